"""Estimated Table 1 times for rows too long to pack here, from measurements that fit.

    python -m benchmarks.estimate --table1 CAPPED.json --profiles PROFILE.json ... [--finished FULL.json]

Three measured figures per row make the estimate:
* iterations to the stop criterion: from the grown profile's coarse pack (`profile_iteration
  --grown-from-slices 10`: the row's own layout with every 11th slice, packed to its stop criterion);
* seconds per iteration at the start: the capped table1 run (`table1 --max-iterations 100`, CPU time);
* seconds per iteration at the end: the profile from that grown packing (CPU time).
Collision work grows with the elements (the grown step costs ~3x the first one) and most of the growth
happens early (lion: 80 % of it in the first sixth of the iterations), so iterations x end cost is the
estimate and iterations x start cost a lower bound. All are estimates, not runs.
"""

from __future__ import annotations

import argparse
import json
import re
import sys

from benchmarks.scenes import PAPER
from benchmarks.table1 import clock

GROWN = re.compile(r"grown packing \((\d+) iterations at (\d+) slices, ([a-z-]+)\)")


def load_profiles(paths: list[str]) -> dict[str, dict]:
    """row -> {"start": profile, "grown": profile} from profile_iteration JSON files."""
    out: dict[str, dict] = {}
    for path in paths:
        with open(path) as f:
            p = json.load(f)
        kind = "grown" if str(p.get("start", "")).startswith("grown") else "start"
        out.setdefault(p["row"], {})[kind] = p
    return out


def estimate_rows(table1: dict, profiles: dict[str, dict], finished: dict | None = None) -> list[dict]:
    rows = []
    done = {r["row"]: r for r in (finished or {}).get("rows", []) if "error" not in r}
    for r in table1["rows"]:
        if "error" in r:
            continue
        name = r["row"]
        prof = profiles.get(name, {})
        grown = prof.get("grown")
        start_s = r.get("cpu_s_per_iteration") or r["s_per_iteration"]
        out = {
            "row": name,
            "vertices": r["vertices"],
            "start_s_per_iteration": start_s,
            "grown_s_per_iteration": None,
            "iterations": None,
            "coarse_stop": None,
            "estimate_s": None,
            "lower_bound_s": None,
            "paper_s": PAPER[name].time_s if name in PAPER else None,
        }
        if grown is not None:
            m = GROWN.search(grown["start"])
            out["grown_s_per_iteration"] = grown["step_s"]
            if m:
                out["iterations"] = int(m.group(1))
                out["coarse_stop"] = f"{m.group(3)} at {m.group(2)} slices"
                out["estimate_s"] = out["iterations"] * grown["step_s"]
                out["lower_bound_s"] = out["iterations"] * start_s
        if name in done:
            d = done[name]
            out["measured"] = {"iterations": d["iterations"], "wall_s": d["wall_s"], "stop_reason": d["stop_reason"]}
        rows.append(out)
    return rows


def markdown(rows: list[dict]) -> str:
    lines = [
        "| row | vertices | est. iterations (coarse pack) | CPU s/iter at start | CPU s/iter grown "
        "| est. time (iterations x grown) | lower bound (x start) | paper time |",
        "|" + "---|" * 8,
    ]
    for r in rows:
        it = "-" if r["iterations"] is None else f"{r['iterations']:,} ({r['coarse_stop']})"
        grown = "-" if r["grown_s_per_iteration"] is None else f"{r['grown_s_per_iteration']:.4f}"
        lines.append(
            f"| {r['row']} | {r['vertices']:,} | {it} | {r['start_s_per_iteration']:.4f} | {grown} "
            f"| {'-' if r['estimate_s'] is None else 'est. ' + clock(r['estimate_s'])} "
            f"| {clock(r['lower_bound_s'])} "
            f"| {clock(r['paper_s'])} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.estimate", description=__doc__.split("\n\n")[0])
    parser.add_argument("--table1", required=True, help="table1 JSON of capped runs (--max-iterations)")
    parser.add_argument("--profiles", nargs="+", default=[], help="profile_iteration JSON files (start and grown)")
    parser.add_argument("--finished", help="table1 JSON of runs packed to the end, shown beside the estimate")
    parser.add_argument("--json", help="write the estimates here")
    args = parser.parse_args(argv)
    with open(args.table1) as f:
        table1 = json.load(f)
    finished = None
    if args.finished:
        with open(args.finished) as f:
            finished = json.load(f)
    rows = estimate_rows(table1, load_profiles(args.profiles), finished)
    print(markdown(rows))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rows": rows}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
