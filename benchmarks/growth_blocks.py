"""What holds growth back, and how far the slices of an element come apart, while a pack runs.

    python -m benchmarks.growth_blocks time_springs_low --slices 10 --iterations 3000 [--reduced] [NAME=VALUE ...]

Steps the example directly (no coarse stage) at `--slices` and, every 200 iterations, prints: mean and
smallest g; how many slices have a vertex overlapping another element, outside the container, or a
neighbour within the growth threshold; how many sit at their steady-size cap; for each element's
smallest slice (the one that holds the element back) which of those it is; how many time-edge
probes overlap; the median and largest distance between the centroids of two neighbouring slices
of an element, box units; and for the guided elements together, their median g and how many of their
slices overlap, and how many of those only through a time or outline probe (no vertex of the slice
inside anything: a tube passing through another between slices). benchmarks/README, "Guided
elements stay small", quotes it on aquatic.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np
import warp as wp

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from apak.api import with_options  # noqa: E402
from apak_scene.examples import example_scenes  # noqa: E402
from benchmarks.pack_example import overrides  # noqa: E402
from solver.kernels.launch import Launcher  # noqa: E402
from solver.model_build import build_model  # noqa: E402
from solver.run.step import Solver  # noqa: E402


def per_slice_any(values: np.ndarray, first: np.ndarray, count: np.ndarray) -> np.ndarray:
    return np.array([values[f : f + c].any() for f, c in zip(first, count)])


def probe_only_overlap(model, work) -> np.ndarray:
    """Per vertex: overlapping by a probe's hand-over alone, not by its own position.

    The collision kernel sets a vertex's own flag; the probe gather ORs in its probes' flags. A
    vertex none of whose probes overlaps holds its own flag; one flagged while a probe overlaps may
    be either, so it counts as probe-only when the vertex itself lies outside (its gap > 0)."""
    flagged = work.vertex_overlap.numpy() != 0
    overlapping_probes = work.probe_overlap.numpy() != 0
    from_probe = np.zeros(len(flagged), dtype=bool)
    from_probe[model.probe_a.numpy()[overlapping_probes]] = True
    from_probe[model.probe_b.numpy()[overlapping_probes]] = True
    return flagged & from_probe & (work.vertex_gap.numpy() > 0.0)


def guided_figures(model, work, g: np.ndarray, slice_overlap: np.ndarray, guided_elements: list[int]) -> str:
    """The guided elements' median g and overlapping slices (and those by probes only), from the
    per-slice figures `report` has already read back."""
    if not guided_elements:
        return ""
    first, count = model.slice_first_vertex.numpy(), model.slice_vertex_count.numpy()
    slices = np.isin(model.slice_element.numpy(), guided_elements)
    overlapping = slice_overlap & slices
    by_vertex = work.vertex_overlap.numpy().astype(bool) & ~probe_only_overlap(model, work)
    by_probe_only = overlapping & ~per_slice_any(by_vertex, first, count)
    return (
        f"  guided: g median {np.median(g[slices]):.3f}, slices overlapping {overlapping.sum()} of {slices.sum()}, "
        f"{by_probe_only.sum()} of them by probes only"
    )


def report(model, state, work, options, guided_elements: list[int]) -> str:
    first, count = model.slice_first_vertex.numpy(), model.slice_vertex_count.numpy()
    element = model.slice_element.numpy()
    overlap = per_slice_any(work.vertex_overlap.numpy(), first, count)
    outside = per_slice_any(work.vertex_outside.numpy(), first, count)
    gap = work.vertex_gap.numpy()
    close = np.array([gap[f : f + c].min() for f, c in zip(first, count)]) <= options.growth_threshold
    g = state.slice_scale.numpy()
    cap = np.minimum(work.element_min_scale.numpy()[element] * (1 + options.growth_spread), options.max_scale)
    capped = g >= cap - 1e-6
    held = {"overlap": 0, "outside": 0, "close": 0, "free": 0}
    for e in range(element.max() + 1):
        slices = np.flatnonzero(element == e)
        s = slices[np.argmin(g[slices])]
        held["overlap" if overlap[s] else "outside" if outside[s] else "close" if close[s] else "free"] += 1
    probes = int((work.probe_overlap.numpy() != 0).sum())
    positions = state.positions.numpy()
    centroids = np.array([positions[f : f + c, :2].mean(axis=0) for f, c in zip(first, count)])
    same = element[1:] == element[:-1]
    steps = np.linalg.norm(np.diff(centroids, axis=0), axis=1)[same]
    return (
        f"g {g.mean():.3f}/{g.min():.3f}  slices overlapping {overlap.sum()} outside {outside.sum()} "
        f"close {close.sum()} capped {capped.sum()} of {len(g)}  smallest slice held by {held}  "
        f"probes overlapping {probes}/{len(work.probe_overlap)}  "
        f"slice-to-slice step median {np.median(steps):.2f} max {steps.max():.2f}"
        f"{guided_figures(model, work, g, overlap, guided_elements)}"
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene")
    parser.add_argument("overrides", nargs="*", help="NAME=VALUE Options overrides")
    parser.add_argument("--slices", type=int, default=10)
    parser.add_argument("--iterations", type=int, default=1000)
    parser.add_argument("--reduced", action="store_true")
    args = parser.parse_args(argv)
    scene = with_options(
        example_scenes(reduced=args.reduced)[args.scene],
        slices=args.slices,
        coarse_slices=0,
        **overrides(args.overrides),
    )
    wp.init()
    model, state, layout = build_model(scene)
    guided_elements = [k for k, placed in enumerate(layout.placed) if placed.guide is not None]
    with Launcher(1) as launcher:
        solver = Solver(model, launcher=launcher)
        for iteration in range(1, args.iterations + 1):
            solver.step(state, scene.options.timestep)
            if iteration % 200 == 0 or iteration == args.iterations:
                print(
                    f"iteration {iteration}: {report(model, state, solver.work, scene.options, guided_elements)}",
                    flush=True,
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
