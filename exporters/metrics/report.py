"""The report of a list of frames (`check_frames`) and of a packed stage (`check_packed_stage`)."""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence

import numpy as np
import shapely

from apak_scene.errors import SceneError
from exporters.container import is_animated, shape_at
from solver.result.frames import ContainerShape, Frame, element_keys

from .crosscheck import mujoco_check
from .loops import loop_error, loop_partners, slice_loop_error
from .motion import guide_distances, temporal_coherence
from .shapes import DEFAULT_EVENNESS_SPACING, _crossing_section, _evenness_grid, _measure_areas, container_polygon
from .sizes import deformation, size_steadiness
from .values import _as_array, _stats, _summary

SLICE_TIME_TOLERANCE = 1.0e-6


class _Reporting(Sequence):
    """Frames that call progress(what, done, total) as a loop over them finishes each one: the
    per-frame measuring is most of a check, and it only loops over its frames."""

    def __init__(self, frames: Sequence[Frame], progress: Callable[[str, int, int], None], what: str):
        self.frames, self.progress, self.what = frames, progress, what

    def __len__(self) -> int:
        return len(self.frames)

    def __getitem__(self, k):
        return self.frames[k]

    def __iter__(self):
        for k, frame in enumerate(self.frames):
            yield frame
            self.progress(self.what, k + 1, len(self.frames))


def _check_consistent(frames: Sequence[Frame]) -> None:
    if not frames:
        raise ValueError("there are no frames to measure")
    count = len(frames[0].elements)
    for frame in frames:
        if len(frame.elements) != count:
            raise ValueError(f"frame {frame.index} has {len(frame.elements)} elements, frame 0 has {count}")


def slice_frame_indices(frames: Sequence[Frame], info: Mapping | None) -> list[int] | None:
    """The frames that sit at slice times, from info["provenance"]: "sliceTimes" (list of t), or
    options.slices = n_s giving t = j / (n_s - 1). None when the provenance says neither."""
    provenance = (info or {}).get("provenance") or {}
    times = provenance.get("sliceTimes")
    if times is None:
        options = provenance.get("options") or {}
        n_s = options.get("slices")
        if isinstance(n_s, (int, float)) and n_s >= 2:
            times = np.arange(int(n_s)) / (int(n_s) - 1)
    if times is None:
        return None
    times = _as_array(times).reshape(-1)
    return [
        k for k, f in enumerate(frames) if len(times) and float(np.min(np.abs(times - f.time))) <= SLICE_TIME_TOLERANCE
    ]


def check_frames(
    container: ContainerShape,
    frames: list[Frame],
    info: dict | None = None,
    slice_frames: Sequence[int] | None = None,
    *,
    closing_frame: Frame | None = None,
    evenness_spacing: float = DEFAULT_EVENNESS_SPACING,
    progress: Callable[[str, int, int], None] | None = None,
) -> dict:
    """The packing-quality report of `frames` in `container` (the schema is the package doc of
    `exporters.metrics`).

    info: {fps, loop, provenance} as `read_packed_stage` returns it (fps defaults to 30, loop
    to provenance["loop"] or False). slice_frames: the indices of frames that sit at slice
    times, for overlap at slices versus in between; by default from the provenance
    (`slice_frame_indices`), else every frame counts as a slice frame. closing_frame: the
    packing cut at t = 1, for an exact loop error. progress: called as progress("measuring
    frames", done, frames) as each frame's areas are measured.
    """
    frames = list(frames)
    _check_consistent(frames)
    info = dict(info or {})
    provenance = info.get("provenance") or {}
    fps = float(info.get("fps") or provenance.get("framesPerSecond") or 30.0)
    loop = bool(info.get("loop", provenance.get("loop", False)))
    boxes = _frame_containers(container, frames)
    area = float(boxes[0].area)
    lo_x, lo_y, hi_x, hi_y = shapely.total_bounds(boxes)
    scale = float(max(hi_x - lo_x, hi_y - lo_y))
    names = element_keys([e.name for e in frames[0].elements])
    spacing = float(evenness_spacing) * scale
    if is_animated(container):
        grids = [_evenness_grid(box, spacing) for box in boxes]
    else:
        grids = [_evenness_grid(boxes[0], spacing)] * len(frames)
    measured = frames if progress is None else _Reporting(frames, progress, "measuring frames")
    figures = _measure_areas(measured, names, boxes, grids)

    if loop or closing_frame is not None:
        partners, partners_from = loop_partners(frames, names, info, closing_frame)
    else:
        partners, partners_from = list(range(len(names))), "none"
    at_slices = list(slice_frames) if slice_frames is not None else slice_frame_indices(frames, info)
    if at_slices is None:
        at_slices = list(range(len(frames)))
    at_slices = sorted({int(k) for k in at_slices if 0 <= int(k) < len(frames)})
    between = [k for k in range(len(frames)) if k not in set(at_slices)]

    report = {
        "frames": len(frames),
        "elements": len(names),
        "container_area": area,
        "container_areas": _summary(figures.container_areas),
        "container_size": scale,
        "fps": fps,
        "loop": loop,
        "times": [float(f.time) for f in frames],
        "coverage": _summary(figures.coverage),
        "overlap": {
            **_summary(figures.overlap),
            "worst_pair": figures.worst_pair,
            "slices": {"frames": at_slices, **_stats([figures.overlap[k] for k in at_slices])},
            "between": {"count": len(between), **_stats([figures.overlap[k] for k in between])} if between else None,
            "pairs_per_frame": figures.pairs_per_frame,
        },
        "containment": {**_summary(figures.containment), "worst_element": figures.worst_out},
        "outside": {**_summary(figures.outside), "worst": figures.worst_outside},
        "crossing": _crossing_section(figures.crossing, figures.worst_crossing),
        "size_steadiness": size_steadiness(frames, names, info, figures.shape_areas),
        "evenness": {
            "mean": _summary(figures.even_mean),
            "cv": _summary(figures.even_cv),
            "mean_relative": _summary([None if v is None else v / scale for v in figures.even_mean]),
            "spacing": float(evenness_spacing) * scale,
            "points_per_frame": figures.even_points,
        },
        "temporal_coherence": temporal_coherence(frames, names, scale, fps, loop, figures.centroids, partners),
        "deformation": deformation(frames, names, info, scale),
        "guides": guide_distances(frames, names, info, scale, partners),
        "loop_error": {
            **loop_error(frames, scale, loop, closing_frame, partners),
            "partners": {names[k]: names[j] for k, j in enumerate(partners) if j != k},
            "partners_from": partners_from,
        },
    }
    return report


