"""One pack from Blender: the scene written, `apak pack` and `apak check` run, the result imported.

`start_pack` does everything that can fail at once, before any process starts: find apak, read
and write the scene. The job then advances by `tick()` calls: the modal operator's timer callback
interactively, a loop in `wait()` in background mode. Each tick reads what apak said (progress into
scene.apak.progress_text and progress_fraction, which the panel and the status bar show), and when
a process ends starts the next step. Only a finished job changes the scene's content: it imports the
packed stage (result_import) and sets result_path and the figures.

Files go next to the .blend file, in a folder named after it with "_apak" (a temporary folder while
the file is unsaved): SCENE.usda (the scene, which `apak pack` takes from the command line as well),
SCENE_packed_N.usda (the packed stage the imported meshes keep reading; N counts the packs, and a
result's files go when a new result replaces it), SCENE_packed_N.usda.check.json (`apak check`'s
report) and, after a cancel, SCENE_packed_N.usda.checkpoint.npz.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
import time
from dataclasses import dataclass

import bpy

from .apak_process import EXIT_INTERRUPTED, ApakNotFound, ApakRun, find_apak
from .capture import CaptureError, capture_scene
from .result_import import ImportFailed, import_result
from .usda_text import scene_text, usd_identifier

CHECKPOINT_SUFFIX = ".checkpoint.npz"  # apak pack's default checkpoint: OUT + this


class PackError(Exception):
    """A pack that cannot start: one line for the report."""


@dataclass(frozen=True)
class Outcome:
    state: str  # "FINISHED", "CANCELLED" or "FAILED"
    message: str


_active: PackJob | None = None


def active_job() -> PackJob | None:
    """The pack running now, if any: one at a time, whichever scene it packs."""
    return _active


def apak_preference(context: bpy.types.Context) -> str:
    addon = context.preferences.addons.get(__package__)
    preferences = addon.preferences if addon is not None else None
    return preferences.apak_executable if preferences is not None else ""


def output_folder() -> str:
    if bpy.data.filepath:
        stem = os.path.splitext(os.path.basename(bpy.data.filepath))[0]
        return os.path.join(os.path.dirname(bpy.data.filepath), f"{stem}_apak")
    return os.path.join(tempfile.gettempdir(), "animationpak")


def _write_text(path: str, text: str) -> None:
    """Whole or not at all: a half-written scene must not be packed."""
    partial = path + ".partial"
    with open(partial, "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(partial, path)


def _new_packed_path(folder: str, name: str) -> str:
    """SCENE_packed_N.usda, N one more than any there: Blender's USD keeps a stage it has read open
    by its path, so a new result written over the old file would import as the old one."""
    pattern = re.compile(rf"{re.escape(name)}_packed_(\d+)\.usda$")
    taken = [int(m[1]) for m in map(pattern.match, os.listdir(folder)) if m]
    return os.path.join(folder, f"{name}_packed_{max(taken, default=0) + 1}.usda")


def start_pack(context: bpy.types.Context, resume: bool) -> PackJob:
    """Start a pack of the context's scene (`resume`: continue the cancelled one from its checkpoint)."""
    global _active
    if _active is not None:
        raise PackError("a pack is already running: wait for it or cancel it")
    try:
        apak = find_apak(apak_preference(context))
    except ApakNotFound as exc:
        raise PackError(str(exc)) from None
    settings = context.scene.apak
    if resume:
        checkpoint = settings.checkpoint_path
        if not checkpoint or not os.path.exists(checkpoint) or not os.path.exists(settings.checkpoint_scene_path):
            raise PackError("nothing to resume: no cancelled pack left a checkpoint")
        scene_file, preset = settings.checkpoint_scene_path, settings.checkpoint_preset
        packed = checkpoint[: -len(CHECKPOINT_SUFFIX)]
        extra = ["--resume", checkpoint]
        frames = _written_range(scene_file)
    else:
        try:
            spec = capture_scene(context, settings)
        except CaptureError as exc:
            raise PackError(str(exc)) from None
        folder = output_folder()
        name = usd_identifier(context.scene.name, set())
        try:
            os.makedirs(folder, exist_ok=True)
            scene_file, packed = os.path.join(folder, f"{name}.usda"), _new_packed_path(folder, name)
            _write_text(scene_file, scene_text(spec))
        except OSError as exc:
            raise PackError(f"{exc.filename or folder}: {exc.strerror or exc}") from None
        # A fresh pack starts over: the cancelled run's checkpoint would not match its new scene file.
        if settings.checkpoint_path and os.path.exists(settings.checkpoint_path):
            os.unlink(settings.checkpoint_path)
        settings.checkpoint_path = settings.checkpoint_scene_path = ""
        preset, extra, frames = settings.preset, [], (spec.frame_start, spec.frame_end)
    argv = [apak, "pack", scene_file, "-o", packed, "--preset", preset.lower(), *extra]
    _active = PackJob(context.scene, apak, scene_file, packed, preset, frames, argv)
    return _active


