"""Benchmark scenes at the scale of each row of the paper's Table 1, plus a `tiny` row for smoke tests.

Every row is built from `apak_scene.artwork` elements with `SceneBuilder`: the paper's element
count, 100 slices, the loop constraint on, animated unguided elements and two guided ones. The
slice resolution (`apak:option:boundarySamples`, `apak:option:interiorSpacing`) is tuned per row so
that vertices, springs and envelope triangles land within 15 % of the paper's row (checked with
`solver.types.layout_scene(scene).sizes['total']`), with `autoBoundarySamples` off so that they stay where
they were tuned. The artwork is not the paper's (there is no
giraffe or lion mane here); the rows reproduce the model sizes, not the pictures.

    python -m benchmarks.scenes --out DIR [--row NAME ...]

writes DIR/<row>.usda for each row and prints the sizes beside the paper's.
"""

from __future__ import annotations

import argparse
import copy
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from apak_scene import artwork
from apak_scene.author import SceneBuilder, write_scene
from apak_scene.scene import Element, Scene

TOLERANCE = 0.15  # relative size error allowed against the paper's row


@dataclass(frozen=True)
class PaperRow:
    """One row of Table 1 (the authors' C++ on an i7-4790, 8 threads)."""

    label: str
    elements: int
    vertices: int
    springs: int
    triangles: int
    time_s: int  # simulation time


PAPER = {
    "aquatic": PaperRow("Aquatic animals (Fig. 1)", 37, 97_800, 623_634, 106_000, 1 * 3600 + 6 * 60 + 35),
    "snake_bird": PaperRow("Snake and bird (Fig. 11)", 37, 58_700, 370_571, 58_700, 1 * 3600 + 1 * 60 + 32),
    "penguin_giraffe": PaperRow("Penguin to giraffe (Fig. 12)", 33, 124_300, 824_164, 143_000, 1 * 3600 + 19 * 60 + 50),
    "heart_stars": PaperRow("Heart stars (Fig. 13c)", 26, 85_200, 598_218, 85_800, 23 * 60 + 8),
    "animals": PaperRow("Animals (Fig. 15b)", 34, 69_600, 444_337, 69_800, 1 * 3600 + 0 * 60 + 19),
    "lion": PaperRow("Lion (Fig. 14b)", 16, 39_400, 236_086, 41_800, 41 * 60 + 56),
}


# --------------------------------------------------------------------------- geometry helpers


def arc_targets(radius: float, start_deg: float, sweep_deg: float, n: int = 9, centre=(0.0, 0.0)) -> np.ndarray:
    """n guide targets (x, y, t) on a circle from start_deg, sweeping sweep_deg (negative: clockwise)."""
    t = np.linspace(0.0, 1.0, n)
    a = np.radians(start_deg + sweep_deg * t)
    return np.column_stack([centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a), t])


def swing_targets(radius: float, from_deg: float, to_deg: float, n: int = 9) -> np.ndarray:
    """Targets that go along an arc and back: a closed path, so a guide can loop onto itself."""
    t = np.linspace(0.0, 1.0, n)
    a = np.radians(from_deg + (to_deg - from_deg) * np.sin(np.pi * t) ** 2)
    return np.column_stack([radius * np.cos(a), radius * np.sin(a), t])


def square(side: float) -> np.ndarray:
    h = side / 2.0
    return np.array([[-h, -h], [h, -h], [h, h], [-h, h]])


def half_ring(r_out: float, r_in: float, n_out: int = 48, n_in: int = 24) -> np.ndarray:
    """The right half of a ring (a lion's half mane, Fig. 14b simulates only half): a C shape, CCW."""
    outer = np.radians(np.linspace(-90.0, 90.0, n_out))
    inner = np.radians(np.linspace(90.0, -90.0, n_in))
    return np.vstack(
        [
            np.column_stack([r_out * np.cos(outer), r_out * np.sin(outer)]),
            np.column_stack([r_in * np.cos(inner), r_in * np.sin(inner)]),
        ]
    )


def _named(element: Element, name: str, **attrs) -> Element:
    e = copy.deepcopy(element)
    e.name = name
    for k, v in attrs.items():
        setattr(e, k, v)
    return e


def _swap_pair(b: SceneBuilder, element: Element, radius: float, stem: str, centre=(0.0, 0.0), **attrs) -> None:
    """Two guided copies walking clockwise half way round a circle, trading places: a loop between elements."""
    a_name, b_name = f"{stem}_a", f"{stem}_b"
    b.add_guide(element, arc_targets(radius, 90.0, -180.0, centre=centre), name=a_name, loop_to=b_name, **attrs)
    b.add_guide(element, arc_targets(radius, -90.0, -180.0, centre=centre), name=b_name, loop_to=a_name, **attrs)


