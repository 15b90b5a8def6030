"""`apak`: the command line over the front's pipeline (apak.pipeline).

Every bad input ends as one line on stderr naming the file (and the prim and attribute where
there is one) and exit status 2, with no traceback and no partial output file.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130


class UsageError(Exception):
    """A bad command line or output location: reported like a bad input."""


def _known_errors() -> tuple[type[BaseException], ...]:
    """The error types that mean bad input. Solver ones only count when the solver was loaded:
    importing it (Warp, SciPy) just to name them would slow every error exit by a second."""
    from apak_scene.errors import SceneError

    names = {
        "solver.budget": "BudgetError",
        "solver.checkpoint": "CheckpointError",
        "solver.placement": "PlacementError",
        "solver.run": "SolverError",
    }
    loaded = [getattr(sys.modules[m], n) for m, n in names.items() if m in sys.modules]
    return (SceneError, UsageError, *loaded)


def _output_folder_ok(path: str, what: str) -> None:
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise UsageError(f"{path}: the folder for the {what} does not exist")
    if not os.access(folder, os.W_OK):
        raise UsageError(f"{path}: the folder for the {what} is not writable")


def _load(path: str):
    from apak_scene.load import load

    return load(path)


def cmd_validate(args) -> int:
    from apak_scene.load import summarize

    for path in args.scenes:
        scene = _load(path)
        print(f"{path}: ok")
        print(summarize(scene))
    return 0


def cmd_stats(args) -> int:
    from solver.model_build import layout_scene

    scene = _load(args.scene)
    sizes = layout_scene(scene).sizes
    if args.json:
        print(json.dumps(sizes, indent=2))
        return 0
    header = f"{'element':<28}{'vertices':>10}{'boundary':>10}{'springs':>10}{'envelope':>10}{'slices':>8}"
    print(header)
    for e in sizes["elements"]:
        print(f"{e['name']:<28}{e['vertices']:>10}{e['boundary_vertices']:>10}{sum(e['springs'].values()):>10}"
              f"{e['envelope_triangles']:>10}{e['slices']:>8}")
    t = sizes["total"]
    print(f"{'total':<28}{t['vertices']:>10}{t['boundary_vertices']:>10}{t['springs_total']:>10}"
          f"{t['envelope_triangles']:>10}{t['slices']:>8}")
    print("springs by class: " + ", ".join(f"{k} {v}" for k, v in t["springs"].items()))
    return 0


def _apply_overrides(scene, args):
    from apak.api import with_options

    changes = {name: getattr(args, name) for name in ("slices", "frames") if getattr(args, name, None) is not None}
    return with_options(scene, **changes)


def _check_pack_flags(args) -> None:
    if args.seed is not None and args.seed < 0:
        raise UsageError(f"--seed must be >= 0, got {args.seed}")
    if args.max_iterations is not None and args.max_iterations < 1:
        raise UsageError(f"--max-iterations must be >= 1, got {args.max_iterations}")
    if args.checkpoint_every < 0:
        raise UsageError(f"--checkpoint-every must be >= 0, got {args.checkpoint_every}")
    if args.device is not None and not re.fullmatch(r"cpu|cuda(:[0-9]+)?", args.device):
        raise UsageError(f"--device must be cpu, cuda or cuda:N, got {args.device!r}")
    threads = getattr(args, "threads", None)
    if threads is not None and threads < 1:
        raise UsageError(f"--threads must be >= 1, got {threads}")


def run_pack(scene, out: str, args, progress_stream=None, render_outputs=None):
    """Pack a scene, write the packed stage and render `render_outputs` from it; returns the
    pipeline's result, or None when interrupted."""
    from apak.pipeline import StageWriteError, run
    from apak.progress import ProgressLine

    _output_folder_ok(out, "packed stage")
    _check_pack_flags(args)
    checkpoint = args.checkpoint or (out + ".checkpoint.npz")
    _output_folder_ok(checkpoint, "checkpoint")
    line = None if args.quiet else ProgressLine(progress_stream)
    try:
        result = run(scene, out, render_outputs=render_outputs, progress=line, device=args.device, seed=args.seed,
                     max_iterations=args.max_iterations, checkpoint=checkpoint,
                     checkpoint_every=args.checkpoint_every, resume=args.resume,
                     method=getattr(args, "method", "animationpak"), threads=getattr(args, "threads", None))
    except StageWriteError as exc:
        raise UsageError(f"{exc}; the finished run is kept: continue with --resume {checkpoint}") from None
    finally:
        if line is not None:
            line.close()
    packing = result.packing
    if result.interrupted:
        print(f"apak: interrupted at iteration {packing.iterations}; checkpoint written to {checkpoint}; "
              f"continue with --resume {checkpoint}", file=sys.stderr)
        return None
    if not args.checkpoint and os.path.exists(checkpoint):
        os.unlink(checkpoint)  # the default checkpoint has done its job once the result is written
    if not args.quiet:
        print(f"{out}: {len(packing.elements)} elements, {packing.iterations} iterations, "
              f"stopped by {packing.stop_reason}, {packing.wall_time_s:.1f} s on {packing.device}")
    return result


