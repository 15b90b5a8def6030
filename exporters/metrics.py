"""Packing-quality metrics of a finished animation, frame by frame and summarised.

`check_frames` measures a list of `Frame`s; `check_packed_stage` reads a packed stage and
measures its frames (optionally with MuJoCo's contact reference beside the polygon overlaps).
The report is plain JSON: dicts, lists, str, int, float, bool and None (never NaN).

Geometry. An element's shape at a frame is the even-odd fill of its silhouette loops (outer
outline and holes) as a shapely polygon; the container is its outer loop minus its holes.
A = container area, L = the container's larger bounding-box side (the "container size"),
fps = the playback rate. A "summary" is {per_frame: [...], mean, min, max} over frames (or
{mean, min, max} over elements).

Top-level names of the report, with units:

frames, elements            counts
container_area              A, scene units^2
container_size              L, scene units
fps, loop, times            playback rate; whether the animation loops; frame times t in [0, 1]
coverage                    summary of area(union of shapes ∩ container) / A (fraction)
overlap                     summary of sum over pairs of area(S_i ∩ S_j) / A (fraction; pairs
                            below 1e-12 A are touching and left out), plus
                            worst_pair {frame, time, a, b, area (scene units^2), fraction (of A)} or None,
                            slices {frames: [...indices], mean, min, max} over the frames at slice times,
                            between {count, mean, min, max} over the other frames (None when there are none),
                            pairs_per_frame: [[{a, b, ia, ib, area}], ...] overlapping pairs of each frame
                            (ia < ib: element indices)
containment                 summary of sum over elements of area(S_i − container) / A (fraction), plus
                            worst_element {frame, time, name, area, fraction} or None
crossing                    summary of the largest area(S_i ∩ S_j) / min(area(S_i), area(S_j)) over the
                            overlapping pairs of `overlap` (fraction of the smaller element, at most 1;
                            0 for a frame without any): one element lying wholly on another gives 1, however
                            small it is beside the container. Plus worst {frame, time, a, b, fraction}
                            (the largest over all frames) or None, threshold 0.1, frames_over (how many
                            frames have crossing > threshold) and frames_over_list [their indices]
size_steadiness             per element, packed_ratio = max_k area(S_k) / min_k area(S_k) over the frames,
                            scripted_ratio = the same ratio of its scripted animation alone (provenance
                            scriptedArea; 1, a static script, without it), steadiness = packed_ratio /
                            scripted_ratio (dimensionless; 1 = as steady as the script, a pulsating
                            element judged against its own pulse; None when a shape has no area):
                            elements {name: {packed_ratio, scripted_ratio, steadiness, scripted_from
                            "provenance" | "static"}}, median and max of steadiness over elements, worst
                            (the element of the largest steadiness) or None, per_frame_area {name:
                            [area(S_k) per frame]} (scene units^2)
evenness                    negative-space points: the cell centres of a square grid of spacing
                            `evenness_spacing` * L that lie in the container and outside every
                            shape; d = their distances to the nearest shape (scene units).
                            mean: summary of the mean of d (scene units); cv: summary of
                            std(d) / mean(d) (dimensionless); mean_relative: summary of mean(d) / L;
                            spacing (scene units); points_per_frame: [counts]
temporal_coherence          per element (see `temporal_coherence`): acceleration, the mean
                            |c_{k+1} - 2 c_k + c_{k-1}| * fps^2 / L of the shape's area centroid c
                            (container sizes per s^2), and shape_change, the mean
                            |(q_{k+1} - mean q_{k+1}) - (q_k - mean q_k)| * fps / L over the fill
                            points q (container sizes per s: rotation and deformation, not
                            translation); elements {name: {acceleration, shape_change}},
                            acceleration and shape_change {mean, min, max} over elements
deformation                 per element, each fill-mesh edge's length ratio r = l / l_ref against a
                            reference, divided by the median ratio of the element at that frame (so
                            uniform growth or scaling is no deformation): mean and max of |r / median - 1|
                            (dimensionless). reference: "rest" when provenance has restFill, else
                            "first-frame". elements {name: {mean, max}}, mean and max {mean, min, max}
                            over elements, per_frame [mean over elements]
guides                      {} unless provenance has "guides" (see `guide_distances`); else
                            elements {name: {times, distances (scene units), relative (/ L), mean, max}},
                            mean and max over all targets (scene units), mean_relative, max_relative
loop_error                  {value, method, units, partners, partners_from}: see `loop_error`
                            (methods "exact", "estimate", "not-looping") and, for a packed
                            stage, `slice_loop_error` (method "slices");
                            partners {name: partner name} for the elements that loop onto
                            another (guides swapping places), partners_from "provenance",
                            "matched" or "none" (see `loop_partners`)
file, mujoco                `check_packed_stage` only: the stage's absolute path, and with
                            mujoco=True the MuJoCo section (see `mujoco_check`)

What the metrics read from info["provenance"] (all optional): "framesPerSecond", "loop";
"sliceTimes" [t, ...] or "options": {"slices": n_s} (the frames at slice times); "guides":
{name: {"targets": [[x, y, t], ...], "anchor": int | {"face", "bary"} | [face, b0, b1, b2],
"loopTo": partner name}}; "loopTo": {name: partner name}; "restFill": {name: (P, 2) or
(frames, P, 2) rest fill points}; "scriptedArea": {name: [scripted area at each frame]}. Nested
lists may be JSON text, as USD customData holds them.

`parse_bounds` and `broken_bounds` turn a report into pass or fail (`apak check --fail-on`).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Mapping, Sequence

import numpy as np
import shapely
from shapely.geometry import Polygon

from apak_scene.errors import SceneError
from apak_scene.polygon import areal, even_odd_shape
from solver.frames import ContainerShape, ElementFrame, Frame
from solver.packing import PackedElement

DEFAULT_EVENNESS_SPACING = 1.0 / 80.0  # grid spacing of the negative-space sample, relative to L
SLICE_TIME_TOLERANCE = 1.0e-6
OVERLAP_AREA_FLOOR = 1.0e-12  # pairwise intersections below this fraction of the container are touching
DEFAULT_MUJOCO_FRAMES = 8
CROSSING_THRESHOLD = 0.1  # a frame whose worst pair shares more than this of the smaller element is "over"


# --------------------------------------------------------------------------------------------
# shapes and small helpers




def container_polygon(container: ContainerShape) -> shapely.Geometry:
    outer = areal(shapely.make_valid(Polygon(np.asarray(container.outer, dtype=np.float64).reshape(-1, 2))))
    for hole in container.holes:
        pts = np.asarray(hole, dtype=np.float64).reshape(-1, 2)
        if len(pts) >= 3:
            outer = shapely.difference(outer, areal(shapely.make_valid(Polygon(pts))))
    return areal(outer)




def _f(value) -> float | None:
    """A plain float, None for anything not finite."""
    if value is None:
        return None
    v = float(value)
    return v if math.isfinite(v) else None


def _stats(values: Sequence) -> dict:
    vals = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    if not vals:
        return {"mean": None, "min": None, "max": None}
    return {"mean": float(np.mean(vals)), "min": float(np.min(vals)), "max": float(np.max(vals))}


def _summary(per_frame: Sequence) -> dict:
    return {"per_frame": [_f(v) for v in per_frame], **_stats(per_frame)}


def _unique_names(names: Sequence[str]) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for name in names:
        n = seen.get(name, 0)
        seen[name] = n + 1
        out.append(name if n == 0 else f"{name}#{n + 1}")
    return out


def _as_array(value, dtype=np.float64) -> np.ndarray:
    """Provenance values come back from USD customData as lists, or as JSON text for nested lists."""
    if isinstance(value, str):
        value = json.loads(value)
    return np.asarray(value, dtype=dtype)


def _points(element: ElementFrame) -> np.ndarray:
    """The element's corresponding points at a frame: fill points, then silhouette points."""
    parts = [np.asarray(element.fill_points, dtype=np.float64).reshape(-1, 2)]
    parts += [np.asarray(lp, dtype=np.float64).reshape(-1, 2) for lp in element.silhouette]
    return np.concatenate(parts) if parts else np.zeros((0, 2))


