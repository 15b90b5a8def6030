"""An example packed as a user runs it: `apak pack SCENE -o OUT --threads N --quiet` in a
child process per run, for each thread count, alternating.

    python -m benchmarks.user_pack [examples/aquatic.usda] [--threads 1,2] [--repeat 1] [--json FILE]

Per run: the child's wall time (imports, loading, packing, writing the stage: all a user waits
for), its CPU time and peak resident memory (`os.wait4`), and a digest of the packed stage with its
wall-time line left out, so one line says whether every thread count wrote the same packing. Thread
counts alternate run by run, so a change in the machine's load falls on each alike. Medians per
thread count, and each one's speed against the first count's.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

from benchmarks.provenance import REPO, machine

WALL_TIME_KEY = b"wallTimeSeconds"  # exporters.usd_stage.write: the one line that differs run to run


def stage_digest(path: str) -> str:
    """sha256 of the packed stage's lines but its wall time."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for line in f:
            if WALL_TIME_KEY not in line:
                h.update(line)
    return h.hexdigest()[:16]


def timed_run(scene: str, threads: int, folder: str) -> dict:
    out = os.path.join(folder, f"packed_{threads}.usda")
    command = [sys.executable, "-m", "apak.cli", "pack", scene, "-o", out, "--threads", str(threads), "--quiet"]
    start = time.perf_counter()
    child = subprocess.Popen(command, cwd=REPO)
    _, status, usage = os.wait4(child.pid, 0)
    wall = time.perf_counter() - start
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"user_pack: {' '.join(command)} exited with {os.waitstatus_to_exitcode(status)}")
    return {
        "threads": threads,
        "wall_s": round(wall, 2),
        "cpu_s": round(usage.ru_utime + usage.ru_stime, 2),
        "peak_rss_mib": round(usage.ru_maxrss / 1024, 1),
        "stage": stage_digest(out),
        "load": round(os.getloadavg()[0], 2),
    }


def summarise(runs: list[dict], counts: list[int]) -> list[dict]:
    rows = []
    for n in counts:
        mine = [r for r in runs if r["threads"] == n]
        rows.append(
            {
                "threads": n,
                "runs": len(mine),
                "wall_s": statistics.median(r["wall_s"] for r in mine),
                "cpu_s": statistics.median(r["cpu_s"] for r in mine),
                "peak_rss_mib": max(r["peak_rss_mib"] for r in mine),
            }
        )
    for row in rows:
        row["speed"] = round(rows[0]["wall_s"] / row["wall_s"], 2)
    return rows


def markdown(rows: list[dict]) -> str:
    lines = ["| threads | runs | wall s (median) | CPU s | peak RSS MiB | speed |", "|---|---|---|---|---|---|"]
    lines += [
        f"| {r['threads']} | {r['runs']} | {r['wall_s']:.1f} | {r['cpu_s']:.1f} | {r['peak_rss_mib']:.0f} | "
        f"{r['speed']:.2f}x |"
        for r in rows
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.user_pack", description=__doc__.split("\n\n")[0])
    parser.add_argument("scene", nargs="?", default=os.path.join(REPO, "examples", "aquatic.usda"))
    parser.add_argument("--threads", default="1,2", help="thread counts, comma-separated (default 1,2)")
    parser.add_argument("--repeat", type=int, default=1, help="runs per thread count (default 1)")
    parser.add_argument("--json", metavar="FILE", help="also write the runs and medians here")
    args = parser.parse_args(argv)
    counts = [int(n) for n in args.threads.split(",")]
    scene = os.path.abspath(args.scene)
    runs = []
    with tempfile.TemporaryDirectory() as folder:
        for round_ in range(args.repeat):
            for n in counts:
                runs.append(timed_run(scene, n, folder))
                print(
                    f"run {round_ + 1}, {n} threads: {runs[-1]['wall_s']:.1f} s wall, {runs[-1]['cpu_s']:.1f} s CPU, "
                    f"{runs[-1]['peak_rss_mib']:.0f} MiB, stage {runs[-1]['stage']}, load {runs[-1]['load']}",
                    flush=True,
                )
    rows = summarise(runs, counts)
    same = len({r["stage"] for r in runs}) == 1
    print(markdown(rows))
    print("every run wrote the same packed stage" if same else "the packed stages DIFFER between runs")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(
                {"scene": scene, "machine": machine("cpu"), "runs": runs, "medians": rows, "same_stage": same},
                f,
                indent=1,
            )
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
