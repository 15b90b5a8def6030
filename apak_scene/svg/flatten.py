"""Subpaths to polylines in the root viewport, within a chord tolerance of every curve.

Béziers are subdivided uniformly with the bound of Wang's formula, arcs by angle with the
sagitta bound, both after the transform, so that scaled shapes keep the same accuracy.
"""

from __future__ import annotations

import math

import numpy as np

from .path_data import Subpath

_MAX_SEGMENTS_PER_CURVE = 4096


def _transform_points(m: np.ndarray, pts) -> np.ndarray:
    """Points (one, or an array of them) through the 3x3 affine map `m`, as an (n, 2) array."""
    p = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
    with np.errstate(all="ignore"):  # non-finite input is refused by the caller's coordinate check
        return p @ m[:2, :2].T + m[:2, 2]


def _arc_linear(m, seg):
    """The 2x2 map from the unit circle to the transformed ellipse, and its centre."""
    _, cx, cy, rx, ry, phi, _, _, _ = seg
    c, s = math.cos(phi), math.sin(phi)
    a = m[:2, :2] @ np.array([[c * rx, -s * ry], [s * rx, c * ry]])
    return a, _transform_points(m, (cx, cy))[0]


def control_points(subpaths: list[Subpath], m: np.ndarray) -> np.ndarray:
    """Points whose bounding box holds the transformed subpaths (an arc's whole ellipse box)."""
    pts = []
    for sp in subpaths:
        pts.append(_transform_points(m, sp.start))
        for seg in sp.segments:
            if seg[0] == "A":
                a, c = _arc_linear(m, seg)
                ext = np.sqrt((a**2).sum(axis=1))  # the full ellipse's half extents in x and y
                pts.append(np.array([c - ext, c + ext]))
                pts.append(_transform_points(m, seg[-1]))
            else:
                pts.append(_transform_points(m, seg[1:]))
    return np.concatenate(pts) if pts else np.zeros((0, 2))


def _segment_count(value: float) -> int:
    if not math.isfinite(value):
        return _MAX_SEGMENTS_PER_CURVE
    return int(min(_MAX_SEGMENTS_PER_CURVE, max(1, math.ceil(value))))


def flatten(sp: Subpath, m: np.ndarray, tol: float) -> np.ndarray:
    """The subpath as a polyline in root coordinates, within `tol` of every curve."""
    out = [_transform_points(m, sp.start)]
    cur = out[0][0]
    for seg in sp.segments:
        kind = seg[0]
        if kind == "L":
            p = _transform_points(m, seg[1])
        elif kind == "Q":
            p0 = cur
            p1, p2 = _transform_points(m, seg[1:])
            # Wang's bound: |B''| = 2|p0 - 2p1 + p2|, chord error <= |B''| / (8 n^2).
            dd = float(np.linalg.norm(p0 - 2 * p1 + p2))
            n = _segment_count(math.sqrt(dd / (4.0 * tol)))
            t = (np.arange(1, n + 1) / n)[:, None]
            p = (1 - t) ** 2 * p0 + 2 * (1 - t) * t * p1 + t**2 * p2
            p[-1] = p2
        elif kind == "C":
            p0 = cur
            p1, p2, p3 = _transform_points(m, seg[1:])
            # Wang's bound: |B''| <= 6 max|second differences|, chord error <= |B''| / (8 n^2).
            dd = max(float(np.linalg.norm(p0 - 2 * p1 + p2)), float(np.linalg.norm(p1 - 2 * p2 + p3)))
            n = _segment_count(math.sqrt(0.75 * dd / tol))
            t = (np.arange(1, n + 1) / n)[:, None]
            u = 1 - t
            p = u**3 * p0 + 3 * u**2 * t * p1 + 3 * u * t**2 * p2 + t**3 * p3
            p[-1] = p3
        else:  # A
            p = _flatten_arc(m, seg, tol)
        p = p.reshape(-1, 2)
        out.append(p)
        cur = p[-1]
    return np.concatenate(out)


def _flatten_arc(m: np.ndarray, seg, tol: float) -> np.ndarray:
    a, c = _arc_linear(m, seg)
    th1, dth = seg[6], seg[7]
    r_max = float(np.linalg.svd(a, compute_uv=False)[0])
    # Sagitta of a step of angle h on a circle of radius r_max: r_max (1 - cos(h / 2)).
    if tol < r_max:
        h = 2.0 * math.acos(1.0 - tol / r_max)
        n = _segment_count(abs(dth) / h)
    else:
        n = 1
    n = max(n, int(math.ceil(abs(dth) / (math.pi / 2) - 1e-9)))  # at least one step per quarter turn
    th = th1 + dth * np.arange(1, n + 1) / n
    p = c + np.column_stack([np.cos(th), np.sin(th)]) @ a.T
    p[-1] = _transform_points(m, seg[-1])[0]
    return p


def clean_loop(pts: np.ndarray) -> np.ndarray | None:
    """Drop repeated consecutive points and the closing point; None below 3 distinct points."""
    if len(pts) == 0:
        return None
    keep = np.ones(len(pts), dtype=bool)
    keep[1:] = np.any(pts[1:] != pts[:-1], axis=1)
    pts = pts[keep]
    while len(pts) > 1 and np.all(pts[-1] == pts[0]):
        pts = pts[:-1]
    if len(np.unique(pts, axis=0)) < 3:
        return None
    return pts
