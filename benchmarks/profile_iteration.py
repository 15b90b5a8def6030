"""Where one solver iteration goes: every kernel launch timed on its own, as shares of a step.

    python -m benchmarks.profile_iteration [--row NAME] [--device cpu|cuda] [--repeat 20] [--after N]
                                           [--slices N] [--grown-from-slices N] [--option NAME=VALUE ...]
                                           [--json FILE]

Runs `Solver.step` as the solver defines it, with timing wrappers put in for the duration: every
`eval_*` function of solver.kernels.forces and every public function of solver.kernels.constraints (integrate,
apply_slice_constraints, grow, ...) is a stage, bracketed by wp.synchronize(); so is every wp.launch,
wp.copy, wp.utils sort or scan, HashGrid.build and array zero_/fill_/numpy inside them, so a new force
or a new grid shows up without editing this file. Each kernel's host-side launch cost (argument
packing: the same wp.launch with record_cmd=True, which builds the launch without running it) is
measured beside it and taken out of the kernel's line. Python overhead = those launch costs + each
stage's rest (its time less its timed operations) + the glue (the step less its stages). The pack
loop's bookkeeping every `check_every` iterations (reading the progress figures, keeping the last
good state) is amortised into a line of its own. The unprofiled step time is given for comparison.
Medians over --repeat iterations, after --after warm-up iterations from the initial configuration
(or, with --grown-from-slices, from a grown packing). Times are CPU time on the CPU device (--clock).
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import inspect
import json
import statistics
import sys
import time
from collections import defaultdict

import warp as wp

OTHER = "(outside any eval_* call)"


class Recorder:
    """Collects, per iteration, seconds per (stage, item); stage is the innermost wrapped function."""

    def __init__(self):
        self.stack: list[str] = []
        self.current: dict[tuple[str, str], float] = defaultdict(float)
        self.iterations: list[dict[tuple[str, str], float]] = []
        self.launch_counts: dict[tuple[str, str], int] = defaultdict(int)
        self.active = False

    @property
    def stage(self) -> str:
        return self.stack[-1] if self.stack else OTHER

    def add(self, item: str, seconds: float) -> None:
        if self.active:
            self.current[(self.stage, item)] += seconds

    def end_iteration(self) -> None:
        if self.active:
            self.iterations.append(dict(self.current))
        self.current = defaultdict(float)


# The clock every timing here reads. On the CPU device it is this process's CPU time: Warp runs CPU
# kernels on the calling thread, so CPU time is the work itself, and on a shared machine it is not
# inflated by waiting for a core. On CUDA it is wall time (the host waits in wp.synchronize).
CLOCKS = {"cpu": time.process_time, "wall": time.perf_counter}
_clock = [time.perf_counter]


def now() -> float:
    return _clock[0]()


def _timed_call(fn, *args, **kwargs):
    wp.synchronize()
    started = now()
    result = fn(*args, **kwargs)
    wp.synchronize()
    return result, now() - started


# Operations besides wp.launch that do device work: timed like a launch, under the stage that calls them.
UTILS = ("radix_sort_pairs", "segmented_sort_pairs", "array_scan", "array_sum", "array_inner", "runlength_encode")
ARRAY_METHODS = ("zero_", "fill_", "numpy")
STAGE_TOTAL = "(stage total)"
STEP_TOTAL = "(step total)"


@contextlib.contextmanager
def instrument(recorder: Recorder):
    """Wrap wp.launch, wp.copy, wp.utils sorts and scans, HashGrid.build, array.zero_/fill_/numpy and the
    solver's stage functions; undo on exit. An operation inside a timed one is not timed again."""
    undo = []
    busy = [False]

    def patch(owner, name, value):
        undo.append((owner, name, getattr(owner, name)))
        setattr(owner, name, value)

    def timed_op(label, fn):
        @functools.wraps(fn)
        def wrapped(*args, **kwargs):
            if not recorder.active or busy[0]:
                return fn(*args, **kwargs)
            busy[0] = True
            try:
                result, seconds = _timed_call(fn, *args, **kwargs)
            finally:
                busy[0] = False
            recorder.add(label, seconds)
            return result

        return wrapped

    original_launch = wp.launch

    @functools.wraps(original_launch)
    def launch(kernel, *args, **kwargs):
        if kwargs.get("record_cmd") or not recorder.active or busy[0]:
            return original_launch(kernel, *args, **kwargs)
        key = getattr(kernel, "key", str(kernel))
        started = now()
        original_launch(kernel, *args, record_cmd=True, **kwargs)  # packs the arguments, runs nothing
        recorder.add(f"launch overhead: {key}", now() - started)
        busy[0] = True
        try:
            result, seconds = _timed_call(original_launch, kernel, *args, **kwargs)
        finally:
            busy[0] = False
        recorder.add(key, seconds)
        recorder.launch_counts[(recorder.stage, key)] += 1
        return result

    patch(wp, "launch", launch)
    patch(wp, "copy", timed_op("wp.copy", wp.copy))
    for name in UTILS:
        if hasattr(wp.utils, name):
            patch(wp.utils, name, timed_op(f"wp.utils.{name}", getattr(wp.utils, name)))
    patch(wp.HashGrid, "build", timed_op("HashGrid.build", wp.HashGrid.build))
    for name in ARRAY_METHODS:
        patch(wp.array, name, timed_op(f"array.{name}", getattr(wp.array, name)))

    def stage_wrapper(name, fn):
        @functools.wraps(fn)
        def wrapped(*args, **kwargs):
            if not recorder.active:
                return fn(*args, **kwargs)
            recorder.stack.append(name)
            try:
                result, seconds = _timed_call(fn, *args, **kwargs)
                recorder.add(STAGE_TOTAL, seconds)
                return result
            finally:
                recorder.stack.pop()

        return wrapped

    try:
        with patched_stages(lambda fn: stage_wrapper(fn.__name__, fn)):
            yield
    finally:
        for owner, name, value in reversed(undo):
            setattr(owner, name, value)


