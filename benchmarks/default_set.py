"""The default set: scenes nobody tuned, the benchmark on which the solver's default options are chosen.

Every scene sets content only: its container, its elements (art, animation, weight, orientation),
their count (`apak:option:elementCount`) and its guides. Every other option stays at the schema
default, as a new user has it, so that a default chosen here is measured where it will be used.
Together the scenes cover convex and non-convex containers, containers with a hole and animated
ones; art from a public icon set (the Material Design icons in examples/icons, through the SVG
importer) and from `apak_scene.artwork`; keyframed outlines and xformOp animation (turn, swing,
pulse); scenes with and without guides; 10 to 40 elements. Nothing is random: a scene is the same
file every time.

    python -m benchmarks.default_set --out DIR [--scene NAME ...]

writes DIR/<name>.usda for each scene (all by default) and prints one line per scene: its element
count, its container's kind and its total vertices, as `apak stats` counts them.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from dataclasses import fields, replace
from pathlib import Path

import numpy as np
from shapely.geometry import Polygon

from apak_scene import artwork
from apak_scene.author import SceneBuilder, write_scene
from apak_scene.examples import trading_places
from apak_scene.load import load
from apak_scene.scene import Container, Element, Options, Scene, TransformKeys
from apak_scene.svg import read_svg_container, read_svg_element
from benchmarks.scenes import arc_targets

ICONS = Path(__file__).resolve().parents[1] / "examples" / "icons"
ICON_NAMES = (
    "bee",
    "bird",
    "cat",
    "dog",
    "elephant",
    "fish",
    "horse",
    "owl",
    "penguin",
    "rabbit",
    "snail",
    "spider",
    "turtle",
)
# The icons ship black; one colour each tells neighbours apart in renders (linear RGB).
ICON_COLOURS = dict(
    zip(
        ICON_NAMES,
        [
            (0.80, 0.18, 0.12),
            (0.90, 0.55, 0.05),
            (0.62, 0.62, 0.02),
            (0.20, 0.55, 0.12),
            (0.04, 0.45, 0.40),
            (0.05, 0.30, 0.70),
            (0.30, 0.15, 0.65),
            (0.60, 0.10, 0.50),
            (0.35, 0.22, 0.10),
            (0.15, 0.15, 0.15),
            (0.85, 0.30, 0.45),
            (0.10, 0.60, 0.75),
            (0.45, 0.70, 0.10),
        ],
    )
)
UPRIGHT = dict(orientation="preferred")  # preferred_angle stays at its default, 0: the art's own up

# One time code per frame: the stage's time range then gives the default frame count, and the
# settings prim authors apak:option:elementCount alone.
TIME_CODES = Options().frames


# --------------------------------------------------------------------------- xformOp animations


def turn(direction: int = +1) -> TransformKeys:
    """One full turn over the loop (counter-clockwise for +1)."""
    return TransformKeys(rotate=np.array([[0.0, 0.0], [1.0, 360.0 * direction]]))


def swing(amplitude_deg: float = 20.0) -> TransformKeys:
    """A rotation back and forth: 0, +a, 0, -a, 0 at quarters of the loop."""
    t = np.linspace(0.0, 1.0, 5)
    return TransformKeys(rotate=np.column_stack([t, amplitude_deg * np.array([0.0, 1.0, 0.0, -1.0, 0.0])]))


def pulse(peak: float = 1.2) -> TransformKeys:
    """A scale up to `peak` at half the loop and back down."""
    return TransformKeys(scale=np.array([[0.0, 1.0, 1.0], [0.5, peak, peak], [1.0, 1.0, 1.0]]))


def cycle_motions(names) -> dict[str, TransformKeys]:
    """Turn, swing and pulse in turn over `names`, every other turn clockwise."""
    motions = {}
    for i, name in enumerate(names):
        if i % 3 == 0:
            motions[name] = turn(+1 if i % 6 == 0 else -1)
        elif i % 3 == 1:
            motions[name] = swing()
        else:
            motions[name] = pulse()
    return motions


# --------------------------------------------------------------------------- art


def icon(name: str, motion: TransformKeys | None = None) -> Element:
    """A Material Design icon read by the SVG importer, in its colour, with `motion` as its xformOps."""
    element = read_svg_element(ICONS / f"{name}.svg")
    colour = np.asarray(ICON_COLOURS[name], dtype=np.float64)
    paths = [replace(p, color=colour) for p in element.paths]
    return replace(element, paths=paths, transform=motion or TransformKeys())


def svg_heart() -> Container:
    """The heart drawn for the icon example (examples/icons/heart.svg), 100 units square."""
    return read_svg_container(ICONS / "heart.svg")


# --------------------------------------------------------------------------- scenes


def disc_fish() -> Scene:
    """A disc of fish, Pac-Man fish and turning stars: the simplest case, convex, no guides."""
    b = SceneBuilder.from_container(artwork.circle_container(250.0))
    b.add_element(artwork.fish(), weight=2.0)
    b.add_element(artwork.pacman_fish())
    b.add_element(artwork.star(5, +1, name="star"))
    b.set_options(element_count=10)
    return b.build()


def box_icons() -> Scene:
    """Icons turning both ways and swinging in a rectangle, one still: icon art animated by xformOps only."""
    b = SceneBuilder.from_container(artwork.rectangle_container(500.0, 400.0))
    motions = {"bee": turn(+1), "cat": swing(), "dog": swing(), "owl": None, "turtle": turn(-1)}
    for name, motion in motions.items():
        b.add_element(icon(name, motion))
    b.set_options(element_count=14)
    return b.build()


def ring_snake_bird() -> Scene:
    """Snakes, birds and fish in a ring, one bird guided once round it: a hole in the middle."""
    b = SceneBuilder.from_container(artwork.annulus_container(250.0, 90.0))
    for e in (artwork.bird(), artwork.snake(), artwork.fish()):
        b.add_element(e)
    # Clockwise, midway between the hole and the rim, ending where it starts: it loops onto itself.
    b.add_guide(artwork.bird("bird_lead"), arc_targets(170.0, 90.0, -360.0, 13))
    b.set_options(element_count=18)
    return b.build()


def lion_mix() -> Scene:
    """Mane locks, penguins and stars round a lion's face: non-convex, with a non-convex hole."""
    b = SceneBuilder.from_container(artwork.lion_container(250.0))
    b.add_element(artwork.mane_lock(), weight=2.0)
    b.add_element(artwork.penguin(), **UPRIGHT)
    b.add_element(artwork.star(5, -1, name="star"))
    b.set_options(element_count=22)
    return b.build()


