"""What an animated container costs per iteration: the heart of stars static and beating.

    python -m benchmarks.animated_container [--slices 16] [--iterations 200] [--rounds 3] [--warm 300]

Both scenes are the reduced examples (`heart_stars` and `beating_heart`: the same stars, the same
seed, the second one's heart swelling by 15 % of its area twice per loop), at --slices slices.
Each is built and stepped --warm iterations, so that the elements have grown off their seeds;
then the two take turns, --rounds rounds of --iterations steps each, so that a change in the
machine's load falls on both alike. Per scene: the median over rounds of the time per step, and of
it the boundary force (vertices and probes: `solver.kernels.boundary.eval_*`) and the animated container's
hard wall (`solver.kernels.boundary.contain`), one thread, CPU device.
"""

from __future__ import annotations

import json
import os
import sys
from dataclasses import replace

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from benchmarks.turns import Clock, take_turns, turn_arguments, warmed  # noqa: E402

SCENES = ("heart_stars", "beating_heart")


def prepared(name: str, slices: int, warm: int, clocks: dict):
    """A Solver and State of the reduced example, stepped `warm` times."""
    from apak_scene.examples import example_scenes
    from solver.model_build import build_model
    from solver.run.step import Solver

    scene = example_scenes(reduced=True)[name]
    scene = replace(scene, options=replace(scene.options, slices=slices))
    model, state, _ = build_model(scene)
    solver = Solver(model)
    warmed(solver, state, scene.options.timestep, warm, clocks.values())
    return solver, state, scene.options.timestep


def main(argv=None) -> int:
    parser = turn_arguments(__doc__.splitlines()[0], slices=16, iterations=200, warm=300)
    args = parser.parse_args(argv)

    import warp as wp

    import solver.kernels.boundary as boundary
    import solver.kernels.forces as forces
    import solver.run.step as step

    wp.config.quiet = True
    clocks = {"boundary": Clock(), "wall": Clock()}
    # The step module and the forces module call these by the names they imported.
    forces.eval_boundary_forces = clocks["boundary"].wrap(boundary.eval_boundary_forces)
    forces.eval_probe_boundary_forces = clocks["boundary"].wrap(boundary.eval_probe_boundary_forces)
    step.contain = clocks["wall"].wrap(boundary.contain)

    runs = {name: prepared(name, args.slices, args.warm, clocks) for name in SCENES}
    figures = take_turns(runs, clocks, args.iterations, args.rounds)
    vertices = {name: runs[name][0].model.vertex_count for name in SCENES}
    print(f"{args.slices} slices, {args.iterations} iterations x {args.rounds} rounds, ms per step (median):")
    for name in SCENES:
        f = figures[name]
        print(
            f"  {name:<14} {vertices[name]:>7,} vertices  step {f['step']:.3f}  boundary {f['boundary']:.3f}"
            f"  hard wall {f['wall']:.3f}"
        )
    ratio = figures["beating_heart"]["step"] / figures["heart_stars"]["step"]
    print(f"  beating / static: {ratio:.3f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"figures": figures, "vertices": vertices, "ratio": ratio, "args": vars(args)}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
