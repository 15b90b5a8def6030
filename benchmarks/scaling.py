"""How the cost of an iteration grows with the model: 1x, 2x and 4x the vertices, by more elements
and by more slices, with the fitted exponent b of time per iteration ~ vertices^b.

    python -m benchmarks.scaling [--row aquatic] [--device cpu|cuda] [--iterations 50] [--warmup 5]
                                 [--base-elements 8] [--base-slices 50] [--series elements slices] [--json FILE]

No point is packed to the end: each builds its model, runs --warmup steps (the first loads the kernel
modules), then times --iterations steps one by one (wp.synchronize after each) and reports their
median, and the mean per iteration of the whole timed block with the pack loop's bookkeeping (the
progress read-back every 10 iterations) included; CPU time (process time) beside wall time, since Warp
runs CPU kernels on the calling thread and CPU time is not inflated by other loads. `total` is build +
warm-up + timed block.
The elements series keeps the slices and adds unguided elements (the row's two guided ones stay);
the slices series keeps the elements and adds slices. Times are from the initial configuration,
where elements are small and far apart, so collision work per vertex is at its lowest.
"""

from __future__ import annotations

import argparse
import gc
import json
import statistics
import sys
import time
from dataclasses import replace

import numpy as np

FACTORS = (1, 2, 4)
CHECK_EVERY = 10


def measure(scene, device: str = "cpu", iterations: int = 50, warmup: int = 5) -> dict:
    import warp as wp

    from solver.model_build import build_model
    from solver.run.step import Solver

    wp.init()
    started = time.perf_counter()
    model, state, layout = build_model(scene, device=device)
    solver = Solver(model)
    wp.synchronize()
    build_s = time.perf_counter() - started
    dt = scene.options.timestep
    started = time.perf_counter()
    for _ in range(max(warmup, 1)):
        solver.step(state, dt)
    wp.synchronize()
    warmup_s = time.perf_counter() - started
    steps, cpu_steps = [], []
    block_started, block_cpu = time.perf_counter(), time.process_time()
    for i in range(1, iterations + 1):
        t0, c0 = time.perf_counter(), time.process_time()
        solver.step(state, dt)
        wp.synchronize()
        steps.append(time.perf_counter() - t0)
        cpu_steps.append(time.process_time() - c0)
        if i % CHECK_EVERY == 0:
            solver.read_figures(state)
    block_s = time.perf_counter() - block_started
    block_cpu_s = time.process_time() - block_cpu
    sizes = layout.sizes["total"]
    result = {
        "elements": len(layout.placed),
        "slices": int(scene.options.slices),
        "vertices": int(sizes["vertices"]),
        "springs": int(sizes["springs_total"]),
        "triangles": int(sizes["envelope_triangles"]),
        "build_s": build_s,
        "warmup_s": warmup_s,
        "median_step_s": statistics.median(steps),
        "min_step_s": min(steps),
        "max_step_s": max(steps),
        "mean_s_per_iteration": block_s / iterations,
        "median_cpu_step_s": statistics.median(cpu_steps),
        # The fastest tenth: on a shared machine other loads only ever add time, so this is the least disturbed.
        "p10_step_s": float(np.percentile(steps, 10)),
        "mean_cpu_s_per_iteration": block_cpu_s / iterations,
        "total_s": build_s + warmup_s + block_s,
        "iterations": iterations,
    }
    del model, state, layout, solver
    gc.collect()
    return result


def fit_exponent(points: list[dict], key: str = "median_step_s") -> float:
    """b of t = a * V^b, least squares in log-log."""
    v = np.log([p["vertices"] for p in points])
    t = np.log([p[key] for p in points])
    return float(np.polyfit(v, t, 1)[0])


def series_scenes(row: str, series: str, base_elements: int, base_slices: int):
    from benchmarks.scenes import build_scene

    probe = build_scene(row, slices=base_slices)
    guides = len(probe.guides)
    for f in FACTORS:
        if series == "elements":
            elements, slices = base_elements * f, base_slices
        elif series == "slices":
            elements, slices = base_elements, base_slices * f
        else:
            raise ValueError(f"unknown series {series!r}")
        scene = build_scene(row, slices=slices)
        scene = replace(scene, options=replace(scene.options, element_count=max(elements - guides, 0)))
        yield f, scene


