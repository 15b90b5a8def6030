"""The built-in example scenes, built in memory (examples/make_examples.py writes them to USD).

`demo_scene()` is the small, fast scene `apak demo` runs; `example_scenes()`
gives every example by name, and `example_scenes(reduced=True)` the same
scenes at a resolution small enough to pack in a test. The layouts follow the
paper's figures: aquatic animals in a disc with two penguins that trade places
(Fig. 1), the same with time springs at 1 % (Fig. 16b), a snake and a bird
circling a ring (Fig. 11), penguins that turn into giraffes (Fig. 12), stars
turning both ways and pulsating in a heart (Fig. 13c), a lion's mane along a
radial field, packed as one mirrored half (Fig. 14), the "blender": a
rotating beam among small circles (Fig. 17), and a mixed bag of animals, animated and
packed statically beside it (Fig. 15). Two have animated containers: the heart of stars
beating, and a big swimming fish full of small ones.
"""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np

from . import artwork
from .author import SceneBuilder
from .scene import Element, Guide, Options, Scene


def _arc_targets(radius: float, start_deg: float, sweep_deg: float, n: int = 9) -> np.ndarray:
    """n targets (x, y, t) on a circle from start_deg, sweeping sweep_deg (negative = clockwise)."""
    t = np.linspace(0.0, 1.0, n)
    a = np.radians(start_deg + sweep_deg * t)
    return np.column_stack([radius * np.cos(a), radius * np.sin(a), t])


def _guide(element: Element, name: str, targets: np.ndarray, loop_to: str | None = None, **attrs) -> Guide:
    e = copy.deepcopy(element)
    e.name = name
    for k, v in attrs.items():
        setattr(e, k, v)
    return Guide(element=e, targets=targets, loop_to=loop_to)


def trading_places(element: Element, prefix: str, radius: float = 150.0, **attrs) -> list[Guide]:
    """Two copies of `element` going clockwise half way round a circle, trading places: a loop
    permutation (`prefix`_a ends where `prefix`_b starts, and the other way round)."""
    a, b = f"{prefix}_a", f"{prefix}_b"
    return [
        _guide(element, a, _arc_targets(radius, 90.0, -180.0), loop_to=b, **attrs),
        _guide(element, b, _arc_targets(radius, -90.0, -180.0), loop_to=a, **attrs),
    ]


def penguin_swap(radius: float = 150.0) -> list[Guide]:
    """Two upright penguins trading places (Fig. 1)."""
    return trading_places(artwork.penguin(), "penguin", radius, orientation="preferred", preferred_angle=0.0)


def aquatic_library() -> list[Element]:
    """The aquatic animals of Fig. 1 (the elements examples/library/animals.usda holds, with weights)."""
    els = [artwork.fish(), artwork.shark(), artwork.pacman_fish(), artwork.star(5, +1, name="star")]
    for e, w in zip(els, (3.0, 1.0, 2.0, 1.0)):
        e.weight = w
    return els


def library_elements() -> list[Element]:
    """Every built-in element, as written to examples/library/animals.usda (weights 1)."""
    return [
        artwork.fish(),
        artwork.shark(),
        artwork.pacman_fish(),
        artwork.star(5, +1, name="star"),
        artwork.penguin(),
        artwork.bird(),
        artwork.snake(),
        artwork.circle(),
        artwork.beam(),
        artwork.penguin_giraffe(),
        artwork.mane_lock(),
    ]


def aquatic_scene() -> Scene:
    b = SceneBuilder.from_container(artwork.circle_container(250.0))
    for e in aquatic_library():
        b.add_element(e)
    b.guides.extend(penguin_swap())
    b.set_options(element_count=35)
    return b.build(validate=False)


def time_springs_low_scene() -> Scene:
    """Fig. 16b: the aquatic scene with time springs 1 % as stiff: tighter, but the animals jitter."""
    s = aquatic_scene()
    # Slices this loosely tied jump far between two slices: three probes per time edge, not one, keep
    # their tubes from crossing in between.
    s.options = replace(s.options, k_time=Options().k_time * 0.01, time_probes=3)
    return s


