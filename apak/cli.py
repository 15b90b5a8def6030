"""`apak`: the command line over the front's pipeline (apak.pipeline).

Every bad input ends as one line on stderr naming the file (and the prim and attribute where
there is one) and exit status 2, with no traceback and no partial output file.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import warnings
from contextlib import contextmanager

from apak.cli_checks import (
    USD_EXTENSIONS,
    UsageError,
    check_check_request,
    check_device_available,
    check_device_flag,
    check_extension,
    check_pack_flags,
    check_pack_outputs,
    check_pack_request,
    check_render_request,
    folder_can_be_made,
    mjcf_frame,
    output_folder_ok,
)
from apak.option_sets import PRESETS

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130


def _known_errors() -> tuple[type[BaseException], ...]:
    """The error types that mean bad input. Solver ones only count when the solver was loaded:
    importing it (Warp, SciPy) just to name them would slow every error exit by a second."""
    from apak_scene.errors import SceneError

    names = {
        "solver.elements.budget": "BudgetError",
        "solver.run.checkpoint": "CheckpointError",
        "solver.model_build.placement": "PlacementError",
        "solver.run.loop": "SolverError",
    }
    loaded = [getattr(sys.modules[m], n) for m, n in names.items() if m in sys.modules]
    return (SceneError, UsageError, *loaded)


def _load(path: str):
    from apak_scene.load import load

    return load(path)


def cmd_validate(args) -> int:
    """Every scene given is read: each bad one gets its one-line error, each good one its summary."""
    from apak_scene.load import summarize

    bad = 0
    for path in args.scenes:
        try:
            scene = _load(path)
        except _known_errors() as exc:
            print(f"apak: error: {exc}", file=sys.stderr)
            bad += 1
            continue
        print(f"{path}: ok")
        print(summarize(scene))
    return EXIT_BAD_INPUT if bad else 0


def cmd_stats(args) -> int:
    from solver.model_build import layout_scene

    scene = _apply_overrides(_load(args.scene), args)
    sizes = layout_scene(scene).sizes
    if args.json:
        print(json.dumps(sizes, indent=2))
        return 0
    header = f"{'element':<28}{'vertices':>10}{'boundary':>10}{'springs':>10}{'envelope':>10}{'slices':>8}"
    print(header)
    for e in sizes["elements"]:
        print(
            f"{e['name']:<28}{e['vertices']:>10}{e['boundary_vertices']:>10}{sum(e['springs'].values()):>10}"
            f"{e['envelope_triangles']:>10}{e['slices']:>8}"
        )
    t = sizes["total"]
    print(
        f"{'total':<28}{t['vertices']:>10}{t['boundary_vertices']:>10}{t['springs_total']:>10}"
        f"{t['envelope_triangles']:>10}{t['slices']:>8}"
    )
    print("springs by class: " + ", ".join(f"{k} {v}" for k, v in t["springs"].items()))
    return 0


def _apply_overrides(scene, args):
    """The scene with --preset, --set, --slices and --frames applied, checked as a file's options are; where
    --slices leaves no room for the scene's coarse stage, that stage is turned off, with a note."""
    from apak.api import OptionAdjusted, with_options
    from apak.option_sets import parse_overrides, preset_overrides

    # Weakest first: the preset, then --set, then --slices and --frames.
    changes = preset_overrides(getattr(args, "preset", "final"), scene.options)
    changes.update(parse_overrides(getattr(args, "sets", None)))
    changes.update(
        {name: getattr(args, name) for name in ("slices", "frames") if getattr(args, name, None) is not None}
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", OptionAdjusted)
        scene = with_options(scene, **changes)
    for w in caught:
        if not issubclass(w.category, OptionAdjusted):
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
        elif not getattr(args, "quiet", False):
            print(f"apak: note: {w.message}", file=sys.stderr)
    return scene


def run_pack(scene, out: str, args, progress_stream=None, render_outputs=None):
    """Pack a scene, write the packed stage and render `render_outputs` from it; returns the
    pipeline's result, or None when interrupted. The caller has run check_pack_request."""
    from apak.pipeline import StageWriteError, run
    from apak.progress import ProgressLine, StopCriteria

    if args.device:
        check_device_available(args.device, "--device")
    else:
        check_device_available(
            scene.options.device, f"{scene.path}: {scene.settings_prim}: apak:option:device", "; pack with --device cpu"
        )
    checkpoint = args.checkpoint or (out + ".checkpoint.npz")
    line = None if args.quiet else ProgressLine(progress_stream, criteria=StopCriteria.of(scene.options))
    try:
        with _closing(line):
            result = run(
                scene,
                out,
                render_outputs=render_outputs,
                progress=line,
                device=args.device,
                seed=args.seed,
                max_iterations=args.max_iterations,
                checkpoint=checkpoint,
                checkpoint_every=args.checkpoint_every,
                resume=args.resume,
                method=getattr(args, "method", "animationpak"),
                threads=getattr(args, "threads", None),
                tolerance=getattr(args, "tolerance", None),
            )
    except StageWriteError as exc:
        raise UsageError(f"{exc}; the finished run is kept: continue with --resume {checkpoint}") from None
    packing = result.packing
    if result.interrupted:
        print(
            f"apak: interrupted at iteration {packing.iterations}; checkpoint written to {checkpoint}; "
            f"continue with --resume {checkpoint}",
            file=sys.stderr,
        )
        return None
    if not args.checkpoint and os.path.exists(checkpoint):
        os.unlink(checkpoint)  # the default checkpoint has done its job once the result is written
    if not args.quiet:
        print(
            f"{out}: {len(packing.elements)} elements, {packing.iterations} iterations, "
            f"stopped by {packing.stop_reason}, {packing.wall_time_s:.1f} s on {packing.device}"
        )
    return result


def cmd_pack(args) -> int:
    check_pack_request(args.output, args)
    scene = _apply_overrides(_load(args.scene), args)
    outputs = dict(png=args.render, size=args.size) if args.render else None
    return EXIT_INTERRUPTED if run_pack(scene, args.output, args, render_outputs=outputs) is None else 0


@contextmanager
def _closing(line):
    """A status line (apak.progress), or None, ended when the work is done or fails."""
    try:
        yield line
    finally:
        if line is not None:
            line.close()


def _work_line(command: str, args):
    """The progress line of a long render or check, None with --quiet."""
    from apak.progress import WorkLine

    return None if args.quiet else WorkLine(command)


def cmd_render(args) -> int:
    outputs = dict(
        png=args.png,
        exr=args.exr,
        svg=args.svg,
        gif=args.gif,
        mp4=args.mp4,
        strip=args.strip,
        envelopes=args.envelopes,
        spacetime=args.spacetime,
        lottie=args.lottie,
        svg_animated=args.svg_animated,
    )
    check_render_request(args, outputs)
    from apak.pipeline import render

    with _closing(_work_line("render", args)) as line:
        written = render(
            args.stage,
            size=args.size,
            frames=args.frames,
            outlines=args.outlines,
            meshes=args.meshes,
            tolerance=args.tolerance,
            progress=line,
            **outputs,
        )
    for what, where in written.items():
        print(f"{what}: {where}")
    return 0


def _write_json_atomically(data: dict, path: str) -> None:
    from apak_scene.atomic import write_text_atomic

    output_folder_ok(path, "report")  # checked before the measuring too; the folder may have gone since
    write_text_atomic(path, json.dumps(data, indent=2))


def cmd_check(args) -> int:
    from apak.pipeline import measure
    from exporters.metrics import broken_bounds, parse_bounds

    bounds = {}
    if args.fail_on is not None:
        try:
            bounds = parse_bounds(args.fail_on)
        except ValueError as exc:
            # Before the stage is read: a mistyped gate fails at once, not after the measuring.
            raise UsageError(f"--fail-on: {exc}") from None
    check_check_request(args)
    mjcf_index = mjcf_frame(args)
    if mjcf_index is not None:
        from exporters.usd_stage import read_packed_stage

        # The frame is checked against the stage before the measuring, which takes far longer.
        container, frames, _ = read_packed_stage(args.stage)
        if mjcf_index >= len(frames):
            raise UsageError(f"--export-mjcf: frame {mjcf_index} is not in 0..{len(frames) - 1}")
    mujoco = False
    if args.mujoco:
        from solver.analysis.mujoco_reference import mujoco_overlaps

        mujoco = mujoco_overlaps
    with _closing(_work_line("check", args)) as line:
        report = measure(args.stage, mujoco=mujoco, progress=line)
    if args.json:
        _write_json_atomically(report, args.json)
    if args.plots:
        from exporters.plots import write_metric_plots

        write_metric_plots(report, args.plots)
    if mjcf_index is not None:
        from solver.analysis.mujoco_reference import export_mjcf

        export_mjcf(frames[mjcf_index], args.export_mjcf[1], container=container)

    def number(value, spec=".3f") -> str:
        # None: not measured (a loop error of frames that do not loop, evenness with no free space).
        return "n/a" if value is None else format(value, spec)

    print(f"{args.stage}: {report['frames']} frames, {report['elements']} elements")
    for name in ("coverage", "overlap", "containment"):
        m = report[name]
        print(f"  {name:<12} mean {m['mean']:.4f}  min {m['min']:.4f}  max {m['max']:.4f}")
    outside = report["outside"]
    far = outside["worst"]
    print(
        f"  outside      max {outside['max']:.4f} of an element's area"
        + (f" ({far['name']}, frame {far['frame']})" if far else "")
    )
    crossing, size = report["crossing"], report["size_steadiness"]
    worst = crossing["worst"]
    print(
        f"  crossing     max {crossing['max']:.4f}"
        + (f" ({worst['a']} / {worst['b']}, frame {worst['frame']})" if worst else "")
        + f"  frames over {crossing['threshold']:.0%}: {crossing['frames_over']} of {report['frames']}"
    )
    print(
        f"  size         steadiness median {number(size['median'])}  max {number(size['max'])}"
        + (f" ({size['worst']})" if size["worst"] is not None else "")
    )
    print(f"  evenness     cv mean {number(report['evenness']['cv']['mean'])}")
    coherence = report["temporal_coherence"]
    print(
        f"  temporal     acceleration {number(coherence['acceleration']['mean'])} L/s^2, "
        f"shape change {number(coherence['shape_change']['mean'])} L/s"
    )
    print(f"  loop error   {number(report['loop_error']['value'], '.5f')} ({report['loop_error']['method']})")
    if args.mujoco and "mujoco" in report:
        m = report["mujoco"]
        print(f"  mujoco       agreement with polygon overlaps {m['agreement']} on frames {m['frames']}")
    broken = broken_bounds(report, bounds)
    for b in broken:
        where = f" ({b['where']})" if b["where"] else ""
        print(
            f"  FAILED {b['name']}: {number(b['value'], '.4g')} {'>' if b['kind'] == 'max' else '<'} "
            f"bound {b['bound']:g}{where}"
        )
    if bounds and not broken:
        print(f"  fail-on      all {len(bounds)} bounds kept")
    return 1 if broken else 0


def cmd_sweep(args) -> int:
    from apak.sweep import parse_seeds, parse_set, run_sweep

    rows = run_sweep(
        args.scene,
        [parse_set(text) for text in args.sets],
        parse_seeds(args.seeds) if args.seeds else None,
        args.out,
        address=args.address,
        workers=args.workers,
        progress=not args.quiet,
    )
    failed = [r for r in rows if r.get("status") != "done"]
    print(
        f"{args.out}: {len(rows) - len(failed)} of {len(rows)} variants done; table in "
        f"{os.path.join(args.out, 'summary.md')}"
    )
    return 1 if failed else 0


def _svg_or_mask_container(path: str):
    """The container of an import: an SVG outline, else a PNG mask."""
    from apak_scene.mask_import import read_mask_container
    from apak_scene.svg import read_svg_container

    return read_svg_container(path) if path.lower().endswith(".svg") else read_mask_container(path)


def _write_imported_scene(command: str, elements, container, overrides: dict, output: str) -> None:
    """The scene of an import (`elements` as its library, the options `overrides` authored), written
    to `output`; two elements of one name are refused."""
    from apak.api import with_options
    from apak_scene.author import write_scene
    from apak_scene.scene import Options, Scene

    names = [e.name for e in elements]
    if len(set(names)) != len(names):
        raise UsageError(f"{command}: two element files give the same element name: " + ", ".join(names))
    scene = Scene(path="", container=container, library=elements, guides=[], options=Options())
    write_scene(with_options(scene, **overrides), output)


def cmd_import_svg(args) -> int:
    from apak.option_sets import parse_overrides
    from apak_scene.svg import read_svg_element

    check_extension(args.output, "-o", USD_EXTENSIONS)
    output_folder_ok(args.output, "scene")
    overrides = parse_overrides(args.sets)  # before any file is read
    elements = [read_svg_element(p) for p in args.elements]
    _write_imported_scene("import-svg", elements, _svg_or_mask_container(args.container), overrides, args.output)
    print(f"{args.output}: {len(elements)} elements, container from {args.container}")
    return 0


def cmd_import_lottie(args) -> int:
    from apak.option_sets import parse_overrides
    from apak_scene.lottie import read_lottie, read_lottie_container

    check_extension(args.output, "-o", USD_EXTENSIONS)
    output_folder_ok(args.output, "scene")
    overrides = parse_overrides(args.sets)  # before any file is read
    for path in args.elements:
        if not path.lower().endswith((".json", ".lottie")):
            raise UsageError(f"{path}: an element is a Lottie file (.json or .lottie)")
    lottie_container = args.container.lower().endswith((".json", ".lottie"))
    if args.container_layer is not None and not lottie_container:
        raise UsageError("--container-layer names a layer of a Lottie container (.json or .lottie)")
    elements = [read_lottie(p, loop_close=args.loop_close, flatten=args.flatten) for p in args.elements]
    if lottie_container:
        container = read_lottie_container(args.container, layer=args.container_layer, loop_close=args.loop_close)
    else:
        container = _svg_or_mask_container(args.container)
    _write_imported_scene("import-lottie", elements, container, overrides, args.output)
    animated = sum(e.is_animated for e in elements)
    print(f"{args.output}: {len(elements)} elements ({animated} animated), container from {args.container}")
    return 0


def cmd_demo(args) -> int:
    from apak_scene.author import write_scene
    from apak_scene.examples import demo_scene

    folder_can_be_made(args.out, "--out")
    check_device_flag(args.device)  # before the folder and the scene are written
    out = os.path.abspath(args.out)
    stage = os.path.join(out, "demo_packed.usda")
    pack_args = argparse.Namespace(
        device=args.device,
        seed=None,
        max_iterations=args.max_iterations,
        checkpoint=None,
        checkpoint_every=0,
        resume=None,
        quiet=args.quiet,
        size=args.size,
    )
    check_pack_flags(pack_args)  # before the folder is made
    os.makedirs(out, exist_ok=True)
    check_pack_outputs(stage, pack_args)
    scene = demo_scene()
    scene_path = os.path.join(out, "demo_scene.usda")
    write_scene(scene, scene_path)
    scene = _load(scene_path)
    outputs = dict(
        png=os.path.join(out, "frames"),
        gif=os.path.join(out, "demo.gif"),
        mp4=os.path.join(out, "demo.mp4"),
        strip=os.path.join(out, "demo_strip.png"),
        size=args.size,
    )
    result = run_pack(scene, stage, pack_args, render_outputs=outputs)
    if result is None:
        return EXIT_INTERRUPTED
    written = result.rendered
    print(f"scene: {scene_path}\npacked stage: {stage}")
    for what, where in written.items():
        print(f"{what}: {where}")
    return 0


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("animationpak")
    except PackageNotFoundError:
        return "unknown (not installed)"


def add_scene_output_arguments(p: argparse.ArgumentParser) -> None:
    """-o and --set of the commands that write a scene (import-svg, import-lottie)."""
    p.add_argument(
        "-o", "--output", required=True, metavar="SCENE.usda", help="the scene to write (.usda, .usdc or .usd)"
    )
    p.add_argument(
        "--set",
        dest="sets",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="author one scene option on the written scene (its schema name: elementCount=30, "
        "slices=50); repeatable; every other option keeps the schema default",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="apak", description="Pack animated 2D elements into a container (AnimationPak)."
    )
    parser.add_argument(
        "--version",
        action="version",
        version=f"apak {_version()}",
        help="print the installed animationpak version and exit",
    )
    verbose_help = "let Warp print its banner, module loads, warnings and CUDA driver notices"
    parser.add_argument("--verbose", action="store_true", help=verbose_help)
    # Also after the command (apak pack ... --verbose); not set there unless given, so the global one counts.
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--verbose", action="store_true", default=argparse.SUPPRESS, help=verbose_help)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", help="what to do")

    def command(name: str, help_text: str, run):
        p = sub.add_parser(name, help=help_text, description=help_text, parents=[common])
        p.set_defaults(run=run)
        return p

    quiet_help = "no progress line and no notes on stderr"
    set_help = (
        "set one scene option for this run (its schema name: growthRate=0.2, kBoundary=40, "
        "apak:option:slices=16); repeatable; the scene file is not changed"
    )
    slices_help = "override the scene's apak:option:slices (a coarse stage that no longer fits is turned off)"
    tolerance_help = (
        "how far, in scene units, the key reduction may move any point of any frame of {}: a frame is kept "
        "as a key only where interpolating between its kept neighbours would move a point further (default "
        "0.01%% of the container's diagonal; 0 keeps every frame)"
    )
    frames_help = "override the scene's apak:option:frames (output frames)"

    p = command("validate", "check scenes and print a summary of each", cmd_validate)
    p.add_argument("scenes", nargs="+", metavar="SCENE.usda", help="scene files; every one is checked")

    p = command("stats", "model sizes without simulating", cmd_stats)
    p.add_argument("scene", metavar="SCENE.usda", help="the scene file")
    p.add_argument("--slices", type=int, default=None, metavar="N", help=slices_help)
    p.add_argument("--frames", type=int, default=None, metavar="N", help=frames_help)
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="NAME=VALUE", help=set_help)
    p.add_argument("--json", action="store_true", help="print JSON")

    def pack_options(p):
        p.add_argument(
            "--device",
            default=None,
            metavar="cpu|cuda|cuda:N",
            help="where the solver runs (default: the scene's apak:option:device)",
        )
        p.add_argument(
            "--seed",
            type=int,
            default=None,
            metavar="N",
            help="seed of the element placement (default: the scene's apak:option:seed)",
        )
        p.add_argument(
            "--max-iterations",
            type=int,
            default=None,
            metavar="N",
            help="stop after N iterations at the latest (default: the scene's apak:option:maxIterations)",
        )
        p.add_argument(
            "--checkpoint",
            default=None,
            metavar="PATH",
            help="where Ctrl-C and --checkpoint-every write the run's state (default: OUT.checkpoint.npz)",
        )
        p.add_argument(
            "--checkpoint-every",
            type=int,
            default=0,
            metavar="N",
            help="also write the checkpoint every N iterations (default 0: only when interrupted)",
        )
        p.add_argument("--resume", default=None, metavar="PATH", help="continue the run a checkpoint holds")
        p.add_argument(
            "--threads",
            type=int,
            default=None,
            metavar="N",
            help="CPU threads each solver kernel is split over on the cpu device; the result is the "
            "same for every N (default: the CPUs this process may use)",
        )
        p.add_argument("--quiet", action="store_true", help=quiet_help + ", no summary line")

    p = command("pack", "simulate and write the packed stage", cmd_pack)
    p.add_argument("scene", metavar="SCENE.usda", help="the scene file")
    p.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="OUT.usda",
        help="the packed stage to write (.usda, .usdc, .usd or .usdz)",
    )
    p.add_argument("--slices", type=int, default=None, metavar="N", help=slices_help)
    p.add_argument("--frames", type=int, default=None, metavar="N", help=frames_help)
    p.add_argument("--render", default=None, metavar="DIR", help="also write PNG frames to DIR")
    p.add_argument("--size", type=int, default=512, metavar="PX", help="size of the --render frames (default 512)")
    p.add_argument(
        "--tolerance", type=float, default=None, metavar="DIST", help=tolerance_help.format("the packed stage")
    )
    p.add_argument(
        "--method",
        default="animationpak",
        choices=["animationpak", "static", "rigid", "cavd"],
        help="the paper's method, or a baseline it compares with",
    )
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="NAME=VALUE", help=set_help)
    p.add_argument(
        "--preset",
        default="final",
        choices=list(PRESETS),
        help="final (default): the scene as authored; draft: a first look in seconds (8 slices, fast "
        "growth, a short run), every output still written; --set and --slices win over it",
    )
    pack_options(p)

    p = command("render", "images, video and SVG from a packed stage", cmd_render)
    p.add_argument("stage", metavar="OUT.usda", help="the packed stage")
    p.add_argument("--png", metavar="DIR", help="a PNG per frame in DIR")
    p.add_argument("--exr", metavar="DIR", help="a linear half-float EXR per frame in DIR")
    p.add_argument("--svg", metavar="DIR", help="an SVG per frame in DIR")
    p.add_argument("--gif", metavar="FILE.gif", help="the animation as a looping GIF")
    p.add_argument("--mp4", metavar="FILE.mp4", help="the animation as an H.264 MP4")
    p.add_argument("--svg-animated", metavar="FILE.svg", help="the whole animation in one SVG, animated by SMIL")
    p.add_argument(
        "--lottie",
        metavar="FILE.json|.lottie",
        help="the whole animation as a Lottie (bodymovin) JSON file, or as a dotLottie archive (.lottie)",
    )
    p.add_argument("--strip", metavar="FILE.png", help="four evenly spaced frames side by side in one PNG")
    p.add_argument("--envelopes", metavar="FILE", help="the spacetime envelopes as a .glb or .ply mesh")
    p.add_argument("--spacetime", metavar="FILE.png", help="a PNG picture of the spacetime tubes (the paper's Fig. 5)")
    p.add_argument("--size", type=int, default=512, metavar="PX", help="image size in pixels (default 512)")
    p.add_argument("--frames", type=int, default=None, metavar="N", help="render N evenly spaced frames")
    p.add_argument(
        "--tolerance",
        type=float,
        default=None,
        metavar="DIST",
        help=tolerance_help.format("the Lottie and the animated SVG"),
    )
    p.add_argument("--outlines", action="store_true", help="stroke element silhouettes")
    p.add_argument(
        "--meshes",
        action="store_true",
        help="draw each frame's simulated slice meshes over the artwork (PNG, EXR, GIF, MP4, strip)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress line on stderr")

    p = command("check", "packing-quality metrics of a packed stage", cmd_check)
    p.add_argument("stage", metavar="OUT.usda", help="the packed stage")
    p.add_argument("--json", metavar="FILE.json", help="write the whole report as JSON")
    p.add_argument("--plots", metavar="DIR", help="write per-frame metric plots (PNG) to DIR")
    p.add_argument("--mujoco", action="store_true", help="also check contacts with MuJoCo on a few frames")
    p.add_argument("--export-mjcf", nargs=2, metavar=("FRAME", "FILE.xml"), help="write one frame as MJCF")
    p.add_argument(
        "--fail-on",
        default=None,
        metavar="NAME=BOUND,...",
        help="exit 1 when a bound is broken; names: crossing, crossing_frames, overlap, containment, "
        "outside (upper bounds on the max over frames), size, size_max (median and max size steadiness), "
        "coverage (a lower bound on the mean), e.g. crossing=0.1,overlap=0.005,size=1.15",
    )
    p.add_argument("--quiet", action="store_true", help="no progress line on stderr")

    p = command("sweep", "pack the cross product of option values and seeds as Ray tasks", cmd_sweep)
    p.add_argument("scene", metavar="SCENE.usda", help="the scene file")
    p.add_argument(
        "--set",
        dest="sets",
        action="append",
        default=[],
        metavar="NAME=V1,V2,...",
        help="values of one option (its USD or Python name) to sweep; repeat for more options",
    )
    p.add_argument("--seeds", default=None, metavar="A..B", help="also sweep the seeds A to B")
    p.add_argument("--out", required=True, metavar="DIR", help="one folder per variant, and the summary table")
    p.add_argument("--address", default=None, help="an existing Ray cluster (default: start a local one)")
    p.add_argument("--workers", type=int, default=None, metavar="N", help="variants packed at once")
    p.add_argument("--quiet", action="store_true", help="no progress bar")

    p = command("import-svg", "make a scene from SVG elements and an SVG or PNG container", cmd_import_svg)
    p.add_argument("elements", nargs="+", metavar="ELEMENT.svg", help="one SVG file per element")
    p.add_argument(
        "--container",
        required=True,
        metavar="C.svg|C.png",
        help="the container: an SVG outline, or a PNG mask (inside where alpha, or else brightness, is at least 0.5)",
    )
    add_scene_output_arguments(p)

    p = command(
        "import-lottie", "make a scene from Lottie animations and a Lottie, SVG or PNG container", cmd_import_lottie
    )
    p.add_argument("elements", nargs="+", metavar="ELEMENT.json", help="one Lottie file (.json or .lottie) per element")
    p.add_argument(
        "--container",
        required=True,
        metavar="C.json|C.lottie|C.svg|C.png",
        help="the container: a Lottie file (its first fill's shapes, animated or not), an SVG outline, or a PNG mask",
    )
    p.add_argument(
        "--container-layer",
        default=None,
        metavar="NAME",
        help="take the Lottie container from the layer, fill or shape of this name instead of the first fill",
    )
    add_scene_output_arguments(p)
    p.add_argument(
        "--loop-close",
        action="store_true",
        help="import animations whose last frame differs from their first, blending their last 10%% into the start",
    )
    p.add_argument(
        "--flatten",
        action="store_true",
        help="bake each element from what rlottie renders, one traced outline per frame (for masks, mattes, "
        "trim paths, expressions, text)",
    )

    p = command("demo", "the built-in example, packed and rendered end to end", cmd_demo)
    p.add_argument("--out", default="demo_out", metavar="DIR", help="where everything goes (default demo_out)")
    p.add_argument("--device", default=None, metavar="cpu|cuda|cuda:N", help="where the solver runs (default cpu)")
    p.add_argument("--size", type=int, default=384, metavar="PX", help="image size in pixels (default 384)")
    p.add_argument(
        "--max-iterations",
        type=int,
        default=None,
        metavar="N",
        help="stop the pack after N iterations at the latest, for a quick look (default: the demo's own)",
    )
    p.add_argument("--quiet", action="store_true", help=quiet_help)
    return parser


def main(argv: list[str] | None = None) -> int:
    from apak.pipeline import show_warp_output

    args = build_parser().parse_args(argv)
    show_warp_output(args.verbose)
    try:
        return args.run(args)
    except _known_errors() as exc:
        print(f"apak: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("apak: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except MemoryError:
        print("apak: error: out of memory", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:
        # A writer failed (full disk, vanished folder): one line, and whatever was written before stays.
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"apak: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