def run(
    row: str = "aquatic",
    device: str = "cpu",
    iterations: int = 50,
    warmup: int = 5,
    base_elements: int = 8,
    base_slices: int = 50,
    series=("elements", "slices"),
    log=None,
) -> dict:
    out = {"row": row, "device": device, "iterations": iterations, "warmup": warmup, "series": {}}
    for name in series:
        points = []
        for f, scene in series_scenes(row, name, base_elements, base_slices):
            point = measure(scene, device, iterations, warmup)
            point["factor"] = f
            points.append(point)
            if log:
                log(f"{name} x{f}: {point['vertices']:,} vertices, {1e3 * point['median_step_s']:.1f} ms/iteration")
        out["series"][name] = {
            "points": points,
            "exponent": fit_exponent(points),
            "exponent_mean": fit_exponent(points, "mean_s_per_iteration"),
            "exponent_cpu": fit_exponent(points, "median_cpu_step_s"),
            "exponent_p10": fit_exponent(points, "p10_step_s"),
        }
    every = [p for s in out["series"].values() for p in s["points"]]
    out["exponent_all"] = fit_exponent(every)
    out["exponent_all_cpu"] = fit_exponent(every, "median_cpu_step_s")
    out["exponent_all_p10"] = fit_exponent(every, "p10_step_s")
    return out


def markdown(result: dict) -> str:
    lines = [
        "| series | factor | elements | slices | vertices | springs | triangles | median s/iter "
        "| median CPU s/iter | fastest 10% s/iter | mean s/iter (with bookkeeping) | build s | total s |",
        "|" + "---|" * 13,
    ]
    for name, s in result["series"].items():
        for p in s["points"]:
            lines.append(
                f"| {name} | {p['factor']}x | {p['elements']} | {p['slices']} | {p['vertices']:,} "
                f"| {p['springs']:,} | {p['triangles']:,} | {p['median_step_s']:.4f} "
                f"| {p['median_cpu_step_s']:.4f} | {p['p10_step_s']:.4f} | {p['mean_s_per_iteration']:.4f} "
                f"| {p['build_s']:.1f} "
                f"| {p['total_s']:.1f} |"
            )
    lines.append("")
    for name, s in result["series"].items():
        lines.append(
            f"- {name}: time per iteration ~ vertices^{s['exponent']:.2f} (CPU time: "
            f"^{s['exponent_cpu']:.2f}; fastest 10%: ^{s['exponent_p10']:.2f}; mean with bookkeeping: "
            f"^{s['exponent_mean']:.2f})"
        )
    lines.append(
        f"- all points: ^{result['exponent_all']:.2f} (CPU time: ^{result['exponent_all_cpu']:.2f}; "
        f"fastest 10%: ^{result['exponent_all_p10']:.2f})"
    )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from benchmarks.provenance import machine
    from benchmarks.scenes import ROWS

    parser = argparse.ArgumentParser(prog="python -m benchmarks.scaling", description=__doc__.split("\n\n")[0])
    parser.add_argument("--row", default="aquatic", choices=[r for r in ROWS if r != "tiny"])
    parser.add_argument("--device", default="cpu", choices=["cpu", "cuda"])
    parser.add_argument("--iterations", type=int, default=50)
    parser.add_argument("--warmup", type=int, default=5)
    parser.add_argument("--base-elements", type=int, default=8)
    parser.add_argument("--base-slices", type=int, default=50)
    parser.add_argument("--series", nargs="+", default=["elements", "slices"], choices=["elements", "slices"])
    parser.add_argument("--json", help="write the results here")
    args = parser.parse_args(argv)
    provenance = machine(args.device)
    import warp as wp

    wp.config.log_level = wp.LOG_WARNING
    result = run(
        args.row,
        args.device,
        args.iterations,
        args.warmup,
        args.base_elements,
        args.base_slices,
        args.series,
        log=lambda m: print(m, file=sys.stderr, flush=True),
    )
    result["machine"] = provenance
    print(markdown(result))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