def snake_bird_scene() -> Scene:
    b = SceneBuilder.from_container(artwork.annulus_container(250.0, 90.0))
    b.add_element(artwork.bird())
    b.add_element(artwork.snake())
    # Both lead with their heads (+x in the artwork) along the clockwise path, a quarter turn behind
    # the path's angle, and torsion holds that heading: dragged by its anchor alone, the snake swung
    # about it, turning up to 94 degrees between two slices, and was drawn squashed in between.
    for element, start, name in ((artwork.snake(), 0.0, "snake_lead"), (artwork.bird(), 180.0, "bird_lead")):
        targets = _arc_targets(170.0, start, -360.0, 13)
        b.add_guide(element, targets, name=name, orientations=start - 90.0 - 360.0 * targets[:, 2], torsion=True)
    b.set_options(element_count=35)
    return b.build(validate=False)


def heart_stars_scene() -> Scene:
    """Fig. 13c: stars turning both ways and pulsating, counter-clockwise ones out of phase with clockwise
    ones, so that neighbours can mesh like gears."""
    b = SceneBuilder.from_container(artwork.heart_container(250.0))
    upright = dict(orientation="preferred", preferred_angle=0.0)
    b.add_element(artwork.star(5, +1, name="star5_ccw", pulsate=True), **upright)
    b.add_element(
        artwork.star(5, -1, name="star5_cw", pulsate=True, pulse_phase=0.5, color=(1.0, 0.55, 0.2)), **upright
    )
    b.add_element(artwork.star(6, +1, name="star6_ccw", pulsate=True, color=(0.95, 0.35, 0.45)), **upright)
    b.add_element(
        artwork.star(4, -1, name="star4_cw", pulsate=True, pulse_phase=0.5, color=(0.85, 0.2, 0.3)), **upright
    )
    b.set_options(element_count=26)
    return b.build(validate=False)


def penguins_giraffes_scene() -> Scene:
    """Fig. 12: upright penguins that turn in place, upside down into giraffe heads at t = 0.5 and back;
    torsional forces keep every slice at its scripted orientation."""
    b = SceneBuilder.from_container(artwork.rectangle_container(500.0, 400.0))
    b.add_element(artwork.penguin_giraffe(), orientation="preferred", preferred_angle=0.0, torsion=True)
    # The figure's one parameter: a quarter of the default torsion, so that turning neighbours can
    # still turn out of each other's way.
    b.set_options(element_count=24, k_torsion=0.05)
    return b.build(validate=False)


def lion_mane_scene() -> Scene:
    """Fig. 14: swaying locks of a mane, each pointing along a radial field and kept there by torsion,
    in a lion's head with the face as a hole; one half is packed and mirrored across x."""
    b = SceneBuilder.from_container(artwork.lion_container(250.0))
    b.set_orientation_field("radial")
    field = dict(orientation="field", preferred_angle=0.0, torsion=True)
    b.add_element(artwork.mane_lock(), weight=2.0, **field)
    b.add_element(
        artwork.mane_lock(
            "mane_lock_dark", color=(0.55, 0.27, 0.08), highlight_color=(0.8, 0.45, 0.15), curl_deg=-80.0, sway_deg=16.0
        ),
        **field,
    )
    b.set_options(element_count=16, mirror="x")
    return b.build(validate=False)


def blender_scene() -> Scene:
    """Fig. 17, the failure case: a beam held at the centre turning clockwise once, among small circles
    (which slip past its ends rather than being swept along)."""
    b = SceneBuilder.from_container(artwork.circle_container(250.0))
    b.add_element(artwork.circle("circle", color=(0.3, 0.5, 0.85)))
    centre = [(0.0, 0.0, 0.0), (0.0, 0.0, 0.5), (0.0, 0.0, 1.0)]
    b.add_guide(
        artwork.beam(direction=-1),
        centre,
        name="beam",
        scales=[3.5, 3.5, 3.5],
        orientation="preferred",
        preferred_angle=0.0,
        torsion=True,
    )
    b.set_options(element_count=12)
    return b.build(validate=False)


