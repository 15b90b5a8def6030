"""Neighbour lists (solver.kernels.neighbours): collision time per iteration and rebuild rate by skin.

    python -m benchmarks.neighbour_lists [--row aquatic | --example NAME] [--slices N]
                                         [--skins 0,5,10,20]
                                         [--iterations 20] [--rounds 3] [--after 300]
                                         [--early-iterations 200] [--grown-from-slices 10]
                                         [--grown-cache NPZ] [--json FILE]

Two states of the row: early growth (the initial configuration, --early-iterations iterations) and
late (a grown packing carried onto every slice and relaxed for --after iterations, as
benchmarks.profile_iteration does). From each, every variant steps its own copy of the same state:
`skin S` is the solver with `Workspace(neighbour_skin=S)` (0: the grid walk every step). Late,
the variants take turns, --rounds rounds of --iterations iterations each, so that
a change in the machine's load falls on all alike; early, each runs its iterations in one go.
`--example NAME` takes a gallery example at its reduced resolution instead of a Table 1 row,
`--slices` sets the slice count, and `--rounds 0` leaves out the grown state.

Per variant: the collision stage's time per iteration (`eval_collision_forces`: the grid build, the
lists' upkeep, the collision kernel, the probes' container test and gather), process CPU time and
wall time, the median over rounds of each round's mean (so rebuilds are counted); of which the
lists' upkeep (displacement check, rebuilds, the pair table); the whole step's CPU time; rebuilds
per 100 iterations; the lists' memory; and whether every variant's positions are the same bits at
the end (they must be: the lists change no result).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from dataclasses import replace


class StageClock:
    """CPU and wall seconds spent inside the wrapped calls since the last `take`."""

    def __init__(self):
        self.cpu = 0.0
        self.wall = 0.0

    def wrap(self, fn):
        import warp as wp

        def timed(*args, **kwargs):
            wp.synchronize()
            cpu, wall = time.process_time(), time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                wp.synchronize()
                self.cpu += time.process_time() - cpu
                self.wall += time.perf_counter() - wall

        return timed

    def take(self) -> tuple[float, float]:
        out = (self.cpu, self.wall)
        self.cpu = self.wall = 0.0
        return out


class Variant:
    """One solver configuration stepping its own copy of the state, with its collision stage timed."""

    def __init__(self, name: str, model, state, skin: float):
        from solver.kernels.workspace import Workspace
        from solver.run.step import Solver

        self.name, self.model, self.state, self.skin = name, model, state, skin
        self.solver = Solver(model)
        self.solver.work = Workspace(model, neighbour_skin=skin)
        self.lists = self.solver.work.neighbours
        self.collision, self.upkeep = StageClock(), StageClock()
        self.lists.update = self.upkeep.wrap(self.lists.update)
        self.rows: list[dict] = []

    def run(self, iterations: int, dt: float, phase: str) -> dict:
        from solver.kernels import forces

        step_cpu = 0.0
        rebuilds = self.lists.rebuilds
        original = forces.eval_collision_forces
        forces.eval_collision_forces = self.collision.wrap(original)
        try:
            for _ in range(iterations):
                started = time.process_time()
                self.solver.step(self.state, dt)
                step_cpu += time.process_time() - started
        finally:
            forces.eval_collision_forces = original
        cpu, wall = self.collision.take()
        upkeep_cpu, _ = self.upkeep.take()
        row = {
            "phase": phase,
            "iterations": iterations,
            "collision_cpu_s": cpu / iterations,
            "collision_wall_s": wall / iterations,
            "upkeep_cpu_s": upkeep_cpu / iterations,
            "step_cpu_s": step_cpu / iterations,
            "rebuilds": self.lists.rebuilds - rebuilds,
        }
        self.rows.append(row)
        return row


def lists_figures(variant: Variant) -> dict:
    """The lists' memory and sizes, and how many points read a list at the variant's positions."""
    lists = variant.lists
    if not lists.enabled or lists.rebuilds == 0:
        return {"bytes": 0, "homes": 0, "entries": 0, "longest_list": 0, "overflowed_homes": 0, "listed_share": 0.0}
    homes, kept = lists.home_cells()
    listed = lists.listed_points(variant.model, variant.state.positions, variant.solver.work.grid)
    return {
        "bytes": int(lists.nbytes),
        "homes": int(len(homes)),
        "entries": lists.entries,
        "longest_list": int(lists.list_count.numpy()[homes].max()),
        "overflowed_homes": int((~kept).sum()),
        "listed_share": listed / lists.points,
    }


def summarise(variant: Variant, phase: str) -> dict:
    rows = [r for r in variant.rows if r["phase"] == phase]
    iterations = sum(r["iterations"] for r in rows)
    out = {
        "variant": variant.name,
        "phase": phase,
        "iterations": iterations,
        "rebuilds_per_100": 100.0 * sum(r["rebuilds"] for r in rows) / max(iterations, 1),
    }
    for key in ("collision_cpu_s", "collision_wall_s", "upkeep_cpu_s", "step_cpu_s"):
        out[key] = statistics.median(r[key] for r in rows)
    out.update(lists_figures(variant))
    return out


def same_bits(variants: list[Variant]) -> bool:
    first = variants[0].state.positions.numpy().tobytes()
    return all(v.state.positions.numpy().tobytes() == first for v in variants[1:])


def markdown(result: dict) -> str:
    lines = [
        "| state | variant | collision CPU ms/iter | collision wall ms/iter | of which lists' upkeep ms | "
        "step CPU ms/iter | rebuilds per 100 iterations | homes (cells) | list entries | longest list | "
        "lists MiB | lists over capacity | points on a list |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in result["summary"]:
        lines.append(
            f"| {r['phase']} | {r['variant']} | {1e3 * r['collision_cpu_s']:.1f} | "
            f"{1e3 * r['collision_wall_s']:.1f} | {1e3 * r['upkeep_cpu_s']:.1f} | "
            f"{1e3 * r['step_cpu_s']:.1f} | "
            f"{r['rebuilds_per_100']:.1f} | {r['homes']:,} | {r['entries']:,} | {r['longest_list']:,} | "
            f"{r['bytes'] / 2**20:.1f} | "
            f"{r['overflowed_homes']:,} | {100 * r['listed_share']:.0f}% |"
        )
    lines.append("")
    same = ", ".join(f"{phase} {bits}" for phase, bits in result["same_bits"].items())
    lines.append(f"Positions the same bits in every variant at the end: {same}.")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from benchmarks.provenance import machine

    provenance = machine("cpu")  # before the solver is imported: its digest is of the files on disk
    parser = argparse.ArgumentParser(prog="python -m benchmarks.neighbour_lists", description=__doc__.split("\n\n")[0])
    parser.add_argument("--row", default="aquatic")
    parser.add_argument("--example", help="a gallery example (reduced) instead of a Table 1 row")
    parser.add_argument("--slices", type=int, help="override the scene's slice count")
    parser.add_argument("--skins", default="0,5,10,20", help="comma-separated skins in box units; 0 = no lists")
    parser.add_argument("--iterations", type=int, default=20, help="late: iterations per variant per round")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--after", type=int, default=300, help="iterations relaxing the grown state first")
    parser.add_argument("--early-iterations", type=int, default=200)
    parser.add_argument("--grown-from-slices", type=int, default=10)
    parser.add_argument("--grown-cache", metavar="NPZ")
    parser.add_argument("--json", help="write the results here (and the table beside it, .md)")
    args = parser.parse_args(argv)

    import warp as wp

    wp.config.log_level = wp.LOG_WARNING
    wp.init()
    from benchmarks.scenes import build_scene
    from solver.model_build import build_model

    log = lambda m: print(m, file=sys.stderr, flush=True)  # noqa: E731
    if args.example:
        from apak_scene.examples import example_scenes

        scene = example_scenes(reduced=True)[args.example]
    else:
        scene = build_scene(args.row)
    if args.slices:
        scene = replace(scene, options=replace(scene.options, slices=args.slices))
    dt = scene.options.timestep
    skins = [float(s) for s in args.skins.split(",")]

    def variants_from(model, state) -> list[Variant]:
        out = [Variant(f"skin {s:g}" if s > 0 else "skin 0 (grid walk)", model, state.copy(), s) for s in skins]
        for v in out:  # one step each, not counted: loads the kernels; every variant takes it alike
            v.run(1, dt, "warm-up")
        return out

    result = {
        "row": args.example or args.row,
        "slices": int(scene.options.slices),
        "machine": provenance,
        "args": vars(args),
        "summary": [],
        "same_bits": {},
    }
    model, state, layout = build_model(scene, device="cpu")
    result["points"] = int(model.boundary_vertices.shape[0] + model.probe_a.shape[0])
    early = variants_from(model, state)
    for v in early:
        row = v.run(args.early_iterations, dt, "early")
        log(f"early {v.name}: collision {1e3 * row['collision_cpu_s']:.1f} ms/iter CPU, {row['rebuilds']} rebuilds")
    result["summary"] += [summarise(v, "early") for v in early]
    result["same_bits"]["early"] = same_bits(early)
    del early
    if args.rounds > 0:
        late_phase(args, result, scene, model, state, layout, variants_from, log)
    table = markdown(result)
    print(table)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)
        with open(os.path.splitext(args.json)[0] + ".md", "w") as f:
            f.write(table + "\n")
    return 0


def late_phase(args, result: dict, scene, model, state, layout, variants_from, log) -> None:
    """The grown state: variants take turns, --rounds rounds of --iterations iterations."""
    from benchmarks.profile_iteration import grown_start, start_from_grown
    from solver.run.step import Solver

    dt = scene.options.timestep
    grown = grown_start(scene, args.grown_from_slices, "cpu", log=log, cache=args.grown_cache)
    start_from_grown(state, layout, grown)
    relax = Solver(model)
    started = time.perf_counter()
    for _ in range(args.after):
        relax.step(state, dt)
    log(f"relaxed {args.after} iterations in {time.perf_counter() - started:.0f} s")
    result["grown"] = {k: grown[k] for k in ("iterations", "stop_reason", "slices")}
    late = variants_from(model, state)
    for r in range(args.rounds):
        for v in late:
            row = v.run(args.iterations, dt, "late")
            log(
                f"round {r + 1} {v.name}: collision {1e3 * row['collision_cpu_s']:.1f} ms/iter CPU, "
                f"{row['rebuilds']} rebuilds"
            )
    result["summary"] += [summarise(v, "late") for v in late]
    result["same_bits"]["late"] = same_bits(late)
    result["rounds"] = {v.name: v.rows for v in late}
    result["load_average_after"] = [round(x, 2) for x in os.getloadavg()]


if __name__ == "__main__":
    sys.exit(main())
