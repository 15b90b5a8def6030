"""Does coarse to fine keep the packing? Each scene packed directly and coarse to fine, side by side.

    python -m benchmarks.coarse_to_fine [--scene NAME ...] [--slices N] [--coarse N] [--refine N]
                                        [--stall-window N] [--json FILE]

Scenes are the gallery examples at a reduced resolution (`example_scenes(reduced=True)` at --slices
slices with the default boundary sampling, the fast growth of the reduced scenes) and, at the paper's
growth rate, benchmark rows at --slices (`row:NAME`, e.g. `row:lion`). Both variants pack the same
scene to its stop criterion; the coarse-to-fine one sets apak:option:coarseSlices (and stallWindow,
which the direct one gets too, so that only the route differs). The goal asks that the route keep
coverage within 0.02 of the direct run's and the overlap and containment bounds (0.5 %).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace

from benchmarks.provenance import machine
from benchmarks.quality import packing_quality

DEFAULT_SCENES = (
    "demo",
    "aquatic",
    "snake_bird",
    "heart_stars",
    "penguins_giraffes",
    "lion_mane",
    "time_springs_low",
    "blender",
    "row:lion",
)


def scene_named(name: str, slices: int):
    if name.startswith("row:"):
        from benchmarks.scenes import build_scene

        scene = build_scene(name[4:])
    else:
        from apak_scene.examples import example_scenes

        scene = example_scenes(reduced=True)[name]
        scene = replace(scene, options=replace(scene.options, boundary_samples=14, max_iterations=30000))
    return replace(scene, options=replace(scene.options, slices=slices))


def run(scene) -> dict:
    from solver.run.loop import pack

    wall, cpu = time.perf_counter(), time.process_time()
    packing = pack(scene)
    out = {
        "iterations": packing.iterations,
        "stop_reason": packing.stop_reason,
        "wall_s": time.perf_counter() - wall,
        "cpu_s": time.process_time() - cpu,
    }
    out.update(packing_quality(packing))
    return out


def markdown(rows: list[dict]) -> str:
    lines = [
        "| scene | slices (coarse) | route | iterations | stop | CPU s | coverage | overlap max | containment min |",
        "|" + "---|" * 9,
    ]
    for r in rows:
        for route in ("direct", "coarse_to_fine"):
            v = r[route]
            lines.append(
                f"| {r['scene']} | {r['slices']} ({r['coarse']}) | {route.replace('_', ' ')} "
                f"| {v['iterations']:,} | {v['stop_reason']} | {v['cpu_s']:.1f} | {v['coverage_mean']:.3f} "
                f"| {v['overlap_max']:.4f} | {v['containment_min']:.4f} |"
            )
        lines.append(f"| | | **change** | | | **{r['speedup']:.2f}x faster** | **{r['coverage_change']:+.3f}** | | |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.coarse_to_fine", description=__doc__.split("\n\n")[0])
    parser.add_argument("--scene", action="append", help=f"repeatable; default: {' '.join(DEFAULT_SCENES)}")
    parser.add_argument("--slices", type=int, default=25)
    parser.add_argument("--coarse", type=int, default=7)
    parser.add_argument("--refine", type=int, default=300)
    parser.add_argument("--stall-window", type=int, default=200)
    parser.add_argument("--json")
    args = parser.parse_args(argv)
    import warp as wp

    wp.config.log_level = wp.LOG_WARNING
    rows = []
    for name in args.scene or DEFAULT_SCENES:
        base = scene_named(name, args.slices)
        base = replace(base, options=replace(base.options, stall_window=args.stall_window, coarse_slices=0))
        fast = replace(base, options=replace(base.options, coarse_slices=args.coarse, refine_iterations=args.refine))
        direct, c2f = run(base), run(fast)
        rows.append(
            {
                "scene": name,
                "slices": args.slices,
                "coarse": args.coarse,
                "direct": direct,
                "coarse_to_fine": c2f,
                "speedup": direct["cpu_s"] / c2f["cpu_s"],
                "coverage_change": c2f["coverage_mean"] - direct["coverage_mean"],
            }
        )
        print("\n".join(markdown(rows[-1:]).splitlines()[2:]), file=sys.stderr, flush=True)
        if args.json:
            with open(args.json, "w") as f:
                json.dump({"rows": rows, "machine": machine("cpu"), "args": vars(args)}, f, indent=1)
    print(markdown(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
