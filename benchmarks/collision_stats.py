"""What the collision kernel does per collision point (slice-boundary vertex and probe): cells, segments,
exact triangle tests, and how many of those tests the nearest surface point needs. The profile says
the collision kernel is most of an iteration; this says what its work is made of, in counts that do not
depend on the machine's load.

    python -m benchmarks.collision_stats [--row lion] [--slices N]
                                         [--grown-from-slices 10 [--grow-max-iterations N] [--after 300]]
                                         [--grown-cache NPZ] [--json FILE]

`count_kernel` walks the collision grid as solver.kernels.collision.collision_search does (a vertex the
5x5x5 block of cells, a probe the inner 3x3x3; own-element segments skipped; a segment of the inner block
tested triangle by triangle when its box is within a cell width of the point, else, for a vertex, counted
as one weighted far-field point; a probe skipping a segment whose box is farther than its nearest
triangle so far) and keeps the kernel's running nearest triangle with the kernel's own tie rule, so
that it counts what the kernel computes. The neighbour lists visit the same segments in the same order.
If the kernel's traversal changes, update `count_kernel` with it. A probe within an end vertex's clear
radius does no search (solver.kernels.collision.probe_collision_kernel): its counts are zero, and
`clear_radius_skips` is the share of the probes that skip so.

Besides the work done, two figures bound what a search for the nearest triangle alone could save:
`box_skippable_triangles`, the exact tests whose triangle's box is already farther than the running
nearest (they cannot change it), and `within_nearest_triangles`, the triangles whose box is within the
final nearest distance (plus the probes' prune margin): any order of visiting must test those. A
vertex's repulsion sums every exact test, so for vertices these say only what the nearest-point part
of the work is.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
import warp as wp

from solver.kernels.collision import PROBE_PRUNE_MARGIN, box_distance, closest_point_in_frame, collision_point
from solver.kernels.spatial import SHELL, cell_coords, grid_cell
from solver.types import NO_NEIGHBOUR, TIE_TOLERANCE

BINS = (3.0, 10.0, 20.0, 40.0)  # distance bins of the exact tests, box units (3 = the stop distance)
NB = len(BINS) + 1
COUNTERS = (
    "cells",
    "own_segments",
    "far_segments",  # vertices: weighted far-field points (outer shell, and inner-block box misses)
    "box_misses",  # inner-block segments whose box is beyond a cell width (probes skip them)
    "pruned_segments",  # probes: segments whose box is beyond the nearest so far
    "exact_segments",
    "exact_triangles",  # closest-point tests
    "box_skippable_triangles",
    "tie_candidates",  # tests within the tie margin of the nearest so far: the normal is computed
    "within_nearest_triangles",
)
(
    CELLS,
    OWN_SEGMENTS,
    FAR_SEGMENTS,
    BOX_MISSES,
    PRUNED_SEGMENTS,
    EXACT_SEGMENTS,
    EXACT_TRIANGLES,
    BOX_SKIPPABLE_TRIANGLES,
    TIE_CANDIDATES,
    WITHIN_NEAREST_TRIANGLES,
) = (wp.constant(k) for k in range(len(COUNTERS)))
SHELL_CELLS = wp.constant(SHELL)


@wp.func
def triangle_box_distance(p: wp.vec3, a: wp.vec3, ab: wp.vec3, ac: wp.vec3) -> float:
    """From a triangle's frame (solver.kernels.spatial), to within rounding."""
    b = a + ab
    c = a + ac
    return box_distance(p, wp.min(wp.min(a, b), c), wp.max(wp.max(a, b), c))


