"""The pages that come from the code and the measurements: docs/reference/scene.md from the schema
(every API schema and attribute, with its type, fallback, unit and doc), docs/reference/cli.md from
the `apak` argparse parsers (every subcommand and flag), and docs/performance.md with its plot from
benchmarks/results/scaling.json. `make docs` runs it before `mkdocs build`.

    .venv/bin/python docs/generate.py
"""

from __future__ import annotations

import argparse
import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

SCHEMAS = ("ApakSceneAPI", "ApakContainerAPI", "ApakElementAPI", "ApakGuideAPI")
SCENE_PAGE = os.path.join(HERE, "reference", "scene.md")
CLI_PAGE = os.path.join(HERE, "reference", "cli.md")
PERFORMANCE_PAGE = os.path.join(HERE, "performance.md")
SCALING_PLOT = os.path.join(HERE, "img", "scaling.png")
RESULTS = os.path.join(os.path.dirname(HERE), "benchmarks", "results")
SCALING = os.path.join(RESULTS, "scaling.json")
# The step_threads results the performance page's thread table is made from: (row label, file).
THREAD_ROWS = (
    ("aquatic at 100 slices, grown", "step_threads_aquatic_grown.json"),
    ("aquatic's coarse stage, 6 slices", "step_threads_aquatic_coarse.json"),
)
# The step_threads arguments that set up the measured state, in the order its command line gives them.
THREAD_SETUP_FLAGS = ("row", "slices", "grown_from_slices", "grow_max_iterations", "warm_up", "steps", "rounds")


def unit_of(doc: str) -> str:
    """The unit a value is in, as its doc states it: the simulation box, scene units, or none."""
    text = doc.lower()
    if "box unit" in text or "simulation box" in text or "500-unit" in text:
        return "simulation box"
    if "scene unit" in text:
        return "scene units"
    if "degree" in text:
        return "degrees"
    if "per second" in text or "frames per" in text:
        return "per second"
    return ""