def _check_consistent(frames: Sequence[Frame]) -> None:
    if not frames:
        raise ValueError("there are no frames to measure")
    count = len(frames[0].elements)
    for frame in frames:
        if len(frame.elements) != count:
            raise ValueError(f"frame {frame.index} has {len(frame.elements)} elements, frame 0 has {count}")


# --------------------------------------------------------------------------------------------
# per-frame area metrics


class _FrameGeometry:
    """One frame's shapes, their union and the overlapping pairs."""

    def __init__(self, frame: Frame, min_area: float = 0.0):
        self.shapes = [even_odd_shape(e.silhouette) for e in frame.elements]
        self.union = areal(shapely.union_all(self.shapes)) if self.shapes else Polygon()
        self.tree = shapely.STRtree(self.shapes)
        left, right = self.tree.query(self.shapes, predicate="intersects") if self.shapes else ([], [])
        self.pairs: list[tuple[int, int, float]] = []
        for i, j in zip(left, right):
            if i < j:
                area = float(shapely.area(shapely.intersection(self.shapes[i], self.shapes[j])))
                if area > min_area:
                    self.pairs.append((int(i), int(j), area))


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
        k for k, f in enumerate(frames)
        if len(times) and float(np.min(np.abs(times - f.time))) <= SLICE_TIME_TOLERANCE
    ]


