"""What the defaults pack in a fixed time: a scene packed with its iterations capped so that the
whole pack takes about a given wall time, checked frame by frame, beside the same scene packed to
its own stop criterion.

    python -m benchmarks.experiments.time_budget SCENE=ITERATIONS [...] [--json FILE]

SCENE is an example's name (examples/NAME.usda, its full pack the row of docs/gallery_full.json)
or a default-set scene's (benchmarks.default_set, its full pack the `defaults` row of
benchmarks/results/defaults.json). ITERATIONS is `apak:option:maxIterations` for the capped pack:
the coarse stage ends `refineIterations` before it and the full stage settles in those. Each pack
is `apak pack SCENE -o OUT --set maxIterations=N` alone (benchmarks.file_pack), so the figures mean
what the gallery's do. An example's row also carries its gallery coverage of `BAR_COMMIT`, the
rows the "good by default" acceptance was written against. The table goes into
benchmarks/results/time_budget.md and, for the default JSON file, docs/guide/defaults.md.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

from apak_scene.atomic import write_text_atomic
from benchmarks.default_set import SCENES, build
from benchmarks.defaults_table import DEFAULT_JSON as DEFAULTS_JSON
from benchmarks.defaults_table import load_rows, row_key
from benchmarks.doc_tables import DEFAULTS_PAGE, write_row_tables
from benchmarks.file_pack import pack_and_check
from benchmarks.provenance import REPO, row_provenance

GALLERY_JSON = os.path.join(REPO, "docs", "gallery_full.json")
DEFAULT_JSON = os.path.join(REPO, "benchmarks", "results", "time_budget.json")
# The commit whose gallery rows the acceptance of "good by default" compares coverage with.
BAR_COMMIT = "a08b98f"


def bar_rows() -> dict:
    """The gallery rows at BAR_COMMIT (docs/gallery_full.json as it was then); none where the
    checkout lacks that history (a shallow clone)."""
    shown = subprocess.run(
        ["git", "show", f"{BAR_COMMIT}:{os.path.relpath(GALLERY_JSON, REPO)}"], cwd=REPO, capture_output=True, text=True
    )
    return json.loads(shown.stdout) if shown.returncode == 0 else {}


def full_row(name: str) -> dict:
    """The scene's pack to its own stop criterion: wall s, iterations, coverage, broken bounds."""
    if name in SCENES:
        row = load_rows(DEFAULTS_JSON)[row_key(name, "defaults")]
        return {k: row[k] for k in ("wall_s", "iterations", "coverage", "broken", "commit")}
    row = load_rows(GALLERY_JSON)[name]
    return {"wall_s": row["seconds"], **{k: row[k] for k in ("iterations", "coverage", "broken", "commit")}}


def example_path(name: str) -> str:
    return os.path.join(REPO, "examples", f"{name}.usda")


def check_scene(name: str) -> None:
    """SystemExit naming `name` unless it is a default-set scene or an example."""
    if name not in SCENES and not os.path.exists(example_path(name)):
        raise SystemExit(f"{name}: neither an example nor a default-set scene ({', '.join(SCENES)})")


def scene_file(name: str, folder: str) -> str:
    check_scene(name)
    return build(name, folder) if name in SCENES else example_path(name)


def markdown(rows: dict) -> str:
    lines = [
        "Each scene packed with `--set maxIterations=N` (capped) and to its own stop criterion (full), "
        f"alone, 2 threads. Bar: the example's gallery coverage at {BAR_COMMIT}. "
        "Made by `python -m benchmarks.experiments.time_budget`.",
        "",
        "| scene | N | capped wall s | capped coverage | capped bounds | full wall s | full iterations "
        "| full coverage | bar | commit |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for key in sorted(rows):
        r, full = rows[key], rows[key]["full"]
        bar = f"{r['bar']:.3f}" if r.get("bar") is not None else "-"
        bounds = "broken: " + ", ".join(r["broken"]) if r["broken"] else "all kept"
        lines.append(
            f"| {r['scene_name']} | {r['max_iterations']:,} | {r['wall_s']:.0f} | {r['coverage']:.3f} | {bounds} "
            f"| {full['wall_s']:.0f} | {full['iterations']:,} | {full['coverage']:.3f} | {bar} | {r['commit'][:10]} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.experiments.time_budget", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("runs", nargs="+", metavar="SCENE=ITERATIONS")
    parser.add_argument("--json", default=DEFAULT_JSON, help=f"the rows (default {DEFAULT_JSON})")
    args = parser.parse_args(argv)
    runs = []
    for text in args.runs:
        name, _, count = text.partition("=")
        if not count.isdigit():
            parser.error(f"{text!r}: expected SCENE=ITERATIONS")
        check_scene(name)  # every name before the first pack
        runs.append((name, int(count)))
    rows = load_rows(args.json)
    bars = bar_rows()
    with tempfile.TemporaryDirectory() as folder:
        for name, count in runs:
            work = os.path.join(folder, f"{name}-{count}")
            os.makedirs(work)
            about = row_provenance()
            row = pack_and_check(scene_file(name, folder), work, sets=[f"maxIterations={count}"])
            row.update(
                scene_name=name,
                max_iterations=count,
                full=full_row(name),
                bar=bars[name]["coverage"] if name in bars else None,
                **about,
            )
            rows[f"{name}/{count}"] = row
            print(json.dumps({k: row.get(k) for k in ("scene_name", "max_iterations", "wall_s", "coverage", "broken")}))
            write_text_atomic(args.json, json.dumps(rows, indent=1))
    write_row_tables(args.json, markdown(rows), "time budget", DEFAULTS_PAGE, DEFAULT_JSON)
    return 0


if __name__ == "__main__":
    sys.exit(main())
