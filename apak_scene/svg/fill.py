"""Fill rules: a shape's flattened subpaths to the region SVG paints, and that region's loops.

Every shape's subpaths (open ones closed, as SVG fills them) are resolved with shapely into the
region the rule fills: the subpaths are noded, and every face of the arrangement is kept when
its winding number is odd (evenodd) or non-zero (nonzero). The region's exterior rings
(counter-clockwise) and interior rings (clockwise) are the loops, so the result is correct
under the even-odd rule that `VectorPath` uses. A simple path of non-crossing subpaths keeps
one loop per subpath.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from ..polygon import polygon_parts

# Point-edge pairs tested at once: larger problems query an STRtree, and crossings are summed
# in chunks of this size, so memory stays bounded.
_PAIRS_AT_ONCE = 4_000_000


def fill_region(loops: list[np.ndarray], rule: str):
    """The region the fill rule ("evenodd" or "nonzero") paints, as a shapely (Multi)Polygon."""
    if len(loops) == 1:
        ring = shapely.LinearRing(loops[0])
        if ring.is_simple:
            return Polygon(ring)
    lines = shapely.MultiLineString([np.vstack([lp, lp[:1]]) for lp in loops])
    noded = shapely.union_all(shapely.get_parts(lines))
    faces = shapely.get_parts(shapely.polygonize(shapely.get_parts(noded)))
    if len(faces) == 0:
        return Polygon()
    probes = shapely.get_coordinates(shapely.point_on_surface(faces))
    w = _winding_numbers(probes, loops)
    inside = (w % 2 == 1) if rule == "evenodd" else (w != 0)
    kept = faces[inside]
    if len(kept) == 0:
        return Polygon()
    region = shapely.union_all(kept)
    if not region.is_valid:
        region = shapely.make_valid(region)
    return region


def _winding_numbers(points: np.ndarray, loops: list[np.ndarray]) -> np.ndarray:
    """Winding number of every point with respect to all the loops (closed implicitly)."""
    a = np.concatenate(loops)
    b = np.concatenate([np.roll(lp, -1, axis=0) for lp in loops])
    if len(points) * len(a) <= _PAIRS_AT_ONCE:
        pi = np.repeat(np.arange(len(points)), len(a))
        ej = np.tile(np.arange(len(a)), len(points))
    else:
        # Only edges whose boxes meet the ray from each point towards +x can cross it.
        tree = shapely.STRtree(shapely.linestrings(np.stack([a, b], axis=1)))
        far = float(max(a[:, 0].max(), b[:, 0].max())) + 1.0
        rays = shapely.linestrings(
            np.stack([points, np.column_stack([np.full(len(points), far), points[:, 1]])], axis=1)
        )
        pi, ej = tree.query(rays)
    return _crossings(points, a, b, pi, ej)


def _crossings(points, a, b, pi, ej) -> np.ndarray:
    """Signed crossings of the rays from points[pi] towards +x with the edges a[ej] -> b[ej], summed per point."""
    w = np.zeros(len(points), dtype=np.int64)
    for s in range(0, len(pi), _PAIRS_AT_ONCE):
        i, j = pi[s : s + _PAIRS_AT_ONCE], ej[s : s + _PAIRS_AT_ONCE]
        px, py = points[i, 0], points[i, 1]
        ax, ay, bx, by = a[j, 0], a[j, 1], b[j, 0], b[j, 1]
        cross = (bx - ax) * (py - ay) - (px - ax) * (by - ay)
        up = (ay <= py) & (by > py) & (cross > 0)
        down = (ay > py) & (by <= py) & (cross < 0)
        np.add.at(w, i, up.astype(np.int64) - down.astype(np.int64))
    return w


def oriented_rings(poly: Polygon) -> list[np.ndarray]:
    """The polygon's exterior ring (counter-clockwise) then its holes (clockwise), closing
    point dropped, rings below three points left out."""
    poly = orient(poly, sign=1.0)
    rings = [_ring_array(ring.coords) for ring in [poly.exterior, *poly.interiors]]
    return [r for r in rings if len(r) >= 3]


def region_loops(region) -> list[np.ndarray]:
    """Exterior rings (CCW) each followed by its holes (CW), largest polygon first."""
    return [ring for poly in sorted(polygon_parts(region), key=lambda p: -p.area) for ring in oriented_rings(poly)]


def _ring_array(coords) -> np.ndarray:
    a = np.asarray(coords, dtype=np.float64)[:, :2]
    if len(a) > 1 and np.all(a[0] == a[-1]):
        a = a[:-1]
    return a