def _evenness_grid(container_shape: shapely.Geometry, spacing: float) -> np.ndarray:
    lo_x, lo_y, hi_x, hi_y = container_shape.bounds
    xs = np.arange(lo_x + 0.5 * spacing, hi_x, spacing)
    ys = np.arange(lo_y + 0.5 * spacing, hi_y, spacing)
    gx, gy = np.meshgrid(xs, ys)
    gx, gy = gx.ravel(), gy.ravel()
    shapely.prepare(container_shape)
    inside = shapely.contains_xy(container_shape, gx, gy)
    return np.column_stack([gx[inside], gy[inside]])


def _evenness(geo: _FrameGeometry, grid: np.ndarray) -> tuple[float | None, float | None, int]:
    if not len(grid) or geo.union.is_empty:
        return None, None, 0
    shapely.prepare(geo.union)
    free = grid[~shapely.contains_xy(geo.union, grid[:, 0], grid[:, 1])]
    if not len(free):
        return None, None, 0
    # Distance from a point outside every shape to the nearest shape: a nearest-neighbour query.
    _, dist = geo.tree.query_nearest(shapely.points(free), return_distance=True, all_matches=False)
    dist = np.asarray(dist, dtype=np.float64)
    mean = float(dist.mean())
    cv = float(dist.std() / mean) if mean > 0.0 else None
    return mean, cv, int(len(free))


def _frame_crossing(pairs: Sequence[tuple[int, int, float]], areas: Sequence[float]) -> tuple[float, tuple | None]:
    """The frame's largest pairwise intersection as a share of the smaller element, and its pair
    (i, j); (0, None) without overlapping pairs. Shared against the smaller element because a
    share of the container hides a small element lying entirely on a big one."""
    best, best_pair = 0.0, None
    for i, j, a in pairs:
        smaller = min(areas[i], areas[j])
        if smaller > 0.0 and (best_pair is None or a / smaller > best):
            best, best_pair = min(a / smaller, 1.0), (i, j)  # rounding may nudge a full cover past 1
    return best, best_pair


def _crossing_section(per_frame: Sequence[float], worst: dict | None) -> dict:
    over = [k for k, v in enumerate(per_frame) if v > CROSSING_THRESHOLD]
    return {**_summary(per_frame), "worst": worst, "threshold": CROSSING_THRESHOLD,
            "frames_over": len(over), "frames_over_list": over}


def _scripted_area_table(info: Mapping | None) -> Mapping:
    provenance = (info or {}).get("provenance") or {}
    table = provenance.get("scriptedArea")
    if isinstance(table, str):
        table = json.loads(table)
    return table if isinstance(table, Mapping) else {}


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


def size_steadiness(frames: Sequence[Frame], names: Sequence[str], info: Mapping | None,
                    areas: np.ndarray) -> dict:
    """How much each element's size swings over the frames beyond what its script does.

    areas: (frames, elements) shape areas. packed_ratio = max / min of the element's areas;
    scripted_ratio = max / min of info["provenance"]["scriptedArea"][name] (the element's
    scripted animation alone, at growth 1), or 1 without a usable entry (a static script);
    steadiness = packed_ratio / scripted_ratio, so a star that pulses by its script scores 1.
    """
    table = _scripted_area_table(info)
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


# --------------------------------------------------------------------------------------------
# temporal metrics


def temporal_coherence(frames: Sequence[Frame], names: Sequence[str], scale: float, fps: float, loop: bool,
                       centroids: np.ndarray, partners: Sequence[int] | None = None) -> dict:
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


