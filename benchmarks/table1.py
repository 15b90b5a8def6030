"""Table 1 of the paper, measured here: pack each benchmark row to its stop criterion and report
sizes, iterations, wall time, seconds per iteration, peak memory, stop reason and packing quality
beside the paper's figures.

    python -m benchmarks.table1 [--row NAME ...] [--device cpu|cuda] [--json FILE] [--repeat N]
                                [--max-iterations N] [--scenes DIR] [--slices N] [--timeout S]
                                [--option NAME=VALUE ...]

Every pack runs in its own child process, so the peak resident memory (ru_maxrss, from os.wait4 on
that child) belongs to that run alone. A child first loads the Warp kernels on a throw-away tiny
pack, so wall time is the pack loop only (`pack`'s own wall_time_s; building the model is reported
as set-up). Rows under 30,000 vertices run 3 times by default, larger ones once; the table shows
medians. A run cut short by --max-iterations is marked `capped`, and its total is an estimate:
seconds per iteration times an iteration count (--estimate-iterations, by default the iterations
that growth from 1 to the maximum scale takes at the full rate, the paper's upper bound).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time

from benchmarks.provenance import machine
from benchmarks.scenes import PAPER, PAPER_ROWS, ROWS

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SMALL_ROW_VERTICES = 30_000
SMALL_ROW_REPEATS = 3
GRACE_S = 300.0  # after the SIGTERM of a timeout: time left to write the result (quality included)


# --------------------------------------------------------------------------- the child: one pack


def parse_option_overrides(pairs: list[str] | None) -> dict:
    """--option NAME=VALUE (Options field names, snake_case or the schema's camelCase) -> typed values."""
    from dataclasses import fields

    from apak_scene.scene import Options

    types = {f.name: type(f.default) for f in fields(Options)}
    out = {}
    for pair in pairs or []:
        name, sep, value = pair.partition("=")
        name = "".join("_" + c.lower() if c.isupper() else c for c in name.strip())
        if not sep or name not in types:
            raise SystemExit(f"--option {pair!r}: expected NAME=VALUE with NAME an apak option")
        kind = types[name]
        out[name] = value.lower() in ("1", "true", "yes") if kind is bool else kind(value)
    return out


def _scene_for(row: str, scenes_dir: str | None, slices: int | None, overrides: dict | None = None):
    from dataclasses import replace

    from benchmarks.scenes import build_scene

    if scenes_dir:
        from apak_scene.load import load

        scene = load(os.path.join(scenes_dir, f"{row}.usda"))
    else:
        scene = build_scene(row)
    if slices:
        scene = replace(scene, options=replace(scene.options, slices=int(slices)))
    if overrides:
        scene = replace(scene, options=replace(scene.options, **overrides))
    return scene


def contact_timings(packing, device: str, frames: int = 4) -> dict:
    """The MuJoCo ratio: on the same frame geometry (`frames` frames at slice times), the solver's
    overlap detection (solver.analysis.frame_contacts, the kernel's inside test) against MuJoCo's collision
    detection (mj_collision on the prism model of solver.analysis.mujoco_reference); medians in ms."""
    from benchmarks.quality import quality_times
    from solver.analysis.frame_contacts import compare_overlaps
    from solver.result.frames import Frame, container_shape, element_frame

    container = container_shape(packing)
    picks = quality_times(packing, frames)
    solver_ms, mujoco_ms, agreement = [], [], []
    for i, t in enumerate(picks):
        frame = Frame(index=i, time=float(t), elements=[element_frame(e, float(t)) for e in packing.elements])
        result = compare_overlaps(frame, container=container, device=device, truth=False)
        solver_ms.append(result["timing_ms"]["solver_detect"])
        mujoco_ms.append(result["timing_ms"]["mujoco_collision"])
        agreement.append(result["agreement"])
    solver, mujoco = statistics.median(solver_ms), statistics.median(mujoco_ms)
    return {
        "frames": len(picks),
        "solver_detect_ms": solver,
        "mujoco_collision_ms": mujoco,
        "ratio": solver / mujoco if mujoco > 0 else None,
        "agreement_min": min(agreement),
    }


def growth_bound_iterations(options) -> int:
    """Iterations for a slice to grow from 1 to max_scale at the full rate, capped by max_iterations."""
    per_iteration = options.growth_rate * options.timestep
    bound = (options.max_scale - 1.0) / per_iteration if per_iteration > 0 else options.max_iterations
    return int(min(round(bound), options.max_iterations))


def run_worker(args) -> dict:
    """Pack one row in this process and return what the parent reports (no peak memory: the parent measures it)."""
    started = time.perf_counter()
    provenance = machine(args.device)  # before the solver is imported: the code this run uses
    import warp as wp

    import apak_scene  # noqa: F401  registers the schema
    from benchmarks.quality import packing_quality
    from benchmarks.scenes import build_scene
    from solver.model_build import layout_scene
    from solver.run.loop import pack

    wp.config.log_level = wp.LOG_WARNING
    wp.init()
    # Load (or compile) every kernel module once, off the clock.
    pack(build_scene("tiny"), device=args.device, max_iterations=2)
    wp.synchronize()
    startup_s = time.perf_counter() - started

    scene = _scene_for(args.worker, args.scenes, args.slices, parse_option_overrides(args.option))
    layout = layout_scene(scene)
    total = layout.sizes["total"]
    trace = []

    def progress(p):
        if p.iteration % args.trace_every == 0 or not trace:
            trace.append(
                {
                    "iteration": p.iteration,
                    "elapsed_s": round(p.elapsed_s, 3),
                    "cpu_s": round(time.process_time(), 3),
                    "mean_scale": round(p.mean_scale, 4),
                    "min_scale": round(p.min_scale, 4),
                    "open_slices": p.open_slices,
                    "iterations_per_second": round(p.iterations_per_second, 3),
                }
            )
        elif p.iteration == args.max_iterations or p.iteration == p.max_iterations:
            trace.append(
                {
                    "iteration": p.iteration,
                    "elapsed_s": round(p.elapsed_s, 3),
                    "cpu_s": round(time.process_time(), 3),
                    "mean_scale": round(p.mean_scale, 4),
                    "min_scale": round(p.min_scale, 4),
                    "open_slices": p.open_slices,
                    "iterations_per_second": round(p.iterations_per_second, 3),
                }
            )
        if args.verbose:
            print(
                f"  [{args.worker}] it {p.iteration} g {p.mean_scale:.3f}/{p.min_scale:.3f} open {p.open_slices}"
                f"/{p.slice_count} {p.iterations_per_second:.2f} it/s",
                file=sys.stderr,
                flush=True,
            )

    call_started = time.perf_counter()
    packing = pack(scene, device=args.device, max_iterations=args.max_iterations, progress=progress)
    wp.synchronize()
    call_s = time.perf_counter() - call_started
    quality_started = time.perf_counter()
    quality = packing_quality(packing, args.quality_times)
    contacts = contact_timings(packing, args.device)
    # CPU seconds per iteration between the first and the last progress sample: the machine may be shared,
    # and Warp runs CPU kernels on one thread, so this is the figure that other loads disturb least.
    cpu_per_iteration = None
    if len(trace) >= 2 and trace[-1]["iteration"] > trace[0]["iteration"]:
        cpu_per_iteration = (trace[-1]["cpu_s"] - trace[0]["cpu_s"]) / (trace[-1]["iteration"] - trace[0]["iteration"])
    # Not at its stop criterion: cut short by --max-iterations, or by the parent's --timeout (SIGTERM).
    capped = (
        args.max_iterations is not None
        and packing.stop_reason == "max-iterations"
        and packing.iterations >= args.max_iterations
    ) or packing.stop_reason == "interrupted"
    return {
        "row": args.worker,
        "device": args.device,
        "elements": len(layout.placed),
        "slices": int(scene.options.slices),
        "coarse_slices": int(scene.options.coarse_slices),
        "options_set": parse_option_overrides(args.option),
        "vertices": int(total["vertices"]),
        "springs": int(total["springs_total"]),
        "triangles": int(total["envelope_triangles"]),
        "iterations": int(packing.iterations),
        "stop_reason": packing.stop_reason,
        "capped": bool(capped),
        "wall_s": float(packing.wall_time_s),
        "s_per_iteration": float(packing.wall_time_s) / max(packing.iterations, 1),
        "cpu_s_per_iteration": cpu_per_iteration,
        "setup_s": float(call_s - packing.wall_time_s),
        "call_s": float(call_s),  # the whole pack() call: layout, both stages' models, lifting, stepping
        "startup_s": float(startup_s),
        "quality_s": time.perf_counter() - quality_started,
        "growth_bound_iterations": growth_bound_iterations(scene.options),
        "quality": quality,
        "contacts": contacts,
        "trace": trace,
        "machine": provenance,
    }


# --------------------------------------------------------------------------- the parent: children and the table


def _child_command(row: str, args, result_path: str) -> list[str]:
    cmd = [
        sys.executable,
        "-m",
        "benchmarks.table1",
        "--worker",
        row,
        "--result",
        result_path,
        "--device",
        args.device,
        "--trace-every",
        str(args.trace_every),
    ]
    for flag, value in (
        ("--max-iterations", args.max_iterations),
        ("--scenes", args.scenes),
        ("--slices", args.slices),
        ("--quality-times", args.quality_times),
    ):
        if value is not None:
            cmd += [flag, str(value)]
    for pair in args.option or []:
        cmd += ["--option", pair]
    if args.verbose:
        cmd.append("--verbose")
    return cmd


def run_child(row: str, args) -> dict:
    """One pack in a child process; adds its peak resident memory (MiB) and exit status."""
    with tempfile.TemporaryDirectory(prefix="apak_table1_") as tmp:
        result_path = os.path.join(tmp, "result.json")
        env = dict(os.environ)
        env["PYTHONPATH"] = REPO + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        proc = subprocess.Popen(_child_command(row, args, result_path), cwd=REPO, env=env)
        deadline = None if args.timeout is None else time.monotonic() + args.timeout
        timed_out = False
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid == proc.pid:
                break
            if deadline is not None and time.monotonic() > deadline and not timed_out:
                # pack() stops cleanly on SIGTERM ("interrupted") and the child still reports what it got.
                proc.send_signal(signal.SIGTERM)
                timed_out = True
                deadline = time.monotonic() + GRACE_S
            elif timed_out and time.monotonic() > deadline:
                proc.kill()
                pid, status, usage = os.wait4(proc.pid, 0)
                break
            time.sleep(0.2)
        proc.returncode = os.waitstatus_to_exitcode(status)
        peak_mib = usage.ru_maxrss / 1024.0  # KiB on Linux
        child_cpu_s = usage.ru_utime + usage.ru_stime
        if proc.returncode != 0 or not os.path.exists(result_path):
            reason = "timeout" if timed_out else f"failed (exit {proc.returncode})"
            return {"row": row, "device": args.device, "error": reason, "peak_rss_mib": peak_mib}
        with open(result_path) as f:
            result = json.load(f)
    result["timed_out"] = timed_out
    result["peak_rss_mib"] = peak_mib
    result["child_cpu_s"] = child_cpu_s
    return result


def _median(runs: list[dict], key: str):
    return statistics.median(r[key] for r in runs)


def estimates_from(path: str | None) -> dict[str, int]:
    """Per-row iteration counts of finished runs in an earlier table1 JSON (e.g. one run with --slices 10)."""
    if not path:
        return {}
    with open(path) as f:
        data = json.load(f)
    return {r["row"]: int(r["iterations"]) for r in data.get("rows", []) if "error" not in r and not r.get("capped")}


def summarise(row: str, runs: list[dict], estimate_iterations: int | None, estimated_by: str = "growth bound") -> dict:
    good = [r for r in runs if "error" not in r]
    paper = PAPER.get(row)
    out = {"row": row, "repeats": len(runs), "runs": runs, "paper": None if paper is None else {**paper.__dict__}}
    if not good:
        out.update(device=runs[0]["device"], error=runs[0]["error"])
        return out
    first = good[0]
    out.update(
        {
            k: first[k]
            for k in (
                "device",
                "elements",
                "slices",
                "vertices",
                "springs",
                "triangles",
                "stop_reason",
                "capped",
                "growth_bound_iterations",
                "quality",
            )
        }
    )
    out["contacts"] = first.get("contacts")
    for key in ("iterations", "wall_s", "s_per_iteration", "setup_s", "peak_rss_mib"):
        out[key] = _median(good, key)
    cpu = [r["cpu_s_per_iteration"] for r in good if r.get("cpu_s_per_iteration") is not None]
    out["cpu_s_per_iteration"] = statistics.median(cpu) if cpu else None
    out["repeat_spread_s_per_iteration"] = [
        min(r["s_per_iteration"] for r in good),
        max(r["s_per_iteration"] for r in good),
    ]
    out["estimated_iterations"] = out["estimated_total_s"] = out["estimated_by"] = None
    if out["capped"]:
        est = estimate_iterations or first["growth_bound_iterations"]
        out["estimated_iterations"] = int(est)
        out["estimated_total_s"] = out["s_per_iteration"] * est
        out["estimated_by"] = estimated_by if estimate_iterations else "growth bound"
    return out


def clock(seconds: float | None) -> str:
    if seconds is None:
        return "-"
    if seconds < 60:
        return f"{seconds:.1f} s"
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


def markdown_table(rows: list[dict]) -> str:
    head = (
        "| row | device | elements | vertices | springs | triangles | iterations | stop | wall | s/iter "
        "| CPU s/iter | peak RSS MiB | coverage | overlap | containment | overlap test ms: solver / MuJoCo "
        "| paper time | paper s/iter* |"
    )
    lines = [head, "|" + "---|" * 18]
    for r in rows:
        p = r.get("paper")

        def with_paper(key):
            value = f"{r[key]:,}"
            return value if p is None else f"{value} ({p[key]:,})"

        if "error" in r:
            lines.append(f"| {r['row']} | {r['device']} | {r['error']} |" + " |" * 15)
            continue
        q = r["quality"]
        if r["capped"]:
            iterations = f"{int(r['iterations']):,} of est. {r['estimated_iterations']:,} ({r['estimated_by']})"
            wall = f"est. {clock(r['estimated_total_s'])} ({clock(r['wall_s'])} run)"
            stop = "capped" if r["stop_reason"] == "max-iterations" else r["stop_reason"]
        else:
            iterations, wall, stop = f"{int(r['iterations']):,}", clock(r["wall_s"]), r["stop_reason"]
        paper_time = "-" if p is None else clock(p["time_s"])
        cpu = "-" if r.get("cpu_s_per_iteration") is None else f"{r['cpu_s_per_iteration']:.4f}"
        paper_rate = "-" if p is None else f"{p['time_s'] / 28_000:.3f}"
        c = r.get("contacts")
        contact = (
            "-"
            if not c
            else (
                f"{c['solver_detect_ms']:.1f} / {c['mujoco_collision_ms']:.1f} ({c['ratio']:.2f}x)"
                if c["ratio"]
                else "-"
            )
        )
        lines.append(
            f"| {r['row']} | {r['device']} | {with_paper('elements')} | {with_paper('vertices')} "
            f"| {with_paper('springs')} | {with_paper('triangles')} | {iterations} | {stop} | {wall} "
            f"| {r['s_per_iteration']:.4f} | {cpu} | {r['peak_rss_mib']:.0f} | {q['coverage_mean']:.3f} "
            f"| {q['overlap_max']:.4f} | {q['containment_min']:.4f} | {contact} | {paper_time} | {paper_rate} |"
        )
    lines.append("")
    lines.append(
        "Our figures first, the paper's in brackets. wall: the pack loop's median wall time; `capped` rows "
        "stopped at --max-iterations and their total is an estimate (s/iter x est. iterations). CPU s/iter: "
        "the run's CPU time per iteration (Warp runs CPU kernels on one thread, so on a shared machine this "
        "is the steadier figure). coverage: mean over slice times; overlap: worst over slice times (share "
        "of the container covered twice); containment: worst share of element area inside the container. "
        "overlap test: on 4 frames at slice times, the solver's inside test (upload, kernel, read back) "
        "against MuJoCo's mj_collision on the same geometry, medians, and their ratio. "
        "*paper s/iter assumes ~28,000 iterations (paper-facts)."
    )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.table1", description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--row", action="append", choices=list(ROWS), help="rows to run (repeatable); default: every paper row"
    )
    parser.add_argument("--device", default="cpu", choices=["cpu", "cuda"])
    parser.add_argument("--json", help="write the results (every run, with its progress trace) here")
    parser.add_argument(
        "--repeat",
        type=int,
        help=f"runs per row (default {SMALL_ROW_REPEATS} under {SMALL_ROW_VERTICES:,} vertices, else 1)",
    )
    parser.add_argument("--max-iterations", type=int, help="cap every pack at this many iterations")
    parser.add_argument(
        "--estimate-iterations",
        type=int,
        help="iterations a capped row would take to its stop criterion (default: growth bound)",
    )
    parser.add_argument(
        "--estimate-from",
        metavar="JSON",
        help="a table1 JSON of finished runs (e.g. with --slices 10): their iterations per row "
        "are the estimates for capped rows",
    )
    parser.add_argument("--scenes", help="load DIR/<row>.usda (from benchmarks.scenes --out) instead of building")
    parser.add_argument("--slices", type=int, help="override the rows' slice count (not Table 1 scale)")
    parser.add_argument(
        "--option",
        action="append",
        metavar="NAME=VALUE",
        help="set an apak option on every row, e.g. coarseSlices=10 or stallWindow=200 (repeatable)",
    )
    parser.add_argument("--quality-times", type=int, help="measure quality at this many slice times (default all)")
    parser.add_argument(
        "--timeout", type=float, help="stop a run after this many seconds (SIGTERM: it reports as 'interrupted')"
    )
    parser.add_argument("--trace-every", type=int, default=100, help="keep a progress sample every N iterations")
    parser.add_argument("--verbose", action="store_true", help="progress lines from the runs on stderr")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    parser.add_argument("--result", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)

    if args.worker:
        result = run_worker(args)
        with open(args.result, "w") as f:
            json.dump(result, f)
        return 0

    provenance = machine(args.device)
    summaries = []
    estimates = estimates_from(args.estimate_from)
    for row in args.row or list(PAPER_ROWS):
        runs = [run_child(row, args)]
        repeat = args.repeat
        if repeat is None:
            small = "error" not in runs[0] and runs[0]["vertices"] < SMALL_ROW_VERTICES
            repeat = SMALL_ROW_REPEATS if small else 1
        while len(runs) < repeat and "error" not in runs[0]:
            runs.append(run_child(row, args))
        known = estimates.get(row)
        if args.estimate_iterations:
            summary = summarise(row, runs, args.estimate_iterations, "--estimate-iterations")
        elif known:
            summary = summarise(row, runs, known, f"finished run in {os.path.basename(args.estimate_from)}")
        else:
            summary = summarise(row, runs, None)
        summaries.append(summary)
        print(f"{row}: done ({len(runs)} run(s))", file=sys.stderr, flush=True)
    print(markdown_table(summaries))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(
                {"argv": sys.argv[1:] if argv is None else argv, "rows": summaries, "machine": provenance}, f, indent=1
            )
    return 0 if all("error" not in s for s in summaries) else 1


if __name__ == "__main__":
    sys.exit(main())