def beating_heart_icons() -> Scene:
    """Swinging, pulsing and turning icons in a heart that beats twice a loop: an animated container."""
    b = SceneBuilder.from_container(artwork.pulsing(artwork.heart_container(250.0), keys=16, area_change=0.15, beats=2))
    for name, motion in cycle_motions(("fish", "rabbit", "snail", "bird", "spider", "elephant")).items():
        b.add_element(icon(name, motion))
    b.set_options(element_count=26)
    return b.build()


def icon_heart() -> Scene:
    """The scene a user reported: 30 elements drawn from the 13 icons in the SVG heart, turning, swinging
    and pulsing by xformOps, and a waddling penguin icon guided round the heart's middle."""
    b = SceneBuilder.from_container(svg_heart())
    for name, motion in cycle_motions(ICON_NAMES).items():
        b.add_element(icon(name, motion))
    # Clockwise, every target 11 units (an eighth of the heart's width) from the rim: centred below the
    # heart's centroid (50, 56.6), where the notch on top comes down to y = 79.
    b.add_guide(
        icon("penguin", swing(10.0)),
        arc_targets(20.0, 90.0, -360.0, 13, centre=(50.0, 48.0)),
        name="penguin_lead",
        **UPRIGHT,
    )
    b.set_options(element_count=30)
    return b.build()


