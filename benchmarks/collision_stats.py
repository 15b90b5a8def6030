"""What the collision kernel does per boundary vertex: cells, segments and exact triangle tests, and how
far away the exactly-tested triangles are. The profile says the collision kernel is most of an
iteration; this says what its work is made of.

    python -m benchmarks.collision_stats [--row lion] [--grown-from-slices 10 [--after 300]] [--json FILE]

The counting kernel walks the collision grid exactly as solver.kernels.collision.collision_kernel does (the
5x5x5 block of cells, own-element segments skipped, a segment of the inner 3x3x3 block tested
triangle by triangle when its box is within a cell width of the vertex, else counted as one weighted
far-field point) and counts instead of pushing. It applies the per-segment test the kernel's docstring
describes, to every segment; the kernel's source (as of this writing) overwrites its inner-block flag
with the first segment's result, so later segments of that cell go far-field and it does slightly
fewer exact tests than counted here (see benchmarks/experiments/collision_whatif.py). If the solver's
traversal changes, update `count_kernel` with it. It counts the slice-boundary vertices only, not the
time-edge probes the kernel also serves (`apak:option:timeProbes`; they search the inner 3x3x3 block only).
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
import warp as wp

from solver.kernels.collision import closest_point_on_triangle
from solver.kernels.spatial import SHELL, cell_coords, grid_cell

SHELL_CELLS = wp.constant(SHELL)
BINS = (3.0, 10.0, 20.0, 40.0)  # distance bins of the exact tests, box units (3 = the stop distance)
NB = len(BINS) + 1
COUNTERS = ("cells", "nonempty_cells", "own_segments", "far_segments", "near_segments", "exact_triangles")


@wp.kernel
def count_kernel(
    positions: wp.array(dtype=wp.vec3),
    vertex_element: wp.array(dtype=wp.int32),
    boundary_vertices: wp.array(dtype=wp.int32),
    envelope: wp.array(dtype=wp.vec3i),
    sorted_triangles: wp.array(dtype=wp.int32),
    segment_start: wp.array(dtype=wp.int32),
    segment_end: wp.array(dtype=wp.int32),
    segment_element: wp.array(dtype=wp.int32),
    segment_lo: wp.array(dtype=wp.vec3),
    segment_hi: wp.array(dtype=wp.vec3),
    cell_start: wp.array(dtype=wp.int32),
    origin: wp.vec3,
    inv_cell: wp.vec3,
    dims: wp.vec3i,
    bins: wp.array(dtype=wp.float32),
    counts: wp.array2d(dtype=wp.int32),  # (boundary vertices, COUNTERS)
    histogram: wp.array2d(dtype=wp.int32),  # (boundary vertices, NB)
):
    i = wp.tid()
    v = boundary_vertices[i]
    p = positions[v]
    own = vertex_element[v]
    home = cell_coords(p, origin, inv_cell, dims)
    cell_width = 1.0 / inv_cell[0]  # x and y; the exact zone is a distance
    cells = int(0)
    nonempty = int(0)
    own_segments = int(0)
    far = int(0)
    near_segments = int(0)
    exact = int(0)
    for dz in range(-SHELL_CELLS, SHELL_CELLS + 1):
        for dy in range(-SHELL_CELLS, SHELL_CELLS + 1):
            for dx in range(-SHELL_CELLS, SHELL_CELLS + 1):
                cell = grid_cell(wp.vec3i(home[0] + dx, home[1] + dy, home[2] + dz), dims)
                if cell < 0:
                    continue
                cells += 1
                if cell_start[cell + 1] > cell_start[cell]:
                    nonempty += 1
                near_block = wp.max(wp.max(wp.abs(dx), wp.abs(dy)), wp.abs(dz)) <= 1
                for s in range(cell_start[cell], cell_start[cell + 1]):
                    if segment_element[s] == own:
                        own_segments += 1
                        continue
                    near = near_block
                    if near:
                        gap = wp.max(wp.max(segment_lo[s] - p, p - segment_hi[s]), wp.vec3(0.0))
                        near = wp.length(gap) <= cell_width
                    if not near:
                        far += 1
                        continue
                    near_segments += 1
                    for k in range(segment_start[s], segment_end[s]):
                        tri = envelope[sorted_triangles[k]]
                        q = closest_point_on_triangle(p, positions[tri[0]], positions[tri[1]], positions[tri[2]])
                        d = wp.length(p - q)
                        exact += 1
                        b = int(0)
                        while b < bins.shape[0] and d >= bins[b]:
                            b += 1
                        histogram[i, b] = histogram[i, b] + 1
    counts[i, 0] = cells
    counts[i, 1] = nonempty
    counts[i, 2] = own_segments
    counts[i, 3] = far
    counts[i, 4] = near_segments
    counts[i, 5] = exact


def collision_counts(model, state, work) -> dict:
    """Per-boundary-vertex work of the collision kernel for the current positions: mean, median, p90, max."""
    grid = work.grid
    grid.build(state.positions, model.envelope, model.envelope_element)
    n = model.boundary_vertices.shape[0]
    counts = wp.zeros((n, len(COUNTERS)), dtype=wp.int32, device=model.device)
    histogram = wp.zeros((n, NB), dtype=wp.int32, device=model.device)
    wp.launch(
        count_kernel,
        dim=n,
        inputs=[
            state.positions,
            model.vertex_element,
            model.boundary_vertices,
            model.envelope,
            grid.values,
            grid.segment_start,
            grid.segment_end,
            grid.segment_element,
            grid.segment_lo,
            grid.segment_hi,
            grid.cell_start,
            grid.origin,
            grid.inv_cell,
            grid.dims,
            wp.array(np.array(BINS, dtype=np.float32), dtype=wp.float32, device=model.device),
        ],
        outputs=[counts, histogram],
        device=model.device,
    )
    c = counts.numpy()
    h = histogram.numpy()
    out = {"boundary_vertices": int(n)}
    for j, name in enumerate(COUNTERS):
        col = c[:, j]
        out[name] = {
            "mean": float(col.mean()),
            "median": float(np.median(col)),
            "p90": float(np.percentile(col, 90)),
            "max": int(col.max()),
        }
    edges = ("0",) + tuple(f"{b:g}" for b in BINS)
    labels = [f"{lo}-{hi}" for lo, hi in zip(edges, edges[1:])] + [f">={BINS[-1]:g}"]
    total = max(int(h.sum()), 1)
    out["exact_distance_share"] = {label: float(h[:, k].sum()) / total for k, label in enumerate(labels)}
    return out


def markdown(results: dict) -> str:
    states = list(results)
    lines = ["| per boundary vertex (mean / p90) | " + " | ".join(states) + " |", "|---|" + "---|" * len(states)]
    for name in COUNTERS:
        cells = [f"{results[s][name]['mean']:.1f} / {results[s][name]['p90']:.0f}" for s in states]
        lines.append(f"| {name.replace('_', ' ')} | " + " | ".join(cells) + " |")
    lines.append("")
    lines.append("| exact tests by distance (box units) | " + " | ".join(states) + " |")
    lines.append("|---|" + "---|" * len(states))
    for label in results[states[0]]["exact_distance_share"]:
        cells = [f"{100 * results[s]['exact_distance_share'][label]:.1f}%" for s in states]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from dataclasses import replace

    from benchmarks.profile_iteration import grown_start, start_from_grown
    from benchmarks.provenance import machine
    from benchmarks.scenes import ROWS, build_scene
    from solver.model_build import build_model
    from solver.run.step import Solver

    parser = argparse.ArgumentParser(prog="python -m benchmarks.collision_stats", description=__doc__.split("\n\n")[0])
    parser.add_argument("--row", default="lion", choices=list(ROWS))
    parser.add_argument("--device", default="cpu", choices=["cpu", "cuda"])
    parser.add_argument("--slices", type=int, help="override the row's slice count")
    parser.add_argument("--grown-from-slices", type=int, help="also count at a grown packing (see profile_iteration)")
    parser.add_argument("--after", type=int, default=300, help="iterations run from the grown packing first")
    parser.add_argument("--grown-cache", metavar="NPZ", help="keep the grown packing here and reuse it next time")
    parser.add_argument("--json", help="write the counts here")
    args = parser.parse_args(argv)
    provenance = machine(args.device)
    wp.config.log_level = wp.LOG_WARNING
    wp.init()
    scene = build_scene(args.row)
    if args.slices:
        scene = replace(scene, options=replace(scene.options, slices=args.slices))
    results = {}
    model, state, layout = build_model(scene, device=args.device)
    solver = Solver(model)
    results["initial configuration"] = collision_counts(model, state, solver.work)
    if args.grown_from_slices:
        grown = grown_start(
            scene,
            args.grown_from_slices,
            args.device,
            log=lambda m: print(m, file=sys.stderr, flush=True),
            cache=args.grown_cache,
        )
        start_from_grown(state, layout, grown)
        for _ in range(args.after):  # let the interpolated slices settle (see profile_iteration --after)
            solver.step(state, scene.options.timestep)
        label = f"grown ({grown['iterations']} iterations, +{args.after})"
        results[label] = collision_counts(model, state, solver.work)
    print(f"Collision work per boundary vertex, row {args.row} ({model.vertex_count:,} vertices)\n")
    print(markdown(results))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"row": args.row, "results": results, "machine": provenance}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