# --------------------------------------------------------------------------- rows

UPRIGHT = dict(orientation="preferred", preferred_angle=0.0)


def aquatic(boundary_samples: int = 14, interior_spacing: float = 0.175, **options) -> Scene:
    """Fig. 1: fish, sharks, Pac-Man fish and stars in a disc; two penguins swap places."""
    b = SceneBuilder.from_container(artwork.circle_container(250.0))
    for e, w in (
        (artwork.fish(), 3.0),
        (artwork.shark(), 1.0),
        (artwork.pacman_fish(), 2.0),
        (artwork.star(5, +1, name="star"), 1.0),
    ):
        b.add_element(e, weight=w)
    _swap_pair(b, artwork.penguin(), 150.0, "penguin", **UPRIGHT)
    b.set_options(
        element_count=35,
        k_boundary=40.0,
        boundary_samples=boundary_samples,
        auto_boundary_samples=False,
        interior_spacing=interior_spacing,
        **options,
    )
    return b.build(validate=False)


def snake_bird(boundary_samples: int = 8, interior_spacing: float = 0.2, **options) -> Scene:
    """Fig. 11: birds and snakes in a ring; a snake chases a bird round it (each guide loops onto itself)."""
    b = SceneBuilder.from_container(artwork.annulus_container(250.0, 90.0))
    b.add_element(artwork.bird())
    b.add_element(artwork.snake())
    b.add_guide(artwork.snake(), arc_targets(170.0, 0.0, -360.0, 13), name="snake_lead")
    b.add_guide(artwork.bird(), arc_targets(170.0, 180.0, -360.0, 13), name="bird_lead")
    b.set_options(
        element_count=35,
        k_boundary=40.0,
        boundary_samples=boundary_samples,
        auto_boundary_samples=False,
        interior_spacing=interior_spacing,
        **options,
    )
    return b.build(validate=False)


def penguin_giraffe(boundary_samples: int = 22, interior_spacing: float = 0.14, **options) -> Scene:
    """Fig. 12: waddling penguins and upright 'giraffes' (a standing shark stands in) in a square, torsion on."""
    b = SceneBuilder(square(500.0))
    b.add_element(artwork.penguin(), torsion=True, **UPRIGHT)
    b.add_element(_named(artwork.shark(), "giraffe"), torsion=True, orientation="preferred", preferred_angle=90.0)
    _swap_pair(b, artwork.penguin(), 150.0, "penguin", torsion=True, **UPRIGHT)
    b.set_options(
        element_count=31,
        k_boundary=40.0,
        boundary_samples=boundary_samples,
        auto_boundary_samples=False,
        interior_spacing=interior_spacing,
        **options,
    )
    return b.build(validate=False)


def heart_stars(boundary_samples: int = 17, interior_spacing: float = 0.147, **options) -> Scene:
    """Fig. 13c: stars turning both ways, one kind pulsating, in a heart; two stars swap places."""
    b = SceneBuilder.from_container(artwork.heart_container(250.0))
    b.add_element(artwork.star(5, +1, name="star5_ccw"), **UPRIGHT)
    b.add_element(artwork.star(5, -1, name="star5_cw"), **UPRIGHT)
    b.add_element(artwork.star(6, +1, name="star6_ccw", pulsate=True), **UPRIGHT)
    b.add_element(artwork.star(4, -1, name="star4_cw"), **UPRIGHT)
    _swap_pair(b, artwork.star(5, +1, name="lead_star"), 80.0, "star", centre=(0.0, -20.0), **UPRIGHT)
    b.set_options(
        element_count=24,
        k_boundary=40.0,
        boundary_samples=boundary_samples,
        auto_boundary_samples=False,
        interior_spacing=interior_spacing,
        **options,
    )
    return b.build(validate=False)


def animals(boundary_samples: int = 10, interior_spacing: float = 0.16, **options) -> Scene:
    """Fig. 15b: a mixed bag of animals in a disc; two Pac-Man fish swap places."""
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
    _swap_pair(b, artwork.pacman_fish(), 150.0, "pacman")
    b.set_options(
        element_count=32,
        k_boundary=40.0,
        boundary_samples=boundary_samples,
        auto_boundary_samples=False,
        interior_spacing=interior_spacing,
        **options,
    )
    return b.build(validate=False)


def lion(boundary_samples: int = 13, interior_spacing: float = 0.14, **options) -> Scene:
    """Fig. 14b: half a lion's mane (a C-shaped half ring), animated elements with torsion on;
    two guided fish swing along the mane and back."""
    b = SceneBuilder(half_ring(250.0, 110.0))
    for e in (artwork.fish(), artwork.bird(), artwork.shark()):
        b.add_element(e, torsion=True)
    b.add_guide(artwork.fish(), swing_targets(185.0, -60.0, -10.0), name="fish_low", torsion=True)
    b.add_guide(artwork.fish(), swing_targets(185.0, 60.0, 10.0), name="fish_high", torsion=True)
    b.set_options(
        element_count=14,
        k_boundary=40.0,
        boundary_samples=boundary_samples,
        auto_boundary_samples=False,
        interior_spacing=interior_spacing,
        **options,
    )
    return b.build(validate=False)


