"""Steps from a grown packing: an `apak pack` checkpoint (Ctrl-C, or --checkpoint-every) stepped
again, for timing the solver where a pack spends its time, and for checking that a change keeps
the bits.

    python -m benchmarks.checkpoint_steps CHECKPOINT.npz SCENE.usda [--slices N] [--steps 8]
                                          [--threads 1,2] [--rounds 3] [--json FILE]

For each round and thread count: the model built from SCENE (with --slices N and no coarse stage,
for a checkpoint of a coarse stage or of `--slices N`), the checkpoint's state restored, one step
to record the launches, then --steps steps timed (wall time). Prints ms per step and a digest of
the state after them (positions, velocities, slice scales and gaps): the same digest for every
thread count and every solver version that keeps the bits. Then the collision kernel alone, as one
launch over the slice-boundary vertices and one over the time-edge probes, in us per point (one
thread, the best of 3). Medians over rounds.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def prepared(checkpoint, scene_path: str, slices: int | None):
    from apak.api import load, with_options
    from solver.model_build import build_model
    from solver.run.checkpoint import load_checkpoint, restore

    cp = load_checkpoint(checkpoint)
    scene = load(scene_path)
    if slices:
        scene = with_options(scene, slices=slices, coarse_slices=0)
    model, state, _ = build_model(scene, device="cpu")
    restore(state, cp, model)
    return cp, model, state


def digest(state) -> str:
    h = hashlib.sha256()
    for a in (state.positions, state.velocities, state.slice_scale, state.slice_gap):
        h.update(a.numpy().tobytes())
    return h.hexdigest()[:16]


def timed_steps(args, threads: int) -> dict:
    import warp as wp

    from solver.kernels.launch import Launcher
    from solver.run.step import Solver

    cp, model, state = prepared(args.checkpoint, args.scene, args.slices)
    with Launcher(threads) as launcher:
        solver = Solver(model, launcher=launcher)
        solver.step(state, cp.timestep)  # records the launches (and loads the modules)
        started = time.perf_counter()
        for _ in range(args.steps):
            solver.step(state, cp.timestep)
        wp.synchronize()
        seconds = (time.perf_counter() - started) / args.steps
    return {"threads": threads, "ms_per_step": 1e3 * seconds, "digest": digest(state)}


def collision_split(args) -> dict:
    """The vertices' collision kernel, then the probes', after one step."""
    import warp as wp

    from solver.kernels.collision import probe_collision_kernel, vertex_collision_kernel
    from solver.kernels.forces import probe_collision_arguments, vertex_collision_arguments
    from solver.run.step import Solver

    cp, model, state = prepared(args.checkpoint, args.scene, args.slices)
    solver = Solver(model)
    solver.step(state, cp.timestep)  # builds this state's grid and lists
    boundary, probes = model.boundary_vertices.shape[0], model.probe_a.shape[0]
    out = {"boundary_vertices": boundary, "probes": probes}
    kinds = (
        ("vertex", vertex_collision_kernel, vertex_collision_arguments, boundary),
        ("probe", probe_collision_kernel, probe_collision_arguments, probes),
    )
    for name, kernel, arguments, count in kinds:
        inputs, outputs = arguments(model, state, solver.work)
        best = float("inf")
        for _ in range(3):
            started = time.perf_counter()
            wp.launch(kernel, dim=count, inputs=[0, *inputs], outputs=outputs, device="cpu")
            wp.synchronize()
            best = min(best, time.perf_counter() - started)
        out[f"us_per_{name}"] = 1e6 * best / max(count, 1)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint")
    parser.add_argument("scene")
    parser.add_argument("--slices", type=int, help="the slice count the checkpoint was packed at (no coarse stage)")
    parser.add_argument("--steps", type=int, default=8)
    parser.add_argument("--threads", default="1,2")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--json")
    args = parser.parse_args(argv)
    import warp as wp

    from benchmarks.provenance import machine

    wp.config.quiet = True
    counts = [int(t) for t in args.threads.split(",")]
    runs = []
    for round_ in range(args.rounds):
        for threads in counts:
            run = timed_steps(args, threads)
            runs.append(run)
            print(
                f"round {round_ + 1}, {threads} threads: {run['ms_per_step']:.1f} ms a step, state {run['digest']}",
                flush=True,
            )
    medians = {t: statistics.median(r["ms_per_step"] for r in runs if r["threads"] == t) for t in counts}
    digests = sorted({r["digest"] for r in runs})
    split = collision_split(args)
    for t in counts:
        print(f"{t} threads: {medians[t]:.1f} ms a step (median), {medians[counts[0]] / medians[t]:.2f}x")
    print(f"state digests: {', '.join(digests)} ({'the same' if len(digests) == 1 else 'DIFFERENT'})")
    print(
        f"collision kernel, one thread: {split['us_per_vertex']:.2f} us a boundary vertex "
        f"({split['boundary_vertices']:,}), {split['us_per_probe']:.2f} us a probe ({split['probes']:,})"
    )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(
                {
                    "machine": machine("cpu"),
                    "args": vars(args),
                    "runs": runs,
                    "medians_ms": medians,
                    "digests": digests,
                    "collision": split,
                },
                f,
                indent=1,
            )
    return 0 if len(digests) == 1 else 1


if __name__ == "__main__":
    sys.exit(main())