def _frame_containers(container: ContainerShape, frames: Sequence[Frame]) -> list:
    """The container polygon each frame is measured against: the container at the frame's time
    (one polygon for every frame when it is static). ValueError when one has no area."""
    if is_animated(container):
        boxes = [container_polygon(shape_at(container, frame.time)) for frame in frames]
    else:
        boxes = [container_polygon(container)] * len(frames)
    for frame, box in zip(frames, boxes):
        if not box.area > 0.0:
            at = f" at frame {frame.index} (t = {frame.time:.4g})" if is_animated(container) else ""
            raise ValueError(f"the container has no area{at}")
    return boxes


def _stage_loop_error(file: str, frames: Sequence[Frame], report: dict) -> dict | None:
    """The slice-exact loop error of a packed stage, or None when its Spacetime prims do not allow it."""
    from exporters.usd_stage import read_spacetime  # lazily: check_frames needs no USD

    try:
        _, slices = read_spacetime(file)
    except SceneError:
        return None
    names = element_keys([e.name for e in frames[0].elements])
    if [e.name for e in slices] != [e.name for e in frames[0].elements]:
        return None
    index = {n: k for k, n in enumerate(names)}
    told = report["loop_error"].get("partners_from") == "provenance"
    partners = [index.get(report["loop_error"]["partners"].get(n, n), k) for k, n in enumerate(names)] if told else None
    exact = slice_loop_error(slices, report["container_size"], partners)
    if exact is None:
        return None
    found = exact.pop("partner_indices")
    return {
        **exact,
        "partners": {names[k]: names[j] for k, j in enumerate(found) if j != k},
        "partners_from": "provenance" if told else "matched",
    }


def check_packed_stage(
    path,
    mujoco: bool | Callable = False,
    mujoco_frames=None,
    progress: Callable[[str, int, int], None] | None = None,
    **options,
) -> dict:
    """The report of a packed stage (read with `exporters.usd_stage.read_packed_stage`).

    Adds "file" (the absolute path), and with `mujoco` a "mujoco" section (`mujoco_check`:
    MuJoCo's overlapping pairs against the polygon overlaps, on `mujoco_frames`: indices, or
    a count of evenly spaced frames, default 8). `mujoco` may also be the overlap function to
    use. `progress` is called as progress(what, done, total) (see `check_frames`; and
    ("mujoco", 0, 1) before the MuJoCo check). Other keyword options go to `check_frames`.
    """
    from exporters.usd_stage import read_packed_stage  # lazily: check_frames needs no USD

    file = os.path.abspath(os.fspath(path))
    container, frames, info = read_packed_stage(file)
    report = {"file": file, **check_frames(container, frames, info, progress=progress, **options)}
    if report["loop"] and options.get("closing_frame") is None:
        report["loop_error"] = _stage_loop_error(file, frames, report) or report["loop_error"]
    if mujoco:
        if progress is not None:
            progress("mujoco", 0, 1)
        report["mujoco"] = mujoco_check(
            container, frames, report, mujoco_frames, overlaps=mujoco if callable(mujoco) else None
        )
    return report
