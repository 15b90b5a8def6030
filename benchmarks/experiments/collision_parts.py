"""Where the collision pass's time goes, part by part, and what one Eq. 1 term costs on this CPU.

    python -m benchmarks.experiments.collision_parts [--row aquatic] [--grown-from-slices 10]
        [--grow-max-iterations 3000] [--grown-cache NPZ] [--after 50] [--rounds 7] [--json FILE]

The row is built and grown as `benchmarks.profile_iteration` does, stepped --after times and once
more, so that the collision grid and neighbour lists are this step's. Then the shipped
`vertex_collision_kernel` and `probe_collision_kernel` are launched alone, whole, on one thread,
beside variants of them that each leave one part out. The variants are the shipped source of
solver/kernels/collision.py with one line changed (`VARIANTS`), written to a scratch module: they
are not solvers, they show what a part costs. The rounds take turns, so a change in the machine's
load falls on all alike; medians of process CPU time.

Two microbenchmarks give the floor of the arithmetic: one Eq. 1 term from a point (a length and
three divisions, what every tested triangle adds to a vertex's repulsion), with Warp's fast_math
off and on; and the shipped closest point (`closest_point_in_frame`) on random triangles.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import statistics
import sys
import tempfile
import time

import numpy as np
import warp as wp

from benchmarks.provenance import REPO, machine

COLLISION_SOURCE = os.path.join(REPO, "solver", "kernels", "collision.py")

# name -> (what is left out, the shipped line, its replacement)
VARIANTS = {
    "closest point by a blend": (
        "the Voronoi regions of the closest-point test (the same loads, a blend of the frame instead)",
        "        q = closest_point_in_frame(\n"
        "            p, sorted_frames[4 * k], sorted_frames[4 * k + 1], sorted_frames[4 * k + 2],"
        " sorted_frames[4 * k + 3]\n"
        "        )",
        "        q = sorted_frames[4 * k] + 0.3 * sorted_frames[4 * k + 1] + 0.3 * sorted_frames[4 * k + 2]"
        " + 0.0001 * sorted_frames[4 * k + 3]",
    ),
    "no tie rule": (
        "the nearest-triangle tracking and its tie rule (probes then see no surface)",
        "        if d < nearest + TIE_TOLERANCE:",
        "        if d < -1.0:",
    ),
    "no triangle loop": (
        "every closest-point test: the list walk, the far field and the box tests only",
        "    for k in range(segment_start[s], segment_end[s]):",
        "    for k in range(segment_start[s], segment_start[s]):",
    ),
}


def variant_source(source: str, shipped: str, replacement: str) -> str:
    """`source` with its one `shipped` passage replaced; an error where the kernel no longer has it."""
    if source.count(shipped) != 1:
        raise SystemExit(f"{COLLISION_SOURCE}: the passage a variant changes is not there once:\n{shipped}")
    return source.replace(shipped, replacement)


def load_variant(name: str, source: str, folder: str):
    """The variant's source as a module of its own (Warp compiles a kernel from its file's source)."""
    path = os.path.join(folder, "collision_variant_" + name.replace(" ", "_") + ".py")
    with open(path, "w") as f:
        f.write(source)
    spec = importlib.util.spec_from_file_location(os.path.basename(path)[:-3], path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def time_pass(module, model, state, work) -> tuple[float, float]:
    """CPU ms of one whole launch of the module's vertex kernel, then of its probe kernel."""
    from solver.kernels.forces import probe_collision_arguments, vertex_collision_arguments

    inputs, outputs = vertex_collision_arguments(model, state, work)
    work.forces.zero_()
    wp.synchronize()
    started = time.process_time()
    wp.launch(module.vertex_collision_kernel, dim=model.boundary_vertices.shape[0], inputs=[0, *inputs, *outputs])
    wp.synchronize()
    between = time.process_time()
    inputs, outputs = probe_collision_arguments(model, state, work)
    wp.launch(module.probe_collision_kernel, dim=model.probe_a.shape[0], inputs=[0, *inputs, *outputs])
    wp.synchronize()
    return (between - started) * 1e3, (time.process_time() - between) * 1e3


def median_launch_seconds(kernel, dim: int, inputs: list, rounds: int) -> float:
    """Median process CPU seconds of one launch, over `rounds` after one untimed (which compiles)."""
    wp.launch(kernel, dim=dim, inputs=inputs)
    wp.synchronize()
    seconds = []
    for _ in range(rounds):
        started = time.process_time()
        wp.launch(kernel, dim=dim, inputs=inputs)
        wp.synchronize()
        seconds.append(time.process_time() - started)
    return statistics.median(seconds)


def term_microbenchmark(points: int = 20000, terms: int = 128, rounds: int = 7) -> dict[str, float]:
    """ns per Eq. 1 term from a point, 1/(d (1 + d^2)) over `terms` points for each of `points`
    points, with fast_math off and on: the least a tested triangle can add to a vertex's pass."""
    rng = np.random.default_rng(0)
    result = {}
    for fast in (False, True):

        @wp.kernel(module_options={"fast_math": fast}, module="unique")
        def terms_kernel(
            queries: wp.array(dtype=wp.vec3), sources: wp.array(dtype=wp.vec3), out: wp.array(dtype=wp.vec3)
        ):
            i = wp.tid()
            p = queries[i]
            push = wp.vec3(0.0)
            first = (i % 64) * 3
            for k in range(terms):
                u = p - sources[first + k]
                d = wp.length(u)
                push += u / (d * (1.0 + d * d))
            out[i] = push

        queries = wp.array(rng.random((points, 3), dtype=np.float32), dtype=wp.vec3)
        sources = wp.array(10.0 * rng.random((64 * 3 + terms, 3), dtype=np.float32), dtype=wp.vec3)
        out = wp.zeros(points, dtype=wp.vec3)
        seconds = median_launch_seconds(terms_kernel, points, [queries, sources, out], rounds)
        result["fast_math" if fast else "plain"] = seconds * 1e9 / (points * terms)
    return result