@wp.kernel
def count_kernel(
    # Model:
    vertex_element: wp.array(dtype=wp.int32),
    boundary_vertices: wp.array(dtype=wp.int32),
    probe_a: wp.array(dtype=wp.int32),
    probe_b: wp.array(dtype=wp.int32),
    probe_w: wp.array(dtype=wp.float32),
    origin: wp.vec3,
    inv_cell: wp.vec3,
    dims: wp.vec3i,
    bins: wp.array(dtype=wp.float32),
    # State in: the positions and this step's collision grid
    positions: wp.array(dtype=wp.vec3),
    sorted_frames: wp.array(dtype=wp.vec3),
    sorted_normals: wp.array(dtype=wp.vec3),
    segment_start: wp.array(dtype=wp.int32),
    segment_end: wp.array(dtype=wp.int32),
    segment_element: wp.array(dtype=wp.int32),
    segment_lo: wp.array(dtype=wp.vec3),
    segment_hi: wp.array(dtype=wp.vec3),
    cell_start: wp.array(dtype=wp.int32),
    # Out:
    counts: wp.array2d(dtype=wp.int32),  # (collision points, COUNTERS)
    histogram: wp.array2d(dtype=wp.int32),  # (collision points, NB)
):
    i = wp.tid()
    p, own = collision_point(i, positions, vertex_element, boundary_vertices, probe_a, probe_b, probe_w)
    is_vertex = i < boundary_vertices.shape[0]
    shell = int(1)
    if is_vertex:
        shell = SHELL_CELLS
    home = cell_coords(p, origin, inv_cell, dims)
    cell_width = 1.0 / inv_cell[0]
    nearest = float(NO_NEIGHBOUR)
    nearest_side = float(0.0)
    # Second walk: 0 counts the work and follows the nearest; 1 counts the triangles within it.
    for walk in range(2):
        for dz in range(-shell, shell + 1):
            for dy in range(-shell, shell + 1):
                for dx in range(-shell, shell + 1):
                    cell = grid_cell(wp.vec3i(home[0] + dx, home[1] + dy, home[2] + dz), dims)
                    if cell < 0:
                        continue
                    if walk == 0:
                        counts[i, CELLS] += 1
                    inner = wp.max(wp.max(wp.abs(dx), wp.abs(dy)), wp.abs(dz)) <= 1
                    for s in range(cell_start[cell], cell_start[cell + 1]):
                        if segment_element[s] == own:
                            if walk == 0:
                                counts[i, OWN_SEGMENTS] += 1
                            continue
                        box = float(NO_NEIGHBOUR)
                        if inner:
                            box = box_distance(p, segment_lo[s], segment_hi[s])
                        if walk == 1:
                            if box <= cell_width and box <= nearest + PROBE_PRUNE_MARGIN:
                                for k in range(segment_start[s], segment_end[s]):
                                    a = sorted_frames[4 * k]
                                    ab = sorted_frames[4 * k + 1]
                                    ac = sorted_frames[4 * k + 2]
                                    if triangle_box_distance(p, a, ab, ac) <= nearest + PROBE_PRUNE_MARGIN:
                                        counts[i, WITHIN_NEAREST_TRIANGLES] += 1
                            continue
                        if box > cell_width:
                            if inner:
                                counts[i, BOX_MISSES] += 1
                            if is_vertex:
                                counts[i, FAR_SEGMENTS] += 1
                            continue
                        if not is_vertex and box > nearest + PROBE_PRUNE_MARGIN:
                            counts[i, PRUNED_SEGMENTS] += 1
                            continue
                        counts[i, EXACT_SEGMENTS] += 1
                        for k in range(segment_start[s], segment_end[s]):
                            a = sorted_frames[4 * k]
                            ab = sorted_frames[4 * k + 1]
                            ac = sorted_frames[4 * k + 2]
                            if triangle_box_distance(p, a, ab, ac) > nearest + PROBE_PRUNE_MARGIN:
                                counts[i, BOX_SKIPPABLE_TRIANGLES] += 1
                            u = p - closest_point_in_frame(p, a, ab, ac, sorted_frames[4 * k + 3])
                            d = wp.length(u)
                            counts[i, EXACT_TRIANGLES] += 1
                            slot = int(0)
                            while slot < bins.shape[0] and d >= bins[slot]:
                                slot += 1
                            histogram[i, slot] += 1
                            if d < nearest + TIE_TOLERANCE:  # the kernel's tie rule
                                counts[i, TIE_CANDIDATES] += 1
                                side = wp.dot(u, sorted_normals[k])
                                if d < nearest - TIE_TOLERANCE or wp.abs(side) > wp.abs(nearest_side):
                                    nearest = wp.min(d, nearest)
                                    nearest_side = side


def probe_skips(model, state, work) -> np.ndarray:
    """Which probes lie within an end vertex's clear radius (by the margin), as probe_collision_kernel tests."""
    x = state.positions.numpy()
    a, b, w = model.probe_a.numpy(), model.probe_b.numpy(), model.probe_w.numpy()[:, None]
    p = (1.0 - w) * x[a] + w * x[b]
    clear = work.vertex_clear.numpy()
    margin = float(PROBE_PRUNE_MARGIN)
    near_a = clear[a] > np.linalg.norm(p - x[a], axis=1) + margin
    return near_a | (clear[b] > np.linalg.norm(p - x[b], axis=1) + margin)


