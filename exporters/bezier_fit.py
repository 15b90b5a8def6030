"""Closed polylines as cubic Bézier curves with an error bound, at every key of an animation at once.

Lottie's shapes are cubic Bézier curves (vertices with in and out tangents), and a player
interpolates a shape's keyframes linearly in its vertices and tangents, which needs one vertex
count at every key. So a loop keyed at K times (K, n, 2) is fitted with FIXED breakpoints, the same
vertex indices at every key, and each segment's two inner control points are fitted by least
squares at each key, every vertex at one curve parameter shared by all keys (chord length,
averaged over the keys, then refined by Gauss-Newton steps). Since a Bézier point is linear in its
control points, the player's curve between two keys, at a vertex's parameter, is the
interpolation of the two keys' curve points there, so its distance from the interpolated
vertex is at most the larger of the two keys' distances: checking the keys bounds every frame
in between, vertex by vertex.

The bound is on the vertices (every one within `budget` of the curve point of its parameter,
hence of the curve), as the key reduction's is, and on points along every edge much longer than
the loop's median edge (a rounded rectangle's straight side between its corner arcs): a cubic held
only at the vertices clustered at such an edge's two ends is free to bow across the gap between
them. Breakpoints are chosen greedily, loop by loop: from the
loop's sharpest vertex, each segment is extended (doubling, then halving back to the last length
that held) as far as its fit holds at every key; a vertex that turns by more than CORNER_DEGREES
is always a breakpoint, so a corner stays a corner. A segment of one edge is the edge itself
(zero tangents).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# A vertex where the outline turns by more than this (at any key) is always a breakpoint, so a
# corner stays a corner and is never rounded over. Not more: the bound is on the vertices, and 90
# degrees (2.3 % off the aquatic Lottie) lets a segment round a rectangle's corner over.
CORNER_DEGREES = 60.0
# Gauss-Newton steps on the vertices' parameters after the chord-length fit.
REFINE_STEPS = 2
# An edge longer than this many of the loop's median edges is held at points along it, one median
# edge apart: a cubic held only at the vertices clustered at its two ends is free to bow across
# it. Shorter edges are not: the chords of a finely sampled curve are the curve.
LONG_EDGE = 2.0


@dataclass(frozen=True)
class BezierLoop:
    """A closed loop of cubic Bézier segments at each of K keys: breakpoints (S,), indices into
    the polyline's vertices, increasing but for the wrap; vertices (K, S, 2) the polyline's points
    there; in_tangents and out_tangents (K, S, 2) relative to the vertex, as Lottie writes them
    (segment s runs from vertex s with its out tangent to vertex s + 1, with that one's in
    tangent; the last segment closes the loop); error the farthest the curves stray, as bounded."""

    breakpoints: np.ndarray
    vertices: np.ndarray
    in_tangents: np.ndarray
    out_tangents: np.ndarray
    error: float


def turning_degrees(points: np.ndarray) -> np.ndarray:
    """(n,): how far a closed loop (K, n, 2) turns at each vertex, the most over the keys, degrees."""
    pts = np.asarray(points, dtype=np.float64)
    incoming = pts - np.roll(pts, 1, axis=1)
    outgoing = np.roll(pts, -1, axis=1) - pts
    cross = incoming[..., 0] * outgoing[..., 1] - incoming[..., 1] * outgoing[..., 0]
    dot = (incoming * outgoing).sum(axis=-1)
    return np.degrees(np.abs(np.arctan2(cross, dot))).max(axis=0)


def _bernstein(t: np.ndarray) -> np.ndarray:
    """(len(t), 4): the cubic Bernstein weights at each parameter."""
    s = 1.0 - t
    return np.column_stack([s**3, 3.0 * s * s * t, 3.0 * s * t * t, t**3])


def fit_segment(
    points: np.ndarray, refine: int = REFINE_STEPS, spacing: float = np.inf
) -> tuple[np.ndarray, np.ndarray, float]:
    """One cubic from points[:, 0] to points[:, -1] through the polyline points (K, m + 1, 2) at
    each key, its inner control points fitted by least squares to the vertices, and to points
    `spacing` apart along the edges longer than LONG_EDGE times that, at parameters shared by
    every key: (first control points (K, 2), second control points (K, 2), the farthest a held
    point lies from the curve point of its parameter, over the keys). Vectorised over the keys:
    the design matrix is the same at every key, so one pseudo-inverse of it solves them all."""
    pts = np.asarray(points, dtype=np.float64)
    start, end = pts[:, 0], pts[:, -1]
    m = pts.shape[1] - 1
    if m <= 1:
        return start.copy(), end.copy(), 0.0  # one edge: the edge itself, exactly
    lengths = np.sqrt((np.diff(pts, axis=1) ** 2).sum(axis=-1)).mean(axis=0)
    total = float(lengths.sum())
    if not total > 0.0:
        spread = float(np.sqrt(((pts - start[:, None]) ** 2).sum(axis=-1)).max())
        return start.copy(), end.copy(), spread
    pts, lengths = held_points(pts, lengths, spacing)
    t = np.concatenate([[0.0], np.cumsum(lengths)]) / total
    best = None
    for step in range(refine + 1):
        weights = _bernstein(t)
        first, second, control = _solve(pts, weights)
        miss = weights @ control - pts  # (K, points, 2): each held point's curve point less the point
        vertex_error = float(np.sqrt((miss * miss).sum(axis=-1).max()))
        if best is None or vertex_error < best[2]:
            best = (first, second, vertex_error)
        if step == refine:
            break
        t = _reparameterise(t, control, miss)
        if t is None:
            break
    return best


def held_points(pts: np.ndarray, lengths: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """The polyline (K, m + 1, 2) with points inserted evenly, `spacing` apart at most, along each
    edge longer than LONG_EDGE times that (`lengths` (m,), over the keys); and the new edges'
    lengths. An inserted point is a fixed blend of its edge's two vertices, so between two keys it
    moves linearly as they do and the keys' bound still bounds every frame between them."""
    long = lengths > LONG_EDGE * spacing
    if not long.any():
        return pts, lengths
    pieces = np.where(long, np.ceil(lengths / spacing), 1).astype(np.int64)
    edge = np.repeat(np.arange(len(lengths)), pieces)
    first_piece = np.repeat(np.cumsum(pieces) - pieces, pieces)  # each inserted point's edge's first
    fraction = (np.arange(len(edge)) - first_piece) / pieces[edge]
    inserted = pts[:, edge] + fraction[None, :, None] * (pts[:, edge + 1] - pts[:, edge])
    dense = np.concatenate([inserted, pts[:, -1:]], axis=1)
    return dense, np.repeat(lengths / pieces, pieces)