def _shape_points(element: ElementFrame) -> np.ndarray:
    fill = np.asarray(element.fill_points, dtype=np.float64).reshape(-1, 2)
    if len(fill):
        return fill
    loops = [np.asarray(lp, dtype=np.float64).reshape(-1, 2) for lp in element.silhouette]
    return np.concatenate(loops) if loops else np.zeros((0, 2))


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
    provenance = (info or {}).get("provenance") or {}
    rest = provenance.get("restFill")
    if isinstance(rest, str):
        rest = json.loads(rest)
    rest = rest if isinstance(rest, Mapping) else {}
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
    frame_means = [
        _f(np.nanmean(row)) if np.any(np.isfinite(row)) else None for row in per_frame
    ]
    return {
        "reference": "rest" if used_rest else "first-frame",
        "elements": per_element,
        "mean": _stats([v["mean"] for v in per_element.values()]),
        "max": _stats([v["max"] for v in per_element.values()]),
        "per_frame": frame_means,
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


def guide_distances(frames: Sequence[Frame], names: Sequence[str], info: Mapping | None, scale: float,
                    partners: Sequence[int] | None = None) -> dict:
    """Distance of each guided element's anchor to its targets at the target times.

    Needs info["provenance"]["guides"] = {element name: {"targets": [[x, y, t], ...] (scene
    units, t in [0, 1]), "anchor": see `_anchor_position` (optional: the area centroid)}};
    targets may also come as JSON text, as USD customData stores nested lists. Without it: {}.

    The anchor at a target time t is interpolated linearly between the two frames around t.
    A looping animation wraps: past the last frame the anchor heads for its place at frame 0
    of the element's loop partner (`loop_partners`: a guide that swaps places ends where the
    other began). Targets outside the frames' time span are measured at the nearest frame.
    """
    provenance = (info or {}).get("provenance") or {}
    guides = provenance.get("guides")
    if isinstance(guides, str):
        guides = json.loads(guides)
    if not isinstance(guides, Mapping) or not guides:
        return {}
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


def _interpolate(values: Sequence[np.ndarray], times: np.ndarray, t: float, loop: bool,
                 wrap: np.ndarray | None = None) -> np.ndarray:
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


def _max_distance(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.linalg.norm(a - b, axis=1))) if len(a) else 0.0


def loop_partners(frames: Sequence[Frame], names: Sequence[str], info: Mapping | None,
                  closing_frame: Frame | None = None) -> tuple[list[int], str]:
    """For each element, the element whose frame 0 its t = 1 state must meet, and how that was found.

    Guides may loop onto each other (`apak:guide:loopTo`: two penguins that swap places), so
    the partner is not always the element itself. From info["provenance"]["loopTo"] = {name:
    partner name} or provenance["guides"][name]["loopTo"] ("provenance"); otherwise matched
    ("matched"): the element with the same number of points whose frame 0 is nearest (largest
    point distance) to this element's t = 1 state, the closing frame's when given, else the
    last frame extrapolated one step (2 p_{n-1} - p_{n-2}); itself on a tie.
    """
    provenance = (info or {}).get("provenance") or {}
    index = {}
    for k, name in enumerate(names):
        index.setdefault(name, k)
        index.setdefault(frames[0].elements[k].name, k)
    explicit = provenance.get("loopTo")
    if isinstance(explicit, str):
        explicit = json.loads(explicit)
    mapping = dict(explicit) if isinstance(explicit, Mapping) else {}
    guides = provenance.get("guides")
    if isinstance(guides, str):
        guides = json.loads(guides)
    if isinstance(guides, Mapping):
        for gname, spec in guides.items():
            if isinstance(spec, Mapping) and spec.get("loopTo"):
                mapping.setdefault(gname, spec["loopTo"])
    count = len(names)
    if mapping:
        partners = list(range(count))
        for a, b in mapping.items():
            if a in index and b in index:
                partners[index[a]] = index[b]
        return partners, "provenance"
    starts = [_points(e) for e in frames[0].elements]
    if closing_frame is not None:
        ends = [_points(e) for e in closing_frame.elements]
    elif len(frames) >= 2:
        ends = [2.0 * _points(a) - _points(b) for a, b in zip(frames[-1].elements, frames[-2].elements)]
    else:
        ends = starts
    partners = []
    for k in range(count):
        best, best_d = k, _max_distance(ends[k], starts[k]) if len(ends[k]) == len(starts[k]) else math.inf
        for j in range(count):
            if j != k and len(starts[j]) == len(ends[k]) and len(ends[k]):
                d = _max_distance(ends[k], starts[j])
                if d < best_d:
                    best, best_d = j, d
        partners.append(best)
    return partners, "matched"