def animals_scene() -> Scene:
    """Fig. 15b: 34 animated animals of every kind in a disc, two Pac-Man fish trading places."""
    b = SceneBuilder.from_container(artwork.circle_container(250.0))
    for e in (
        artwork.fish(),
        artwork.shark(),
        artwork.pacman_fish(),
        artwork.penguin(),
        artwork.bird(),
        artwork.snake(),
        artwork.star(5, +1, name="star"),
    ):
        b.add_element(e)
    b.guides.extend(trading_places(artwork.pacman_fish(), "pacman"))
    b.set_options(element_count=32)
    return b.build(validate=False)


def animals_static_scene() -> Scene:
    """Fig. 15a: the same animals packed statically (one slice, one frame), as RepulsionPak packs: no
    guides (a still frame has no one to trade places with), the two Pac-Man fish among the 34 unguided."""
    s = animals_scene()
    s.guides = []
    s.options = replace(s.options, slices=1, frames=1, element_count=s.options.element_count + 2)
    return s


def beating_heart_scene() -> Scene:
    """The heart of stars in a container that beats twice per loop, its area swelling by 15 %."""
    s = heart_stars_scene()
    s.container = artwork.pulsing(s.container, keys=16, area_change=0.15, beats=2)
    return s


def fish_school_scene() -> Scene:
    """A big fish whose tail swings and whose body bobs, filled with small fish and
    Pac-Man fish swimming along with it."""
    b = SceneBuilder.from_container(artwork.swimming_fish_container(250.0, keys=16, swings=1))
    b.add_element(artwork.fish(), weight=2.0)
    b.add_element(artwork.pacman_fish())
    b.set_options(element_count=24)
    return b.build(validate=False)


def demo_scene() -> Scene:
    """About a dozen elements in a disc, 16 slices, 60 frames: a packing that finishes quickly."""
    b = SceneBuilder.from_container(artwork.circle_container(250.0))
    b.add_element(artwork.fish(), weight=2.0)
    b.add_element(artwork.star(5, +1, name="star"))
    b.add_element(artwork.pacman_fish())
    b.guides.extend(penguin_swap())
    b.set_options(element_count=10, slices=16, frames=60)
    return b.build(validate=False)


# The resolution of example_scenes(reduced=True): small enough to pack every example in a test.
REDUCED = dict(slices=8, frames=16, boundary_samples=10, growth_rate=0.2, max_iterations=1500)


def reduced_scene(scene: Scene) -> Scene:
    """The same scene at the REDUCED resolution, with half the unguided elements (at least one);
    a static packing (one slice, one frame) stays static."""
    s = copy.deepcopy(scene)
    o = s.options
    reduced = dict(REDUCED, slices=min(REDUCED["slices"], o.slices), frames=min(REDUCED["frames"], o.frames))
    s.options = replace(
        o, **reduced, element_count=max(1, o.element_count // 2) if o.element_count else 0, coarse_slices=0
    )
    return s


def example_scenes(reduced: bool = False) -> dict[str, Scene]:
    """Every example scene by name (the file stem make_examples.py writes); reduced: the
    `reduced_scene` variant of each (what the gallery tests pack), never written to examples/."""
    scenes = {
        "aquatic": aquatic_scene(),
        "snake_bird": snake_bird_scene(),
        "heart_stars": heart_stars_scene(),
        "demo": demo_scene(),
        "penguins_giraffes": penguins_giraffes_scene(),
        "lion_mane": lion_mane_scene(),
        "time_springs_low": time_springs_low_scene(),
        "blender": blender_scene(),
        "animals": animals_scene(),
        "animals_static": animals_static_scene(),
        "beating_heart": beating_heart_scene(),
        "fish_school": fish_school_scene(),
    }
    if reduced:
        scenes = {name: reduced_scene(s) for name, s in scenes.items()}
    return scenes


# Examples an importer writes from the art files beside them (examples/<name>/), not make_examples.py:
# no Scene here builds them, and the full gallery packs their files as the others'.
IMPORTED_EXAMPLES = ("lottie_icons",)

# Which examples make_examples.py writes with their library elements referenced from library/animals.usda.
USES_LIBRARY = ("aquatic", "time_springs_low")