def cmd_pack(args) -> int:
    scene = _apply_overrides(_load(args.scene), args)
    outputs = dict(png=args.render, size=args.size) if args.render else None
    return EXIT_INTERRUPTED if run_pack(scene, args.output, args, render_outputs=outputs) is None else 0


def cmd_render(args) -> int:
    outputs = dict(png=args.png, exr=args.exr, svg=args.svg, gif=args.gif, mp4=args.mp4, strip=args.strip,
                   envelopes=args.envelopes, spacetime=args.spacetime, lottie=args.lottie,
                   svg_animated=args.svg_animated)
    if not any(outputs.values()):
        raise UsageError("render: name at least one output (--png, --exr, --svg, --svg-animated, --lottie, --gif, "
                         "--mp4, --strip, --envelopes or --spacetime)")
    if args.size < 1:
        raise UsageError(f"--size must be at least 1 pixel, got {args.size}")
    if args.frames is not None and args.frames < 1:
        raise UsageError(f"--frames must be at least 1, got {args.frames}")
    if args.strip and not args.strip.lower().endswith(".png"):
        raise UsageError(f"{args.strip}: --strip writes a .png")
    if args.envelopes and not args.envelopes.lower().endswith((".glb", ".ply")):
        raise UsageError(f"{args.envelopes}: --envelopes writes .glb or .ply")
    if args.lottie and not args.lottie.lower().endswith(".json"):
        raise UsageError(f"{args.lottie}: --lottie writes a .json")
    if args.svg_animated and not args.svg_animated.lower().endswith(".svg"):
        raise UsageError(f"{args.svg_animated}: --svg-animated writes a .svg")
    from apak.pipeline import render

    written = render(args.stage, size=args.size, frames=args.frames, outlines=args.outlines,
                             meshes=args.meshes, **outputs)
    for what, where in written.items():
        print(f"{what}: {where}")
    return 0


def _write_json_atomically(data: dict, path: str) -> None:
    from apak_scene.atomic import write_text_atomic

    _output_folder_ok(path, "report")
    write_text_atomic(path, json.dumps(data, indent=2))


def cmd_check(args) -> int:
    from apak.pipeline import measure
    from exporters.metrics import broken_bounds, parse_bounds
    from exporters.plots import write_metric_plots

    bounds = {}
    if args.fail_on is not None:
        try:
            bounds = parse_bounds(args.fail_on)
        except ValueError as exc:
            # Before the stage is read: a mistyped gate fails at once, not after the measuring.
            raise UsageError(f"--fail-on: {exc}") from None
    mujoco = False
    if args.mujoco:
        from solver.mujoco_reference import mujoco_overlaps

        mujoco = mujoco_overlaps
    report = measure(args.stage, mujoco=mujoco)
    if args.json:
        _write_json_atomically(report, args.json)
    if args.plots:
        write_metric_plots(report, args.plots)
    if args.export_mjcf:
        from exporters.usd_stage import read_packed_stage
        from solver.mujoco_reference import export_mjcf

        index, target = int(args.export_mjcf[0]), args.export_mjcf[1]
        container, frames, _ = read_packed_stage(args.stage)
        if not 0 <= index < len(frames):
            raise UsageError(f"--export-mjcf: frame {index} is not in 0..{len(frames) - 1}")
        _output_folder_ok(target, "MJCF file")
        export_mjcf(frames[index], target, container=container)

    def number(value, spec=".3f") -> str:
        # None: not measured (a loop error of frames that do not loop, evenness with no free space).
        return "n/a" if value is None else format(value, spec)

    print(f"{args.stage}: {report['frames']} frames, {report['elements']} elements")
    for name in ("coverage", "overlap", "containment"):
        m = report[name]
        print(f"  {name:<12} mean {m['mean']:.4f}  min {m['min']:.4f}  max {m['max']:.4f}")
    crossing, size = report["crossing"], report["size_steadiness"]
    worst = crossing["worst"]
    print(f"  crossing     max {crossing['max']:.4f}"
          + (f" ({worst['a']} / {worst['b']}, frame {worst['frame']})" if worst else "")
          + f"  frames over {crossing['threshold']:.0%}: {crossing['frames_over']} of {report['frames']}")
    print(f"  size         steadiness median {number(size['median'])}  max {number(size['max'])}"
          + (f" ({size['worst']})" if size["worst"] is not None else ""))
    print(f"  evenness     cv mean {number(report['evenness']['cv']['mean'])}")
    coherence = report["temporal_coherence"]
    print(f"  temporal     acceleration {number(coherence['acceleration']['mean'])} L/s^2, "
          f"shape change {number(coherence['shape_change']['mean'])} L/s")
    print(f"  loop error   {number(report['loop_error']['value'], '.5f')} ({report['loop_error']['method']})")
    if args.mujoco and "mujoco" in report:
        m = report["mujoco"]
        print(f"  mujoco       agreement with polygon overlaps {m['agreement']} on frames {m['frames']}")
    broken = broken_bounds(report, bounds)
    for b in broken:
        where = f" ({b['where']})" if b["where"] else ""
        print(f"  FAILED {b['name']}: {number(b['value'], '.4g')} {'>' if b['kind'] == 'max' else '<'} "
              f"bound {b['bound']:g}{where}")
    if bounds and not broken:
        print(f"  fail-on      all {len(bounds)} bounds kept")
    return 1 if broken else 0


