"""Lottie shapes as cubic Béziers at many frames at once, and those Béziers as polylines.

Every shape is one closed loop of cubic segments, held as an (S, V, 4, 2) array: S frames, V
segments of four control points, in the shape's own coordinates (Lottie's, y down). The drawing
instructions are the specification's: an ellipse from its top point clockwise with tangents of
E_t = 0.5519... times the radius; a rectangle from its top-right corner clockwise, with rounded
corners where `r` > 0; a polystar's first corner straight up from its centre, the rest clockwise,
alternating outer and inner radius for a star, its roundness a tangent along the circle of
`roundness` times 2 pi r / (4 points).

Flattening samples each segment at the same parameters at every frame (a count from Wang's bound
on the segment's largest second difference over all frames), so a loop has one point count for the
whole animation and points correspond from frame to frame, as keyframed outlines need; and since a
Bézier is linear in its control points, interpolating two flattened keys is flattening the
interpolated key.
"""

from __future__ import annotations

import math

import numpy as np

from ..polygon import signed_area
from .properties import Property, PropertyError

E_T = 0.5519150244935105707435627  # the specification's circle-quadrant tangent factor
MAX_SEGMENTS_PER_CURVE = 256
MAX_POLYSTAR_POINTS = 1000


def _bezier_value(value, what: str) -> tuple[np.ndarray, bool]:
    """A Lottie bezier object as (V, 4, 2) segment control points, closed or not. An open path is
    closed by a straight segment, as a fill closes it."""
    if isinstance(value, list) and len(value) == 1:  # keyframe values are wrapped in a list
        value = value[0]
    if not isinstance(value, dict):
        raise PropertyError(f"{what} is not a bezier")
    try:
        v = np.asarray(value.get("v", []), dtype=np.float64).reshape(-1, 2)
        i = np.asarray(value.get("i", []), dtype=np.float64).reshape(-1, 2)
        o = np.asarray(value.get("o", []), dtype=np.float64).reshape(-1, 2)
    except (TypeError, ValueError):
        raise PropertyError(f"{what}: vertices and tangents must be pairs of numbers") from None
    if len(i) != len(v) or len(o) != len(v):
        raise PropertyError(f"{what}: {len(v)} vertices but {len(i)} in and {len(o)} out tangents")
    if not (np.all(np.isfinite(v)) and np.all(np.isfinite(i)) and np.all(np.isfinite(o))):
        raise PropertyError(f"{what} is not finite")
    closed = bool(value.get("c", False))
    nxt = np.roll(np.arange(len(v)), -1)
    controls = np.stack([v, v + o, v[nxt] + i[nxt], v[nxt]], axis=1)
    if not closed and len(v):
        controls[-1, 1] = controls[-1, 0]
        controls[-1, 2] = controls[-1, 3]
    return controls, closed


def segment_counts(controls: np.ndarray, tol: float) -> np.ndarray:
    """Segments per cubic (V,) so that the chord error is at most `tol` at every frame of (S, V, 4, 2)."""
    d1 = np.linalg.norm(controls[..., 0, :] - 2 * controls[..., 1, :] + controls[..., 2, :], axis=-1)
    d2 = np.linalg.norm(controls[..., 1, :] - 2 * controls[..., 2, :] + controls[..., 3, :], axis=-1)
    dd = np.maximum(d1, d2).max(axis=0)
    n = np.ceil(np.sqrt(0.75 * dd / tol))
    # The curve lies in the hull of its control points: one chord is enough where the inner two are
    # within tol of it (straight segments, whose zero tangents Wang's bound would still count).
    chord = controls[..., 3, :] - controls[..., 0, :]
    length = np.maximum(np.linalg.norm(chord, axis=-1), 1e-300)
    rel = [controls[..., k, :] - controls[..., 0, :] for k in (1, 2)]
    off = [np.abs(chord[..., 0] * r[..., 1] - chord[..., 1] * r[..., 0]) / length for r in rel]
    along = [np.einsum("...d,...d->...", chord, r) / length for r in rel]
    inside = (along[0] >= -tol) & (along[0] <= length + tol) & (along[1] >= -tol) & (along[1] <= length + tol)
    flat = ((np.maximum(off[0], off[1]) <= tol) & inside).all(axis=0)
    n = np.where(flat, 1, n)
    return np.clip(np.nan_to_num(n, nan=1.0), 1, MAX_SEGMENTS_PER_CURVE).astype(np.int64)