def one_line(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def fallback_text(value) -> str:
    if value is None:
        return ""
    if hasattr(value, "__len__") and not isinstance(value, str) and len(value) == 0:
        return "(empty)"
    if isinstance(value, float):
        return f"{value:g}"
    return one_line(value)


def scene_reference() -> str:
    from pxr import Usd

    import apak_scene  # noqa: F401  (registers the schema with USD)

    registry = Usd.SchemaRegistry()
    lines = [
        "# Scene schema reference",
        "",
        "Generated from `apak_scene/schema/schema.usda` by `docs/generate.py`: every applied API schema of",
        "a scene and every attribute, with its type, fallback value, unit and documentation. Lengths, time",
        "steps and force constants under `apak:option:*` and `apak:force:*` are in the simulation box: the",
        "container's larger side spans 500 units and animation time runs from 0 to 500.",
        "",
    ]
    for schema in SCHEMAS:
        definition = registry.FindAppliedAPIPrimDefinition(schema)
        info = Usd.SchemaRegistry.GetSchemaTypeName(Usd.SchemaRegistry.GetTypeFromSchemaTypeName(schema))
        applies = registry.GetAPISchemaCanOnlyApplyToTypeNames(info)
        lines += [f"## {schema}", "", one_line(definition.GetDocumentation()), ""]
        if applies:
            lines += [f"Applies to: {', '.join(f'`{t}`' for t in applies)}.", ""]
        lines += ["| attribute | type | fallback | unit | doc |", "|---|---|---|---|---|"]
        for name in definition.GetPropertyNames():
            doc = definition.GetPropertyDocumentation(name)
            attribute = definition.GetSchemaAttributeSpec(name)
            if attribute:
                kind = str(attribute.typeName)
                fallback = fallback_text(definition.GetAttributeFallbackValue(name))
            else:
                kind, fallback = "relationship", ""
            lines.append(f"| `{name}` | `{kind}` | {fallback} | {unit_of(doc)} | {one_line(doc)} |")
        lines.append("")
    return "\n".join(lines)


def subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """The parser of every subcommand, in the order `apak --help` lists them."""
    for action in parser._actions:  # argparse keeps subparsers only here
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def cli_reference() -> str:
    from apak.cli import build_parser

    # The help text's width, so that the page does not depend on the terminal it was made in.
    columns = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "110"
    try:
        return _cli_reference(build_parser())
    finally:
        if columns is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = columns


def _cli_reference(parser: argparse.ArgumentParser) -> str:
    lines = [
        "# CLI reference",
        "",
        "Generated from the `apak` command's parsers by `docs/generate.py`: `apak COMMAND --help` for",
        "every subcommand. Every bad input ends in one line on stderr naming the file, prim and attribute,",
        "with exit status 2 ([troubleshooting](../troubleshooting.md)).",
        "",
        "```",
        parser.format_help().rstrip(),
        "```",
        "",
    ]
    for name, sub in subcommands(parser).items():
        lines += [f"## apak {name}", "", "```", sub.format_help().rstrip(), "```", ""]
    return "\n".join(lines)


def scaling_plot(results: dict, path: str) -> None:
    """Time per iteration against vertices, log-log, one line per series (more elements, more slices)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(6.0, 4.0), dpi=100)
    for name, series in results["series"].items():
        points = series["points"]
        vertices = [p["vertices"] for p in points]
        axes.plot(vertices, [1000.0 * p["median_step_s"] for p in points], marker="o", label=f"more {name}")
    axes.set_xscale("log")
    axes.set_yscale("log")
    axes.set_xlabel("vertices")
    axes.set_ylabel("median time per iteration (ms)")
    axes.set_title(f"{results['row']} row, {results['device']} device")
    axes.legend()
    axes.grid(True, which="both", alpha=0.3)
    figure.tight_layout()
    os.makedirs(os.path.dirname(path), exist_ok=True)
    figure.savefig(path)
    plt.close(figure)


def thread_section() -> list[str]:
    """The two-thread table of the performance page, from benchmarks/results/step_threads_*.json, each
    row with the command that measured it (the arguments the result records)."""
    rows = ["| state | 1 thread, ms a step | 2 threads | speed-up |", "|---|---|---|---|"]
    for label, name in THREAD_ROWS:
        with open(os.path.join(RESULTS, name), encoding="utf-8") as f:
            result = json.load(f)
        medians, machine, args = result["medians"], result["machine"], result["args"]
        flags = " ".join(
            f"--{key.replace('_', '-')} {args[key]}" for key in THREAD_SETUP_FLAGS if args.get(key) is not None
        )
        one, two = medians["1"]["wall_ms"], medians["2"]["wall_ms"]
        rows.append(f"| {label} (`{flags}`) | {one:.1f} | {two:.1f} | {one / two:.2f}x |")
    return [
        "## Two threads",
        "",
        "On the CPU device a pack splits each kernel over threads (`apak pack --threads N`, by default",
        "every CPU the process may use), with the same result bit for bit. The step alone",
        "(`python -m benchmarks.step_threads`, the thread counts taking turns, medians of wall time;",
        f"{machine['cpu']}, {machine['cpus']} cores, {machine['device']} device):",
        "",
        *rows,
        "",
        "Most of a pack's iterations are coarse ones, whose few dozen short launches split less well, so a",
        "whole pack gains about what the coarse stage does. `python -m benchmarks.step_threads --stages`",
        "times each stage at every thread count: the collision stage is the one that falls short.",
        "",
    ]


def collision_section() -> list[str]:
    """Where the collision pass's time goes, from benchmarks/results/collision_parts.json."""
    with open(os.path.join(RESULTS, "collision_parts.json"), encoding="utf-8") as f:
        result = json.load(f)
    state, machine, micro = result["state"], result["machine"], result["microbenchmarks"]
    rows = ["| kernel | left out | vertex pass, ms | us a vertex | probe pass, ms |", "|---|---|---|---|---|"]
    for row in result["rows"]:
        per_vertex = row["vertex_ms"] * 1e3 / state["boundary_vertices"]
        rows.append(
            f"| {row['name']} | {row['left_out']} | {row['vertex_ms']:.1f} | {per_vertex:.2f} | {row['probe_ms']:.1f} |"
        )
    return [
        "## The collision pass",
        "",
        "Most of a full-resolution step is the collision pass over the slice-boundary vertices. Where its",
        f"time goes, at the grown aquatic at 100 slices ({state['vertices']:,} vertices, "
        f"{state['boundary_vertices']:,} on slice boundaries,",
        f"{state['probes']:,} probes): the shipped kernels beside variants that each leave one part out",
        "(`python -m benchmarks.experiments.collision_parts`, one thread, process CPU time, medians;",
        f"{machine['cpu']}, {machine['device']} device):",
        "",
        *rows,
        "",
        "A vertex's repulsion sums Eq. 1 over every triangle it counts exactly, about a hundred in a grown",
        f"packing; one term alone costs {micro['term_ns']['plain']:.1f} ns here, and the closest point with its",
        f"term {micro['closest_point_ns']:.1f} ns, so the closest-point tests are most of the pass.",
        "",
    ]


def performance_page() -> str:
    with open(SCALING, encoding="utf-8") as f:
        results = json.load(f)
    scaling_plot(results, SCALING_PLOT)
    machine = results["machine"]
    rows = ["| series | vertices | slices | elements | median s / iteration |", "|---|---|---|---|---|"]
    for name, series in results["series"].items():
        for p in series["points"]:
            rows.append(f"| {name} | {p['vertices']:,} | {p['slices']} | {p['elements']} | {p['median_step_s']:.4f} |")
    return "\n".join(
        [
            "# Performance",
            "",
            "How the cost of one iteration grows with the model: the aquatic scene at 1x, 2x and 4x its",
            "vertices, by more elements and by more slices, each step timed from the initial configuration",
            f"(`python -m benchmarks.scaling`, {results['iterations']} iterations per point, medians;",
            f"{machine['cpu']}, {machine['cpus']} cores, {results['device']} device, Warp {machine['warp']}).",
            "",
            "![Time per iteration against vertices](img/scaling.png)",
            "",
            f"Time per iteration grows as vertices^{results['exponent_all']:.2f} over all points: about",
            "linearly in the slices, a little faster in the elements (more of them meet in each cell).",
            "",
            *rows,
            "",
            "A whole pack's time is iterations times this, and elements grow, so later iterations cost more;",
            "the [gallery](gallery/index.md) gives each example's pack time, and the",
            "[defaults](guide/defaults.md) the default set's. `benchmarks/README.md` lists every benchmark",
            "and the command that runs it.",
            "",
            *collision_section(),
            *thread_section(),
        ]
    )


def main() -> int:
    from apak_scene.atomic import write_text_atomic

    pages = ((SCENE_PAGE, scene_reference()), (CLI_PAGE, cli_reference()), (PERFORMANCE_PAGE, performance_page()))
    for path, text in pages:
        write_text_atomic(path, text)
        print(f"wrote {os.path.relpath(path)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
