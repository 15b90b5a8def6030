"""The solver step alone at 1 and at N threads, from one state: what the threaded launches give a step.

    python -m benchmarks.step_threads [--row aquatic] [--slices N] [--grown-from-slices 10]
        [--grow-max-iterations 3000] [--grown-cache NPZ] [--warm-up 50] [--steps 20] [--rounds 3]
        [--threads 1,2] [--stages] [--json FILE]

The row (benchmarks.scenes) is set up once: at its own slices from the packing grown at
--grown-from-slices (benchmarks.profile_iteration's grown start), or with --grown-from-slices 0
from its initial placement stepped --warm-up iterations. Each round then steps that same state
--steps times at every thread count in turn, with a fresh launcher (solver.kernels.launch), after
5 untimed steps that record its launches; the counts take turns, so a change in the machine's load
falls on all alike. Per step: wall and process CPU time. Unlike benchmarks.threads (a whole
reduced pack), this leaves out the pack loop's host work and model building, and unlike
benchmarks.profile_iteration (one thread, every launch whole) it runs the launches as a pack
does. The states the counts end in are compared bit for bit. With --stages, each stage function
of the step (benchmarks.profile_iteration.patched_stages: the eval_* force passes and the
constraint passes) is timed on the wall too, outermost calls only, so a thread count's gain can be
read stage by stage; the rest of the step is the passes outside those functions and the host's
glue between them.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import json
import statistics
import sys
import time
from collections import defaultdict

import numpy as np
import warp as wp

from benchmarks.provenance import machine


@contextlib.contextmanager
def timed_stages(totals: dict[str, float]):
    """Add each stage function's wall seconds (outermost calls only) into `totals` while open."""
    from benchmarks.profile_iteration import patched_stages

    inside = [False]

    def timed(fn):
        @functools.wraps(fn)
        def wrapped(*args, **kwargs):
            if inside[0]:
                return fn(*args, **kwargs)
            inside[0] = True
            started = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                wp.synchronize()
                totals[fn.__name__] += time.perf_counter() - started
                inside[0] = False

        return wrapped

    with patched_stages(timed):
        yield


def time_steps(model, state, timestep: float, threads: int, steps: int, stages: bool = False) -> dict:
    """Wall and CPU ms per step over `steps` steps of `state` with `threads` threads, after 5 untimed;
    with `stages`, each stage's wall ms per step too."""
    from solver.kernels.launch import Launcher
    from solver.run.step import Solver

    totals = defaultdict(float)
    with Launcher(threads) as launcher:
        solver = Solver(model, launcher=launcher)
        for _ in range(5):
            solver.step(state, timestep)
        wp.synchronize()
        with timed_stages(totals) if stages else contextlib.nullcontext():
            wall, cpu = time.perf_counter(), time.process_time()
            for _ in range(steps):
                solver.step(state, timestep)
            wp.synchronize()
            wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    result = {"wall_ms": wall / steps * 1e3, "cpu_ms": cpu / steps * 1e3}
    if stages:
        result["stages_ms"] = {name: seconds / steps * 1e3 for name, seconds in sorted(totals.items())}
    return result


def stage_table(runs: list[dict], counts: list[int]) -> str:
    """Per stage, the median wall ms a step at each thread count, largest first; then the rest of the step."""
    names = sorted({n for r in runs for n in r["stages_ms"]})
    median = {
        (n, t): statistics.median(r["stages_ms"].get(n, 0.0) for r in runs if r["threads"] == t)
        for n in names
        for t in counts
    }
    rest = {
        t: statistics.median(r["wall_ms"] - sum(r["stages_ms"].values()) for r in runs if r["threads"] == t)
        for t in counts
    }
    lines = ["| stage | " + " | ".join(f"{t} threads, ms" for t in counts) + " |", "|---" * (len(counts) + 1) + "|"]
    for n in sorted(names, key=lambda n: -median[(n, counts[0])]):
        lines.append(f"| {n} | " + " | ".join(f"{median[(n, t)]:.2f}" for t in counts) + " |")
    lines.append(
        "| (the rest of the step: passes outside these stages, host glue) | "
        + " | ".join(f"{rest[t]:.2f}" for t in counts)
        + " |"
    )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from benchmarks.profile_iteration import row_model
    from benchmarks.scenes import ROWS
    from solver.run.step import Solver

    parser = argparse.ArgumentParser(prog="python -m benchmarks.step_threads", description=__doc__.split("\n\n")[0])
    parser.add_argument("--row", default="aquatic", choices=list(ROWS))
    parser.add_argument("--slices", type=int, help="override the row's slice count")
    parser.add_argument("--grown-from-slices", type=int, default=10, help="0: from the initial placement")
    parser.add_argument("--grow-max-iterations", type=int)
    parser.add_argument("--grown-cache", metavar="NPZ")
    parser.add_argument("--warm-up", type=int, default=50, help="plain iterations before the rounds")
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--threads", default="1,2")
    parser.add_argument("--stages", action="store_true", help="time each stage function too")
    parser.add_argument("--json")
    args = parser.parse_args(argv)
    counts = [int(c) for c in args.threads.split(",")]
    if args.steps < 1 or args.rounds < 1 or not counts or min(counts) < 1:
        parser.error("--steps, --rounds and every thread count must be at least 1")
    wp.config.log_level = wp.LOG_WARNING
    wp.init()
    scene, model, state, _ = row_model(
        args.row, args.slices, args.grown_from_slices, max_iterations=args.grow_max_iterations, cache=args.grown_cache
    )
    solver = Solver(model)
    for _ in range(args.warm_up):
        solver.step(state, scene.options.timestep)
    start = state.copy()
    runs, ends = [], {}
    for rnd in range(args.rounds):
        for threads in counts:
            state.assign(start)
            run = {
                "round": rnd,
                "threads": threads,
                **time_steps(model, state, scene.options.timestep, threads, args.steps, args.stages),
            }
            runs.append(run)
            ends.setdefault(threads, state.positions.numpy().copy())
            print(
                f"round {rnd} threads {threads}: wall {run['wall_ms']:.1f} ms a step, cpu {run['cpu_ms']:.1f}",
                flush=True,
            )
    medians = {
        t: {k: statistics.median(r[k] for r in runs if r["threads"] == t) for k in ("wall_ms", "cpu_ms")}
        for t in counts
    }
    first = counts[0]
    for t in counts:
        medians[t]["speedup_wall"] = medians[first]["wall_ms"] / medians[t]["wall_ms"]
    same = all(np.array_equal(ends[first], ends[t]) for t in counts)
    print(f"{model.vertex_count:,} vertices, {model.slice_count:,} slices;", end=" ")
    print(f"medians of {args.rounds} rounds of {args.steps} steps")
    for t in counts:
        m = medians[t]
        print(f"  {t} threads: wall {m['wall_ms']:.1f} ms a step, cpu {m['cpu_ms']:.1f}, {m['speedup_wall']:.2f}x")
    if args.stages:
        print(stage_table(runs, counts))
    print(f"the same positions at every count: {same}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(
                {
                    "args": vars(args),
                    "machine": machine("cpu"),
                    "vertices": model.vertex_count,
                    "medians": medians,
                    "bit_identical": same,
                    "runs": runs,
                },
                f,
                indent=1,
            )
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
