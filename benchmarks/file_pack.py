"""A scene file packed as a user packs it, then checked frame by frame: one row of figures.

    python -m benchmarks.file_pack SCENE.usda [--set NAME=VALUE ...] [--preset P] [--threads N]
        [--out DIR] [--strip FILE.png]

The pack is `apak pack SCENE -o OUT --quiet` in a child process (imports, loading, packing and
writing the stage: all a user waits for), timed from outside, with its CPU time and peak memory
(`os.wait4`); then `apak check OUT --json --fail-on BOUNDS` on every output frame. The row holds
the wall time, iterations and stop reason (from the packed stage), coverage, the frame bounds and
which of them broke. The gallery (examples/make_gallery.py) and the default set
(benchmarks.default_set) both take their rows from here, so a figure means the same in each.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time

from benchmarks.provenance import REPO
from exporters.metrics import broken_bounds, parse_bounds

# The frame bounds every example and every scene of the default set must keep.
BOUNDS = "crossing=0.1,overlap=0.005,size=1.15,size_max=1.5,outside=0.005"


def _child(command: list[str], quiet: bool = False) -> tuple[float, object, int]:
    start = time.perf_counter()
    child = subprocess.Popen(command, cwd=REPO, stdout=subprocess.DEVNULL if quiet else None)
    _, status, usage = os.wait4(child.pid, 0)
    return time.perf_counter() - start, usage, os.waitstatus_to_exitcode(status)


def _apak(*args: str) -> list[str]:
    return [sys.executable, "-m", "apak.cli", *args]


def packed_stage_facts(stage: str) -> dict:
    """Iterations and stop reason as the packed stage's provenance records them (a .usda's text:
    reading the whole stage back for two numbers would take longer than checking it)."""
    with open(stage, encoding="utf-8") as f:
        text = f.read()
    iterations = re.search(r"\bint iterations = (\d+)", text)
    reason = re.search(r'\bstring stopReason = "([^"]*)"', text)
    return {
        "iterations": int(iterations.group(1)) if iterations else None,
        "stop_reason": reason.group(1) if reason else None,
    }


def pack_and_check(
    scene: str,
    folder: str,
    *,
    sets: list[str] = (),
    preset: str | None = None,
    threads: int | None = None,
    strip: str | None = None,
    bounds: str = BOUNDS,
) -> dict:
    """Pack `scene` into `folder`/packed.usda and check it; the row of figures (see the module doc)."""
    out = os.path.join(folder, "packed.usda")
    report_path = os.path.join(folder, "check.json")
    command = _apak("pack", os.path.abspath(scene), "-o", out, "--quiet")
    for text in sets:
        command += ["--set", text]
    if preset:
        command += ["--preset", preset]
    if threads:
        command += ["--threads", str(threads)]
    wall, usage, code = _child(command)
    if code != 0:
        return {"scene": scene, "sets": list(sets), "status": f"pack exited {code}", "wall_s": round(wall, 1)}
    _, _, check_code = _child(_apak("check", out, "--json", report_path, "--fail-on", bounds, "--quiet"), quiet=True)
    with open(report_path) as f:
        report = json.load(f)
    broken = broken_bounds(report, parse_bounds(bounds))
    if strip:
        _child(_apak("render", out, "--strip", strip, "--size", "200", "--quiet"), quiet=True)
    crossing, size = report["crossing"], report["size_steadiness"]
    facts = packed_stage_facts(out)
    return {
        "scene": scene,
        "sets": list(sets),
        "preset": preset,
        "status": "bounds broken" if broken or check_code else "ok",
        "wall_s": round(wall, 1),
        "cpu_s": round(usage.ru_utime + usage.ru_stime, 1),
        "peak_rss_mib": round(usage.ru_maxrss / 1024),
        "iterations": facts.get("iterations"),
        "stop_reason": facts.get("stop_reason"),
        "elements": report["elements"],
        "frames": report["frames"],
        "coverage": report["coverage"]["mean"],
        "coverage_min": report["coverage"]["min"],
        "overlap_max": report["overlap"]["max"],
        "outside_max": report["outside"]["max"],
        "crossing_max": crossing["max"],
        "crossing_frames": crossing["frames_over"],
        "crossing_worst": crossing.get("worst"),
        "size_median": size["median"],
        "size_max": size["max"],
        "acceleration": report["temporal_coherence"]["acceleration"]["mean"],
        "loop_error": report["loop_error"]["value"],
        "broken": [b["name"] for b in broken],
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.file_pack", description=__doc__.splitlines()[0])
    parser.add_argument("scene")
    parser.add_argument("--set", dest="sets", action="append", default=[], metavar="NAME=VALUE")
    parser.add_argument("--preset", default=None)
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--out", help="keep the packed stage and report here (default: a temporary folder)")
    parser.add_argument("--strip", help="also render a four-frame strip here")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as folder:
        out = args.out or folder
        os.makedirs(out, exist_ok=True)
        row = pack_and_check(
            args.scene, out, sets=args.sets, preset=args.preset, threads=args.threads, strip=args.strip
        )
    print(json.dumps(row))
    return 0 if row["status"] == "ok" else 1


if __name__ == "__main__":
    raise SystemExit(main())
