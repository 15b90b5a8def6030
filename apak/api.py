"""The public Python API: load or build a scene, pack it, save, render and check the result.

    import apak
    packing = apak.pack("examples/demo.usda", slices=16, max_iterations=2000)
    apak.save(packing, "demo_packed.usda")
    apak.render("demo_packed.usda", strip="demo_strip.png", size=256)
    report = apak.check("demo_packed.usda")

Each call is one step of the front's pipeline (apak.pipeline), the same the CLI runs. The
solver and the exporters are imported on first use, so `import apak` stays quick.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import fields, replace


def load(path):
    """The Scene a USD scene file describes (apak_scene.load.load): SceneError on a bad file."""
    from apak_scene.load import load as load_scene

    return load_scene(os.fspath(path))


class OptionAdjusted(UserWarning):
    """An override left another option of the scene invalid, and `with_options` changed that
    one to fit; the warning's text says what changed."""


def _fit_coarse_slices(options):
    """`options` with coarse_slices turned off (0) where it is not below `slices`, and the note
    that says so (None when nothing changed).

    A scene's coarse stage (coarseSlices) is sized for its own slice count; a smaller slice
    count asked for afterwards (`--slices 8` on a scene with coarseSlices 10) leaves no room
    for it. Off rather than shrunk: at so few slices the coarse stage saves little, and a
    shrunk one would be a stage the scene's author never chose."""
    if options.slices > 1 and options.coarse_slices >= options.slices:
        note = (
            f"slices {options.slices} leaves no room for the scene's coarse stage of {options.coarse_slices} "
            f"slices (coarseSlices must be below slices): packing without it (coarseSlices 0)"
        )
        return replace(options, coarse_slices=0), note
    return options, None


def with_options(scene, **overrides):
    """`scene` with some Options fields replaced (snake_case names: slices=16, k_repulsion=8, ...),
    checked as the loader checks a file's options.

    A `slices` override too small for the scene's coarse stage turns the coarse stage off
    (coarse_slices=0), with an OptionAdjusted warning, unless coarse_slices is overridden too
    (then both are checked as given)."""
    from apak_scene.load import check_options
    from apak_scene.scene import Options

    known = {f.name for f in fields(Options)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise TypeError(f"unknown option(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}")
    if not overrides:
        return scene
    options, note = replace(scene.options, **overrides), None
    if "slices" in overrides and "coarse_slices" not in overrides:
        options, note = _fit_coarse_slices(options)
    scene = replace(scene, options=options)
    check_options(scene.options, file=scene.path, prim=scene.settings_prim)
    if note:
        warnings.warn(note, OptionAdjusted, stacklevel=2)
    return scene


def pack(
    scene_or_path,
    *,
    device: str | None = None,
    method: str = "animationpak",
    progress=None,
    checkpoint: str | None = None,
    checkpoint_every: int = 0,
    resume: str | None = None,
    threads: int | None = None,
    **overrides,
):
    """Pack a Scene (or the scene file at a path) and return the solver's Packing.

    `overrides` are Options fields; `progress` is called with a solver Progress every few
    iterations (apak.progress.ProgressLine prints them); with `checkpoint`, Ctrl-C leaves a
    checkpoint that `resume` continues from. `threads` splits the solver's kernels over that many
    CPU threads on the cpu device (default: the CPUs this process may use); the packing is the
    same for every count."""
    from apak.pipeline import pack_scene

    scene = scene_or_path if hasattr(scene_or_path, "options") else load(scene_or_path)
    return pack_scene(
        with_options(scene, **overrides),
        device=device,
        method=method,
        progress=progress,
        checkpoint=checkpoint,
        checkpoint_every=checkpoint_every,
        resume=resume,
        threads=threads,
    )


def save(packing, path, tolerance: float | None = None) -> str:
    """Write a Packing as a packed USD stage (its output frames as time samples, a key wherever
    linear interpolation would move a point by more than `tolerance`, scene units, by default
    0.01 % of the container's diagonal; 0 keeps every frame); returns its path. The file appears
    whole or not at all."""
    from apak.pipeline import write_stage

    return write_stage(packing, os.fspath(path), tolerance)


def render(stage_path, **outputs) -> dict:
    """Pictures, video and SVG of a packed stage: png=DIR, exr=DIR, svg=DIR, gif=FILE, mp4=FILE,
    strip=FILE, envelopes=FILE, spacetime=FILE, lottie=FILE, svg_animated=FILE, size=PX, frames=N,
    outlines=, meshes=, tolerance= (scene units, the key reduction's bound for Lottie and animated SVG); and
    progress=, called as progress(what, done, total) along the way (apak.progress.WorkLine
    prints it). Returns what was written, by kind."""
    from apak.pipeline import render as render_stage

    return render_stage(os.fspath(stage_path), **outputs)


def check(stage_path, *, fail_on: str | None = None, mujoco: bool = False, progress=None) -> dict:
    """`apak check`'s report of a packed stage. With `fail_on` ("crossing=0.1,size=1.15", as the
    CLI's --fail-on), the report's "broken" lists the bounds the packing breaks. `progress` is
    called as progress(what, done, total) while the frames are measured."""
    from apak.pipeline import measure
    from exporters.metrics import broken_bounds, parse_bounds

    bounds = parse_bounds(fail_on) if fail_on else {}
    options = {"progress": progress}
    if mujoco:
        from solver.analysis.mujoco_reference import mujoco_overlaps

        options["mujoco"] = mujoco_overlaps
    report = measure(os.fspath(stage_path), **options)
    if bounds:
        report["broken"] = broken_bounds(report, bounds)
    return report
