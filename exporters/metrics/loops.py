"""Whether the animation closes its loop: each element's loop partner, and the loop error."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from solver.result.frames import ElementFrame, Frame
from solver.result.packing import PackedElement

from .values import _provenance_mapping


def _points(element: ElementFrame) -> np.ndarray:
    """The element's corresponding points at a frame: fill points, then silhouette points."""
    parts = [np.asarray(element.fill_points, dtype=np.float64).reshape(-1, 2)]
    parts += [np.asarray(lp, dtype=np.float64).reshape(-1, 2) for lp in element.silhouette]
    return np.concatenate(parts) if parts else np.zeros((0, 2))


def _max_distance(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.linalg.norm(a - b, axis=1))) if len(a) else 0.0


def _nearest_starts(
    ends: Sequence[np.ndarray], starts: Sequence[np.ndarray], fits: Callable[[np.ndarray, np.ndarray], bool]
) -> list[int]:
    """For each start state's element, the index of the start state nearest its end state
    (largest point distance) among those the end `fits` point for point; its own index on a
    tie, or when none fits."""
    partners = []
    for k in range(len(starts)):
        end = ends[k]
        best, best_d = k, _max_distance(end, starts[k]) if fits(end, starts[k]) else math.inf
        for j, start in enumerate(starts):
            if j != k and fits(end, start):
                d = _max_distance(end, start)
                if d < best_d:
                    best, best_d = j, d
        partners.append(best)
    return partners


def loop_partners(
    frames: Sequence[Frame], names: Sequence[str], info: Mapping | None, closing_frame: Frame | None = None
) -> tuple[list[int], str]:
    """For each element, the element whose frame 0 its t = 1 state must meet, and how that was found.

    Guides may loop onto each other (`apak:guide:loopTo`: two penguins that swap places), so
    the partner is not always the element itself. From info["provenance"]["loopTo"] = {name:
    partner name} or provenance["guides"][name]["loopTo"] ("provenance"); otherwise matched
    ("matched"): the element with the same number of points whose frame 0 is nearest (largest
    point distance) to this element's t = 1 state, the closing frame's when given, else the
    last frame extrapolated one step (2 p_{n-1} - p_{n-2}); itself on a tie.
    """
    index = {}
    for k, name in enumerate(names):
        index.setdefault(name, k)
        index.setdefault(frames[0].elements[k].name, k)
    mapping = dict(_provenance_mapping(info, "loopTo"))
    for gname, spec in _provenance_mapping(info, "guides").items():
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
    # An empty end fits no start: such an element is its own partner.
    return _nearest_starts(ends, starts, lambda end, start: len(end) == len(start) and len(end) > 0), "matched"


def loop_error(
    frames: Sequence[Frame],
    scale: float,
    loop: bool,
    closing_frame: Frame | None = None,
    partners: Sequence[int] | None = None,
) -> dict:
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
        seam = np.maximum(
            np.linalg.norm(p0 - 2.0 * own[-1] + own[-2], axis=1), np.linalg.norm(p1 - 2.0 * p0 + own[-1], axis=1)
        )
        worst = max(worst, float(np.max(np.maximum(0.0, seam - inside))))
    # Equal differences carry rounding; below this they are no jolt.
    value = worst / scale
    return {"value": 0.0 if value < 1e-12 else value, "method": "estimate", "units": units}


def slice_loop_error(
    elements: Sequence[PackedElement], scale: float, partners: Sequence[int] | None = None
) -> dict | None:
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
        partners = _nearest_starts(ends, starts, lambda end, start: end.shape == start.shape)
    worst = 0.0
    for k, end in enumerate(ends):
        start = starts[partners[k]]
        if end.shape != start.shape:
            return None
        worst = max(worst, _max_distance(end, start))
    return {"value": worst / scale, "method": "slices", "units": "container sizes", "partner_indices": list(partners)}
