"""How well the collision kernel's overlap flag agrees with geometry: after eval_collision_forces, every
boundary vertex's `vertex_overlap` is compared with a 2D test, whether the vertex lies inside another
element's slice polygon of the same slice (shapely), at a grown packing.

    python -m benchmarks.experiments.overlap_check [--row lion] [--grown-from-slices 10] [--grown-cache NPZ]

The kernel decides "inside" from the side of the nearest exactly-tested envelope triangle. The 2D test
takes the other elements' slices at the same slice index (simultaneity keeps slices near their own
time), so it is a reference, not the exact spacetime answer.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import shapely
import warp as wp
from shapely.geometry import Polygon


def main(argv: list[str] | None = None) -> int:
    from benchmarks.profile_iteration import row_model
    from benchmarks.scenes import ROWS
    from solver.kernels.forces import eval_collision_forces
    from solver.run.step import Solver

    parser = argparse.ArgumentParser(prog="python -m benchmarks.experiments.overlap_check")
    parser.add_argument("--row", default="lion", choices=list(ROWS))
    parser.add_argument("--slices", type=int)
    parser.add_argument("--grown-from-slices", type=int, default=10)
    parser.add_argument("--grown-cache", metavar="NPZ")
    parser.add_argument("--after", type=int, default=300)
    args = parser.parse_args(argv)
    wp.config.log_level = wp.LOG_WARNING
    wp.init()
    scene, model, state, layout = row_model(args.row, args.slices, args.grown_from_slices, cache=args.grown_cache)
    solver = Solver(model)
    for _ in range(args.after):
        solver.step(state, scene.options.timestep)
    work = solver.work
    work.forces.zero_()
    eval_collision_forces(model, state, work)
    flags, positions = work.vertex_overlap.numpy(), state.positions.numpy()
    agree_inside = false_flag = missed = boundary = 0
    false_depth = []
    for i in range(layout.placed[0].spacetime.slices):
        polygons, blocks = [], []
        for e, p in enumerate(layout.placed):
            st = p.spacetime
            base = int(layout.vertex_base[e]) + i * st.vertices_per_slice
            polygons.append(Polygon(positions[base : base + st.boundary_count, :2]).buffer(0))
            blocks.append((base, st.boundary_count))
        for e, (base, nb) in enumerate(blocks):
            others = shapely.union_all([q for k, q in enumerate(polygons) if k != e])
            xy = positions[base : base + nb, :2]
            inside = shapely.contains_xy(others, xy[:, 0], xy[:, 1])
            flagged = flags[base : base + nb] == 1
            boundary += nb
            agree_inside += int((flagged & inside).sum())
            false_flag += int((flagged & ~inside).sum())
            missed += int((~flagged & inside).sum())
            if (flagged & ~inside).any():
                false_depth.extend(shapely.distance(others.boundary, shapely.points(xy[flagged & ~inside])).tolist())
    print(f"row {args.row}: {boundary:,} boundary vertices")
    print(f"flagged and inside another element's slice: {agree_inside:,}")
    print(f"flagged but outside every other slice: {false_flag:,}")
    print(f"inside another slice but not flagged: {missed:,}")
    if false_depth:
        d = np.asarray(false_depth)
        print(
            f"distance of the falsely flagged to the nearest other outline (box units): median {np.median(d):.1f}, "
            f"p90 {np.percentile(d, 90):.1f}, max {d.max():.1f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
