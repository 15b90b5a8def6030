"""One example scene packed with some options overridden, every output frame checked: the figures a
gallery row has, for comparing settings on a full-resolution pack.

    python -m benchmarks.pack_example aquatic growth_rate=0.1 [--reduced] [--offset DS] [--guide-scale S]
        [--threads 1] [--out DIR]

Overrides are Options fields (snake_case) with Python literal values; --offset sets every element's
Δs (`apak:element:offset`, library and guided alike); --guide-scale multiplies every guided
element's scale at its targets (`apak:guide:scales`, 1 where the guide sets none). Prints a progress line every
200 iterations, then one JSON line (iterations, stop reason, seconds, coverage mean and min, the worst
overlap and containment, crossing frames and the worst pair, size steadiness median / max / worst,
the largest share of an element outside its frame's container, evenness mean and CV, secondaries),
also written to DIR/summary.json with the packed stage and a strip picture beside it.
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from apak.api import with_options  # noqa: E402
from apak.pipeline import run  # noqa: E402
from apak_scene.examples import example_scenes  # noqa: E402


def overrides(pairs: list[str]) -> dict:
    values = {}
    for pair in pairs:
        name, _, literal = pair.partition("=")
        if not literal:
            raise SystemExit(f"pack_example: {pair!r} is not NAME=VALUE")
        values[name] = ast.literal_eval(literal)
    return values


def set_offset(scene, offset: float) -> None:
    """Every element's Δs, the library's and the guided ones', set to `offset` (the loader's range: >= 0)."""
    if not offset >= 0.0:
        raise SystemExit(f"pack_example: --offset must be >= 0, got {offset}")
    for element in [*scene.library, *(guide.element for guide in scene.guides)]:
        element.offset = offset


def scale_guides(scene, factor: float) -> None:
    """Every guided element's scale at each of its targets multiplied by `factor` (> 0)."""
    if not (factor > 0.0 and np.isfinite(factor)):
        raise SystemExit(f"pack_example: --guide-scale must be a positive number, got {factor}")
    for guide in scene.guides:
        scales = np.ones(len(guide.targets)) if guide.scales is None else np.asarray(guide.scales, dtype=np.float64)
        guide.scales = scales * factor


def summary(result, seconds: float) -> dict:
    report, packing = result.report, result.packing
    crossing, size = report["crossing"], report["size_steadiness"]
    return dict(
        iterations=packing.iterations,
        stop=packing.stop_reason,
        seconds=round(seconds, 1),
        coverage=report["coverage"]["mean"],
        coverage_min=report["coverage"].get("min"),
        overlap=report["overlap"]["max"],
        outside=report["containment"]["max"],
        crossing=crossing["max"],
        crossing_frames=crossing["frames_over"],
        worst=crossing.get("worst"),
        size=[size["median"], size["max"], size["worst"]],
        outside_share=report["outside"]["max"],
        evenness=[report["evenness"]["mean_relative"]["mean"], report["evenness"]["cv"]["mean"]],
        secondaries=sum(e.secondary for e in packing.elements),
        elements=len(packing.elements),
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene", help="an example's name (apak_scene.examples)")
    parser.add_argument("overrides", nargs="*", help="NAME=VALUE Options overrides")
    parser.add_argument("--reduced", action="store_true", help="the reduced example, as the tests pack it")
    parser.add_argument("--offset", type=float, help="every element's Δs, relative to its unit square")
    parser.add_argument("--guide-scale", type=float, help="a factor on every guided element's target scales")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", help="folder for the stage, the strip and summary.json (default: a temporary one)")
    args = parser.parse_args(argv)
    scene = with_options(example_scenes(reduced=args.reduced)[args.scene], **overrides(args.overrides))
    if args.offset is not None:
        set_offset(scene, args.offset)
    if args.guide_scale is not None:
        scale_guides(scene, args.guide_scale)
    last = [-1]

    def progress(p):
        if p.iteration - last[0] >= 200 or p.iteration < last[0]:
            last[0] = p.iteration
            print(
                f"{p.stage} {p.iteration} g {p.mean_scale:.3f}/{p.min_scale:.3f} open {p.open_slices}/"
                f"{p.slice_count} {p.iterations_per_second:.1f} it/s {p.elapsed_s:.0f} s",
                flush=True,
            )

    with tempfile.TemporaryDirectory() as folder:
        out = args.out or folder
        os.makedirs(out, exist_ok=True)
        started = time.perf_counter()
        result = run(
            scene,
            os.path.join(out, f"{args.scene}.usda"),
            measured=True,
            progress=progress,
            threads=args.threads,
            render_outputs=dict(strip=os.path.join(out, f"{args.scene}.png"), size=200),
        )
        figures = summary(result, time.perf_counter() - started)
        with open(os.path.join(out, "summary.json"), "w") as f:
            json.dump(figures, f, default=str)
    print(json.dumps(figures, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