@contextlib.contextmanager
def patched_stages(wrap):
    """Every reference of `stage_references` replaced by wrap(its function) while open."""
    references = stage_references()
    for module, name, fn in references:
        setattr(module, name, wrap(fn))
    try:
        yield
    finally:
        for module, name, fn in reversed(references):
            setattr(module, name, fn)


def stage_references() -> list[tuple[object, str, object]]:
    """(module, name, function) for every reference the solver's modules hold to a stage function:
    every eval_* of solver.kernels.forces (but not eval_forces, which only calls them) and every
    public function defined in solver.kernels.constraints. Patching each reference wraps the stage
    wherever the step calls it."""
    import solver.kernels.constraints as constraints
    import solver.kernels.forces as forces
    import solver.run.step as solver_mod

    stages = set()
    for module, predicate in (
        (forces, lambda n: n.startswith("eval_") and n != "eval_forces"),
        (constraints, lambda n: not n.startswith("_")),
    ):
        for name, fn in vars(module).items():
            if inspect.isfunction(fn) and fn.__module__ == module.__name__ and predicate(name):
                stages.add(fn)
    return [
        (module, name, value)
        for module in (forces, constraints, solver_mod)
        for name, value in list(vars(module).items())
        if inspect.isfunction(value) and value in stages
    ]


def _median(values):
    return statistics.median(values) if values else 0.0


