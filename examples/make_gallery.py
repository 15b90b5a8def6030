"""Pack every example, render a frame strip of each, and write the gallery table with sizes, run
times and `apak check` figures.

    make gallery        # = .venv/bin/python examples/make_gallery.py --full
    .venv/bin/python examples/make_gallery.py [--full] [--only NAME ...] [--out docs] [--table-only]

With --full, each example file as it ships: `apak pack examples/<name>.usda -o <name>.usda` with
nothing else set, alone, timed as a user waits for it, then every output frame checked against the
gallery's bounds and a four-frame strip rendered (benchmarks.file_pack): docs/gallery_full.json,
docs/gallery_full.md, docs/gallery/full/<name>.png, and the table in docs/gallery/index.md between its
gallery markers. Every row carries the commit it was packed at (the full hash) and the machine
(CPU model, threads); the run refuses a tree whose solver/, apak_scene/ or examples/ differ from
that commit, so every figure describes code that exists. Without --full, the reduced resolution of
`example_scenes(reduced=True)` packed in memory (the whole gallery in minutes): docs/gallery.md and
docs/gallery/<name>.png. Rows are written as each example finishes, so an interrupted run keeps the
ones done (and --only redoes some).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from dataclasses import replace

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
sys.path.insert(0, REPO)

from apak.pipeline import run  # noqa: E402
from apak_scene.atomic import write_text_atomic  # noqa: E402
from apak_scene.examples import IMPORTED_EXAMPLES, example_scenes  # noqa: E402

HEADER = (
    "| example | frames 0, 1/4, 1/2, 3/4 | elements | vertices | springs | iterations | pack time "
    "| coverage | overlap max | crossing frames (worst) | size steadiness median / max | acceleration (L/s²) "
    "| loop error |"
)
COLUMNS = 13
# What a gallery figure depends on: a row packed at a commit where these differ from HEAD's is stale.
PACKED_CODE = ("solver", "apak_scene", "examples")


def _git(*args: str) -> str:
    return subprocess.run(["git", *args], cwd=REPO, capture_output=True, text=True, check=True).stdout.strip()


def tree_matches(commit: str | None) -> bool:
    """Whether the working tree's solver/, apak_scene/ and examples/ are those of `commit` (None: a row
    from before rows named their commit)."""
    if not commit:
        return False
    return (
        subprocess.run(
            ["git", "diff", "--quiet", commit, "--", *PACKED_CODE], cwd=REPO, stderr=subprocess.DEVNULL
        ).returncode
        == 0
    )


def gallery_row(name: str, picture: str, packing, seconds: float, report: dict) -> dict:
    """A reduced gallery row, from a pack in memory and its check report."""
    sizes = packing.sizes
    return {
        "name": name,
        "picture": picture,
        "elements": len(packing.elements),
        "vertices": sizes["vertices"],
        "springs": sizes["springs_total"],
        "iterations": packing.iterations,
        "stop_reason": packing.stop_reason,
        "seconds": seconds,
        "coverage": report["coverage"]["mean"],
        "overlap_max": report["overlap"]["max"],
        "crossing_frames": report["crossing"]["frames_over"],
        "frames": report["frames"],
        "crossing_max": report["crossing"]["max"],
        "size_median": report["size_steadiness"]["median"],
        "size_max": report["size_steadiness"]["max"],
        "acceleration": report["temporal_coherence"]["acceleration"]["mean"],
        "loop_error": report["loop_error"]["value"],
        "outside_max": report["outside"]["max"],
    }


def full_row(name: str, picture: str, commit: str, threads: int) -> dict:
    """A full gallery row: examples/<name>.usda packed as a user packs it, then checked."""
    from apak_scene.load import load
    from benchmarks.file_pack import pack_and_check
    from benchmarks.provenance import machine
    from solver.model_build import layout_scene

    path = os.path.join(HERE, f"{name}.usda")
    with tempfile.TemporaryDirectory() as folder:
        row = pack_and_check(path, folder, threads=threads, strip=os.path.join(REPO, "docs", picture))
    if row["status"].startswith("pack exited"):
        raise SystemExit(f"make_gallery: apak pack {path} failed ({row['status']})")
    sizes = layout_scene(load(path)).sizes["total"]
    about = machine("cpu")
    return {
        "name": name,
        "picture": picture,
        "vertices": sizes["vertices"],
        "springs": sizes["springs_total"],
        "seconds": row["wall_s"],
        **{
            k: row[k]
            for k in (
                "elements",
                "iterations",
                "stop_reason",
                "coverage",
                "overlap_max",
                "crossing_frames",
                "frames",
                "crossing_max",
                "size_median",
                "size_max",
                "acceleration",
                "loop_error",
                "outside_max",
                "broken",
                "peak_rss_mib",
            )
        },
        "commit": commit,
        "machine": {"cpu": about.get("cpu"), "threads": threads, "device": "cpu", "warp": about.get("warp")},
    }


def _figure(value, spec: str) -> str:
    # None: not measured (a static packing has no acceleration and no loop to close).
    return "n/a" if value is None else format(value, spec)


def markdown_row(r: dict) -> str:
    minutes = f"{r['seconds'] / 60:.1f} min" if r["seconds"] >= 120 else f"{r['seconds']:.0f} s"
    return (
        f"| {r['name']} | ![{r['name']}]({r['picture']}) | {r['elements']} | {r['vertices']:,} "
        f"| {r['springs']:,} | {r['iterations']:,} ({r['stop_reason']}) | {minutes} "
        f"| {r['coverage']:.3f} | {r['overlap_max']:.4f} "
        f"| {r['crossing_frames']} of {r['frames']} ({r['crossing_max']:.2f}) "
        f"| {r['size_median']:.2f} / {r['size_max']:.2f} "
        f"| {_figure(r['acceleration'], '.2f')} | {_figure(r['loop_error'], '.4f')} |"
    )


def table(rows: dict, pictures_prefix: str = "") -> str:
    lines = [HEADER, "|" + "---|" * COLUMNS]
    for name in sorted(rows):
        r = dict(rows[name], picture=pictures_prefix + rows[name]["picture"])
        lines.append(markdown_row(r))
    return "\n".join(lines)


def provenance_line(rows: dict) -> str:
    """Which commit and machine the full rows come from, as one sentence."""
    commits = sorted({r.get("commit", "unrecorded") for r in rows.values()})
    machines = sorted(
        {f"{r['machine']['cpu']}, {r['machine']['threads']} threads" for r in rows.values() if "machine" in r}
    )
    return (
        f"Packed at commit {', '.join(commits)} on {'; '.join(machines) or 'an unrecorded machine'} "
        f"(CPU device, each pack alone; pack time is the whole `apak pack` a user waits for)."
    )


def stale_line(rows: dict) -> str:
    """The sentence naming the rows packed on other code than HEAD's, or ''."""
    stale = sorted(n for n, r in rows.items() if not tree_matches(r.get("commit")))
    return f" Packed on other code than HEAD's, to be packed again: {', '.join(stale)}." if stale else ""


