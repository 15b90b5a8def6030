"""How large each time-sampled output of a finished packing is, with the key reduction: the packed
stage as .usda, .usdc and .usdz, the Lottie as .json and .lottie, the animated SVG.

    python -m benchmarks.output_sizes PACKED.usda [--tolerance DIST] [--size PX] [--out DIR] [--json FILE]

PACKED is a packed stage: with every frame sampled (`--tolerance 0`), or key-reduced, whose
frames are then rebuilt exactly (`exact_frames`: its samples are exact frames, and every frame is
linear between its element's slice times). Its frames and its spacetime tubes are read back into
a Packing (names, slices, provenance) with those frames, so the stage is rewritten by
`write_packed_stage` exactly as `apak pack` writes it, without packing the scene again. The
Lottie files and the animated SVG are then rendered from the rewritten .usda, as `apak render`
does. Also measured: how far the frames stray from keys at the slice times alone (float
rounding, where the frames are linear between slice times), and how many keys per element the
rewritten stage keeps.

Prints a table and writes benchmarks/results/output_sizes.json (or --json).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

RESULTS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results", "output_sizes.json")
# What each output should stay under, in MB (10^6 bytes): what a web page or a chat attachment takes.
TARGETS_MB = {"usda": 25.0, "usdc": 10.0, "usdz": 10.0, "json": 3.0, "lottie": 1.5, "svg": 5.0}


def packing_from_stage(path: str):
    """(packing, frames) of a packed stage: the Packing holds what `write_packed_stage` reads of it
    (element names, slices and tubes from the Spacetime prims, path names, the provenance); the
    artwork comes as the stage's frames, so the Packing binds none."""
    from pxr import Usd

    from exporters.container import is_animated
    from exporters.usd_stage import ELEMENTS, read_packed_stage, read_spacetime
    from exporters.usd_stage.values import authored_custom_data
    from solver.elements.bound_art import BoundPath
    from solver.result.packing import Packing

    container, frames, info = read_packed_stage(path)
    _tubes_container, tubes = read_spacetime(path)
    stage = Usd.Stage.Open(path)
    for tube, prim in zip(tubes, stage.GetPrimAtPath(ELEMENTS).GetChildren()):
        data = authored_custom_data(prim)
        tube.source_prim = str(data.get("sourcePrim", ""))
        paths = prim.GetChild("Paths").GetChildren() if prim.GetChild("Paths") else []
        tube.paths = [
            BoundPath(name=str(authored_custom_data(p).get("pathName", p.GetName())), color=np.zeros(3), loops=[])
            for p in paths
        ]
    meta = info["provenance"]
    packing = Packing(
        scene_path=str(meta.get("scenePath", path)),
        container_outer=container.outer,
        container_holes=list(container.holes),
        elements=tubes,
        loop=bool(info["loop"]),
        frames=int(info["frames"]),
        frames_per_second=float(info["fps"]),
        iterations=int(meta.get("iterations", 0)),
        stop_reason=str(meta.get("stopReason", "")),
        wall_time_s=float(meta.get("wallTimeSeconds", 0.0)),
        seed=int(meta.get("seed", 0)),
        device=str(meta.get("device", "")),
        options=dict(meta.get("options", {})),
        sizes=dict(meta.get("sizes", {})),
        start_time_code=float(meta.get("sourceStartTimeCode", 0.0)),
        end_time_code=float(meta.get("sourceEndTimeCode", 1.0)),
        guides={name: {"targets": json.loads(g["targets"])} for name, g in meta.get("guides", {}).items()},
        loop_partners=dict(meta.get("loopTo", {})),
        meters_per_unit=float(info["meters_per_unit"]),
        up_axis=str(meta.get("sourceUpAxis", "Z")),
        time_codes_per_second=float(meta.get("sourceTimeCodesPerSecond", info["fps"])),
        container_keys=container.keys if is_animated(container) else None,
    )
    return packing, frames


# How much a frame the source stage interpolates (rather than samples) weighs in the fit below:
# little, so that the exact samples decide every knot they reach, enough to decide the others.
INTERPOLATED_WEIGHT = 1.0e-3