def cmd_sweep(args) -> int:
    from apak.sweep import parse_seeds, parse_set, run_sweep

    rows = run_sweep(args.scene, [parse_set(text) for text in args.sets],
                     parse_seeds(args.seeds) if args.seeds else None, args.out, address=args.address,
                     workers=args.workers, progress=not args.quiet)
    failed = [r for r in rows if r.get("status") != "done"]
    print(f"{args.out}: {len(rows) - len(failed)} of {len(rows)} variants done; table in "
          f"{os.path.join(args.out, 'summary.md')}")
    return 1 if failed else 0


def cmd_import_svg(args) -> int:
    from apak_scene.author import write_scene
    from apak_scene.mask_import import read_mask_container
    from apak_scene.scene import Options, Scene
    from apak_scene.svg import read_svg_container, read_svg_element

    _output_folder_ok(args.output, "scene")
    elements = [read_svg_element(p) for p in args.elements]
    names = [e.name for e in elements]
    if len(set(names)) != len(names):
        raise UsageError("import-svg: two element files give the same element name: " + ", ".join(names))
    if args.container.lower().endswith(".svg"):
        container = read_svg_container(args.container)
    else:
        container = read_mask_container(args.container)
    scene = Scene(path="", container=container, library=elements, guides=[], options=Options())
    write_scene(scene, args.output)
    print(f"{args.output}: {len(elements)} elements, container from {args.container}")
    return 0