def closest_point_microbenchmark(points: int = 20000, triangles: int = 128, rounds: int = 7) -> float:
    """ns per shipped closest-point test plus its Eq. 1 term, on random triangles about the points."""
    from solver.kernels.collision import closest_point_in_frame, repulsion_at

    @wp.kernel
    def closest_kernel(queries: wp.array(dtype=wp.vec3), frames: wp.array(dtype=wp.vec3), out: wp.array(dtype=wp.vec3)):
        i = wp.tid()
        p = queries[i]
        push = wp.vec3(0.0)
        first = (i % 64) * 3
        for k in range(first, first + triangles):
            q = closest_point_in_frame(p, frames[4 * k], frames[4 * k + 1], frames[4 * k + 2], frames[4 * k + 3])
            u = p - q
            push += repulsion_at(u, wp.length(u), 1.0)
        out[i] = push

    rng = np.random.default_rng(1)
    count = 64 * 3 + triangles
    a = 40.0 * rng.random((count, 3)) - 20.0
    ab, ac = 8.0 * rng.random((count, 3)) - 4.0, 8.0 * rng.random((count, 3)) - 4.0
    dots = np.stack([np.sum(ab * ab, 1), np.sum(ab * ac, 1), np.sum(ac * ac, 1)], 1)
    frames = wp.array(np.stack([a, ab, ac, dots], 1).reshape(-1, 3).astype(np.float32), dtype=wp.vec3)
    queries = wp.array(rng.random((points, 3), dtype=np.float32), dtype=wp.vec3)
    out = wp.zeros(points, dtype=wp.vec3)
    return median_launch_seconds(closest_kernel, points, [queries, frames, out], rounds) * 1e9 / (points * triangles)


def markdown(result: dict) -> str:
    s = result["state"]
    lines = [
        f"State: row {result['args']['row']}, {s['vertices']:,} vertices, {s['boundary_vertices']:,} slice-boundary "
        f"vertices, {s['probes']:,} probes; one thread, whole launches, process CPU time, medians of "
        f"{result['args']['rounds']} rounds taking turns.",
        "",
        "| kernel | left out | vertex pass ms | us a vertex | probe pass ms |",
        "|---|---|---|---|---|",
    ]
    for row in result["rows"]:
        lines.append(
            f"| {row['name']} | {row['left_out']} | {row['vertex_ms']:.1f} | "
            f"{row['vertex_ms'] * 1e3 / s['boundary_vertices']:.2f} | {row['probe_ms']:.1f} |"
        )
    m = result["microbenchmarks"]
    lines += [
        "",
        f"One Eq. 1 term from a point: {m['term_ns']['plain']:.2f} ns "
        f"({m['term_ns']['fast_math']:.2f} with fast_math); the shipped closest point and its term "
        f"on random triangles: {m['closest_point_ns']:.2f} ns a test.",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from benchmarks.profile_iteration import row_model
    from benchmarks.scenes import ROWS
    from solver.kernels import collision
    from solver.run.step import Solver

    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.experiments.collision_parts", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--row", default="aquatic", choices=list(ROWS))
    parser.add_argument("--grown-from-slices", type=int, default=10)
    parser.add_argument("--grow-max-iterations", type=int, default=3000)
    parser.add_argument("--grown-cache", metavar="NPZ")
    parser.add_argument("--after", type=int, default=50, help="plain iterations before timing")
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--json")
    args = parser.parse_args(argv)
    if args.rounds < 1 or args.after < 0:
        parser.error("--rounds must be at least 1 and --after at least 0")
    wp.config.log_level = wp.LOG_WARNING
    wp.init()
    scene, model, state, _ = row_model(
        args.row, None, args.grown_from_slices, max_iterations=args.grow_max_iterations, cache=args.grown_cache
    )
    solver = Solver(model)
    for _ in range(args.after + 1):  # the last step leaves this state's grid and lists in the workspace
        solver.step(state, scene.options.timestep)
    with open(COLLISION_SOURCE) as f:
        source = f.read()
    kernels = [("as shipped", "nothing", collision)]
    with tempfile.TemporaryDirectory() as folder:
        for name, (left_out, shipped, replacement) in VARIANTS.items():
            kernels.append((name, left_out, load_variant(name, variant_source(source, shipped, replacement), folder)))
        times = {name: [] for name, _, _ in kernels}
        for _ in range(args.rounds):
            for name, _, module in kernels:
                times[name].append(time_pass(module, model, state, solver.work))
    rows = [
        {
            "name": name,
            "left_out": left_out,
            "vertex_ms": statistics.median(v for v, _ in times[name]),
            "probe_ms": statistics.median(p for _, p in times[name]),
            "runs": times[name],
        }
        for name, left_out, _ in kernels
    ]
    result = {
        "args": vars(args),
        "machine": machine("cpu"),
        "state": {
            "vertices": model.vertex_count,
            "boundary_vertices": int(model.boundary_vertices.shape[0]),
            "probes": int(model.probe_a.shape[0]),
        },
        "rows": rows,
        "microbenchmarks": {"term_ns": term_microbenchmark(), "closest_point_ns": closest_point_microbenchmark()},
    }
    print(markdown(result))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
