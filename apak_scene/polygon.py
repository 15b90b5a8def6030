"""Plane polygons: signed area, and regions from closed loops under the even-odd rule.

One module for the whole project, at the bottom layer, so the scene checks, the slice meshes,
the frame contacts and the metrics all read an outline the same way.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import shapely
from shapely.geometry import Polygon


def signed_area(loop: np.ndarray) -> float:
    """Shoelace area of a closed loop (first point not repeated): positive when counter-clockwise."""
    x, y = loop[:, 0], loop[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def area_centroid(loops: Iterable[np.ndarray]) -> np.ndarray:
    """The area-weighted centroid of loops, each by its own area (the mean of their points where
    they have none)."""
    loops = [np.asarray(lp, dtype=np.float64) for lp in loops]
    num, den = np.zeros(2), 0.0
    for lp in loops:
        a = abs(signed_area(lp))
        x, y = lp[:, 0], lp[:, 1]
        xn, yn = np.roll(x, -1), np.roll(y, -1)
        cross = x * yn - xn * y
        s = cross.sum()
        c = np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (3 * s) if abs(s) > 0 else lp.mean(axis=0)
        num += a * c
        den += a
    if den <= 0:
        return np.vstack(loops).mean(axis=0)
    return num / den


def polygon_parts(geom) -> list[Polygon]:
    """The polygons of a geometry, points and lines dropped."""
    if geom is None or geom.is_empty:
        return []
    if geom.geom_type == "Polygon":
        return [geom]
    if hasattr(geom, "geoms"):
        return [p for g in geom.geoms for p in polygon_parts(g)]
    return []


def areal(geom) -> shapely.Geometry:
    """Only the areal part of a geometry, as one (multi)polygon: make_valid and overlays add lines and points."""
    parts = [p for p in polygon_parts(geom) if p.area > 0.0]
    if not parts:
        return Polygon()
    return shapely.union_all(parts) if len(parts) > 1 else parts[0]


def loop_region(loop) -> shapely.Geometry:
    """The region one closed loop encloses, a self-crossing loop resolved by make_valid (empty if degenerate)."""
    pts = np.asarray(loop, dtype=np.float64).reshape(-1, 2)
    if len(pts) < 3:
        return Polygon()
    poly = Polygon(pts)
    return poly if poly.is_valid else areal(shapely.make_valid(poly))


# Geometries are immutable, so one empty polygon serves every fill (Polygon() parses WKT each time).
_EMPTY = Polygon()


def even_odd_shape(loops: Iterable[np.ndarray]) -> shapely.Geometry:
    """The even-odd fill of closed loops: a loop inside another is a hole, one inside that an island."""
    shape = _EMPTY
    for loop in loops:
        region = loop_region(loop)
        if not region.is_empty and region.area > 0.0:
            shape = areal(shapely.symmetric_difference(shape, region))
    return shape