def exact_frames(packing, frames, stage_path: str) -> tuple[list, float]:
    """The packing's own frames, from a source stage written with its keys reduced: each element's
    time samples are its exact frames there, and every frame is linear between its slice times;
    so its points at the slice times are fitted to the sampled frames (least squares over the
    slices' hat functions, the frames the stage interpolates weighted INTERPOLATED_WEIGHT) and
    every frame is evaluated from them. Returns (frames, the farthest a sampled frame lies from
    its refit). A source with every frame sampled comes back as it is."""
    from pxr import Usd

    from exporters.key_reduction import _hat_matrix, element_frame_from_points, element_track
    from exporters.usd_stage import ELEMENTS
    from solver.result.frames import Frame

    count = len(frames)
    stage = Usd.Stage.Open(stage_path)
    prims = stage.GetPrimAtPath(ELEMENTS).GetChildren()
    codes = [prim.GetChild("Outline").GetAttribute("points").GetTimeSamples() for prim in prims]
    if count < 3 or all(len(c) == count for c in codes):
        return frames, 0.0
    times = np.array([f.time for f in frames])
    positions = np.arange(count, dtype=np.float64)
    worst = 0.0
    per_element = []
    for k, element in enumerate(packing.elements):
        per_frame = [f.elements[k] for f in frames]
        track = element_track(per_frame)
        knots = np.interp(np.asarray(element.slice_times, dtype=np.float64), times, positions)
        basis = np.unique(np.concatenate([[0.0, count - 1.0], knots[(knots > 0) & (knots < count - 1)]]))
        weight = np.full(count, INTERPOLATED_WEIGHT)
        sampled = np.asarray(codes[k], dtype=np.int64)
        weight[sampled] = 1.0
        hats = _hat_matrix(basis, positions)
        flat = track.reshape(count, -1)
        fitted = np.linalg.lstsq(hats * weight[:, None], flat * weight[:, None], rcond=None)[0]
        refit = (hats @ fitted).reshape(track.shape)
        worst = max(worst, float(np.sqrt(((refit[sampled] - track[sampled]) ** 2).sum(axis=-1)).max()))
        per_element.append([element_frame_from_points(per_frame[0], points) for points in refit])
    rebuilt = [
        Frame(index=f.index, time=f.time, elements=[elements[i] for elements in per_element])
        for i, f in enumerate(frames)
    ]
    return rebuilt, worst


def slice_key_deviation(packing, frames) -> float:
    """The farthest any point of any frame lies from linear interpolation between keys at its
    element's slice times (and the first and last frame), their points fitted to the frames by
    least squares, scene units: how exactly keys at slice times alone give every frame."""
    from exporters.key_reduction import _hat_matrix, element_track

    count = len(frames)
    times = np.array([f.time for f in frames])
    positions = np.arange(count, dtype=np.float64)
    worst = 0.0
    for k, element in enumerate(packing.elements):
        track = element_track([f.elements[k] for f in frames])
        knots = np.interp(np.asarray(element.slice_times, dtype=np.float64), times, positions)
        basis = np.unique(np.concatenate([[0.0, count - 1.0], knots[(knots > 0) & (knots < count - 1)]]))
        hats = _hat_matrix(basis, positions)
        flat = track.reshape(count, -1)
        played = hats @ np.linalg.lstsq(hats, flat, rcond=None)[0]
        worst = max(worst, float(np.sqrt(((played - flat).reshape(track.shape) ** 2).sum(axis=-1)).max()))
    return worst


def stage_deviation(frames, reduced_frames) -> float:
    """The farthest any point of the reduced stage's frames lies from the same point of the source's."""
    from exporters.key_reduction import element_track

    worst = 0.0
    for k in range(len(frames[0].elements)):
        full = element_track([f.elements[k] for f in frames])
        reduced = element_track([f.elements[k] for f in reduced_frames])
        worst = max(worst, float(np.sqrt(((full - reduced) ** 2).sum(axis=-1)).max()))
    return worst


def key_counts(stage_path: str) -> list[int]:
    """How many time samples each element of a written stage has."""
    from pxr import Usd

    from exporters.usd_stage import ELEMENTS

    stage = Usd.Stage.Open(stage_path)
    return [
        len(prim.GetChild("Outline").GetAttribute("points").GetTimeSamples())
        for prim in stage.GetPrimAtPath(ELEMENTS).GetChildren()
    ]


