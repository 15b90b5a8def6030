"""What holds growth in a pack's coarse stage: for each element, why its smallest slice (the one its
steady-size cap waits for) is not growing, counted every `--every` iterations beside mean g.

    python -m benchmarks.experiments.growth_pauses SCENE.usda [--iterations 4000] [--every 1000]
        [--variant NAME ...] [--threads 2] [--json FILE]

With --json, the table is written beside the JSON file (same name, .md).

The coarse stage is stepped as `apak pack` steps it (solver.run.loop.plan_stages, the same options
and launcher). A slice does not grow while a vertex of it lies in another element (`overlap`), one
of its time-edge probes does (`crossing`: the tube lies in another between two slices), a vertex
is outside the container (`outside`), or its closest gap is under the growth threshold (`tight`);
else it is `free` (waiting for its element's cap, or growing). Guided elements are left out, as
the progress figures leave them out. Variants (`VARIANTS`) change the collision kernels' source
for the run, as benchmarks.experiments.collision_parts does:

- `shipped`: the solver as it is;
- `crossings_do_not_pause`: a probe lying in another element still pushes its edge out, but no
  longer pauses its slices' growth.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import tempfile
import time
from dataclasses import replace

import numpy as np

from apak_scene.atomic import write_text_atomic
from benchmarks.doc_tables import write_beside
from benchmarks.experiments.collision_parts import COLLISION_SOURCE, load_variant, variant_source
from benchmarks.provenance import machine

REASONS = ("overlap", "crossing", "outside", "tight", "free")
VARIANTS = {
    "shipped": None,
    "crossings_do_not_pause": ("        overlapping = overlapping | probe_overlap[j]\n", ""),
}


@contextlib.contextmanager
def variant_kernels(name: str):
    """The step launches the variant's probe hand-over kernel for the duration."""
    if VARIANTS[name] is None:
        yield
        return
    import solver.kernels.forces as forces

    with open(COLLISION_SOURCE) as f:
        source = variant_source(f.read(), *VARIANTS[name])
    shipped = forces.gather_probes_kernel
    with tempfile.TemporaryDirectory() as folder:
        forces.gather_probes_kernel = load_variant(name, source, folder).gather_probes_kernel
        try:
            yield
        finally:
            forces.gather_probes_kernel = shipped


def slice_sums(per_vertex: np.ndarray, vertex_slice: np.ndarray, slices: int) -> np.ndarray:
    """How many of each slice's vertices are flagged."""
    return np.bincount(vertex_slice, weights=per_vertex, minlength=slices)


def held_by(model, state, work) -> dict:
    """Mean and min g of the crowd's slices, and the reason each crowd element's smallest slice waits."""
    slices = model.slice_count
    vertex_slice = model.vertex_slice.numpy()
    crossing_vertex = np.zeros(model.vertex_count)
    crossing = work.probe_overlap.numpy() > 0
    crossing_vertex[model.probe_a.numpy()[crossing]] = 1
    crossing_vertex[model.probe_b.numpy()[crossing]] = 1
    own_overlap = work.vertex_overlap.numpy() * (1 - crossing_vertex)
    overlap = slice_sums(own_overlap, vertex_slice, slices) > 0
    crossed = slice_sums(crossing_vertex, vertex_slice, slices) > 0
    outside = slice_sums(work.vertex_outside.numpy(), vertex_slice, slices) > 0
    tight = state.slice_gap.numpy() <= model.options.growth_threshold
    scale, element = state.slice_scale.numpy(), model.slice_element.numpy()
    crowd = np.flatnonzero(model.element_guided.numpy() == 0)
    counts = dict.fromkeys(REASONS, 0)
    for e in crowd:
        own = np.flatnonzero(element == e)
        s = own[np.argmin(scale[own])]
        flags = (overlap[s], crossed[s], outside[s], tight[s], True)
        counts[REASONS[flags.index(True)]] += 1
    in_crowd = np.isin(element, crowd)
    return {"mean_g": float(scale[in_crowd].mean()), "min_g": float(scale[in_crowd].min()), "held_by": counts}


def trace(path: str, variant: str, iterations: int, every: int, threads: int) -> tuple[str, list[dict]]:
    """The records of one variant, and the name of the stage stepped (coarse, or full where the
    scene has no coarse stage)."""
    import warp as wp

    from apak_scene.load.scene_reader import load
    from solver.kernels.launch import Launcher
    from solver.model_build import build_model, layout_scene
    from solver.run.loop import plan_stages
    from solver.run.step import Solver

    scene = load(path)
    wp.init()
    stage = plan_stages(scene, layout_scene(scene))[0]
    if stage.options is not None:
        scene = replace(scene, options=stage.options)
    records = []
    with variant_kernels(variant), Launcher(threads) as launcher:
        model, state, _ = build_model(scene, device="cpu", layout=stage.layout)
        solver = Solver(model, launcher=launcher)
        started = time.perf_counter()
        for iteration in range(1, iterations + 1):
            solver.step(state, scene.options.timestep)
            if iteration % every == 0:
                record = {"iteration": iteration, "seconds": round(time.perf_counter() - started, 1)}
                record.update(held_by(model, state, solver.work))
                records.append(record)
                print(json.dumps({"variant": variant, **record}), flush=True)
    return stage.name, records


def markdown(result: dict) -> str:
    lines = [
        f"{result['scene']}, its {result['stage']} stage, 2 threads: mean and min g of the crowd's slices, and "
        "what holds each crowd element's smallest slice. Made by `python -m benchmarks.experiments.growth_pauses`.",
        "",
        "| variant | iteration | seconds | mean g | min g | " + " | ".join(REASONS) + " |",
        "|---|---|---|---|---|" + "---|" * len(REASONS),
    ]
    for variant, records in result["variants"].items():
        for r in records:
            figures = [f"{r['iteration']:,}", f"{r['seconds']:.0f}", f"{r['mean_g']:.3f}", f"{r['min_g']:.3f}"]
            figures += [str(r["held_by"][k]) for k in REASONS]
            lines.append(f"| {variant} | " + " | ".join(figures) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.experiments.growth_pauses", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("scene")
    parser.add_argument("--iterations", type=int, default=4000)
    parser.add_argument("--every", type=int, default=1000)
    parser.add_argument("--variant", nargs="+", choices=list(VARIANTS), default=list(VARIANTS))
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--json")
    args = parser.parse_args(argv)
    if args.every < 1 or args.iterations < args.every:
        parser.error("--every must be at least 1 and --iterations at least --every")
    traces = {v: trace(args.scene, v, args.iterations, args.every, args.threads) for v in args.variant}
    result = {
        "scene": args.scene,
        "stage": next(iter(traces.values()))[0],
        "args": vars(args),
        "machine": machine("cpu"),
        "variants": {v: records for v, (_, records) in traces.items()},
    }
    print(markdown(result))
    if args.json:
        write_text_atomic(args.json, json.dumps(result, indent=1))
        write_beside(args.json, markdown(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