def loop_error(frames: Sequence[Frame], scale: float, loop: bool, closing_frame: Frame | None = None,
               partners: Sequence[int] | None = None) -> dict:
    """How far the animation is from closing its loop, in container sizes.

    Compared are all corresponding points of an element (its fill points, then its silhouette
    points) at the end of the loop and of its loop partner (`loop_partners`; itself for an
    unguided element) at frame 0.

    method "exact" (a `closing_frame`, the packing cut at t = 1, is given): the largest distance
    between a point at t = 1 and its partner point at frame 0, / L. A perfect loop gives 0.

    method "estimate" (looping frames only: frame times leave out t = 1): whether the seam is
    jerkier than the rest of the animation. For each point, with p' the partner's, the second
    differences at the seam, p'_0 - 2 p_{n-1} + p_{n-2} and p'_1 - 2 p'_0 + p_{n-1}, are set
    against the largest second difference |p_{k+1} - 2 p_k + p_{k-1}| inside the animation
    (k = 1 .. n-2): value = max over points of max(0, largest seam one - largest inside one) / L,
    the part of the seam's jolt that the animation's own motion does not explain. A perfect
    loop gives 0 unless its single sharpest turn falls exactly on the seam (a static element,
    a uniform rotation, a constant-speed path: always 0); a broken loop gives about its jump.
    Needs 3 frames. A packed stage has an exact measure instead (`slice_loop_error`).

    Otherwise (a packing that does not loop, and no closing frame): value None, method
    "not-looping".
    """
    units = "container sizes"
    count = len(frames[0].elements)
    partners = list(range(count)) if partners is None else list(partners)
    if closing_frame is not None:
        if len(closing_frame.elements) != count:
            raise ValueError("the closing frame does not have frame 0's elements")
        worst = 0.0
        for k in range(count):
            end, start = _points(closing_frame.elements[k]), _points(frames[0].elements[partners[k]])
            if len(end) != len(start):
                raise ValueError("the closing frame does not match frame 0 point for point")
            worst = max(worst, _max_distance(end, start))
        return {"value": worst / scale, "method": "exact", "units": units}
    if not loop:
        return {"value": None, "method": "not-looping", "units": units}
    n = len(frames)
    if n < 3:
        return {"value": None, "method": "estimate", "units": units}
    worst = 0.0
    for k in range(count):
        j = partners[k]
        p0, p1 = _points(frames[0].elements[j]), _points(frames[1].elements[j])
        own = np.stack([_points(f.elements[k]) for f in frames])  # (n, P, 2)
        if not own.shape[1] or p0.shape != own.shape[1:]:
            continue
        inside = np.linalg.norm(own[2:] - 2.0 * own[1:-1] + own[:-2], axis=2).max(axis=0)
        seam = np.maximum(np.linalg.norm(p0 - 2.0 * own[-1] + own[-2], axis=1),
                          np.linalg.norm(p1 - 2.0 * p0 + own[-1], axis=1))
        worst = max(worst, float(np.max(np.maximum(0.0, seam - inside))))
    # Equal differences carry rounding; below this they are no jolt.
    value = worst / scale
    return {"value": 0.0 if value < 1e-12 else value, "method": "estimate", "units": units}


def slice_loop_error(elements: Sequence[PackedElement], scale: float,
                     partners: Sequence[int] | None = None) -> dict | None:
    """The exact loop error of a packed stage, from its spacetime slices (`read_spacetime`).

    value = max over elements and slice vertices of |v(t = 1) - v'(t = 0)| / L, v' the loop
    partner's vertex: the frames' artwork is a convex combination of slice vertices, so this
    bounds the artwork's mismatch at t = 1 and is 0 exactly when the loop closes. Without
    `partners` (indices into `elements`), each element's partner is the element with the same
    slice layout whose t = 0 slice is nearest its t = 1 slice (itself on a tie). Returns
    {value, method "slices", units, partner_indices}, or None when the slices do not start at
    t = 0 and end at t = 1, or a partner's slice does not match vertex for vertex.
    """
    if not elements:
        return None
    ends, starts = [], []
    for element in elements:
        times = np.asarray(element.slice_times, dtype=np.float64)
        if not len(times) or abs(times[-1] - 1.0) > 1e-6 or abs(times[0]) > 1e-6:
            return None
        vertices = np.asarray(element.slice_vertices, dtype=np.float64)
        ends.append(vertices[-1])
        starts.append(vertices[0])
    if partners is None:
        partners = []
        for k, end in enumerate(ends):
            best, best_d = k, _max_distance(end, starts[k]) if end.shape == starts[k].shape else math.inf
            for j, start in enumerate(starts):
                if j != k and start.shape == end.shape:
                    d = _max_distance(end, start)
                    if d < best_d:
                        best, best_d = j, d
            partners.append(best)
    worst = 0.0
    for k, end in enumerate(ends):
        start = starts[partners[k]]
        if end.shape != start.shape:
            return None
        worst = max(worst, _max_distance(end, start))
    return {"value": worst / scale, "method": "slices", "units": "container sizes", "partner_indices": list(partners)}


