"""The paper's Fig. 13 comparison as a table: AnimationPak against the baselines on one scene.

    python -m benchmarks.baselines [--scene examples/heart_stars.usda] [--slices 16] [--json FILE]

Every method packs the same scene (at a reduced resolution by default, so the table takes
minutes, not hours) and `apak check`'s metrics are computed on each packed stage.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
from dataclasses import replace

from apak.pipeline import run
from apak_scene.load import load
from solver.run.baselines import METHODS


def compare(scene_path: str, slices: int, frames: int, growth_rate: float) -> list[dict]:
    scene = load(scene_path)
    scene = replace(scene, options=replace(scene.options, slices=slices, frames=frames, growth_rate=growth_rate))
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for method in METHODS:
            result = run(scene, os.path.join(folder, f"{method}.usda"), measured=True, method=method)
            packing, report = result.packing, result.report
            coherence = report["temporal_coherence"]
            rows.append(
                {
                    "method": method,
                    "coverage": report["coverage"]["mean"],
                    "evenness_cv": report["evenness"]["cv"]["mean"],
                    "overlap_max": report["overlap"]["max"],
                    "containment_max": report["containment"]["max"],
                    "acceleration": coherence["acceleration"]["mean"],
                    "shape_change": coherence["shape_change"]["mean"],
                    "iterations": packing.iterations,
                    "wall_s": packing.wall_time_s,
                }
            )
    return rows


def markdown(rows: list[dict]) -> str:
    head = (
        "| method | coverage | evenness CV | overlap max | containment max | acceleration (L/s²) "
        "| shape change (L/s) | iterations | wall (s) |"
    )
    lines = [head, "|" + "---|" * 9]
    for r in rows:
        lines.append(
            f"| {r['method']} | {r['coverage']:.3f} | {r['evenness_cv']:.3f} | {r['overlap_max']:.4f} "
            f"| {r['containment_max']:.4f} | {r['acceleration']:.2f} | {r['shape_change']:.3f} "
            f"| {r['iterations']} | {r['wall_s']:.1f} |"
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--scene", default=os.path.join(os.path.dirname(__file__), "..", "examples", "heart_stars.usda")
    )
    parser.add_argument("--slices", type=int, default=16)
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--growth-rate", type=float, default=0.2)
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    rows = compare(args.scene, args.slices, args.frames, args.growth_rate)
    print(markdown(rows))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