def write_gallery_table(rows: dict) -> None:
    from benchmarks.doc_tables import GALLERY_PAGE, write_table

    write_table("gallery", f"{provenance_line(rows)}{stale_line(rows)}\n\n{table(rows, '../')}", GALLERY_PAGE)


def reduced_scenes() -> dict:
    # A static packing (one slice, one frame: animals_static) stays static.
    return {
        name: replace(
            s,
            options=replace(
                s.options,
                boundary_samples=14,
                max_iterations=2500,
                slices=16 if s.options.slices > 1 else 1,
                frames=48 if s.options.frames > 1 else 1,
            ),
        )
        for name, s in example_scenes(reduced=True).items()
    }


def reduced_row(name: str, scene, out: str, threads: int | None) -> dict:
    picture = f"gallery/{name}.png"
    with tempfile.TemporaryDirectory() as folder:
        result = run(
            scene,
            os.path.join(folder, f"{name}.usda"),
            measured=True,
            threads=threads,
            render_outputs=dict(strip=os.path.join(out, picture), size=200),
        )
    return gallery_row(name, picture, result.packing, result.packing.wall_time_s, result.report)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="every example file as it ships, at full resolution")
    parser.add_argument("--only", action="append", help="pack only these examples (repeatable)")
    parser.add_argument("--out", default=os.path.join(REPO, "docs"))
    parser.add_argument("--threads", type=int, help="CPU threads per pack (default: every core)")
    parser.add_argument(
        "--table-only", action="store_true", help="rewrite the tables from the JSON rows, packing nothing"
    )
    args = parser.parse_args(argv)
    suffix = "_full" if args.full else ""
    results = os.path.join(args.out, f"gallery{suffix}.json")
    rows = {}
    if os.path.exists(results):
        with open(results) as f:
            rows = json.load(f)
    commit = _git("rev-parse", "HEAD")
    # The full gallery packs every example file; the reduced one only the scenes example_scenes builds.
    names = sorted([*example_scenes(), *(IMPORTED_EXAMPLES if args.full else ())])
    todo = [] if args.table_only else [n for n in names if not args.only or n in args.only]
    if args.full and todo and not tree_matches(commit):
        raise SystemExit(
            f"make_gallery: {', '.join(PACKED_CODE)} differ from HEAD ({commit[:10]}); commit first, "
            "so that every row names the code it was packed with"
        )
    scenes = {} if args.full or not todo else reduced_scenes()
    threads = args.threads or os.cpu_count()
    for name in todo:
        os.makedirs(os.path.join(args.out, "gallery", "full" if args.full else ""), exist_ok=True)
        if args.full:
            rows[name] = full_row(name, f"gallery/full/{name}.png", commit, threads)
        else:
            rows[name] = reduced_row(name, scenes[name], args.out, args.threads)
        print(markdown_row(rows[name]), flush=True)
        write_text_atomic(results, json.dumps(rows, indent=1))
    rows = {n: rows[n] for n in names if n in rows}  # examples that no longer exist drop out
    if args.full:
        intro = (
            f"Made by `make gallery` (`examples/make_gallery.py --full`): every example as it ships, packed by "
            f"`apak pack examples/<name>.usda -o <name>.usda` with nothing else set. {provenance_line(rows)}"
            f"{stale_line(rows)}"
        )
        write_gallery_table(rows)
    else:
        intro = (
            "Made by `.venv/bin/python examples/make_gallery.py` (16 slices, 48 frames, half the element counts "
            "of the full examples) on a 2-core CPU."
        )
    write_text_atomic(os.path.join(args.out, f"gallery{suffix}.md"), f"# Gallery\n\n{intro}\n\n{table(rows)}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
