"""What the frame rules cost and buy: one scene packed under the paper's rules and under each of
this solver's additions (collision between slices, steady turns, steady sizes) and some looser
settings, every output frame checked with `apak check`'s metrics.

    python -m benchmarks.frame_quality [--scene examples/demo.usda] [--only NAME ...] [--json FILE]

Prints a markdown table (the one in the README's "Every frame a clean packing"): coverage, the worst
crossing and the frames with a pair over 10 % of the smaller element, the worst overlap, size
steadiness median / max, the largest turn between two slices, iterations and the pack's wall time.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from dataclasses import replace

import numpy as np

PAPER = dict(time_probes=0, k_penetration=0.0, k_time_torsion=0.0, growth_spread=15.0)
VARIANTS = {
    "paper": ("the paper's rules (`timeProbes` 0, `kPenetration` 0, `kTimeTorsion` 0, `growthSpread` 15)", PAPER),
    "probes": (
        "+ collision between slices (`timeProbes` 1, `kPenetration` 5)",
        dict(k_time_torsion=0.0, growth_spread=15.0),
    ),
    "turns": ("+ steady turns (`kTimeTorsion` 1)", dict(growth_spread=15.0)),
    "defaults": ("+ steady sizes (`growthSpread` 0.05): **the defaults**", {}),
    "spread03": ("defaults, `growthSpread` 0.03", dict(growth_spread=0.03)),
    "spread10": ("defaults, `growthSpread` 0.1", dict(growth_spread=0.1)),
    "turns03": ("defaults, `kTimeTorsion` 0.3", dict(k_time_torsion=0.3)),
}


def _turn(a, b) -> float:
    """The least-squares rotation (degrees) from outline a to outline b, about their centroids."""
    a, b = a - a.mean(axis=0), b - b.mean(axis=0)
    return float(np.degrees(np.arctan2((a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]).sum(), (a * b).sum())))


def largest_turn(packing) -> float:
    """The largest turn between two consecutive slices of an element beyond its scripted turn (degrees):
    what linear interpolation between the slices shrinks the element by."""
    worst = 0.0
    for e in packing.elements:
        nb = len(e.boundary)
        for i in range(len(e.slice_times) - 1):
            turn = _turn(e.slice_vertices[i, :nb], e.slice_vertices[i + 1, :nb])
            scripted = _turn(e.rest_slice_vertices[i, :nb], e.rest_slice_vertices[i + 1, :nb])
            worst = max(worst, abs((turn - scripted + 180.0) % 360.0 - 180.0))
    return worst


def measure(scene, overrides: dict) -> dict:
    """Pack with the overrides, write the stage, and read back `apak check`'s figures."""
    from apak.pipeline import run

    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as folder:
        result = run(
            replace(scene, options=replace(scene.options, **overrides)),
            os.path.join(folder, "packed.usda"),
            measured=True,
        )
    seconds = time.perf_counter() - started
    packing, report = result.packing, result.report
    return {
        "coverage": report["coverage"]["mean"],
        "crossing_max": report["crossing"]["max"],
        "crossing_frames": report["crossing"]["frames_over"],
        "frames": report["frames"],
        "overlap_max": report["overlap"]["max"],
        "size_median": report["size_steadiness"]["median"],
        "size_max": report["size_steadiness"]["max"],
        "largest_turn": largest_turn(packing),
        "iterations": packing.iterations,
        "stop_reason": packing.stop_reason,
        "seconds": seconds,
    }


def markdown(rows: dict) -> str:
    lines = [
        "| rules | coverage | crossing max (frames over 10 %) | overlap max | size median / max "
        "| largest turn between slices | iterations | pack time |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, r in rows.items():
        lines.append(
            f"| {VARIANTS[name][0]} | {r['coverage']:.3f} | {r['crossing_max']:.3f} "
            f"({r['crossing_frames']} of {r['frames']}) | {r['overlap_max']:.2%} "
            f"| {r['size_median']:.2f} / {r['size_max']:.2f} | {r['largest_turn']:.0f}° "
            f"| {r['iterations']:,} ({r['stop_reason']}) "
            f"| {r['seconds']:.0f} s |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.frame_quality", description=__doc__.split("\n\n")[0])
    parser.add_argument("--scene", default=os.path.join("examples", "demo.usda"))
    parser.add_argument("--only", action="append", choices=list(VARIANTS))
    parser.add_argument("--json", help="write the rows here")
    args = parser.parse_args(argv)
    from apak_scene.load import load
    from benchmarks.provenance import machine

    scene = load(args.scene)
    rows = {}
    for name, (_, overrides) in VARIANTS.items():
        if args.only and name not in args.only:
            continue
        rows[name] = measure(scene, overrides)
        print(f"{name}: {json.dumps(rows[name])}", file=sys.stderr, flush=True)
    print(markdown(rows))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"scene": args.scene, "machine": machine("cpu"), "rows": rows}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
