"""The one pipeline of the front: pack a scene, write the packed stage, render it, measure it.

The CLI's `pack` and `demo`, each sweep variant, the gallery and the benchmarks all run
through `run`, so a packed stage means the same wherever it was made.
"""

from __future__ import annotations

import os
import sys
import tempfile
from collections.abc import Callable, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field


class StageWriteError(Exception):
    """The pack finished but its packed stage could not be written (the run's checkpoint is kept)."""

    def __init__(self, path: str, reason: str):
        super().__init__(f"{path}: the packed stage could not be written ({reason})")
        self.path = path
        self.reason = reason


@dataclass
class PipelineResult:
    packing: object  # solver.result.packing.Packing
    stage: str | None  # the packed stage written, or None when the pack was interrupted
    rendered: dict = field(default_factory=dict)  # what the renderer wrote: output kind -> path
    report: dict | None = None  # `apak check`'s report of the stage, when measured

    @property
    def interrupted(self) -> bool:
        return self.stage is None


# Whether Warp may print its banner, log messages and native notices (`apak --verbose`).
_warp_verbose = False


def show_warp_output(verbose: bool) -> None:
    """Let Warp print (True) or keep it quiet (False, the default) from now on."""
    global _warp_verbose
    _warp_verbose = bool(verbose)
    if "warp" in sys.modules:
        _set_warp_log_level()


def _set_warp_log_level() -> None:
    import warp as wp

    wp.config.log_level = wp.LOG_INFO if _warp_verbose else wp.LOG_ERROR


# The one line Warp's C++ library prints on a machine without an NVIDIA driver. It writes it
# with fprintf(stderr) while `wp.init()` loads the driver, and no Warp setting turns it off.
WARP_DRIVER_NOTICE = "Warp CUDA warning: Could not find or load the NVIDIA CUDA driver"


@contextmanager
def _native_stderr_without(line_start: str):
    """Run the body with file descriptor 2 (what C code writes to) sent to a temporary file, then
    pass on what was written except the lines that begin with `line_start`."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            kept = [
                line
                for line in sink.read().decode("utf-8", "replace").splitlines(keepends=True)
                if not line.startswith(line_start)
            ]
            if kept:
                sys.stderr.write("".join(kept))
                sys.stderr.flush()


def quiet_warp() -> None:
    """Set Warp's output as `show_warp_output` chose and start Warp's runtime: unless verbose,
    its start-up banner, per-module load lines and warnings (log level), and the native CUDA
    driver notice would drown the progress line and the one-line errors. Set here, by the front,
    rather than as a side effect of importing the solver."""
    import warp as wp

    _set_warp_log_level()
    if _warp_verbose:
        wp.init()
        return
    with _native_stderr_without(WARP_DRIVER_NOTICE):
        wp.init()  # a no-op once the runtime has started


def cuda_device_count() -> int:
    """How many CUDA devices Warp finds on this machine (0 without a driver), found quietly."""
    import warp as wp

    quiet_warp()
    return wp.get_cuda_device_count()


def pack_scene(scene, *, progress: Callable | None = None, **pack_options):
    """solver.pack with the front's Warp settings; `pack_options` are solver.pack's keywords
    (device, seed, threads, checkpoint, ...), passed on as they are."""
    from solver.run.loop import pack

    quiet_warp()
    return pack(scene, progress=progress, **pack_options)


def write_stage(packing, out: str, tolerance: float | None = None) -> str:
    """The packed stage of a finished packing, every output frame within `tolerance` of its samples
    (scene units; None: 0.01 % of the container's diagonal), written atomically."""
    from apak_scene.errors import SceneError
    from exporters.usd_stage import write_packed_stage
    from solver.result.frames import frames_from_packing

    try:
        return write_packed_stage(packing, out, frames=frames_from_packing(packing), tolerance=tolerance)
    except (SceneError, OSError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise StageWriteError(out, reason) from None


def render(stage: str, **outputs) -> dict:
    """exporters.render.render_packed_stage: the named outputs (png=DIR, gif=FILE, strip=FILE, size=PX ...)."""
    from exporters.render import render_packed_stage

    return render_packed_stage(stage, **outputs)


def measure(stage: str, **options) -> dict:
    """`apak check`'s report of a packed stage."""
    from exporters.metrics import check_packed_stage

    return check_packed_stage(stage, **options)


def run(
    scene,
    out: str,
    *,
    render_outputs: Mapping | None = None,
    measured: bool = False,
    progress: Callable | None = None,
    tolerance: float | None = None,
    **pack_options,
) -> PipelineResult:
    """Pack `scene` and write its packed stage to `out`, its keys within `tolerance` (`write_stage`);
    then render `render_outputs` from the stage (keywords of exporters.render.render_packed_stage)
    and, with `measured`, check it.

    An interrupted pack writes nothing and returns a result whose `stage` is None."""
    from solver.types import StopReason

    packing = pack_scene(scene, progress=progress, **pack_options)
    if packing.stop_reason == StopReason.INTERRUPTED:
        return PipelineResult(packing, None)
    stage = write_stage(packing, os.fspath(out), tolerance)
    rendered = render(stage, **render_outputs) if render_outputs else {}
    report = measure(stage) if measured else None
    return PipelineResult(packing, stage, rendered, report)