def _solve(pts: np.ndarray, weights: np.ndarray):
    """The inner control points fitted by least squares at the parameters whose Bernstein weights
    are `weights`, and the control polygons (K, 4, 2). They are solved for as offsets from the
    chord's thirds, the control points of the straight segment: where the vertices do not decide
    them (a segment of two edges), the minimum-norm solution is then the curve nearest the
    straight line, not the one whose control points lie nearest the coordinates' origin, whose
    tangents reach out hundreds of units."""
    start, end = pts[:, 0], pts[:, -1]
    inner = weights[1:-1]
    first_third, second_third = (2.0 * start + end) / 3.0, (start + 2.0 * end) / 3.0
    straight = (
        inner[None, :, 0, None] * start[:, None]
        + inner[None, :, 1, None] * first_third[:, None]
        + inner[None, :, 2, None] * second_third[:, None]
        + inner[None, :, 3, None] * end[:, None]
    )
    offsets = np.linalg.pinv(inner[:, 1:3]) @ (pts[:, 1:-1] - straight)  # (K, 2, 2): per key
    first, second = first_third + offsets[:, 0], second_third + offsets[:, 1]
    control = np.stack([start, first, second, end], axis=1)
    return first, second, control


def _reparameterise(t, control, miss):
    """One Gauss-Newton step for each inner vertex's parameter, shared by the keys; None where it
    would leave the parameters out of order."""
    s = 1.0 - t
    d1 = np.stack([-3 * s * s, 3 * s * s - 6 * s * t, 6 * s * t - 3 * t * t, 3 * t * t], axis=1)
    d2 = np.stack([6 * s, -12 * s + 6 * t, 6 * s - 12 * t, 6 * t], axis=1)
    v1 = d1 @ control
    v2 = d2 @ control
    numerator = (miss * v1).sum(axis=(0, 2))
    denominator = (v1 * v1 + miss * v2).sum(axis=(0, 2))
    step = np.where(denominator > 0.0, numerator / np.where(denominator > 0.0, denominator, 1.0), 0.0)
    new = t.copy()
    new[1:-1] = t[1:-1] - step[1:-1]
    if not (np.diff(new) > 0.0).all():
        return None
    return new