# --------------------------------------------------------------------------------------------
# the report


def check_frames(
    container: ContainerShape,
    frames: list[Frame],
    info: dict | None = None,
    slice_frames: Sequence[int] | None = None,
    *,
    closing_frame: Frame | None = None,
    evenness_spacing: float = DEFAULT_EVENNESS_SPACING,
) -> dict:
    """The packing-quality report of `frames` in `container` (the schema is the module doc).

    info: {fps, loop, provenance} as `read_packed_stage` returns it (fps defaults to 30, loop
    to provenance["loop"] or False). slice_frames: the indices of frames that sit at slice
    times, for overlap at slices versus in between; by default from the provenance
    (`slice_frame_indices`), else every frame counts as a slice frame. closing_frame: the
    packing cut at t = 1, for an exact loop error.
    """
    frames = list(frames)
    _check_consistent(frames)
    info = dict(info or {})
    provenance = info.get("provenance") or {}
    fps = float(info.get("fps") or provenance.get("framesPerSecond") or 30.0)
    loop = bool(info.get("loop", provenance.get("loop", False)))
    box = container_polygon(container)
    area = float(box.area)
    if not area > 0.0:
        raise ValueError("the container has no area")
    lo_x, lo_y, hi_x, hi_y = box.bounds
    scale = float(max(hi_x - lo_x, hi_y - lo_y))
    names = _unique_names([e.name for e in frames[0].elements])
    grid = _evenness_grid(box, float(evenness_spacing) * scale)
    shapely.prepare(box)

    coverage, overlap, containment = [], [], []
    even_mean, even_cv, even_points = [], [], []
    pairs_per_frame = []
    worst_pair = worst_out = None
    crossing, worst_crossing = [], None
    shape_areas = np.zeros((len(frames), len(names)))
    centroids = np.zeros((len(frames), len(names), 2))
    for f, frame in enumerate(frames):
        # Shapes that only touch can leave rounding-sized slivers: those are no overlap.
        geo = _FrameGeometry(frame, min_area=OVERLAP_AREA_FLOOR * area)
        coverage.append(float(shapely.area(shapely.intersection(geo.union, box))) / area)
        total = sum(a for _, _, a in geo.pairs)
        overlap.append(total / area)
        pairs_per_frame.append([{"a": names[i], "b": names[j], "ia": i, "ib": j, "area": a} for i, j, a in geo.pairs])
        for i, j, a in geo.pairs:
            if worst_pair is None or a > worst_pair["area"]:
                worst_pair = {"frame": f, "time": float(frame.time), "a": names[i], "b": names[j], "area": a,
                              "fraction": a / area}
        shape_areas[f] = [float(shape.area) for shape in geo.shapes]
        value, pair = _frame_crossing(geo.pairs, shape_areas[f])
        crossing.append(value)
        if pair is not None and (worst_crossing is None or value > worst_crossing["fraction"]):
            worst_crossing = {"frame": f, "time": float(frame.time), "a": names[pair[0]], "b": names[pair[1]],
                              "fraction": value}
        outside = 0.0
        for k, shape in enumerate(geo.shapes):
            out_area = float(shapely.area(shapely.difference(shape, box))) if not shape.is_empty else 0.0
            outside += out_area
            if out_area > 0.0 and (worst_out is None or out_area > worst_out["area"]):
                worst_out = {"frame": f, "time": float(frame.time), "name": names[k], "area": out_area,
                             "fraction": out_area / area}
            if shape.is_empty:
                pts = _shape_points(frame.elements[k])
                centroids[f, k] = pts.mean(axis=0) if len(pts) else 0.0
            else:
                c = shape.centroid
                centroids[f, k] = (c.x, c.y)
        containment.append(outside / area)
        m, cv, count = _evenness(geo, grid)
        even_mean.append(m)
        even_cv.append(cv)
        even_points.append(count)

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
        "container_size": scale,
        "fps": fps,
        "loop": loop,
        "times": [float(f.time) for f in frames],
        "coverage": _summary(coverage),
        "overlap": {
            **_summary(overlap),
            "worst_pair": worst_pair,
            "slices": {"frames": at_slices, **_stats([overlap[k] for k in at_slices])},
            "between": {"count": len(between), **_stats([overlap[k] for k in between])} if between else None,
            "pairs_per_frame": pairs_per_frame,
        },
        "containment": {**_summary(containment), "worst_element": worst_out},
        "crossing": _crossing_section(crossing, worst_crossing),
        "size_steadiness": size_steadiness(frames, names, info, shape_areas),
        "evenness": {
            "mean": _summary(even_mean),
            "cv": _summary(even_cv),
            "mean_relative": _summary([None if v is None else v / scale for v in even_mean]),
            "spacing": float(evenness_spacing) * scale,
            "points_per_frame": even_points,
        },
        "temporal_coherence": temporal_coherence(frames, names, scale, fps, loop, centroids, partners),
        "deformation": deformation(frames, names, info, scale),
        "guides": guide_distances(frames, names, info, scale, partners),
        "loop_error": {
            **loop_error(frames, scale, loop, closing_frame, partners),
            "partners": {names[k]: names[j] for k, j in enumerate(partners) if j != k},
            "partners_from": partners_from,
        },
    }
    return report