def grown_start(
    scene,
    coarse_slices: int,
    device: str = "cpu",
    max_iterations: int | None = None,
    log=None,
    cache: str | None = None,
) -> dict:
    """Pack the scene's own placement with only `coarse_slices` of its slices to its stop criterion
    (the coarse stage of solver.run.coarse_to_fine, which is cheap) and return its last checkpoint,
    from which the full model starts grown (`start_from_grown`)."""
    import os
    import tempfile
    from dataclasses import replace

    from solver.model_build import layout_scene
    from solver.run.checkpoint import load_checkpoint, save_checkpoint
    from solver.run.coarse_to_fine import coarse_layout, coarse_options, coarse_slice_indices
    from solver.run.loop import pack

    indices = coarse_slice_indices(scene.options.slices, int(coarse_slices))
    layout = coarse_layout(layout_scene(scene), indices)
    coarse = replace(scene, options=replace(coarse_options(scene.options), slices=int(coarse_slices), coarse_slices=0))
    if cache and os.path.exists(cache) and os.path.exists(cache + ".json"):
        with open(cache + ".json") as f:
            meta = json.load(f)
        if log:
            log(f"grown packing from {cache}: {meta['iterations']} iterations, {meta['stop_reason']}")
        return {"layout": layout, "indices": indices, "checkpoint": load_checkpoint(cache), **meta}
    with tempfile.TemporaryDirectory(prefix="apak_profile_") as tmp:
        path = os.path.join(tmp, "grown.npz")
        started = time.perf_counter()
        packing = pack(coarse, device=device, checkpoint=path, max_iterations=max_iterations, layout=layout)
        seconds = time.perf_counter() - started
        cp = load_checkpoint(path)
    if log:
        log(f"grown at {coarse_slices} slices: {packing.iterations} iterations, {packing.stop_reason}, {seconds:.0f} s")
    meta = {
        "iterations": packing.iterations,
        "stop_reason": packing.stop_reason,
        "seconds": seconds,
        "slices": int(coarse_slices),
        "checkpoint_iteration": int(cp.iteration),
    }
    if cache:
        save_checkpoint(cache, cp)
        with open(cache + ".json", "w") as f:
            json.dump(meta, f)
    return {"layout": layout, "indices": indices, "checkpoint": cp, **meta}


def start_from_grown(state, layout, grown: dict) -> None:
    """Set the full state to the coarse packing carried onto every slice (solver.run.coarse_to_fine), at rest."""
    from solver.run.coarse_to_fine import lift_into
    from solver.types import BOX

    cp = grown["checkpoint"]
    lift_into(state, grown["layout"], cp.positions, cp.slice_scale, layout, grown["indices"], BOX)


def row_model(row: str, slices: int | None = None, grown_from_slices: int = 0, **grow):
    """Row `row` of benchmarks.scenes (at `slices` slices if given) built into (scene, model, state,
    layout); with `grown_from_slices`, its state starts from the packing grown at that many slices
    (`grown_start`, given `grow`: max_iterations, cache, ...)."""
    from dataclasses import replace

    from benchmarks.scenes import build_scene
    from solver.model_build import build_model

    scene = build_scene(row)
    if slices:
        scene = replace(scene, options=replace(scene.options, slices=slices))
    model, state, layout = build_model(scene)
    if grown_from_slices:
        start_from_grown(state, layout, grown_start(scene, grown_from_slices, **grow))
    return scene, model, state, layout


