"""What `apak import-lottie` costs per element: a 100-frame, 10-layer Lottie file read into an element.

    python -m benchmarks.lottie_import [--frames 100] [--layers 10] [--repeat 5] [--json FILE]

The file is made here: `--layers` shape layers, each a copy of the example's morphing blob
(examples/lottie_icons/make_icons.py: a six-vertex Bézier path keyframed four times, eased),
moved by eased position keys of its own, over `--frames` frames. Timed, in one process:
the first read (which compiles the Lottie schema's validator once per process) and then
`--repeat` reads, each `apak_scene.lottie.read_lottie` from the file to the `Element` (schema
check, walk, sampling, key choice). Prints the first read and the median of the others, and the
budget the issue set (2 s).
"""

from __future__ import annotations

import argparse
import copy
import importlib.util
import json
import os
import statistics
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
BUDGET_S = 2.0


def _icons():
    spec = importlib.util.spec_from_file_location(
        "make_icons", os.path.join(ROOT, "examples", "lottie_icons", "make_icons.py")
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def animation(frames: int, layers: int) -> dict:
    icons = _icons()
    blob = icons.morphing_blob()["layers"][0]
    doc = icons.animation("benchmark", frames, [])
    for k in range(layers):
        layer = copy.deepcopy(blob)
        layer["ind"], layer["nm"], layer["op"] = k + 1, f"blob {k}", frames
        for key, at in zip(layer["shapes"][0]["it"][0]["ks"]["k"], (0, frames // 3, 2 * frames // 3, frames)):
            key["t"] = at
        layer["ks"]["p"] = icons.keyed(
            (0, [50, 50], icons.EASE_OUT, icons.EASE_IN),
            (frames // 2, [40 + 2 * k, 60 - k], icons.EASE_OUT, icons.EASE_IN),
            (frames, [50, 50]),
        )
        doc["layers"].append(layer)
    return doc


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=100)
    parser.add_argument("--layers", type=int, default=10)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--json", default=None, metavar="FILE", help="also write the timings as JSON")
    args = parser.parse_args(argv)
    from apak_scene.lottie import read_lottie

    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "benchmark.json")
        with open(path, "w", encoding="utf-8") as f:
            json.dump(animation(args.frames, args.layers), f)
        start = time.perf_counter()
        element = read_lottie(path)
        first = time.perf_counter() - start
        times = []
        for _ in range(args.repeat):
            start = time.perf_counter()
            read_lottie(path)
            times.append(time.perf_counter() - start)
    median = statistics.median(times)
    keys = sum(len(p.keys) for p in element.paths)
    print(
        f"{args.frames} frames, {args.layers} layers: {len(element.paths)} paths, {keys} outline keys; "
        f"first read {first:.3f} s (with the schema compiled), median of {args.repeat} {median:.3f} s "
        f"(budget {BUDGET_S:g} s)"
    )
    if args.json:
        result = dict(frames=args.frames, layers=args.layers, first_s=first, median_s=median, runs_s=times)
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(result, f, indent=2)
    return 0 if first <= BUDGET_S else 1


if __name__ == "__main__":
    sys.exit(main())