def _pick_frames(count: int, which) -> list[int]:
    if which is None:
        which = DEFAULT_MUJOCO_FRAMES
    if isinstance(which, (int, np.integer)) and not isinstance(which, bool):
        n = max(1, min(int(which), count))
        return sorted({int(round(v)) for v in np.linspace(0, count - 1, n)})
    return sorted({int(k) for k in which if 0 <= int(k) < count})


def mujoco_check(container: ContainerShape, frames: Sequence[Frame], report: dict, which=None,
                 overlaps: Callable | None = None) -> dict:
    """MuJoCo's overlapping pairs beside the polygon overlaps of the report, on some frames.

    which: frame indices, or a count of evenly spaced frames (default 8). overlaps: the
    function `(frame, container=...) -> {pairs, timing_ms, ...}`; by default
    `solver.mujoco_reference.mujoco_overlaps`, imported here only, lazily, as the one optional
    reference check.

    Returns {frames: [{frame, time, mujoco_pairs: [{a, b, depth}], polygon_pairs: [{a, b, area}],
    only_mujoco, only_polygon, agreement, max_depth, collision_ms, total_ms}], agreement
    {mean, min, max} (|both| / |union|, 1 when both empty), max_depth (scene units), total_ms}.
    """
    if overlaps is None:
        from solver.mujoco_reference import mujoco_overlaps as overlaps  # the optional reference, lazily
    names = _unique_names([e.name for e in frames[0].elements])
    rows = []
    for k in _pick_frames(len(frames), which):
        result = overlaps(frames[k], container=container)
        mj = {(min(p["ia"], p["ib"]), max(p["ia"], p["ib"])): p["depth"] for p in result["pairs"]}
        # Overlaps thinner than MuJoCo's touching tolerance are touching on both sides.
        min_area = float(result.get("tolerance", 0.0)) ** 2
        poly = {(p["ia"], p["ib"]): p["area"] for p in report["overlap"]["pairs_per_frame"][k] if p["area"] > min_area}
        union = set(mj) | set(poly)
        t = result.get("timing_ms", {})
        rows.append({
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
        })
    return {
        "frames": rows,
        "agreement": _stats([r["agreement"] for r in rows]),
        "max_depth": max((r["max_depth"] for r in rows), default=0.0),
        "total_ms": float(sum(r["total_ms"] or 0.0 for r in rows)),
    }


def _stage_loop_error(file: str, frames: Sequence[Frame], report: dict) -> dict | None:
    """The slice-exact loop error of a packed stage, or None when its Spacetime prims do not allow it."""
    from exporters.usd_stage import read_spacetime

    try:
        _, slices = read_spacetime(file)
    except SceneError:
        return None
    names = _unique_names([e.name for e in frames[0].elements])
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


def check_packed_stage(path, mujoco: bool | Callable = False, mujoco_frames=None, **options) -> dict:
    """The report of a packed stage (read with `exporters.usd_stage.read_packed_stage`).

    Adds "file" (the absolute path), and with `mujoco` a "mujoco" section (`mujoco_check`:
    MuJoCo's overlapping pairs against the polygon overlaps, on `mujoco_frames`: indices, or
    a count of evenly spaced frames, default 8). `mujoco` may also be the overlap function to
    use. Other keyword options go to `check_frames`.
    """
    from exporters.usd_stage import read_packed_stage

    file = os.path.abspath(os.fspath(path))
    container, frames, info = read_packed_stage(file)
    report = {"file": file, **check_frames(container, frames, info, **options)}
    if report["loop"] and options.get("closing_frame") is None:
        report["loop_error"] = _stage_loop_error(file, frames, report) or report["loop_error"]
    if mujoco:
        report["mujoco"] = mujoco_check(container, frames, report, mujoco_frames,
                                        overlaps=mujoco if callable(mujoco) else None)
    return report


