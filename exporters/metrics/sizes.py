"""How steady each element's size stays, and how much its shape deforms, over the frames."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from solver.result.frames import Frame

from .values import _as_array, _f, _provenance_mapping, _stats


def _ratio(values) -> float | None:
    """max / min of areas; None when there are none, or one is not finite or not positive."""
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    if not len(v) or not np.all(np.isfinite(v)) or float(v.min()) <= 0.0:
        return None
    return float(v.max() / v.min())


def _scripted_ratio(entry) -> float | None:
    """The ratio of a scriptedArea entry; None (a static script) for a missing or unreadable one."""
    if entry is None:
        return None
    try:
        return _ratio(_as_array(entry))
    except (TypeError, ValueError):  # hand-edited provenance: judge the element as static
        return None


def size_steadiness(frames: Sequence[Frame], names: Sequence[str], info: Mapping | None, areas: np.ndarray) -> dict:
    """How much each element's size swings over the frames beyond what its script does.

    areas: (frames, elements) shape areas. packed_ratio = max / min of the element's areas;
    scripted_ratio = max / min of info["provenance"]["scriptedArea"][name] (the element's
    scripted animation alone, at growth 1), or 1 without a usable entry (a static script);
    steadiness = packed_ratio / scripted_ratio, so a star that pulses by its script scores 1.
    """
    table = _provenance_mapping(info, "scriptedArea")
    elements = {}
    for k, name in enumerate(names):
        original = frames[0].elements[k].name
        scripted = _scripted_ratio(table.get(name, table.get(original)))
        packed = _ratio(areas[:, k])
        elements[name] = {
            "packed_ratio": packed,
            "scripted_ratio": 1.0 if scripted is None else scripted,
            "steadiness": None if packed is None else packed / (1.0 if scripted is None else scripted),
            "scripted_from": "static" if scripted is None else "provenance",
        }
    measured = {n: v["steadiness"] for n, v in elements.items() if v["steadiness"] is not None}
    return {
        "elements": elements,
        "median": float(np.median(list(measured.values()))) if measured else None,
        "max": max(measured.values()) if measured else None,
        "worst": max(measured, key=measured.get) if measured else None,
        "per_frame_area": {name: [float(a) for a in areas[:, k]] for k, name in enumerate(names)},
    }


def _edges(faces: np.ndarray) -> np.ndarray:
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if not len(faces):
        return np.zeros((0, 2), np.int64)
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    return np.unique(np.sort(e, axis=1), axis=0)


def deformation(frames: Sequence[Frame], names: Sequence[str], info: Mapping | None, scale: float) -> dict:
    """Relative edge-length change of each element's Fill mesh against a reference shape.

    Reference: info["provenance"]["restFill"][name] when present, either one (P, 2) list of
    rest fill points or one per frame (frames, P, 2); otherwise the element's own first frame.
    At frame k, with r_e = l_e / l_ref,e for every edge e of the fill mesh (edges shorter than
    1e-9 L in the reference are left out) and m the median of r over the element's edges, the
    edge's deformation is |r_e / m - 1|: dividing by the median forgives uniform growth and
    uniform scaling, so only change of shape counts (rotation and translation never change
    lengths). Per element: mean over frames of the mean over edges, and the max over both.
    """
    rest = _provenance_mapping(info, "restFill")
    used_rest = False
    per_element: dict[str, dict] = {}
    per_frame = np.full((len(frames), len(names)), np.nan)
    for k, name in enumerate(names):
        original = frames[0].elements[k].name
        edges = _edges(frames[0].elements[k].fill_faces)
        ref_points = None
        if name in rest or original in rest:
            candidate = _as_array(rest.get(name, rest.get(original)))
            npts = len(np.asarray(frames[0].elements[k].fill_points).reshape(-1, 2))
            if candidate.ndim == 2 and candidate.shape == (npts, 2):
                ref_points = [candidate] * len(frames)
            elif candidate.ndim == 3 and candidate.shape == (len(frames), npts, 2):
                ref_points = list(candidate)
        if ref_points is not None:
            used_rest = True
        else:
            ref_points = [np.asarray(frames[0].elements[k].fill_points, dtype=np.float64).reshape(-1, 2)] * len(frames)
        means, maxes = [], []
        if len(edges):
            for f, frame in enumerate(frames):
                pts = np.asarray(frame.elements[k].fill_points, dtype=np.float64).reshape(-1, 2)
                ref = ref_points[f]
                l_ref = np.linalg.norm(ref[edges[:, 1]] - ref[edges[:, 0]], axis=1)
                keep = l_ref > 1e-9 * scale
                if not np.any(keep):
                    continue
                l_now = np.linalg.norm(pts[edges[keep, 1]] - pts[edges[keep, 0]], axis=1)
                ratio = l_now / l_ref[keep]
                med = float(np.median(ratio))
                if med <= 0.0:
                    continue
                rel = np.abs(ratio / med - 1.0)
                means.append(float(rel.mean()))
                maxes.append(float(rel.max()))
                per_frame[f, k] = rel.mean()
        per_element[name] = {
            "mean": _f(np.mean(means)) if means else None,
            "max": _f(np.max(maxes)) if maxes else None,
        }
    frame_means = [_f(np.nanmean(row)) if np.any(np.isfinite(row)) else None for row in per_frame]
    return {
        "reference": "rest" if used_rest else "first-frame",
        "elements": per_element,
        "mean": _stats([v["mean"] for v in per_element.values()]),
        "max": _stats([v["max"] for v in per_element.values()]),
        "per_frame": frame_means,
    }
