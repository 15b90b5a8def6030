"""The optional MuJoCo cross-check: MuJoCo's overlapping pairs beside the polygon overlaps."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from solver.result.frames import ContainerShape, Frame, element_keys

from .values import _f, _stats

DEFAULT_MUJOCO_FRAMES = 8


def _pick_frames(count: int, which) -> list[int]:
    if which is None:
        which = DEFAULT_MUJOCO_FRAMES
    if isinstance(which, (int, np.integer)) and not isinstance(which, bool):
        n = max(1, min(int(which), count))
        return sorted({int(round(v)) for v in np.linspace(0, count - 1, n)})
    return sorted({int(k) for k in which if 0 <= int(k) < count})


def mujoco_check(
    container: ContainerShape, frames: Sequence[Frame], report: dict, which=None, overlaps: Callable | None = None
) -> dict:
    """MuJoCo's overlapping pairs beside the polygon overlaps of the report, on some frames.

    which: frame indices, or a count of evenly spaced frames (default 8). overlaps: the
    function `(frame, container=...) -> {pairs, timing_ms, ...}`; by default
    `solver.analysis.mujoco_reference.mujoco_overlaps`, imported here only, lazily, as the one optional
    reference check.

    Returns {frames: [{frame, time, mujoco_pairs: [{a, b, depth}], polygon_pairs: [{a, b, area}],
    only_mujoco, only_polygon, agreement, max_depth, collision_ms, total_ms}], agreement
    {mean, min, max} (|both| / |union|, 1 when both empty), max_depth (scene units), total_ms}.
    """
    if overlaps is None:
        from solver.analysis.mujoco_reference import mujoco_overlaps as overlaps  # the optional reference, lazily
    names = element_keys([e.name for e in frames[0].elements])
    rows = []
    for k in _pick_frames(len(frames), which):
        result = overlaps(frames[k], container=container)
        mj = {(min(p["ia"], p["ib"]), max(p["ia"], p["ib"])): p["depth"] for p in result["pairs"]}
        # Overlaps thinner than MuJoCo's touching tolerance are touching on both sides.
        min_area = float(result.get("tolerance", 0.0)) ** 2
        poly = {(p["ia"], p["ib"]): p["area"] for p in report["overlap"]["pairs_per_frame"][k] if p["area"] > min_area}
        union = set(mj) | set(poly)
        t = result.get("timing_ms", {})
        rows.append(
            {
                "frame": k,
                "time": float(frames[k].time),
                "mujoco_pairs": [{"a": names[i], "b": names[j], "depth": d} for (i, j), d in sorted(mj.items())],
                "polygon_pairs": [{"a": names[i], "b": names[j], "area": v} for (i, j), v in sorted(poly.items())],
                "only_mujoco": [[names[i], names[j]] for i, j in sorted(set(mj) - set(poly))],
                "only_polygon": [[names[i], names[j]] for i, j in sorted(set(poly) - set(mj))],
                "agreement": 1.0 if not union else len(set(mj) & set(poly)) / len(union),
                "max_depth": float(result.get("max_depth", 0.0)),
                "collision_ms": _f(t.get("collision")),
                "total_ms": _f(sum(v for v in t.values() if v is not None)),
            }
        )
    return {
        "frames": rows,
        "agreement": _stats([r["agreement"] for r in rows]),
        "max_depth": max((r["max_depth"] for r in rows), default=0.0),
        "total_ms": float(sum(r["total_ms"] or 0.0 for r in rows)),
    }