# --------------------------------------------------------------------------------------------
# pass or fail: `apak check --fail-on`

# name -> (what it bounds, "max" for an upper bound, "min" for a lower one)
BOUNDS = {
    "crossing": ("max over frames of the crossing figure", "max"),
    "crossing_frames": ("number of frames whose crossing is over its threshold", "max"),
    "overlap": ("max over frames of the overlap (share of the container)", "max"),
    "containment": ("max over frames of the containment figure", "max"),
    "size": ("median size steadiness over elements", "max"),
    "size_max": ("max size steadiness over elements", "max"),
    "coverage": ("mean coverage (a lower bound)", "min"),
}


def parse_bounds(text: str) -> dict[str, float]:
    """NAME=BOUND[,NAME=BOUND...] (names: `BOUNDS`) as {name: bound}; ValueError with a
    one-line reason for an empty item, a missing '=', an unknown or repeated name, or a bound
    that is not a finite number."""
    bounds: dict[str, float] = {}
    for item in str(text).split(","):
        item = item.strip()
        if not item:
            raise ValueError(f"an empty item in {text!r}; give NAME=BOUND[,NAME=BOUND...]")
        name, sep, value = item.partition("=")
        name, value = name.strip(), value.strip()
        if not sep:
            raise ValueError(f"{item!r} has no '='; give NAME=BOUND")
        if name not in BOUNDS:
            raise ValueError(f"unknown bound {name!r}; known: {', '.join(BOUNDS)}")
        if name in bounds:
            raise ValueError(f"bound {name!r} is given twice")
        try:
            bound = float(value)
        except ValueError:
            raise ValueError(f"{name}: bound {value!r} is not a number") from None
        if not math.isfinite(bound):
            raise ValueError(f"{name}: bound {value!r} is not a finite number")
        bounds[name] = bound
    return bounds


def _extreme_frame(values: Sequence, lowest: bool = False) -> int | None:
    """The first frame of the largest (or the lowest) value; None when there is none."""
    measured = [v for v in values if v is not None]
    if not measured:
        return None
    target = min(measured) if lowest else max(measured)
    return next(k for k, v in enumerate(values) if v == target)


def _frame_text(report: dict, k: int | None) -> str:
    return "" if k is None else f"frame {k}, t = {report['times'][k]:.4g}"


def _measure(report: dict, name: str) -> tuple[float | None, str]:
    """The report's figure a bound of `name` judges, and where it is worst (text)."""
    if name in ("crossing", "crossing_frames"):
        section = report["crossing"]
        worst = section["worst"]
        where = "" if worst is None else f"{_frame_text(report, worst['frame'])}, pair {worst['a']} / {worst['b']}"
        if name == "crossing_frames":
            shown = ", ".join(str(k) for k in section["frames_over_list"][:10])
            more = ", ..." if section["frames_over"] > 10 else ""
            return float(section["frames_over"]), (f"frames {shown}{more}; worst {where}" if shown else "")
        return section["max"], where
    if name == "overlap":
        section = report["overlap"]
        k = _extreme_frame(section["per_frame"])
        pairs = section["pairs_per_frame"][k] if k is not None else []
        pair = max(pairs, key=lambda p: p["area"]) if pairs else None
        return section["max"], _frame_text(report, k) + (f", largest pair {pair['a']} / {pair['b']}" if pair else "")
    if name == "containment":
        section = report["containment"]
        worst = section["worst_element"]
        where = "" if worst is None else f"{_frame_text(report, worst['frame'])}, element {worst['name']}"
        return section["max"], where
    if name in ("size", "size_max"):
        section = report["size_steadiness"]
        worst = section["worst"]
        return section["median" if name == "size" else "max"], "" if worst is None else f"element {worst}"
    section = report["coverage"]
    return section["mean"], f"lowest at {_frame_text(report, _extreme_frame(section['per_frame'], lowest=True))}"


def broken_bounds(report: dict, bounds: Mapping[str, float]) -> list[dict]:
    """The bounds of `parse_bounds` the report breaks, in the order given: [{name, value, bound,
    kind ("max" | "min"), where}]. An upper bound is broken when the figure is above it, a lower
    one when below; a figure that could not be measured (None) breaks its bound."""
    out = []
    for name, bound in bounds.items():
        kind = BOUNDS[name][1]
        value, where = _measure(report, name)
        broken = value is None or (value > bound if kind == "max" else value < bound)
        if broken:
            out.append({"name": name, "value": value, "bound": float(bound), "kind": kind, "where": where})
    return out