def cmd_demo(args) -> int:
    from apak_scene.author import write_scene
    from apak_scene.examples import demo_scene

    out = os.path.abspath(args.out)
    os.makedirs(out, exist_ok=True)
    scene = demo_scene()
    scene_path = os.path.join(out, "demo_scene.usda")
    write_scene(scene, scene_path)
    scene = _load(scene_path)
    stage = os.path.join(out, "demo_packed.usda")
    pack_args = argparse.Namespace(device=args.device, seed=None, max_iterations=None, checkpoint=None,
                                   checkpoint_every=0, resume=None, quiet=args.quiet)
    outputs = dict(png=os.path.join(out, "frames"), gif=os.path.join(out, "demo.gif"),
                   mp4=os.path.join(out, "demo.mp4"), strip=os.path.join(out, "demo_strip.png"), size=args.size)
    result = run_pack(scene, stage, pack_args, render_outputs=outputs)
    if result is None:
        return EXIT_INTERRUPTED
    written = result.rendered
    print(f"scene: {scene_path}\npacked stage: {stage}")
    for what, where in written.items():
        print(f"{what}: {where}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="apak", description="Pack animated 2D elements into a container (AnimationPak).")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("validate", help="check scenes and print a summary")
    p.add_argument("scenes", nargs="+", metavar="SCENE.usda")
    p.set_defaults(run=cmd_validate)

    p = sub.add_parser("stats", help="model sizes without simulating")
    p.add_argument("scene", metavar="SCENE.usda")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(run=cmd_stats)

    def pack_options(p):
        p.add_argument("--device", default=None, help="cpu or cuda (default: the scene's apak:option:device)")
        p.add_argument("--seed", type=int, default=None)
        p.add_argument("--max-iterations", type=int, default=None)
        p.add_argument("--checkpoint", default=None, metavar="PATH", help="default: OUT.checkpoint.npz")
        p.add_argument("--checkpoint-every", type=int, default=0, metavar="N")
        p.add_argument("--resume", default=None, metavar="PATH")
        p.add_argument("--threads", type=int, default=None, metavar="N",
                       help="CPU threads each solver kernel is split over on the cpu device; the result is the "
                            "same for every N (default: the CPUs this process may use)")
        p.add_argument("--quiet", action="store_true")

    p = sub.add_parser("pack", help="simulate and write the packed stage")
    p.add_argument("scene", metavar="SCENE.usda")
    p.add_argument("-o", "--output", required=True, metavar="OUT.usda")
    p.add_argument("--slices", type=int, default=None)
    p.add_argument("--frames", type=int, default=None)
    p.add_argument("--render", default=None, metavar="DIR", help="also write PNG frames to DIR")
    p.add_argument("--size", type=int, default=512)
    p.add_argument("--method", default="animationpak", choices=["animationpak", "static", "rigid", "cavd"],
                   help="the paper's method, or a baseline it compares with")
    pack_options(p)
    p.set_defaults(run=cmd_pack)

    p = sub.add_parser("render", help="images, video and SVG from a packed stage")
    p.add_argument("stage", metavar="OUT.usda")
    p.add_argument("--png", metavar="DIR")
    p.add_argument("--exr", metavar="DIR")
    p.add_argument("--svg", metavar="DIR")
    p.add_argument("--gif", metavar="FILE")
    p.add_argument("--mp4", metavar="FILE")
    p.add_argument("--svg-animated", metavar="FILE.svg", help="the whole animation in one SVG, animated by SMIL")
    p.add_argument("--lottie", metavar="FILE.json", help="the whole animation as a Lottie (bodymovin) JSON file")
    p.add_argument("--strip", metavar="FILE", help="four evenly spaced frames side by side in one PNG")
    p.add_argument("--envelopes", metavar="FILE", help="the spacetime envelopes as a .glb or .ply mesh")
    p.add_argument("--spacetime", metavar="FILE", help="a PNG picture of the spacetime tubes (the paper's Fig. 5)")
    p.add_argument("--size", type=int, default=512, metavar="PX")
    p.add_argument("--frames", type=int, default=None, metavar="N", help="render N evenly spaced frames")
    p.add_argument("--outlines", action="store_true", help="stroke element silhouettes")
    p.add_argument("--meshes", action="store_true",
                   help="draw each frame's simulated slice meshes over the artwork (PNG, EXR, GIF, MP4, strip)")
    p.set_defaults(run=cmd_render)

    p = sub.add_parser("check", help="packing-quality metrics of a packed stage")
    p.add_argument("stage", metavar="OUT.usda")
    p.add_argument("--json", metavar="FILE")
    p.add_argument("--plots", metavar="DIR")
    p.add_argument("--mujoco", action="store_true", help="also check contacts with MuJoCo on a few frames")
    p.add_argument("--export-mjcf", nargs=2, metavar=("FRAME", "FILE"), help="write one frame as MJCF")
    p.add_argument("--fail-on", default=None, metavar="NAME=BOUND,...",
                   help="exit 1 when a bound is broken; names: crossing, crossing_frames, overlap, containment "
                        "(upper bounds on the max over frames), size, size_max (median and max size steadiness), "
                        "coverage (a lower bound on the mean), e.g. crossing=0.1,overlap=0.005,size=1.15")
    p.set_defaults(run=cmd_check)

    p = sub.add_parser("sweep", help="pack the cross product of option values and seeds as Ray tasks")
    p.add_argument("scene", metavar="SCENE.usda")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="NAME=V1,V2,...")
    p.add_argument("--seeds", default=None, metavar="A..B")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--address", default=None, help="an existing Ray cluster (default: start a local one)")
    p.add_argument("--workers", type=int, default=None, metavar="N")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(run=cmd_sweep)

    p = sub.add_parser("import-svg", help="make a scene from SVG elements and an SVG or PNG container")
    p.add_argument("elements", nargs="+", metavar="ELEMENT.svg")
    p.add_argument("--container", required=True, metavar="C.svg|C.png")
    p.add_argument("-o", "--output", required=True, metavar="SCENE.usda")
    p.set_defaults(run=cmd_import_svg)

    p = sub.add_parser("demo", help="the built-in example, packed and rendered end to end")
    p.add_argument("--out", default="demo_out", metavar="DIR")
    p.add_argument("--device", default=None)
    p.add_argument("--size", type=int, default=384)
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(run=cmd_demo)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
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