def tiny(boundary_samples: int = 10, interior_spacing: float = 0.3, **options) -> Scene:
    """For smoke tests: six elements (two guided, swapping), 8 slices, fast growth; packs in seconds."""
    b = SceneBuilder.from_container(artwork.circle_container(250.0))
    b.add_element(artwork.fish())
    b.add_element(artwork.star(5, +1, name="star"))
    _swap_pair(b, artwork.penguin(), 150.0, "penguin", **UPRIGHT)
    settings = dict(
        element_count=4,
        slices=8,
        frames=24,
        growth_rate=0.5,
        k_boundary=40.0,
        max_iterations=2000,
        boundary_samples=boundary_samples,
        auto_boundary_samples=False,
        interior_spacing=interior_spacing,
    )
    settings.update(options)
    b.set_options(**settings)
    return b.build(validate=False)


ROWS: dict[str, Callable[..., Scene]] = {
    "tiny": tiny,
    "aquatic": aquatic,
    "snake_bird": snake_bird,
    "penguin_giraffe": penguin_giraffe,
    "heart_stars": heart_stars,
    "animals": animals,
    "lion": lion,
}
PAPER_ROWS = tuple(PAPER)  # the real rows, in the paper's order


def build_scene(name: str, **options) -> Scene:
    """The benchmark scene of a row; keyword options override the row's (Options field names)."""
    try:
        builder = ROWS[name]
    except KeyError:
        raise KeyError(f"unknown row {name!r}; rows: {', '.join(ROWS)}") from None
    return builder(**options)


def scene_sizes(scene: Scene) -> dict:
    """Elements, vertices, springs (all classes, target springs included) and envelope triangles."""
    from solver.model_build import layout_scene  # the solver pulls in Warp; keep `import benchmarks.scenes` light

    layout = layout_scene(scene)
    total = layout.sizes["total"]
    return {
        "elements": len(layout.placed),
        "slices": int(scene.options.slices),
        "vertices": int(total["vertices"]),
        "springs": int(total["springs_total"]),
        "triangles": int(total["envelope_triangles"]),
        "vertices_per_slice": total["vertices"] / max(total["slices"], 1),
    }


def size_errors(name: str, sizes: dict) -> dict:
    """Relative error of each size against the paper's row ({} for rows the paper lacks)."""
    paper = PAPER.get(name)
    if paper is None:
        return {}
    return {k: sizes[k] / getattr(paper, k) - 1.0 for k in ("elements", "vertices", "springs", "triangles")}


def _fmt_delta(x: float) -> str:
    return f"{100.0 * x:+.1f}%"


def sizes_table(results: dict[str, dict]) -> str:
    head = (
        "| row | elements (paper) | vertices (paper, Δ) | springs (paper, Δ) | triangles (paper, Δ) | vertices/slice |"
    )
    lines = [head, "|---|---|---|---|---|---|"]
    for name, s in results.items():
        p = PAPER.get(name)
        err = size_errors(name, s)

        def cell(key):
            if p is None:
                return f"{s[key]:,}"
            return f"{s[key]:,} ({getattr(p, key):,}, {_fmt_delta(err[key])})"

        lines.append(
            f"| {name} | {cell('elements')} | {cell('vertices')} | {cell('springs')} | {cell('triangles')} "
            f"| {s['vertices_per_slice']:.1f} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.scenes", description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", required=True, help="folder for the .usda files")
    parser.add_argument("--row", action="append", choices=list(ROWS), help="only these rows (repeatable)")
    args = parser.parse_args(argv)
    import apak_scene  # noqa: F401  registers the schema
    from apak_scene.load import load

    os.makedirs(args.out, exist_ok=True)
    results, bad = {}, []
    for name in args.row or list(ROWS):
        started = time.perf_counter()
        path = write_scene(build_scene(name), os.path.join(args.out, f"{name}.usda"))
        sizes = scene_sizes(load(path))  # what the file holds, as `apak stats` would count it
        results[name] = sizes
        if any(abs(e) > TOLERANCE for e in size_errors(name, sizes).values()):
            bad.append(name)
        print(f"wrote {path} ({time.perf_counter() - started:.1f} s)", file=sys.stderr)
    print(sizes_table(results))
    if bad:
        print(f"rows outside {TOLERANCE:.0%} of the paper: {', '.join(bad)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
