"""Threaded CPU launches: the same reduced pack with 1 and with 2 threads, side by side.

    python -m benchmarks.threads [--scene aquatic] [--slices 16] [--iterations 300] [--repeat 3]
                                 [--threads 1,2] [--json benchmarks/results/threads.json]

The scene is a gallery example at its reduced resolution (`example_scenes(reduced=True)`) at
--slices slices, packed directly (no coarse stage) for exactly --iterations iterations (at least
20; the stalled-growth stop is off, so every run does the same work). Thread counts alternate run
by run, so a change in the machine's load falls on both alike; one short pack per count first
loads the kernel modules and is not counted.

Per run: wall and process CPU time of the whole pack, and of its stepping between the first and
the last progress report (every 10 iterations; model building left out): iterations per second,
and each thread's CPU time (the pool's from /proc, read while the pool still runs). `critical
path` = the main thread's CPU time in that stretch + the busiest pool thread's: what the stepping
would take on idle cores with no waiting for the GIL or for a core. On a machine whose other jobs
hold the cores, wall time shows what the scheduler gave the process, not what its threads can do;
the critical path does not depend on that.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import threading
import time
from dataclasses import replace

from benchmarks.provenance import machine

CLOCK_TICKS = os.sysconf("SC_CLK_TCK")


def thread_cpu_s(native_id: int) -> float:
    """User + system CPU time of another thread of this process (a pool's threads are new with each
    pack, so this is their time in it), in clock ticks' resolution."""
    with open(f"/proc/self/task/{native_id}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS  # utime, stime: fields 14 and 15 of stat


def reduced_scene(name: str, slices: int, iterations: int):
    from apak_scene.examples import example_scenes

    scene = example_scenes(reduced=True)[name]
    return replace(
        scene, options=replace(scene.options, slices=slices, max_iterations=iterations, coarse_slices=0, stall_window=0)
    )


def clocks() -> dict:
    """Wall, process CPU, main-thread CPU and each pool thread's CPU time, now (call on the main thread)."""
    pool = [t for t in threading.enumerate() if t.name.startswith("apak-launch")]
    return {
        "wall": time.perf_counter(),
        "cpu": time.process_time(),
        "main": time.thread_time(),
        "pool": [thread_cpu_s(t.native_id) for t in pool],
    }


def timed_pack(scene, threads: int) -> dict:
    """One pack: wall and CPU time of the whole of it, and of its stepping between the first and the
    last progress report (model building and the first check_every iterations left out), where the
    pool's threads still run and their CPU time can be read."""
    from solver.run.loop import pack

    reports = []

    def progress(report) -> None:  # called on the main thread, every check_every iterations
        reports.append((report.iteration, clocks()))

    wall, cpu = time.perf_counter(), time.process_time()
    packing = pack(scene, threads=threads, progress=progress)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    (first, a), (last, b) = reports[0], reports[-1]
    # A pool thread's CPU at the first report may be 0 ticks or a few; one list order for both reads.
    pool = sorted((after - before for before, after in zip(a["pool"], b["pool"])), reverse=True)
    step_main = b["main"] - a["main"]
    return {
        "threads": threads,
        "iterations": packing.iterations,
        "stop_reason": packing.stop_reason,
        "wall_s": wall,
        "cpu_s": cpu,
        "iterations_per_s": (last - first) / (b["wall"] - a["wall"]),
        "stepped_iterations": last - first,
        "stepping_wall_s": b["wall"] - a["wall"],
        "stepping_cpu_s": b["cpu"] - a["cpu"],
        "stepping_main_thread_cpu_s": step_main,
        "stepping_pool_thread_cpu_s": pool,
        "critical_path_s": step_main + (pool[0] if pool else 0.0),
        "vertices": sum(e.slice_vertices.shape[0] * e.slice_vertices.shape[1] for e in packing.elements),
        "load_average": [round(x, 2) for x in os.getloadavg()],
    }


def summary(runs: list[dict], counts: list[int]) -> dict:
    keys = ("wall_s", "iterations_per_s", "cpu_s", "stepping_cpu_s", "critical_path_s")
    medians = {t: {k: statistics.median(r[k] for r in runs if r["threads"] == t) for k in keys} for t in counts}
    base = medians[counts[0]]
    for t in counts:
        m = medians[t]
        m["speedup_wall"] = base["wall_s"] / m["wall_s"]
        m["speedup_iterations_per_s"] = m["iterations_per_s"] / base["iterations_per_s"]
        m["cpu_ratio"] = m["cpu_s"] / base["cpu_s"]
        # The baseline's critical path is its stepping CPU time: it runs on the main thread alone.
        m["speedup_critical_path"] = base["critical_path_s"] / m["critical_path_s"]
    return medians


def markdown(medians: dict) -> str:
    lines = [
        "| threads | pack wall s | iterations/s | pack CPU s | stepping CPU s | critical path s "
        "| wall ratio | iterations/s ratio | CPU time ratio | critical path ratio |",
        "|" + "---|" * 10,
    ]
    for t, m in medians.items():
        lines.append(
            f"| {t} | {m['wall_s']:.2f} | {m['iterations_per_s']:.1f} | {m['cpu_s']:.2f} "
            f"| {m['stepping_cpu_s']:.2f} | {m['critical_path_s']:.2f} | {m['speedup_wall']:.2f}x "
            f"| {m['speedup_iterations_per_s']:.2f}x | {m['cpu_ratio']:.2f} "
            f"| {m['speedup_critical_path']:.2f}x |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.threads", description=__doc__.split("\n\n")[0])
    parser.add_argument("--scene", default="aquatic")
    parser.add_argument("--slices", type=int, default=16)
    parser.add_argument("--iterations", type=int, default=300)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--threads", default="1,2", help="comma-separated thread counts; the first is the baseline")
    parser.add_argument("--json", default=None, metavar="FILE")
    args = parser.parse_args(argv)
    counts = [int(t) for t in args.threads.split(",")]
    import warp as wp

    wp.config.log_level = wp.LOG_WARNING
    info = machine("cpu")  # before the solver is imported: its digest is of the code that runs
    scene = reduced_scene(args.scene, args.slices, args.iterations)
    for t in counts:
        timed_pack(replace(scene, options=replace(scene.options, max_iterations=30)), t)
    runs = []
    for k in range(args.repeat):
        for t in counts:
            runs.append(timed_pack(scene, t))
            r = runs[-1]
            print(
                f"run {k + 1}, {t} threads: {r['wall_s']:.2f} s wall, {r['cpu_s']:.2f} s CPU, "
                f"{r['iterations_per_s']:.1f} it/s, critical path {r['critical_path_s']:.2f} s, "
                f"load {r['load_average'][0]}",
                file=sys.stderr,
                flush=True,
            )
    medians = summary(runs, counts)
    table = markdown(medians)
    print(table)
    if args.json:
        os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
        with open(args.json, "w") as f:
            json.dump(
                {
                    "args": vars(args),
                    "machine": info,
                    "cpus_usable": len(os.sched_getaffinity(0)),
                    "medians": {str(t): m for t, m in medians.items()},
                    "runs": runs,
                    "table": table,
                },
                f,
                indent=1,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