def flatten(controls: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """(S, V, 4, 2) cubics to (S, sum(counts), 2) polylines: each segment's first point and its
    inner samples (its end is the next segment's start)."""
    segment = np.repeat(np.arange(len(counts)), counts)
    u = np.concatenate([np.arange(n) / n for n in counts])[:, None]
    v = 1.0 - u
    basis = np.concatenate([v**3, 3 * v * v * u, 3 * v * u * u, u**3], axis=1)  # (N, 4)
    return np.einsum("nk,snkd->snd", basis, controls[:, segment])


def polyline_controls(points: np.ndarray) -> np.ndarray:
    """(S, N, 2) closed polylines as straight cubics (S, N, 4, 2)."""
    nxt = np.roll(points, -1, axis=1)
    return np.stack([points, points, nxt, nxt], axis=2)


def resample_loop(loop: np.ndarray, count: int) -> np.ndarray:
    """A closed polyline resampled to `count` points evenly spaced by arc length from its first point."""
    closed = np.vstack([loop, loop[:1]])
    length = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(closed, axis=0), axis=1))])
    at = np.arange(count) / count * length[-1]
    return np.column_stack([np.interp(at, length, closed[:, 0]), np.interp(at, length, closed[:, 1])])


class ShapeProperty:
    """A path's `ks`: static or keyframed Béziers, evaluated as cubics at many frames.

    Keys with one vertex count interpolate their control points, as players do. Keys whose vertex
    counts differ cannot: each key is flattened, turned the way the first key turns, resampled by
    arc length to the largest count from its first vertex (so the start points stay matched), and
    those polylines interpolate instead."""

    def __init__(self, prop: dict, what: str, tol_local: float):
        keys = prop.get("k")
        animated = prop.get("a") == 1 or (isinstance(keys, list) and keys and isinstance(keys[0], dict))
        if not animated:
            self.controls = _bezier_value(keys, what)[0][None]
            self.index = None
            return
        values, previous_end = [], None
        index_keys = []
        for n, key in enumerate(keys):
            value = key.get("s", previous_end) if isinstance(key, dict) else None
            if value is None:
                raise PropertyError(f"{what}: keyframe {n} has no value")
            previous_end = key.get("e")
            values.append(_bezier_value(value, f"{what}: keyframe {n}")[0])
            index_keys.append({**{k: key[k] for k in ("t", "h", "i", "o") if k in key}, "s": [float(n)]})
        # The keys' own index as a scalar property: its eased value between key k and k + 1 is k + w.
        self.index = Property({"a": 1, "k": index_keys}, 1, what=what)
        if len({len(c) for c in values}) == 1:
            self.controls = np.stack(values)
        else:
            self.controls = self._resampled(values, tol_local)

    @staticmethod
    def _resampled(values: list[np.ndarray], tol_local: float) -> np.ndarray:
        loops = []
        for c in values:
            loop = flatten(c[None], segment_counts(c[None], tol_local))[0]
            if loops and np.sign(signed_area(loop)) != np.sign(signed_area(loops[0])):
                loop = np.vstack([loop[:1], loop[:0:-1]])  # the other way round, from the same first point
            loops.append(loop)
        count = max(len(lp) for lp in loops)
        return polyline_controls(np.stack([resample_loop(lp, count) for lp in loops]))

    def hold_times(self) -> np.ndarray:
        return np.zeros(0) if self.index is None else self.index.hold_times()

    def at(self, frames: np.ndarray) -> np.ndarray:
        if self.index is None:
            return np.repeat(self.controls, len(frames), axis=0)
        f = self.index.at(frames)[:, 0]
        last = len(self.controls) - 1
        k0 = np.clip(np.floor(f), 0, max(last - 1, 0)).astype(np.int64)
        k1 = np.minimum(k0 + 1, last)
        w = (f - k0)[:, None, None, None]
        return (1.0 - w) * self.controls[k0] + w * self.controls[k1]


