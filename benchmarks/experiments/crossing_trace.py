"""Where a pack's worst crossing comes from: the coarse stage's tubes, the lift onto every slice, or
the full stage's settling, traced for the shipped solver and for variants of its collision probes.

    python -m benchmarks.experiments.crossing_trace SCENE.usda [--variant NAME ...] [--json FILE]

For each variant the scene is packed as `apak pack` packs it (2 threads by default), and the worst
pair (the share of the smaller silhouette two elements share, as `apak check` measures it) is
printed: of the coarse packing over every output frame, and at its slice times only; of the lifted
state; and at every clean test of the full stage (every 50 iterations), where the stage decides
whether it may end. Variants (`VARIANTS`) patch the solver's own functions for the run:

- `shipped`: the solver as it is;
- `coarse_outline_probes`: the coarse stage keeps the scene's outline probes (it drops them);
- `fastest_time_probes`: every element's time edges carry as many probes as the fastest element's
  (each element's own step decides it), so a still neighbour sees a guide sweep past between slices.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import time

import numpy as np


@contextlib.contextmanager
def coarse_outline_probes():
    import solver.run.loop as loop

    shipped = loop.coarse_options
    loop.coarse_options = lambda options: options
    try:
        yield
    finally:
        loop.coarse_options = shipped


@contextlib.contextmanager
def fastest_time_probes():
    import solver.model_build.build as build
    import solver.model_build.probes as probes

    shipped_arrays, shipped_count = build.probe_arrays, probes.probes_per_edge

    def arrays(layout, options):
        fastest = max(shipped_count(p.positions, options.time_probes) for p in layout.placed)
        probes.probes_per_edge = lambda positions, requested: fastest if requested else 0
        try:
            return shipped_arrays(layout, options)
        finally:
            probes.probes_per_edge = shipped_count

    build.probe_arrays = arrays
    try:
        yield
    finally:
        build.probe_arrays = shipped_arrays


VARIANTS = {
    "shipped": contextlib.nullcontext,
    "coarse_outline_probes": coarse_outline_probes,
    "fastest_time_probes": fastest_time_probes,
}


def worst(layout, positions: np.ndarray, times: np.ndarray, extent: float) -> dict:
    """The worst pair at `times` (box-unit t), with its elements' names and its time in [0, 1]."""
    from solver.result.crossing import worst_crossing

    share, at, (a, b) = worst_crossing(layout, positions, times)
    pair = [layout.placed[a].name, layout.placed[b].name] if a >= 0 else []
    return {"share": round(share, 4), "time": round(at / extent, 4), "pair": pair}


@contextlib.contextmanager
def traced(events: list[dict]):
    """Record the worst crossing at the lift (and of the coarse packing) and at each clean test."""
    import solver.run.loop as loop
    from solver.result.frames import frame_times

    shipped_lift, shipped_clean = loop._lift, loop._settled_clean

    def record(at: str, layout, positions: np.ndarray, model, times: np.ndarray | None = None) -> None:
        """The worst pair at every output frame (or at `times`, box units) as event `at`."""
        extent = model.time_extent
        if times is None:
            times = frame_times(model.options.frames, model.options.loop) * extent
        events.append({"at": at, **worst(layout, positions, times, extent)})
        print(events[-1], flush=True)

    def lift(coarse, full, model, coarse_state, state):
        shipped_lift(coarse, full, model, coarse_state, state)
        coarse_positions = coarse_state.positions.numpy()
        record("coarse packing, every frame", coarse.layout, coarse_positions, model)
        slice_times = coarse.layout.placed[0].spacetime.slice_times * model.time_extent
        record("coarse packing, its slice times", coarse.layout, coarse_positions, model, slice_times)
        record("lifted", full.layout, state.positions.numpy(), model)

    def clean(stage, model, state, run, iteration, check_every):
        ends = shipped_clean(stage, model, state, run, iteration, check_every)
        if iteration % loop.CLEAN_TEST_EVERY == 0:
            record(f"full stage, {iteration - run.stage_start} in", stage.layout, state.positions.numpy(), model)
        return ends

    loop._lift, loop._settled_clean = lift, clean
    try:
        yield
    finally:
        loop._lift, loop._settled_clean = shipped_lift, shipped_clean


def main(argv: list[str] | None = None) -> int:
    import warp as wp

    import apak
    from benchmarks.provenance import machine

    parser = argparse.ArgumentParser(prog="python -m benchmarks.experiments.crossing_trace")
    parser.add_argument("scene")
    parser.add_argument("--variant", action="append", choices=list(VARIANTS), help="default: every variant")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--json")
    args = parser.parse_args(argv)
    wp.config.log_level = wp.LOG_WARNING
    scene = apak.load(args.scene)
    runs = []
    for name in args.variant or list(VARIANTS):
        print(f"variant {name}", flush=True)
        events: list[dict] = []
        started = time.perf_counter()
        with VARIANTS[name](), traced(events):
            packing = apak.pack(scene, threads=args.threads)
        runs.append(
            {
                "variant": name,
                "iterations": packing.iterations,
                "stop_reason": str(packing.stop_reason),
                "wall_s": round(time.perf_counter() - started, 1),
                "events": events,
            }
        )
        print(f"{name}: {packing.iterations} iterations, {runs[-1]['wall_s']} s", flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"scene": args.scene, "machine": machine("cpu"), "runs": runs}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
