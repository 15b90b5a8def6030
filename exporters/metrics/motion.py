"""How the elements move: temporal coherence (centroid acceleration, rate of shape change) and
the distances of guided elements to their targets."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence

import numpy as np

from apak_scene.polygon import even_odd_shape
from solver.result.frames import ElementFrame, Frame

from .shapes import _shape_points
from .values import _as_array, _f, _provenance_mapping, _stats


def temporal_coherence(
    frames: Sequence[Frame],
    names: Sequence[str],
    scale: float,
    fps: float,
    loop: bool,
    centroids: np.ndarray,
    partners: Sequence[int] | None = None,
) -> dict:
    """Per element: centroid acceleration and rate of shape change.

    With c_k the area centroid of the element's shape at frame k, q_k its fill points (the
    silhouette points when it has no fill) and q̄_k their mean:

        acceleration  = mean_k |c_{k+1} - 2 c_k + c_{k-1}| * fps^2 / L         container sizes / s^2
        shape_change  = mean_k mean_i |(q_{k+1,i} - q̄_{k+1}) - (q_{k,i} - q̄_k)| * fps / L   container sizes / s

    A looping animation wraps: the frame after the last is frame 0 of the element's loop
    partner (itself, or the guide it swaps places with: `loop_partners`), so the seam counts
    like any other step; otherwise k runs over the interior frames (acceleration) and the
    n - 1 steps (shape change). Too few frames give None.
    """
    n = len(frames)
    count = len(names)
    partners = list(range(count)) if partners is None else list(partners)
    before = {}
    for k, j in enumerate(partners):
        before.setdefault(j, k)
    rel_all = []
    for k in range(count):
        q = [_shape_points(f.elements[k]) for f in frames]
        rel_all.append([p - p.mean(axis=0) if len(p) else p for p in q])
    out = {}
    for k, name in enumerate(names):
        c = centroids[:, k]
        acc = None
        if n >= 3:
            second = list(c[2:] - 2.0 * c[1:-1] + c[:-2])
            if loop:
                nxt = centroids[0, partners[k]]
                second.append(c[-2] - 2.0 * c[-1] + nxt)
                if k in before:
                    second.append(centroids[-1, before[k]] - 2.0 * c[0] + c[1])
            acc = float(np.mean(np.linalg.norm(np.asarray(second), axis=1))) * fps * fps / scale
        rel = rel_all[k]
        pairs = [(rel[s], rel[s + 1]) for s in range(n - 1)]
        if loop and n >= 2:
            pairs.append((rel[-1], rel_all[partners[k]][0]))
        changes = [float(np.mean(np.linalg.norm(b - a, axis=1))) for a, b in pairs if len(a) and len(a) == len(b)]
        change = float(np.mean(changes)) * fps / scale if changes else None
        out[name] = {"acceleration": _f(acc), "shape_change": _f(change)}
    return {
        "elements": out,
        "acceleration": _stats([v["acceleration"] for v in out.values()]),
        "shape_change": _stats([v["shape_change"] for v in out.values()]),
        "units": {"acceleration": "container sizes per second^2", "shape_change": "container sizes per second"},
    }


def _anchor_position(element: ElementFrame, anchor) -> np.ndarray:
    """Where a guide's anchor is on an element at a frame.

    anchor: an int, an index into the fill points; {"face": f, "bary": [b0, b1, b2]} or
    [f, b0, b1, b2], a barycentric binding on fill face f; None, the shape's area centroid.
    """
    pts = np.asarray(element.fill_points, dtype=np.float64).reshape(-1, 2)
    if isinstance(anchor, str):
        anchor = json.loads(anchor)
    if anchor is None:
        shape = even_odd_shape(element.silhouette)
        if shape.is_empty:
            return pts.mean(axis=0)
        c = shape.centroid
        return np.array([c.x, c.y])
    if isinstance(anchor, (int, np.integer)) and not isinstance(anchor, bool):
        return pts[int(anchor)]
    if isinstance(anchor, Mapping):
        face, bary = int(anchor["face"]), np.asarray(anchor["bary"], dtype=np.float64).reshape(3)
    else:
        values = np.asarray(anchor, dtype=np.float64).reshape(-1)
        if values.size == 1:
            return pts[int(values[0])]
        face, bary = int(values[0]), values[1:4]
    corners = pts[np.asarray(element.fill_faces, dtype=np.int64).reshape(-1, 3)[face]]
    return bary @ corners


def guide_distances(
    frames: Sequence[Frame],
    names: Sequence[str],
    info: Mapping | None,
    scale: float,
    partners: Sequence[int] | None = None,
) -> dict:
    """Distance of each guided element's anchor to its targets at the target times.

    Needs info["provenance"]["guides"] = {element name: {"targets": [[x, y, t], ...] (scene
    units, t in [0, 1]), "anchor": see `_anchor_position` (optional: the area centroid)}};
    targets may also come as JSON text, as USD customData stores nested lists. Without it: {}.

    The anchor at a target time t is interpolated linearly between the two frames around t.
    A looping animation wraps: past the last frame the anchor heads for its place at frame 0
    of the element's loop partner (`loop_partners`: a guide that swaps places ends where the
    other began). Targets outside the frames' time span are measured at the nearest frame.
    """
    guides = _provenance_mapping(info, "guides")
    if not guides:
        return {}
    provenance = (info or {}).get("provenance") or {}
    loop = bool((info or {}).get("loop", provenance.get("loop", False)))
    times = np.array([f.time for f in frames], dtype=np.float64)
    lookup = {}
    for k, name in enumerate(names):
        lookup.setdefault(name, k)
        lookup.setdefault(frames[0].elements[k].name, k)
    result, all_d = {}, []
    for gname, spec in guides.items():
        if gname not in lookup or not isinstance(spec, Mapping) or "targets" not in spec:
            continue
        k = lookup[gname]
        targets = _as_array(spec["targets"]).reshape(-1, 3)
        anchor = spec.get("anchor")
        positions = [_anchor_position(f.elements[k], anchor) for f in frames]
        j = k if partners is None else partners[k]
        wrap = positions[0] if j == k else _anchor_position(frames[0].elements[j], anchor)
        dists = []
        for x, y, t in targets:
            p = _interpolate(positions, times, float(t), loop, wrap)
            dists.append(float(np.hypot(p[0] - x, p[1] - y)))
        all_d += dists
        result[gname] = {
            "times": [float(t) for t in targets[:, 2]],
            "distances": dists,
            "relative": [d / scale for d in dists],
            "mean": _f(np.mean(dists)) if dists else None,
            "max": _f(np.max(dists)) if dists else None,
        }
    if not result:
        return {}
    return {
        "elements": result,
        "mean": _f(np.mean(all_d)) if all_d else None,
        "max": _f(np.max(all_d)) if all_d else None,
        "mean_relative": _f(np.mean(all_d) / scale) if all_d else None,
        "max_relative": _f(np.max(all_d) / scale) if all_d else None,
    }


def _interpolate(
    values: Sequence[np.ndarray], times: np.ndarray, t: float, loop: bool, wrap: np.ndarray | None = None
) -> np.ndarray:
    """values at time t, linearly between frames; for a loop, `wrap` (default values[0]) is the value at t = 1."""
    n = len(times)
    exact = np.nonzero(np.abs(times - t) <= 1e-9)[0]
    if len(exact):
        return values[int(exact[0])]
    if loop and n >= 1 and t > times[-1]:
        # Between the last frame and t = 1, which is frame 0 again.
        span = 1.0 + times[0] - times[-1]
        w = (t - times[-1]) / span if span > 0.0 else 0.0
        return (1.0 - w) * values[-1] + w * (values[0] if wrap is None else wrap)
    if t <= times[0]:
        return values[0]
    if t >= times[-1]:
        return values[-1]
    upper = int(np.searchsorted(times, t, side="right"))
    lower = upper - 1
    w = (t - times[lower]) / (times[upper] - times[lower])
    return (1.0 - w) * values[lower] + w * values[upper]