def fit_loop(points: np.ndarray, budget: float) -> BezierLoop:
    """The closed loop (K, n, 2) at K keys as cubic Bézier segments with fixed breakpoints, every
    vertex within `budget` of its key's curve (see the module's docstring). A budget of 0, or a
    loop of fewer than 4 vertices, gives the polyline itself: every vertex a breakpoint."""
    pts = np.asarray(points, dtype=np.float64)
    n = pts.shape[1]
    if n < 4 or not budget > 0.0 or not np.isfinite(pts).all():
        return _polyline(pts)
    turns = turning_degrees(pts)
    spacing = float(np.median(np.sqrt(((np.roll(pts, -1, axis=1) - pts) ** 2).sum(axis=-1)).mean(axis=0)))
    first = int(np.argmax(turns))
    order = (first + np.arange(n + 1)) % n  # around the loop and back to the start
    corners = np.flatnonzero(turns[order] > CORNER_DEGREES)
    breakpoints, outs, ins = [], [], []
    error = 0.0
    s = 0
    while s < n:
        limit = int(corners[corners > s].min()) if (corners > s).any() else n
        e, held = _farthest_fit(pts, order, s, limit, budget, spacing)
        breakpoints.append(int(order[s]))
        outs.append(held[0])
        ins.append(held[1])
        error = max(error, held[2])
        s = e
    index = np.asarray(breakpoints, dtype=np.int64)
    vertices = pts[:, index]
    out_tangents = np.stack(outs, axis=1) - vertices
    # Segment s ends at vertex s + 1: its second control point is that vertex's in tangent.
    in_tangents = np.roll(np.stack(ins, axis=1), 1, axis=1) - vertices
    return BezierLoop(index, vertices, in_tangents, out_tangents, error)


def _farthest_fit(pts: np.ndarray, order: np.ndarray, start: int, limit: int, budget: float, spacing: float):
    """(end, fit) of the longest segment from order[start] found to hold within `budget`, ending at
    order[limit] at the farthest: lengths doubling until one fails, then halving the gap between
    the last that held and the first that failed. Only segments checked to hold are returned."""
    held_end, held = start + 1, fit_segment(pts[:, order[start : start + 2]], spacing=spacing)
    step, failed = 2, None
    while held_end < limit:
        end = min(start + step, limit)
        trial = fit_segment(pts[:, order[start : end + 1]], spacing=spacing)
        if trial[2] > budget:
            failed = end
            break
        held_end, held, step = end, trial, step * 2
    while failed is not None and failed - held_end > 1:
        middle = (held_end + failed) // 2
        trial = fit_segment(pts[:, order[start : middle + 1]], spacing=spacing)
        if trial[2] > budget:
            failed = middle
        else:
            held_end, held = middle, trial
    return held_end, held


def _polyline(pts: np.ndarray) -> BezierLoop:
    zeros = np.zeros_like(pts)
    return BezierLoop(np.arange(pts.shape[1]), pts.copy(), zeros, zeros.copy(), 0.0)


def evaluate_loop(vertices: np.ndarray, in_tangents: np.ndarray, out_tangents: np.ndarray, samples: int) -> np.ndarray:
    """Points along a closed Bézier loop (S, 2 each, tangents relative as Lottie's), `samples` per
    segment from its start on: (S * samples, 2)."""
    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 2)
    if not len(v):
        return np.zeros((0, 2))
    start, end = v, np.roll(v, -1, axis=0)
    first = v + np.asarray(out_tangents, dtype=np.float64).reshape(-1, 2)
    second = end + np.roll(np.asarray(in_tangents, dtype=np.float64).reshape(-1, 2), -1, axis=0)
    weights = _bernstein(np.arange(samples) / samples)  # (samples, 4)
    control = np.stack([start, first, second, end], axis=1)  # (S, 4, 2)
    return np.einsum("tc,scd->std", weights, control).reshape(-1, 2)
