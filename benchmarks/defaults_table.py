"""Every scene of the default set (benchmarks.default_set) packed under each candidate setting, one
pack at a time, as a user packs a file (benchmarks.file_pack): the table the defaults are chosen by.

    python -m benchmarks.defaults_table [--candidate NAME ...] [--scene NAME ...]
        [--json benchmarks/results/defaults.json] [--threads N]

A candidate is a list of `--set` values laid over the scene (`defaults`: nothing set, the code's
own defaults). Rows are added to the JSON file as each pack finishes, keyed by scene and candidate,
so an interrupted run keeps what it measured and a later run redoes only what it is asked for; the
Markdown table beside it (same name, .md) is rewritten from all rows each time. Every row carries
the commit and machine it was measured on.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile

from apak_scene.atomic import write_text_atomic
from benchmarks.default_set import SCENES, build
from benchmarks.doc_tables import DEFAULTS_PAGE, write_row_tables
from benchmarks.file_pack import BOUNDS, pack_and_check
from benchmarks.provenance import REPO, row_provenance

# The paper's route is `--preset paper` (apak.option_sets.PRESETS); these are lists of --set values.
CANDIDATES: dict[str, list[str]] = {
    "defaults": [],
    # The previous defaults' route at its old growth rate, coarse stage and boundary force:
    "even_slices": ["boundarySampling=even", "outlineProbes=0"],
    "no_drift_limit": ["maxSliceDrift=0"],
    "growth_0.3": ["growthRate=0.3"],
    "coarse_10": ["coarseSlices=10"],
    # The authors' largest time step ("do not exceed 0.1", paper-facts), twice the default: each
    # iteration moves and grows twice as far.
    "timestep_0.1": ["timestep=0.1"],
}
DEFAULT_JSON = os.path.join(REPO, "benchmarks", "results", "defaults.json")


def row_key(scene: str, candidate: str) -> str:
    """The key of a scene's row under a candidate in the rows' JSON file."""
    return f"{scene}/{candidate}"


def load_rows(path: str) -> dict:
    """The rows kept in `path`; none where it does not exist yet."""
    if not os.path.exists(path):
        return {}
    with open(path) as f:
        return json.load(f)


def markdown(rows: dict) -> str:
    """One line per scene and candidate, then each candidate's median coverage and wall time."""
    lines = [
        f"Frame bounds: `{BOUNDS}`, every output frame. Made by `python -m benchmarks.defaults_table`.",
        "",
        "| scene | candidate | wall s | iterations (stop) | coverage | worst crossing (frames over 10 %) "
        "| overlap max | size median / max | outside max | bounds | commit |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for key in sorted(rows):
        r = rows[key]
        if r.get("status", "").startswith("pack exited"):
            lines.append(f"| {r['scene_name']} | {r['candidate']} | {r['wall_s']} | {r['status']} |||||||")
            continue
        kept = "all kept" if not r["broken"] else "broken: " + ", ".join(r["broken"])
        lines.append(
            f"| {r['scene_name']} | {r['candidate']} | {r['wall_s']:.0f} | {r['iterations']:,} ({r['stop_reason']}) "
            f"| {r['coverage']:.3f} | {r['crossing_max']:.3f} ({r['crossing_frames']}) | {r['overlap_max']:.4f} "
            f"| {r['size_median']:.2f} / {r['size_max']:.2f} | {r['outside_max']:.4f} | {kept} "
            f"| {r['commit'][:10]} |"
        )
    lines += [
        "",
        "| candidate | scenes | median coverage | median wall s | max wall s | scenes keeping every bound |",
        "|---|---|---|---|---|---|",
    ]
    for candidate in sorted({r["candidate"] for r in rows.values()}):
        mine = [r for r in rows.values() if r["candidate"] == candidate and "coverage" in r]
        if not mine:
            continue
        lines.append(
            f"| {candidate} | {len(mine)} | {statistics.median(r['coverage'] for r in mine):.3f} "
            f"| {statistics.median(r['wall_s'] for r in mine):.0f} | {max(r['wall_s'] for r in mine):.0f} "
            f"| {sum(not r['broken'] for r in mine)} of {len(mine)} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.defaults_table", description=__doc__.split("\n\n")[0])
    parser.add_argument("--candidate", nargs="+", choices=list(CANDIDATES), default=["defaults"])
    parser.add_argument("--scene", nargs="+", choices=list(SCENES), default=list(SCENES))
    parser.add_argument("--json", default=DEFAULT_JSON, help=f"the rows (default {DEFAULT_JSON})")
    parser.add_argument("--threads", type=int, default=None, help="CPU threads per pack (default: every core)")
    parser.add_argument(
        "--table-only", action="store_true", help="rewrite the tables from the JSON rows, packing nothing"
    )
    args = parser.parse_args(argv)
    rows = load_rows(args.json)
    with tempfile.TemporaryDirectory() as folder:
        for scene_name in [] if args.table_only else args.scene:
            scene_file = build(scene_name, folder)
            for candidate in args.candidate:
                work = os.path.join(folder, f"{scene_name}-{candidate}")
                os.makedirs(work)
                about = row_provenance()  # per row: the tree may change between two packs of a long run
                row = pack_and_check(scene_file, work, sets=CANDIDATES[candidate], threads=args.threads)
                row.update(
                    scene_name=scene_name,
                    candidate=candidate,
                    scene=f"default_set:{scene_name}",
                    **about,
                    threads=args.threads or about["machine"]["cpus"],
                )
                rows[row_key(scene_name, candidate)] = row
                print(
                    json.dumps(
                        {
                            k: row.get(k)
                            for k in (
                                "scene_name",
                                "candidate",
                                "wall_s",
                                "iterations",
                                "coverage",
                                "crossing_max",
                                "broken",
                            )
                        }
                    ),
                    flush=True,
                )
                write_text_atomic(args.json, json.dumps(rows, indent=1))
    write_row_tables(args.json, markdown(rows), "default set", DEFAULTS_PAGE, DEFAULT_JSON)
    return 0


if __name__ == "__main__":
    sys.exit(main())