def measure(stage_path: str, folder: str, tolerance: float | None, size: int) -> dict:
    from exporters.container import packing_container
    from exporters.key_reduction import default_tolerance
    from exporters.render import render_packed_stage
    from exporters.usd_stage import read_packed_stage, write_packed_stage

    started = time.perf_counter()
    packing, frames = packing_from_stage(stage_path)
    frames, refit = exact_frames(packing, frames, stage_path)
    read_s = time.perf_counter() - started
    key_tolerance = default_tolerance(packing_container(packing)) if tolerance is None else tolerance
    rows, seconds = {}, {}
    for ext in ("usda", "usdc", "usdz"):
        target = os.path.join(folder, f"packed.{ext}")
        started = time.perf_counter()
        write_packed_stage(packing, target, frames=frames, tolerance=key_tolerance)
        seconds[ext] = time.perf_counter() - started
        rows[ext] = os.path.getsize(target)
    reduced = os.path.join(folder, "packed.usda")
    counts = key_counts(reduced)
    started = time.perf_counter()
    deviation = stage_deviation(frames, read_packed_stage(reduced)[1])
    check_s = time.perf_counter() - started
    outputs = {"json": "lottie", "lottie": "lottie", "svg": "svg_animated"}
    for ext, kind in outputs.items():
        target = os.path.join(folder, f"packed.{ext}")
        started = time.perf_counter()
        render_packed_stage(reduced, size=size, tolerance=key_tolerance, **{kind: target})
        seconds[ext] = time.perf_counter() - started
        rows[ext] = os.path.getsize(target)
    return {
        "source": os.path.abspath(stage_path),
        "source_bytes": os.path.getsize(stage_path),
        "frames": len(frames),
        "elements": len(packing.elements),
        "slices_per_element": sorted({len(e.slice_times) for e in packing.elements}),
        "tolerance": key_tolerance,
        "size_px": size,
        "read_s": read_s,
        "source_refit_residual": refit,
        "slice_key_deviation": slice_key_deviation(packing, frames),
        "stage_deviation": deviation,
        "stage_check_s": check_s,
        "keys_per_element": {"min": min(counts), "median": float(np.median(counts)), "max": max(counts)},
        "bytes": rows,
        "write_s": seconds,
        "targets_mb": TARGETS_MB,
    }


def table(result: dict) -> str:
    lines = ["| output | size (MB) | target (MB) | written in (s) |", "|---|---|---|---|"]
    for ext, size in result["bytes"].items():
        target = result["targets_mb"][ext]
        mark = "" if size / 1e6 <= target else " (over)"
        lines.append(f"| .{ext} | {size / 1e6:.2f}{mark} | {target:g} | {result['write_s'][ext]:.1f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("stage", help="a packed stage")
    parser.add_argument("--tolerance", type=float, default=None, help="scene units (default: 0.01 %% of the diagonal)")
    parser.add_argument("--size", type=int, default=512, help="the Lottie's longer side in pixels (default 512)")
    parser.add_argument("--out", help="folder for the outputs (default: a temporary one)")
    parser.add_argument("--json", default=RESULTS)
    args = parser.parse_args(argv)
    if args.tolerance is not None and not (math.isfinite(args.tolerance) and args.tolerance >= 0.0):
        parser.error(f"--tolerance must be a finite distance >= 0, got {args.tolerance}")
    from benchmarks.provenance import machine

    with tempfile.TemporaryDirectory() as scratch:
        folder = args.out or scratch
        os.makedirs(folder, exist_ok=True)
        result = measure(args.stage, folder, args.tolerance, args.size)
    result["machine"] = machine("cpu")
    print(
        f"{result['source']}: {result['frames']} frames, {result['elements']} elements, "
        f"{result['source_bytes'] / 1e6:.1f} MB; tolerance {result['tolerance']:.4g}"
    )
    print(
        f"source frames rebuilt from its samples: at most {result['source_refit_residual']:.3g} off them; "
        f"frames from keys at the slice times alone: at most {result['slice_key_deviation']:.3g} off; "
        f"keys per element {result['keys_per_element']}"
    )
    print(f"the rewritten stage's frames: at most {result['stage_deviation']:.3g} from the source's")
    print(table(result))
    with open(args.json, "w") as f:
        json.dump(result, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
