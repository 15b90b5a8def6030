"""What the drift limit between neighbouring slices costs per iteration (`apak:option:maxSliceDrift`).

    python -m benchmarks.slice_drift [--slices 100] [--iterations 100] [--rounds 3] [--warm 200]

The reduced `time_springs_low` example (half its elements, time springs at 1 %) at --slices slices,
built twice from the same seed: once with the drift limit off, once at the example's own limit.
Each is stepped --warm iterations, so that the elements have grown off their seeds; then the two
take turns, --rounds rounds of --iterations steps each, so that a change in the machine's load falls
on both alike. Per run: the median over rounds of the time per step, and of it the drift limit
(`solver.kernels.constraints.limit_slice_drift`, inside the slice constraints), one thread, CPU device.
"""

from __future__ import annotations

import json
import os
import sys
from dataclasses import replace

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from benchmarks.turns import Clock, take_turns, turn_arguments, warmed  # noqa: E402

SCENE = "time_springs_low"


def prepared(max_slice_drift: float, slices: int, warm: int, clock: Clock):
    """A Solver and State of the reduced example with this drift limit, stepped `warm` times."""
    from apak_scene.examples import example_scenes
    from solver.model_build import build_model
    from solver.run.step import Solver

    scene = example_scenes(reduced=True)[SCENE]
    scene = replace(scene, options=replace(scene.options, slices=slices, max_slice_drift=max_slice_drift))
    model, state, _ = build_model(scene)
    solver = Solver(model)
    warmed(solver, state, scene.options.timestep, warm, [clock])
    return solver, state, scene.options.timestep


def main(argv=None) -> int:
    parser = turn_arguments(__doc__.splitlines()[0], slices=100, iterations=100, warm=200)
    args = parser.parse_args(argv)

    import warp as wp

    import solver.kernels.constraints as constraints
    from apak_scene.examples import example_scenes

    wp.config.quiet = True
    clock = Clock()
    # apply_slice_constraints calls it by the name its module holds.
    constraints.limit_slice_drift = clock.wrap(constraints.limit_slice_drift)
    limit = example_scenes(reduced=True)[SCENE].options.max_slice_drift
    runs = {
        "off": prepared(0.0, args.slices, args.warm, clock),
        f"{limit:g}": prepared(limit, args.slices, args.warm, clock),
    }
    figures = take_turns(runs, {"drift limit": clock}, args.iterations, args.rounds)
    vertices = runs["off"][0].model.vertex_count
    print(
        f"{SCENE} (reduced), {args.slices} slices, {vertices:,} vertices, {args.iterations} iterations x "
        f"{args.rounds} rounds, ms per step (median):"
    )
    for name, f in figures.items():
        print(f"  maxSliceDrift {name:<4} step {f['step']:.3f}  drift limit {f['drift limit']:.3f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"figures": figures, "vertices": vertices, "args": vars(args)}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