def profile(
    scene,
    device: str = "cpu",
    repeat: int = 20,
    after: int = 5,
    check_every: int = 10,
    grown: dict | None = None,
    clock: str | None = None,
) -> dict:
    """Profile `repeat` iterations of the scene's solver after `after` plain iterations, from the initial
    configuration or, given `grown` (from grown_start), from that grown packing."""
    from solver.model_build import build_model
    from solver.run.step import Solver

    clock = clock or ("cpu" if device == "cpu" else "wall")
    _clock[0] = CLOCKS[clock]
    wp.init()
    model, state, layout = build_model(scene, device=device)
    if grown is not None:
        start_from_grown(state, layout, grown)
    solver = Solver(model)
    dt = scene.options.timestep
    started = time.perf_counter()
    for _ in range(max(after, 1)):  # the first step also loads the kernel modules
        solver.step(state, dt)
    wp.synchronize()
    warmup_s = time.perf_counter() - started

    # The step as the pack loop runs it, unprofiled.
    plain = []
    for _ in range(repeat):
        _, seconds = _timed_call(solver.step, state, dt)
        plain.append(seconds)
    last_good = state.copy()

    def bookkeeping():
        solver.read_figures(state)
        wp.copy(last_good.positions, state.positions)
        wp.copy(last_good.velocities, state.velocities)
        wp.copy(last_good.slice_scale, state.slice_scale)

    checks = [_timed_call(bookkeeping)[1] for _ in range(max(repeat // 2, 3))]

    recorder = Recorder()
    with instrument(recorder):
        recorder.active = True
        for _ in range(repeat):
            _, seconds = _timed_call(solver.step, state, dt)
            recorder.add(STEP_TOTAL, seconds)
            recorder.end_iteration()
        recorder.active = False

    keys = sorted({k for it in recorder.iterations for k in it})
    medians = {k: _median([it.get(k, 0.0) for it in recorder.iterations]) for k in keys}
    step_s = _median(plain)
    kernel_rows, overhead_s, stage_totals = [], 0.0, {}
    for (stage, item), seconds in medians.items():
        if item.startswith("launch overhead: "):
            overhead_s += seconds
        elif item == STAGE_TOTAL:
            stage_totals[stage] = seconds
        elif item == STEP_TOTAL:
            continue
        else:
            kernel_rows.append(
                {
                    "stage": stage,
                    "item": item,
                    "median_s": seconds,
                    "launches": recorder.launch_counts.get((stage, item), 0) // max(repeat, 1),
                }
            )
    # What a stage spends outside its timed operations: its own Python, and device work done some other way.
    for stage, seconds in stage_totals.items():
        inner = sum(r["median_s"] for r in kernel_rows if r["stage"] == stage)
        inner += sum(v for (st, item), v in medians.items() if st == stage and item.startswith("launch overhead: "))
        kernel_rows.append(
            {
                "stage": stage,
                "item": "(rest of the stage: host code, untimed work)",
                "median_s": max(seconds - inner, 0.0),
                "launches": 0,
            }
        )
    # Glue, per iteration: the profiled step less everything timed inside it at the top level.
    glue = []
    for it in recorder.iterations:
        top = sum(v for (st, item), v in it.items() if (item == STAGE_TOTAL) or (st == OTHER and item != STEP_TOTAL))
        glue.append(it.get((OTHER, STEP_TOTAL), 0.0) - top)
    glue_s = max(_median(glue), 0.0)
    profiled_step_s = _median([it.get((OTHER, STEP_TOTAL), 0.0) for it in recorder.iterations])
    # Launch timings include each launch's own argument packing; keep the compute part in the kernel rows.
    for r in kernel_rows:
        r["median_s"] = max(r["median_s"] - medians.get((r["stage"], f"launch overhead: {r['item']}"), 0.0), 0.0)
    bookkeeping_s = _median(checks) / check_every
    rows = sorted(kernel_rows, key=lambda r: -r["median_s"])
    rows.append(
        {
            "stage": "Python",
            "item": "launch overhead (argument packing, all launches)",
            "median_s": overhead_s,
            "launches": 0,
        }
    )
    rows.append(
        {"stage": "Python", "item": "glue (profiled step less its timed stages)", "median_s": glue_s, "launches": 0}
    )
    rows.append(
        {
            "stage": "pack loop",
            "item": f"progress figures + last-good copy, every {check_every} iterations",
            "median_s": bookkeeping_s,
            "launches": 0,
        }
    )
    total = sum(r["median_s"] for r in rows)
    for r in rows:
        r["share"] = r["median_s"] / total if total > 0 else 0.0
    by_stage = defaultdict(float)
    for r in rows:
        by_stage[r["stage"]] += r["median_s"]
    sizes = layout.sizes["total"]
    return {
        "device": device,
        "clock": clock,
        "vertices": int(sizes["vertices"]),
        "springs": int(sizes["springs_total"]),
        "triangles": int(sizes["envelope_triangles"]),
        "elements": len(layout.placed),
        "slices": int(scene.options.slices),
        "repeat": repeat,
        "after": after,
        "start": "initial configuration"
        if grown is None
        else f"grown packing ({grown['iterations']} iterations at {grown['slices']} slices, {grown['stop_reason']})",
        "warmup_s": warmup_s,
        "step_s": step_s,
        "step_spread_s": [min(plain), max(plain)],
        "profiled_step_s": profiled_step_s,
        "profiled_total_s": total,
        "python_overhead_s": overhead_s + glue_s + sum(r["median_s"] for r in rows if r["item"].startswith("(rest of")),
        "stage_totals_s": stage_totals,
        "rows": rows,
        "stages": dict(sorted(by_stage.items(), key=lambda kv: -kv[1])),
    }


def markdown(result: dict, title: str = "") -> str:
    lines = []
    if title:
        lines.append(title)
        lines.append("")
    lines.append(
        f"{result['vertices']:,} vertices, {result['springs']:,} springs, {result['triangles']:,} envelope "
        f"triangles, {result['elements']} elements x {result['slices']} slices, device {result['device']}, "
        f"{result['clock']} time; "
        f"medians of {result['repeat']} iterations after {result['after']}, from the {result['start']}. "
        f"Unprofiled step "
        f"{1e3 * result['step_s']:.2f} ms (range {1e3 * result['step_spread_s'][0]:.2f}-"
        f"{1e3 * result['step_spread_s'][1]:.2f}); profiled step {1e3 * result['profiled_step_s']:.2f} ms; "
        f"sum of the profiled parts "
        f"{1e3 * result['profiled_total_s']:.2f} ms."
    )
    lines.append("")
    lines.append("| stage | kernel / operation | launches | median ms | share |")
    lines.append("|---|---|---|---|---|")
    for r in result["rows"]:
        lines.append(
            f"| {r['stage']} | {r['item']} | {r['launches'] or ''} | {1e3 * r['median_s']:.3f} "
            f"| {100 * r['share']:.1f}% |"
        )
    lines.append("")
    lines.append(
        f"Python overhead in all (launch argument packing, each stage's rest, glue): "
        f"{1e3 * result['python_overhead_s']:.2f} ms, "
        f"{100 * result['python_overhead_s'] / result['profiled_total_s']:.1f}% of the profiled step."
    )
    lines.append("")
    lines.append("| stage | share |")
    lines.append("|---|---|")
    total = result["profiled_total_s"]
    for stage, seconds in result["stages"].items():
        lines.append(f"| {stage} | {100 * seconds / total:.1f}% |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from dataclasses import replace

    from benchmarks.scenes import ROWS, build_scene

    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.profile_iteration", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--row", default="lion", choices=list(ROWS))
    parser.add_argument("--device", default="cpu", choices=["cpu", "cuda"])
    parser.add_argument("--repeat", type=int, default=20)
    parser.add_argument("--after", type=int, default=5, help="plain iterations before profiling")
    parser.add_argument("--slices", type=int, help="override the row's slice count")
    parser.add_argument(
        "--clock",
        choices=sorted(CLOCKS),
        help="cpu (process CPU time; the default on the CPU device) or wall (the default on cuda)",
    )
    parser.add_argument(
        "--grown-from-slices",
        type=int,
        help="start from a grown packing: pack the row at this many slices to its stop criterion, "
        "then carry it onto every slice (solver.run.coarse_to_fine)",
    )
    parser.add_argument("--grow-max-iterations", type=int, help="cap the growing pack")
    parser.add_argument("--grown-cache", metavar="NPZ", help="keep the grown packing here and reuse it next time")
    parser.add_argument(
        "--option",
        action="append",
        metavar="NAME=VALUE",
        help="override a scene option (e.g. timeProbes=0 for the cost without collision between slices)",
    )
    parser.add_argument("--json", help="write the profile here")
    args = parser.parse_args(argv)
    from benchmarks.provenance import machine
    from benchmarks.table1 import parse_option_overrides

    provenance = machine(args.device)
    wp.config.log_level = wp.LOG_WARNING
    scene = build_scene(args.row)
    if args.slices:
        scene = replace(scene, options=replace(scene.options, slices=args.slices))
    scene = replace(scene, options=replace(scene.options, **parse_option_overrides(args.option)))
    grown = None
    if args.grown_from_slices:
        grown = grown_start(
            scene,
            args.grown_from_slices,
            args.device,
            args.grow_max_iterations,
            log=lambda m: print(m, file=sys.stderr, flush=True),
            cache=args.grown_cache,
        )
    result = profile(scene, device=args.device, repeat=args.repeat, after=args.after, grown=grown, clock=args.clock)
    result["row"] = args.row
    result["options_set"] = parse_option_overrides(args.option)
    result["machine"] = provenance
    print(markdown(result, f"Profile of one iteration, row {args.row}"))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