def _written_range(scene_file: str) -> tuple[int, int]:
    """The frame range a scene file written by usda_text spans (its start and end time codes)."""
    with open(scene_file, encoding="utf-8") as f:
        head = f.read(2048)
    return tuple(int(re.search(rf"{name}TimeCode = (-?\d+)", head)[1]) for name in ("start", "end"))


class PackJob:
    def __init__(self, scene, apak: str, scene_file: str, packed: str, preset: str, frames: tuple[int, int], argv):
        self.scene_name = scene.name
        self.apak, self.scene_file, self.packed, self.preset = apak, scene_file, packed, preset
        self.frames = frames  # the animation's frame range the scene file was written from
        self.report_path = packed + ".check.json"
        self.pack = ApakRun(argv)
        self.check: ApakRun | None = None
        self.outcome: Outcome | None = None
        scene.apak.progress_text, scene.apak.progress_fraction = "starting apak", 0.0

    @property
    def settings(self):
        return bpy.data.scenes[self.scene_name].apak

    def status_line(self) -> str:
        return f"AnimationPak: {self.settings.progress_text}"

    def cancel(self) -> None:
        """Stop the pack (it writes its checkpoint) or the measuring after it."""
        (self.check or self.pack).cancel()

    def tick(self, context: bpy.types.Context) -> Outcome | None:
        """Advance the job; its outcome once it has ended, None while it runs."""
        if self.outcome is not None:
            return self.outcome
        if self.check is None:
            status = self.pack.poll()
            progress = self.pack.progress
            if progress is not None:
                self.settings.progress_text = progress.text()
                self.settings.progress_fraction = progress.iteration / max(progress.max_iterations, 1)
            if status is None:
                return None
            if status == 0:
                self.check = ApakRun([self.apak, "check", self.packed, "--json", self.report_path, "--quiet"])
                self.settings.progress_text, self.settings.progress_fraction = "measuring the packing", 1.0
                return None
            return self._end(self._stopped(status))
        status = self.check.poll()
        if status is None:
            return None
        if self.check.cancelled:
            return self._end(Outcome("CANCELLED", f"cancelled while measuring; the packed stage is {self.packed}"))
        if status != 0:
            return self._end(Outcome("FAILED", f"apak check failed: {self.check.error()}"))
        return self._end(self._finish(context))

    def _stopped(self, status: int) -> Outcome:
        """The outcome of a pack that did not finish."""
        checkpoint = self.packed + CHECKPOINT_SUFFIX
        if not self.pack.cancelled:
            return Outcome("FAILED", f"apak pack failed: {self.pack.error()}")
        if status == EXIT_INTERRUPTED and os.path.exists(checkpoint):
            settings = self.settings
            settings.checkpoint_path, settings.checkpoint_scene_path = checkpoint, self.scene_file
            settings.checkpoint_preset = self.preset
            at = f" at iteration {self.pack.progress.iteration}" if self.pack.progress else ""
            return Outcome("CANCELLED", f"pack cancelled{at}: Resume continues from {checkpoint}")
        # SIGTERM before the run loop began (loading, building the model) ends apak at once.
        return Outcome("CANCELLED", "pack cancelled before its first iteration: nothing to resume")

    def _finish(self, context: bpy.types.Context) -> Outcome:
        try:
            with open(self.report_path, encoding="utf-8") as f:
                report = json.load(f)
            import_result(context, self.packed)
        except (OSError, ValueError, ImportFailed) as exc:
            return Outcome("FAILED", f"the packed stage {self.packed} could not be read back: {exc}")
        seconds = self.pack.pack_seconds()
        settings = self.settings
        self._remove_replaced(settings.result_path)
        settings.result_path = self.packed
        settings.result_elements = report["elements"]
        settings.result_coverage = report["coverage"]["mean"]
        settings.result_crossing = report["crossing"]["max"]
        settings.result_seconds = seconds or 0.0
        settings.checkpoint_path = settings.checkpoint_scene_path = ""
        settings.animation_frames = self.frames  # the import set the scene's range to the loop
        return Outcome(
            "FINISHED",
            f"packed {settings.result_elements} elements in {settings.result_seconds:.1f} s: coverage "
            f"{settings.result_coverage:.3f}, worst crossing {settings.result_crossing:.4f}",
        )

    def _remove_replaced(self, previous: str) -> None:
        """The files of the result this one replaced, where this extension wrote them: nothing
        imported reads them any more."""
        if not previous or os.path.dirname(previous) != os.path.dirname(self.packed) or previous == self.packed:
            return
        for path in (previous, previous + ".check.json"):
            if os.path.exists(path):
                os.unlink(path)

    def _end(self, outcome: Outcome) -> Outcome:
        global _active
        self.outcome = outcome
        self.settings.progress_text, self.settings.progress_fraction = "", 0.0
        if _active is self:
            _active = None
        return outcome

    def wait(self, context: bpy.types.Context, interval: float = 0.1) -> Outcome:
        """Block until the job ends (background mode, or wait=True)."""
        while (outcome := self.tick(context)) is None:
            time.sleep(interval)
        return outcome
