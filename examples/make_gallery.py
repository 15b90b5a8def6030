"""Pack every example, render a frame strip of each, and write a gallery table with sizes, run
times and `apak check` figures.

    .venv/bin/python examples/make_gallery.py [--full] [--only NAME ...] [--out docs]

Without --full, the reduced resolution of `example_scenes(reduced=True)` with 16 slices and the
default boundary sampling (the whole gallery packs in minutes): docs/gallery.md and
docs/gallery/<name>.png. With --full, each example as examples/<name>.usda authors it (100 slices,
coarse to fine; the scene in memory, whose outlines are float64 where the file's are float32, so
`apak pack examples/<name>.usda` takes another path to its stop: the same options, other figures), then
`apak render <name>.usda --strip <name>.png` and `apak check <name>.usda`:
docs/gallery_full.md and docs/gallery/full/<name>.png. Rows are added as each example finishes,
so an interrupted --full run keeps the ones done (and --only redoes some).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from dataclasses import replace

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from apak.pipeline import run  # noqa: E402
from apak_scene.atomic import write_text_atomic  # noqa: E402
from apak_scene.examples import example_scenes  # noqa: E402

HEADER = ("| example | frames 0, 1/4, 1/2, 3/4 | elements | vertices | springs | iterations | pack time "
          "| coverage | overlap max | crossing frames (worst) | size steadiness median / max | acceleration (L/s²) "
          "| loop error |")
COLUMNS = 13


def gallery_row(name: str, picture: str, packing, seconds: float, report: dict) -> dict:
    sizes = packing.sizes
    return {
        "name": name, "picture": picture, "elements": len(packing.elements), "vertices": sizes["vertices"],
        "springs": sizes["springs_total"], "iterations": packing.iterations, "stop_reason": packing.stop_reason,
        "seconds": seconds, "coverage": report["coverage"]["mean"], "overlap_max": report["overlap"]["max"],
        "crossing_frames": report["crossing"]["frames_over"], "frames": report["frames"],
        "crossing_max": report["crossing"]["max"], "size_median": report["size_steadiness"]["median"],
        "size_max": report["size_steadiness"]["max"],
        "acceleration": report["temporal_coherence"]["acceleration"]["mean"],
        "loop_error": report["loop_error"]["value"],
        "outside_max": report["outside"]["max"],
        "evenness_mean": report["evenness"]["mean_relative"]["mean"], "evenness_cv": report["evenness"]["cv"]["mean"],
        "secondaries": sum(e.secondary for e in packing.elements),
    }


def _figure(value, spec: str) -> str:
    # None: not measured (a static packing has no acceleration and no loop to close).
    return "n/a" if value is None else format(value, spec)


def markdown_row(r: dict) -> str:
    minutes = f"{r['seconds'] / 60:.1f} min" if r["seconds"] >= 120 else f"{r['seconds']:.0f} s"
    return (f"| {r['name']} | ![{r['name']}]({r['picture']}) | {r['elements']} | {r['vertices']:,} "
            f"| {r['springs']:,} | {r['iterations']:,} ({r['stop_reason']}) | {minutes} "
            f"| {r['coverage']:.3f} | {r['overlap_max']:.4f} | {frame_columns(r)} "
            f"| {_figure(r['acceleration'], '.2f')} | {_figure(r['loop_error'], '.4f')} |")


def frame_columns(r: dict) -> str:
    """The crossing and size-steadiness cells; rows kept from a solver before those figures say so."""
    if "crossing_frames" not in r:
        return "not re-measured | not re-measured"
    return (f"{r['crossing_frames']} of {r['frames']} ({r['crossing_max']:.2f}) "
            f"| {r['size_median']:.2f} / {r['size_max']:.2f}")


def scenes_for(full: bool) -> dict:
    if full:
        return example_scenes()
    # A static packing (one slice, one frame: animals_static) stays static.
    return {name: replace(s, options=replace(s.options, boundary_samples=14, max_iterations=2500,
                                             slices=16 if s.options.slices > 1 else 1,
                                             frames=48 if s.options.frames > 1 else 1))
            for name, s in example_scenes(reduced=True).items()}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="the examples at their own (full) resolution")
    parser.add_argument("--only", action="append", help="pack only these examples (repeatable)")
    parser.add_argument("--out", default=os.path.join(os.path.dirname(HERE), "docs"))
    parser.add_argument("--stages", help="keep the packed stages in this folder (default: a temporary one)")
    parser.add_argument("--threads", type=int, help="CPU threads per pack (default: every core)")
    parser.add_argument("--table-only", action="store_true", help="rewrite the table from the JSON rows, packing nothing")
    args = parser.parse_args(argv)
    suffix = "_full" if args.full else ""
    pictures = os.path.join("gallery", "full") if args.full else "gallery"
    results = os.path.join(args.out, f"gallery{suffix}.json")
    rows = {}
    if os.path.exists(results):
        with open(results) as f:
            rows = json.load(f)
    for name, scene in sorted(scenes_for(args.full).items()):
        if args.table_only or (args.only and name not in args.only):
            continue
        os.makedirs(os.path.join(args.out, pictures), exist_ok=True)
        with tempfile.TemporaryDirectory() as folder:
            stages = args.stages or folder
            os.makedirs(stages, exist_ok=True)
            result = run(scene, os.path.join(stages, f"{name}.usda"), measured=True, threads=args.threads,
                         render_outputs=dict(strip=os.path.join(args.out, pictures, f"{name}.png"), size=200))
        packing = result.packing
        rows[name] = gallery_row(name, f"{pictures}/{name}.png", packing, packing.wall_time_s, result.report)
        print(markdown_row(rows[name]), flush=True)
        write_text_atomic(results, json.dumps(rows, indent=1))
    table = "\n".join([HEADER, "|" + "---|" * COLUMNS, *(markdown_row(rows[n]) for n in sorted(rows))])
    if args.full:
        intro = ("Made by `.venv/bin/python examples/make_gallery.py --full`: every example as `examples/<name>.usda` "
                 "authors it (100 slices, 500 frames, packed coarse to fine by default: 10 coarse slices, `stallWindow` 200), "
                 "with the options of `apak pack examples/<name>.usda -o <name>.usda` (the scene in memory, its outlines "
                 "float64 where the file's are float32: a pack of the file takes another path to its stop, with other "
                 "figures). Pack time is the run's own (model builds included) on this 2-core machine's CPU device.")
    else:
        intro = ("Made by `.venv/bin/python examples/make_gallery.py` (16 slices, 48 frames, half the element counts "
                 "of the full examples) on a 2-core CPU.")
    write_text_atomic(os.path.join(args.out, f"gallery{suffix}.md"), f"# Gallery\n\n{intro}\n\n{table}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