def heart_penguins() -> Scene:
    """Turning penguin-giraffes, sharks and Pac-Man fish in a heart, two penguins trading places."""
    b = SceneBuilder.from_container(artwork.heart_container(250.0))
    for e in (artwork.penguin_giraffe(), artwork.shark(), artwork.pacman_fish()):
        b.add_element(e)
    # Radius 80, not the disc's 150: the heart's notch on top comes down to y = 114, and a penguin
    # starting 14 units below it (radius 100) already leaves the heart at its initial size.
    b.guides.extend(trading_places(artwork.penguin(), "penguin", radius=80.0, **UPRIGHT))
    b.set_options(element_count=34)
    return b.build()


def swimming_school() -> Scene:
    """A big fish swimming (its tail swings, its body bobs), full of fish, sharks and Pac-Man fish."""
    b = SceneBuilder.from_container(artwork.swimming_fish_container(250.0, keys=16, swings=1))
    b.add_element(artwork.fish(), weight=2.0)
    b.add_element(artwork.shark())
    b.add_element(artwork.pacman_fish())
    b.set_options(element_count=40)
    return b.build()


SCENES: dict[str, Callable[[], Scene]] = {
    "disc_fish": disc_fish,
    "box_icons": box_icons,
    "ring_snake_bird": ring_snake_bird,
    "lion_mix": lion_mix,
    "beating_heart_icons": beating_heart_icons,
    "icon_heart": icon_heart,
    "heart_penguins": heart_penguins,
    "swimming_school": swimming_school,
}


# --------------------------------------------------------------------------- writing and reporting


def build(name: str, out_dir) -> str:
    """Write scene `name` to out_dir/<name>.usda (atomically, checked by loading it back); returns the path."""
    return write_scene(SCENES[name](), os.path.join(os.fspath(out_dir), f"{name}.usda"), time_codes=TIME_CODES)


def tuned_options(scene: Scene) -> list[str]:
    """The options of `scene` other than element_count that differ from the schema defaults."""
    defaults = Options()
    return [
        f.name
        for f in fields(Options)
        if f.name != "element_count" and getattr(scene.options, f.name) != getattr(defaults, f.name)
    ]


def container_kind(container: Container) -> str:
    """Its outline convex or not, its holes, and whether it is animated."""
    outline = Polygon(container.outer)
    convex = outline.area >= outline.convex_hull.area * (1.0 - 1e-9)
    words = ["convex outline" if convex else "non-convex outline"]
    if container.holes:
        words.append(f"{len(container.holes)} hole" + ("s" if len(container.holes) > 1 else ""))
    if container.animated:
        words.append("animated")
    return ", ".join(words)


def summary_line(name: str, scene: Scene) -> str:
    """One line on a loaded scene: elements, container kind, total vertices as `apak stats` counts them."""
    # Imported here: a module that only builds the scenes need not load the solver and Warp.
    from solver.model_build import layout_scene

    vertices = layout_scene(scene).sizes["total"]["vertices"]
    elements = f"{scene.options.element_count} elements + {len(scene.guides)} guided"
    return f"{name:<20} {elements:<24} {container_kind(scene.container):<30} {vertices:>9,} vertices"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.default_set", description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", required=True, metavar="DIR", help="folder for the .usda files")
    parser.add_argument(
        "--scene",
        nargs="+",
        choices=list(SCENES),
        metavar="NAME",
        help=f"only these scenes (default: all of {', '.join(SCENES)})",
    )
    args = parser.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    for name in args.scene or list(SCENES):
        scene = load(build(name, args.out))
        tuned = tuned_options(scene)
        if tuned:
            raise SystemExit(f"default_set: {name} sets options beyond its content: {', '.join(tuned)}")
        print(summary_line(name, scene), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