def _corner(x, y) -> np.ndarray:
    return np.stack([x, y], axis=-1)


def ellipse_controls(p: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(S, 4, 4, 2) from centres (S, 2) and sizes (S, 2)."""
    r = s / 2.0
    t = r * E_T
    x, y = p[:, 0], p[:, 1]
    zero = np.zeros_like(x)
    vertices = [_corner(x, y - r[:, 1]), _corner(x + r[:, 0], y), _corner(x, y + r[:, 1]), _corner(x - r[:, 0], y)]
    ins = [_corner(-t[:, 0], zero), _corner(zero, -t[:, 1]), _corner(t[:, 0], zero), _corner(zero, t[:, 1])]
    outs = [_corner(t[:, 0], zero), _corner(zero, t[:, 1]), _corner(-t[:, 0], zero), _corner(zero, -t[:, 1])]
    return _loop_controls(vertices, ins, outs)


def _loop_controls(vertices, ins, outs) -> np.ndarray:
    v = np.stack(vertices, axis=1)
    i = np.stack(ins, axis=1)
    o = np.stack(outs, axis=1)
    nv = np.roll(v, -1, axis=1)
    ni = np.roll(i, -1, axis=1)
    return np.stack([v, v + o, nv + ni, nv], axis=2)


def rectangle_controls(p: np.ndarray, s: np.ndarray, r: np.ndarray) -> np.ndarray:
    """(S, V, 4, 2): four corners, or eight vertices where any frame rounds them (one count throughout)."""
    left, right = p[:, 0] - s[:, 0] / 2, p[:, 0] + s[:, 0] / 2
    top, bottom = p[:, 1] - s[:, 1] / 2, p[:, 1] + s[:, 1] / 2
    zero = np.zeros_like(left)
    if not np.any(r > 0):
        corners = [_corner(right, top), _corner(right, bottom), _corner(left, bottom), _corner(left, top)]
        none = [_corner(zero, zero)] * 4
        return _loop_controls(corners, none, none)
    rounded = np.minimum(np.minimum(np.abs(s[:, 0]) / 2, np.abs(s[:, 1]) / 2), np.maximum(r, 0.0))
    t = rounded * E_T
    vertices = [
        _corner(right, top + rounded),
        _corner(right, bottom - rounded),
        _corner(right - rounded, bottom),
        _corner(left + rounded, bottom),
        _corner(left, bottom - rounded),
        _corner(left, top + rounded),
        _corner(left + rounded, top),
        _corner(right - rounded, top),
    ]
    z = _corner(zero, zero)
    ins = [_corner(zero, -t), z, _corner(t, zero), z, _corner(zero, t), z, _corner(-t, zero), z]
    outs = [z, _corner(zero, t), z, _corner(-t, zero), z, _corner(zero, -t), z, _corner(t, zero)]
    return _loop_controls(vertices, ins, outs)


def polystar_controls(p, outer_r, inner_r, outer_round, inner_round, rotation, points: int, star: bool) -> np.ndarray:
    """(S, V, 4, 2) for a star (2 * points corners) or a polygon (points corners); scalars are (S,)."""
    corners = 2 * points if star else points
    step = 2.0 * math.pi / corners
    vertices, ins, outs = [], [], []
    for k in range(corners):
        outer = not star or k % 2 == 0
        radius = outer_r if outer else inner_r
        roundness = (outer_round if outer else inner_round) / 100.0
        angle = np.radians(rotation) - math.pi / 2 + k * step
        cos, sin = np.cos(angle), np.sin(angle)
        vertices.append(_corner(p[:, 0] + radius * cos, p[:, 1] + radius * sin))
        length = roundness * 2.0 * math.pi * radius / (4.0 * points)
        tangent = _corner(-sin * length, cos * length)  # along the circle, clockwise on screen
        outs.append(tangent)
        ins.append(-tangent)
    return _loop_controls(vertices, ins, outs)


def check_points(value: float, what: str) -> int:
    if not (1 <= value <= MAX_POLYSTAR_POINTS):
        raise PropertyError(f"{what}: {value:g} points; 1 to {MAX_POLYSTAR_POINTS} are drawn")
    return int(value)