def collision_counts(model, state, work) -> dict:
    """Per collision point work of the collision kernel at the current positions, for the slice-boundary
    vertices and for the probes: mean, median, p90 and max of each counter, and the exact tests by distance."""
    from solver.kernels.forces import eval_collision_forces

    grid = work.grid
    eval_collision_forces(model, state, work)  # this grid, and the vertices' clear radii
    boundary = model.boundary_vertices.shape[0]
    n = boundary + model.probe_a.shape[0]
    counts = wp.zeros((n, len(COUNTERS)), dtype=wp.int32, device=model.device)
    histogram = wp.zeros((n, NB), dtype=wp.int32, device=model.device)
    wp.launch(
        count_kernel,
        dim=n,
        inputs=[
            model.vertex_element,
            model.boundary_vertices,
            model.probe_a,
            model.probe_b,
            model.probe_w,
            grid.origin,
            grid.inv_cell,
            grid.dims,
            wp.array(np.array(BINS, dtype=np.float32), dtype=wp.float32, device=model.device),
            state.positions,
            grid.sorted_frames,
            grid.sorted_normals,
            grid.segment_start,
            grid.segment_end,
            grid.segment_element,
            grid.segment_lo,
            grid.segment_hi,
            grid.cell_start,
        ],
        outputs=[counts, histogram],
        device=model.device,
    )
    c, h = counts.numpy(), histogram.numpy()
    skips = probe_skips(model, state, work)
    c[boundary:][skips] = 0
    h[boundary:][skips] = 0
    edges = ("0",) + tuple(f"{b:g}" for b in BINS)
    labels = [f"{lo}-{hi}" for lo, hi in zip(edges, edges[1:])] + [f">={BINS[-1]:g}"]
    out = {}
    for kind, rows in (("vertices", slice(0, boundary)), ("probes", slice(boundary, n))):
        part, hist = c[rows], h[rows]
        if len(part) == 0:
            continue
        figures = {"points": len(part)}
        for j, name in enumerate(COUNTERS):
            col = part[:, j]
            figures[name] = {
                "mean": float(col.mean()),
                "median": float(np.median(col)),
                "p90": float(np.percentile(col, 90)),
                "max": int(col.max()),
                "total": int(col.sum()),
            }
        if kind == "probes":
            figures["clear_radius_skips"] = float(skips.mean())
        total = max(int(hist.sum()), 1)
        figures["exact_distance_share"] = {label: float(hist[:, k].sum()) / total for k, label in enumerate(labels)}
        out[kind] = figures
    return out


def markdown(results: dict) -> str:
    columns = [(state, kind) for state, kinds in results.items() for kind in kinds]
    head = " | ".join(f"{state}: {kind} ({results[state][kind]['points']:,})" for state, kind in columns)
    lines = [f"| per collision point (mean / p90) | {head} |", "|---|" + "---|" * len(columns)]
    for name in COUNTERS:
        cells = [f"{results[s][k][name]['mean']:.1f} / {results[s][k][name]['p90']:.0f}" for s, k in columns]
        lines.append(f"| {name.replace('_', ' ')} | " + " | ".join(cells) + " |")
    cells = [f"{100 * results[s][k]['clear_radius_skips']:.1f}%" if k == "probes" else "—" for s, k in columns]
    lines.append("| probes skipped by an end's clear radius | " + " | ".join(cells) + " |")
    lines.append("")
    lines.append("| exact tests by distance (box units) | " + " | ".join(f"{s}: {k}" for s, k in columns) + " |")
    lines.append("|---|" + "---|" * len(columns))
    for label in results[columns[0][0]][columns[0][1]]["exact_distance_share"]:
        cells = [f"{100 * results[s][k]['exact_distance_share'][label]:.1f}%" for s, k in columns]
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
    parser.add_argument("--grow-max-iterations", type=int, help="cap the growing pack")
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
    results["initial"] = collision_counts(model, state, solver.work)
    if args.grown_from_slices:
        grown = grown_start(
            scene,
            args.grown_from_slices,
            args.device,
            args.grow_max_iterations,
            log=lambda m: print(m, file=sys.stderr, flush=True),
            cache=args.grown_cache,
        )
        start_from_grown(state, layout, grown)
        for _ in range(args.after):  # let the interpolated slices settle (see profile_iteration --after)
            solver.step(state, scene.options.timestep)
        results[f"grown +{args.after}"] = collision_counts(model, state, solver.work)
    print(f"Collision work per collision point, row {args.row} ({model.vertex_count:,} vertices)\n")
    print(markdown(results))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"row": args.row, "args": vars(args), "results": results, "machine": provenance}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
