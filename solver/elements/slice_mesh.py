"""One slice of a spacetime element: the offset, sampled and triangulated element shape (paper Sect. 3.1).

`build_slice(element)` turns an element's rest artwork (``keys[0]`` of every path) into a
`SliceMesh`:

* **Normalisation.** All rest points are mapped to the element's unit square,
  ``points_unit = (points - unit_offset) * unit_scale`` with ``unit_offset`` the centre of the
  artwork's bounding box and ``unit_scale = 1 / max(bbox width, bbox height)``: the artwork fits
  ``[-0.5, 0.5]^2`` with its bounding box centred on the origin, aspect ratio kept.
* **Silhouette.** Every path is filled even-odd (symmetric difference of its loops); the element
  silhouette is the union of all paths' filled regions. Holes of the artwork are kept in the
  silhouette (it is exported) but are not part of the slice.
* **Offset outline.** The silhouette is offset outward by ``element.offset`` (Δs, unit-square
  units, round joins). If the offset silhouette still has several parts, it is closed
  morphologically (``buffer(r).buffer(-r)`` with r growing from Δs until the result is one part;
  the convex hull if even r = 1 fails). Only the outer ring is kept: the slice is that ring, filled.
* **Boundary samples.** ``boundary_samples`` points evenly spaced by arc length along the outline,
  counter-clockwise.
* **Coverage strategy.** A polygon through 14 samples cuts chords across convex parts of the
  outline and can cut into the artwork (star tips, square corners). For a given effective offset
  d (starting at Δs) we try ``phase_count`` phases of the even sampling (the arc-length position of
  the first sample, canonical arc-length origin = the outline's rightmost point), keep the phase
  whose sample polygon is simple, covers the silhouette and every artwork point and has the
  largest clearance (distance from the artwork to the polygon boundary); we accept it when that
  clearance is at least ``min_clearance`` (default Δs / 4). Otherwise d grows by ``offset_step``
  and we retry. The effective offset is stored (`effective_offset`) with the outline the samples
  were taken from (`offset_outline`); every boundary vertex lies on that outline.
* **Fitted boundary** (``boundary_sampling="fitted"``; the default ``"even"`` is the paper's
  sampling above alone). Even samples on an outline with a tail notch or fins must inflate the
  offset for every chord to clear the art (a fish's slice 1.67 times its art's area, 1.39 for the
  Δs-offset silhouette itself). A fitted boundary keeps the offset at Δs and puts its vertices where
  they are needed: on the Δs outline (sampled at `FITTED_RING_POINTS` positions), each chord
  reaching as far along it as it may while it keeps ``min_clearance`` from the art, and spanning at
  most 1 / count of the outline (so a circle keeps ``count`` vertices); of ``phase_count`` starts, the
  one with the fewest vertices, then the longest shortest edge. Where the even candidate is still
  smaller (a five-pointed star, whose even chords cut across the outline at its concave corners),
  it is taken instead; the slice is never larger than the even one.
* **Boundary sample count.** ``boundary_samples`` is the minimum. Few samples on an outline with
  spikes, thin limbs or ears cut chords through the artwork; the coverage strategy then has to
  inflate the offset (1.9 times the area of the Δs-offset silhouette for a star of 8 thin spikes),
  which is empty space in the packing. So the count is chosen first, once per element: the
  *sampling outside share* is the share of the artwork's area (even-odd fill of its silhouette)
  left outside the sample polygon of ``count`` samples on the outline at the requested offset Δs
  (best of the ``phase_count`` phases, `sampling_outside_share`). While it exceeds
  ``outside_threshold`` (default `DEFAULT_OUTSIDE_THRESHOLD`, 1 %) the count steps up by about √2
  (14 -> 20 -> 28 -> 40 -> 56, `boundary_sample_ladder`) up to ``max_boundary_samples`` (default
  56; never below the requested count). ``outside_threshold=None`` keeps the requested count. The
  requested count, the count used (``boundary_count``) and the share at both are stored on the
  mesh. Every slice of a spacetime element is a copy of this one slice, so all slices share the
  count. `art_outside_share(mesh)` measures the built mesh itself: the coverage strategy makes it
  0 (to round-off) for every mesh built here.
* **Interior samples.** A hexagonal lattice of spacing ``interior_spacing`` with one lattice point
  at the slice polygon's area centroid; lattice points at least ``0.5 * interior_spacing`` from the
  slice boundary are kept (if none survives, the polygon's pole of inaccessibility is used).
* **Triangulation.** Constrained Delaunay triangulation of the sample polygon with Shewchuk's
  Triangle (``pQY``: the boundary polygon as segments, no Steiner points anywhere), so vertices
  ``0..nb-1`` are the boundary samples in CCW order and the rest are interior samples.
* **Springs.** ``edges``: the unique triangulation edges. ``shear_edges``: for triangles ABC and BCD
  sharing BC, the edge AD (unique, not already a triangulation edge). ``negative_space_edges``: the
  convex hull of the slice minus the slice (its concavities) is triangulated on the boundary
  vertices (Triangle ``pcQY``); its edges that are neither triangulation nor shear edges. The three
  sets are disjoint.
* **Binding.** Every point of every rest loop of every path, the silhouette loops and the fill mesh
  points are expressed by barycentric coordinates in one slice triangle (`BoundPoints`): the
  containing triangle (for points on an edge the one where the point is deepest), or, for points
  outside every triangle, the nearest triangle with its exact (possibly slightly negative)
  barycentrics, so that replaying on the undeformed slice reproduces every point to round-off.
* **Fill.** A planar partition of the visible artwork: path i in paint order is visible where it is
  not covered by any later path; each visible region is triangulated (Triangle, ``pQ`` with hole
  points) and its faces get the path colour.

All geometry of a `SliceMesh` is in unit-square coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import shapely
import triangle as tr
from shapely.geometry import MultiPoint, Polygon
from shapely.geometry.polygon import orient
from shapely.ops import polylabel

from apak_scene.polygon import areal, even_odd_shape, polygon_parts, signed_area
from apak_scene.scene import BOUNDARY_SAMPLINGS
from solver.elements.bound_art import BoundFill, BoundPath, BoundPoints

if TYPE_CHECKING:  # only for annotations: importing apak_scene pulls in USD
    from apak_scene.scene import Element

_AREA_TOL = 1e-10  # smallest triangle area accepted in a slice (unit-square units)
DEFAULT_OUTSIDE_THRESHOLD = 0.01  # sampling outside share above which more boundary samples are used
DEFAULT_MAX_BOUNDARY_SAMPLES = 56  # the automatic count's cap (the requested count wins if larger)
FITTED_RING_POINTS = 512  # positions on the Δs outline a fitted boundary vertex may take


@dataclass
class SliceMesh:
    """The triangulated slice of one element, in its unit-square coordinates."""

    rest_vertices: np.ndarray  # (nv, 2) float64, boundary first (CCW), then interior
    triangles: np.ndarray  # (m, 3) int64, counter-clockwise
    boundary_count: int  # nb: vertices 0..nb-1 are the outer boundary, CCW
    edges: np.ndarray  # (E, 2) int64, unique triangulation edges, i < j
    shear_edges: np.ndarray  # (S, 2) int64
    negative_space_edges: np.ndarray  # (N, 2) int64, between boundary vertices across concavities
    paths: list[BoundPath]  # the rest artwork bound to the slice, one per element path, paint order
    silhouette: list[BoundPoints]  # outer ring(s) of the silhouette first (CCW), then its holes (CW)
    fill: BoundFill  # planar partition of the visible artwork, bound to the slice
    unit_scale: float  # points_unit = (points - unit_offset) * unit_scale
    unit_offset: np.ndarray  # (2,)
    rest_centroid: np.ndarray  # (2,) area centroid of the slice polygon
    offset: float = 0.04  # the element's Δs
    effective_offset: float = 0.04  # the offset actually used for the outline (>= offset, see coverage)
    offset_outline: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (K, 2) CCW ring sampled
    boundary_clearance: float = 0.0  # distance from the artwork to the slice boundary
    silhouette_loops: list[np.ndarray] = field(default_factory=list)  # the silhouette rings, unit coords
    path_loops: list[list[np.ndarray]] = field(default_factory=list)  # the rest loops per path, unit coords
    requested_boundary_samples: int = 0  # the count asked for (the minimum); boundary_count is the count used
    sampling_outside_share: float = 0.0  # art share outside the samples on the Δs outline, at boundary_count
    requested_outside_share: float = 0.0  # the same at requested_boundary_samples

    @property
    def vertex_count(self) -> int:
        return len(self.rest_vertices)

    @property
    def boundary(self) -> np.ndarray:
        """Outer boundary vertex indices, counter-clockwise."""
        return np.arange(self.boundary_count, dtype=np.int64)

    @property
    def interior(self) -> np.ndarray:
        return np.arange(self.boundary_count, len(self.rest_vertices), dtype=np.int64)

    @property
    def spring_count(self) -> int:
        return len(self.edges) + len(self.shear_edges) + len(self.negative_space_edges)

    def to_unit(self, points: np.ndarray) -> np.ndarray:
        """Element (scene) coordinates to unit-square coordinates."""
        return (np.asarray(points, dtype=np.float64) - self.unit_offset) * self.unit_scale

    def from_unit(self, points: np.ndarray) -> np.ndarray:
        """Unit-square coordinates back to the element's authored coordinates."""
        return np.asarray(points, dtype=np.float64) / self.unit_scale + self.unit_offset

    def slice_polygon(self) -> Polygon:
        return Polygon(self.rest_vertices[: self.boundary_count])

    @property
    def boundary_samples_raised(self) -> bool:
        """Whether the automatic count used more boundary samples than requested."""
        return self.boundary_count > self.requested_boundary_samples > 0


# ---------------------------------------------------------------------------------------------
# geometry helpers


def _ring_coords(ring) -> np.ndarray:
    """Coordinates of a shapely ring without the closing duplicate."""
    c = np.asarray(ring.coords, dtype=np.float64)
    if len(c) > 1 and np.all(c[0] == c[-1]):
        c = c[:-1]
    return c


def _single_outline(geom, start: float) -> Polygon:
    """One polygon (outer ring filled) from a possibly multi-part area: morphological closing."""
    parts = polygon_parts(geom)
    if len(parts) == 1:
        return Polygon(parts[0].exterior)
    r = max(start, 1e-3)
    while r <= 1.0:
        closed = polygon_parts(geom.buffer(r, quad_segs=16).buffer(-r, quad_segs=16))
        if len(closed) == 1:
            return Polygon(closed[0].exterior)
        r *= 1.5
    return Polygon(geom.convex_hull.exterior)


def _canonical_ring(poly: Polygon) -> np.ndarray:
    """The CCW exterior ring of poly, starting at its rightmost (then lowest) vertex."""
    ring = _ring_coords(orient(poly, 1.0).exterior)
    # drop consecutive duplicates
    keep = np.ones(len(ring), dtype=bool)
    keep[1:] = np.any(ring[1:] != ring[:-1], axis=1)
    ring = ring[keep]
    start = int(np.lexsort((ring[:, 1], -ring[:, 0]))[0])
    return np.roll(ring, -start, axis=0)


def _sample_ring(ring: np.ndarray, count: int, phase: float) -> np.ndarray:
    """count points evenly spaced by arc length along a closed ring; phase in [0, 1) of a spacing."""
    closed = np.vstack([ring, ring[:1]])
    seg = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    total = cum[-1]
    s = (np.arange(count) + phase) * (total / count)
    idx = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    u = (s - cum[idx]) / np.where(seg[idx] > 0, seg[idx], 1.0)
    return closed[idx] + u[:, None] * (closed[idx + 1] - closed[idx])


def _hex_lattice(poly: Polygon, spacing: float, margin: float) -> np.ndarray:
    c = np.asarray(poly.centroid.coords[0])
    minx, miny, maxx, maxy = poly.bounds
    h = spacing * np.sqrt(3.0) / 2.0
    j_lo, j_hi = int(np.floor((miny - c[1]) / h)) - 1, int(np.ceil((maxy - c[1]) / h)) + 1
    i_lo, i_hi = int(np.floor((minx - c[0]) / spacing)) - 2, int(np.ceil((maxx - c[0]) / spacing)) + 2
    pts = []
    for j in range(j_lo, j_hi + 1):
        shift = 0.5 * spacing if (j % 2) else 0.0
        for i in range(i_lo, i_hi + 1):
            pts.append((c[0] + i * spacing + shift, c[1] + j * h))
    pts = np.asarray(pts, dtype=np.float64)
    if len(pts) == 0:
        return np.zeros((0, 2))
    inside = shapely.contains_xy(poly, pts[:, 0], pts[:, 1])
    pts = pts[inside]
    if len(pts):
        d = shapely.distance(poly.exterior, shapely.points(pts))
        pts = pts[d >= margin - 1e-12]
    return pts


def _unique_edges(pairs: np.ndarray) -> np.ndarray:
    if len(pairs) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    pairs = np.sort(np.asarray(pairs, dtype=np.int64), axis=1)
    return np.unique(pairs, axis=0)


def _triangle_edges(tris: np.ndarray) -> np.ndarray:
    return _unique_edges(np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]]))


def shear_edges_of(triangles: np.ndarray) -> np.ndarray:
    """For every two triangles ABC and BCD sharing edge BC, the edge AD; unique, excluding triangulation edges."""
    tris = np.asarray(triangles, dtype=np.int64)
    opposite: dict[tuple[int, int], list[int]] = {}
    for t in tris:
        for k in range(3):
            a, b, c = int(t[k]), int(t[(k + 1) % 3]), int(t[(k + 2) % 3])
            key = (min(b, c), max(b, c))
            opposite.setdefault(key, []).append(a)
    pairs = []
    for opp in opposite.values():
        if len(opp) == 2 and opp[0] != opp[1]:
            pairs.append(opp)
    shear = _unique_edges(np.asarray(pairs, dtype=np.int64).reshape(-1, 2))
    return _difference(shear, _triangle_edges(tris))


def _difference(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rows of a (sorted pairs) not in b."""
    if len(a) == 0 or len(b) == 0:
        return a.reshape(-1, 2).astype(np.int64)
    bs = {tuple(r) for r in b.tolist()}
    keep = [r for r in a.tolist() if tuple(r) not in bs]
    return np.asarray(keep, dtype=np.int64).reshape(-1, 2)


def negative_space_edges_of(vertices: np.ndarray, boundary_count: int, exclude: np.ndarray) -> np.ndarray:
    """Edges of a triangulation of the slice's concavities (convex hull minus slice) not in `exclude`."""
    nb = boundary_count
    bpts = np.asarray(vertices[:nb], dtype=np.float64)
    seg = np.stack([np.arange(nb), (np.arange(nb) + 1) % nb], axis=1)
    out = tr.triangulate({"vertices": bpts, "segments": seg}, "pcQY")
    tv = out["vertices"]
    if len(tv) != nb or not np.array_equal(tv, bpts):  # Triangle must not have moved or added vertices
        raise RuntimeError("negative-space triangulation changed the boundary vertices")
    tris = np.asarray(out["triangles"], dtype=np.int64)
    poly = Polygon(bpts)
    scale = max(poly.length, 1e-12) ** 2
    pairs = []
    for t in tris:
        p = bpts[t]
        area = 0.5 * ((p[1, 0] - p[0, 0]) * (p[2, 1] - p[0, 1]) - (p[1, 1] - p[0, 1]) * (p[2, 0] - p[0, 0]))
        if abs(area) < 1e-9 * scale:
            continue  # a sliver from (numerically) collinear samples on a straight side
        cen = p.mean(axis=0)
        if shapely.contains_xy(poly, cen[0], cen[1]):
            continue  # inside the slice
        pairs.extend([(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
    cand = _unique_edges(np.asarray(pairs, dtype=np.int64).reshape(-1, 2))
    return _difference(cand, exclude)


# ---------------------------------------------------------------------------------------------
# how much of the artwork a boundary polygon leaves out


def art_region(path_loops: list[list[np.ndarray]]):
    """The artwork's filled area: the union over paths of each path's even-odd fill."""
    regions = [even_odd_shape([np.asarray(l, dtype=np.float64) for l in loops]) for loops in path_loops]
    nonempty = [r for r in regions if not r.is_empty]
    if not nonempty:
        return Polygon()
    return areal(shapely.union_all(nonempty))


def outside_share(art, polygon) -> float:
    """Share of the area of `art` (a shapely area) lying outside `polygon` (a Polygon or a ring's points)."""
    if not isinstance(polygon, Polygon):
        polygon = Polygon(np.asarray(polygon, dtype=np.float64))
    if art.is_empty or art.area <= 0.0:
        return 0.0
    if not polygon.is_valid:
        polygon = areal(shapely.make_valid(polygon))
    return float(min(max(art.difference(polygon).area / art.area, 0.0), 1.0))


def art_outside_share(mesh: SliceMesh) -> float:
    """For an element at rest: the share of its art's area outside the slice's outer boundary polygon."""
    return outside_share(art_region(mesh.path_loops), mesh.slice_polygon())


def _requested_outline(silhouette, offset: float) -> np.ndarray:
    """The canonical ring of the outline at offset Δs (as `_choose_boundary` builds it first)."""
    geom = silhouette.buffer(offset, quad_segs=32) if offset > 0 else silhouette
    return _canonical_ring(_single_outline(geom, max(offset, 1e-3)))


def _sample_polygons(ring: np.ndarray, count: int, phase_count: int):
    """(phase index, samples, polygon) for each of `phase_count` phases of `count` samples on the
    ring whose polygon is simple and counter-clockwise."""
    for k in range(phase_count):
        samples = _sample_ring(ring, count, k / phase_count)
        if signed_area(samples) <= 0.0:
            continue
        poly = Polygon(samples)
        if poly.is_valid:
            yield k, samples, poly


def sampling_outside_share(
    silhouette, offset: float, count: int, phase_count: int = 32, ring: np.ndarray | None = None
) -> float:
    """Share of the silhouette's area outside the polygon of `count` samples evenly spaced on the
    outline at offset Δs, for the best of `phase_count` phases (1.0 if no phase gives a simple CCW
    polygon)."""
    if ring is None:
        ring = _requested_outline(silhouette, offset)
    best = 1.0
    for _, _, poly in _sample_polygons(ring, count, phase_count):
        best = min(best, outside_share(silhouette, poly))
        if best == 0.0:
            break
    return best


def boundary_sample_ladder(requested: int, cap: int = DEFAULT_MAX_BOUNDARY_SAMPLES) -> list[int]:
    """The counts tried: requested, then about √2 times more per step, capped (14, 20, 28, 40, 56)."""
    ladder = [int(requested)]
    k = 1
    while ladder[-1] < cap:
        ladder.append(min(int(cap), max(ladder[-1] + 1, int(round(requested * 2.0 ** (k / 2.0))))))
        k += 1
    return ladder


def choose_boundary_count(
    silhouette,
    offset: float,
    requested: int,
    threshold: float | None,
    cap: int = DEFAULT_MAX_BOUNDARY_SAMPLES,
    phase_count: int = 32,
) -> tuple[int, float, float]:
    """The boundary sample count of an element: the first of `boundary_sample_ladder` whose sampling
    outside share is at most `threshold` (the last one if none is); (count, share at count, share at
    requested)."""
    ring = _requested_outline(silhouette, offset)
    first = sampling_outside_share(silhouette, offset, requested, phase_count, ring)
    if threshold is None or first <= threshold:
        return int(requested), first, first
    count, share = int(requested), first
    for n in boundary_sample_ladder(requested, cap)[1:]:
        count, share = n, sampling_outside_share(silhouette, offset, n, phase_count, ring)
        if share <= threshold:
            break
    return count, share, first


# ---------------------------------------------------------------------------------------------
# barycentric binding


def _barycentrics(points: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """(N, m, 3) barycentric coordinates of N points in m triangles with corners (m, 3, 2)."""
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    v0 = b - a  # (m,2)
    v1 = c - a
    den = v0[:, 0] * v1[:, 1] - v0[:, 1] * v1[:, 0]  # (m,)
    d = points[:, None, :] - a[None, :, :]  # (N,m,2)
    l1 = (d[..., 0] * v1[None, :, 1] - d[..., 1] * v1[None, :, 0]) / den
    l2 = (v0[None, :, 0] * d[..., 1] - v0[None, :, 1] * d[..., 0]) / den
    l0 = 1.0 - l1 - l2
    return np.stack([l0, l1, l2], axis=-1)


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, axis=-1) / np.maximum(np.sum(ab * ab, axis=-1), 1e-300), 0.0, 1.0)
    q = a + t[..., None] * ab
    return np.linalg.norm(p - q, axis=-1)


def bind_points(points: np.ndarray, vertices: np.ndarray, triangles: np.ndarray) -> BoundPoints:
    """Barycentric coordinates of points in the triangulation (see module docstring for the rule)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    n = len(pts)
    tri_idx = np.zeros(n, dtype=np.int64)
    bary = np.zeros((n, 3), dtype=np.float64)
    if n == 0:
        return BoundPoints(triangle=tri_idx, bary=bary)
    corners = vertices[triangles]  # (m,3,2)
    chunk = max(1, 200000 // max(len(triangles), 1))
    for s in range(0, n, chunk):
        p = pts[s : s + chunk]
        bc = _barycentrics(p, corners)  # (k,m,3)
        minb = bc.min(axis=-1)
        best = np.argmax(minb, axis=1)
        inside = minb[np.arange(len(p)), best] >= -1e-12
        if not np.all(inside):
            out = np.nonzero(~inside)[0]
            q = p[out][:, None, :]
            dist = np.minimum(
                np.minimum(
                    _point_segment_distance(q, corners[None, :, 0], corners[None, :, 1]),
                    _point_segment_distance(q, corners[None, :, 1], corners[None, :, 2]),
                ),
                _point_segment_distance(q, corners[None, :, 2], corners[None, :, 0]),
            )
            best[out] = np.argmin(dist, axis=1)
        tri_idx[s : s + chunk] = best
        bary[s : s + chunk] = bc[np.arange(len(p)), best]
    return BoundPoints(triangle=tri_idx, bary=bary)


# ---------------------------------------------------------------------------------------------
# fill


def _triangulate_region(poly: Polygon) -> tuple[np.ndarray, np.ndarray]:
    """Constrained triangulation of a polygon with holes (Triangle 'pQ'); vertices, triangles."""
    verts: list[np.ndarray] = []
    segs: list[np.ndarray] = []
    holes: list[np.ndarray] = []
    base = 0
    rings = [poly.exterior] + list(poly.interiors)
    for k, ring in enumerate(rings):
        c = _ring_coords(ring)
        if len(c) < 3:
            continue
        verts.append(c)
        i = np.arange(len(c))
        segs.append(np.stack([base + i, base + (i + 1) % len(c)], axis=1))
        base += len(c)
        if k > 0:
            hp = Polygon(c).representative_point()
            holes.append(np.asarray(hp.coords[0]))
    if not verts:
        return np.zeros((0, 2)), np.zeros((0, 3), dtype=np.int64)
    data = {"vertices": np.vstack(verts), "segments": np.vstack(segs)}
    if holes:
        data["holes"] = np.asarray(holes)
    out = tr.triangulate(data, "pQ")
    v = np.asarray(out["vertices"], dtype=np.float64)
    t = np.asarray(out.get("triangles", np.zeros((0, 3))), dtype=np.int64).reshape(-1, 3)
    if len(t):
        p = v[t]
        area = 0.5 * (
            (p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
            - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0])
        )
        t = t[area > 0.0]
    return v, t


def _build_fill(regions: list, colors: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Visible parts per path (painter's order) triangulated: points, faces, face colours."""
    points: list[np.ndarray] = []
    faces: list[np.ndarray] = []
    fcol: list[np.ndarray] = []
    base = 0
    for i, region in enumerate(regions):
        if region.is_empty:
            continue
        later = [r for r in regions[i + 1 :] if not r.is_empty]
        visible = region if not later else areal(region.difference(shapely.union_all(later)))
        for part in polygon_parts(visible):
            if part.area <= 1e-14:
                continue
            v, t = _triangulate_region(part)
            if len(t) == 0:
                continue
            points.append(v)
            faces.append(t + base)
            fcol.append(np.repeat(np.asarray(colors[i], dtype=np.float64).reshape(1, 3), len(t), axis=0))
            base += len(v)
    if not points:
        return np.zeros((0, 2)), np.zeros((0, 3), dtype=np.int64), np.zeros((0, 3))
    return np.vstack(points), np.vstack(faces).astype(np.int64), np.vstack(fcol)


# ---------------------------------------------------------------------------------------------
# the slice


def _choose_boundary(
    silhouette,
    art_points: np.ndarray,
    offset: float,
    count: int,
    min_clearance: float,
    phase_count: int,
    offset_step: float,
    max_offset: float,
):
    """Boundary samples covering the artwork (see the coverage strategy); samples, outline, d, clearance."""
    cover = silhouette.union(MultiPoint(art_points)) if len(art_points) else silhouette
    d = offset
    last = []
    while d <= max_offset:
        outline_poly = _single_outline(silhouette.buffer(d, quad_segs=32) if d > 0 else silhouette, max(d, 1e-3))
        ring = _canonical_ring(outline_poly)
        cands = []
        for k, samples, poly in _sample_polygons(ring, count, phase_count):
            if poly.covers(cover):
                clearance = float(poly.exterior.distance(cover))
            else:
                # covered up to round-off? every artwork point inside or on (within 1e-12)
                if cover.difference(poly).area > 1e-12:
                    continue
                if len(art_points) and np.max(shapely.distance(poly, shapely.points(art_points))) > 1e-12:
                    continue
                clearance = 0.0
            cands.append((clearance, k, samples, ring, d))
        cands.sort(key=lambda c: (-c[0], c[1]))
        good = [c for c in cands if c[0] >= min_clearance - 1e-15]
        for c in good:
            yield c[2], c[3], c[4], c[0]
        if cands:
            last = cands
        d += offset_step
    for c in last:  # the clearance target was never met: accept mere coverage
        yield c[2], c[3], c[4], c[0]


def _fitted_boundary(
    ring: np.ndarray, cover, clearance: float, count: int, phase_count: int, dense: int = FITTED_RING_POINTS
) -> np.ndarray | None:
    """Boundary vertices on the Δs outline, each chord reaching as far along it as it may while it
    keeps `clearance` from the art and spans at most 1 / count of the outline; the start (of
    `phase_count`) giving the fewest vertices, then the longest shortest edge (no slivers). None if
    no start gives a simple polygon."""
    points = _sample_ring(ring, dense, 0.0)
    twice = np.vstack([points, points])
    max_step = -(-dense // max(int(count), 3))  # a circle keeps `count` vertices
    zone = cover.buffer(clearance, quad_segs=16) if clearance > 0 else cover
    start = np.repeat(np.arange(dense), max_step)
    step = np.tile(np.arange(1, max_step + 1), dense)
    chords = shapely.linestrings(np.stack([twice[start], twice[start + step]], axis=1))
    clear = ~shapely.intersects(chords, zone).reshape(dense, max_step)
    # the reach from each point: the chords up to the first one that enters the zone
    reach = np.maximum(np.where(clear.all(axis=1), max_step, np.argmin(clear, axis=1)), 1)
    best, best_key = None, None
    for first in np.unique(np.linspace(0, dense, phase_count, endpoint=False).astype(np.int64)):
        picks = [int(first)]
        while picks[-1] + reach[picks[-1] % dense] < first + dense:
            picks.append(picks[-1] + int(reach[picks[-1] % dense]))
        if len(picks) < 3:
            continue
        vertices = points[np.asarray(picks) % dense]
        if signed_area(vertices) <= 0.0 or not Polygon(vertices).is_valid:
            continue
        shortest = float(np.min(np.linalg.norm(vertices - np.roll(vertices, -1, axis=0), axis=1)))
        key = (len(picks), -shortest)
        if best_key is None or key < best_key:
            best, best_key = vertices, key
    return best


def _tighter_first(fitted, even_candidates):
    """The fitted boundary and the even candidates, the smaller slice first: spiky art (a
    five-pointed star) can be tighter with chords cutting across its outline than on it."""
    even = iter(even_candidates)
    first_even = next(even, None)
    pair = [c for c in (fitted, first_even) if c is not None]
    pair.sort(key=lambda c: Polygon(c[0]).area)
    yield from pair
    yield from even


def build_slice(
    element: Element,
    boundary_samples: int = 14,
    interior_spacing: float = 0.2,
    *,
    boundary_sampling: str = "even",
    min_clearance: float | None = None,
    phase_count: int = 32,
    offset_step: float | None = None,
    outside_threshold: float | None = DEFAULT_OUTSIDE_THRESHOLD,
    max_boundary_samples: int = DEFAULT_MAX_BOUNDARY_SAMPLES,
) -> SliceMesh:
    """The slice of an element's rest artwork (module docstring explains every step).

    `boundary_samples` is the minimum count; with `outside_threshold` set the count is raised (up
    to `max_boundary_samples`) until the sampling outside share is at most that threshold.
    `boundary_sampling` is "even" (the paper's: even samples, the offset inflated until they
    cover the art) or "fitted" (chords fitted to the art on the Δs outline, or the even samples
    where those are tighter).
    """
    if boundary_sampling not in BOUNDARY_SAMPLINGS:
        raise ValueError(f"boundary_sampling must be one of {', '.join(BOUNDARY_SAMPLINGS)}")
    if boundary_samples < 3:
        raise ValueError("boundary_samples must be at least 3")
    if outside_threshold is not None and not 0.0 <= outside_threshold < 1.0:
        raise ValueError("outside_threshold must be in [0, 1) or None")
    if interior_spacing <= 0.0:
        raise ValueError("interior_spacing must be positive")
    rest = [[np.asarray(l, dtype=np.float64).reshape(-1, 2) for l in p.keys[0].loops] for p in element.paths]
    allpts = [l for loops in rest for l in loops if len(l)]
    if not allpts:
        raise ValueError(f"element {element.name!r} has no artwork points")
    stacked = np.vstack(allpts)
    lo, hi = stacked.min(axis=0), stacked.max(axis=0)
    side = float(np.max(hi - lo))
    if not side > 0.0:
        raise ValueError(f"element {element.name!r} has degenerate artwork")
    unit_scale = 1.0 / side
    unit_offset = 0.5 * (lo + hi)

    def to_unit(p):
        return (p - unit_offset) * unit_scale

    loops_unit = [[to_unit(l) for l in loops] for loops in rest]
    regions = [even_odd_shape(loops) for loops in loops_unit]
    nonempty = [r for r in regions if not r.is_empty]
    if not nonempty:
        raise ValueError(f"element {element.name!r} encloses no area")
    silhouette = areal(shapely.union_all(nonempty))
    art_points = np.vstack([l for loops in loops_unit for l in loops if len(l)])

    offset = float(element.offset)
    clearance_req = 0.25 * offset if min_clearance is None else float(min_clearance)
    step = max(0.1 * offset, 0.004) if offset_step is None else float(offset_step)

    requested = int(boundary_samples)
    count, share_used, share_requested = choose_boundary_count(
        silhouette, offset, requested, outside_threshold, max(int(max_boundary_samples), requested), phase_count
    )

    candidates = _choose_boundary(
        silhouette, art_points, offset, count, clearance_req, phase_count, step, max(2.0, 4 * offset)
    )
    if boundary_sampling == "fitted" and offset > 0.0:
        cover = silhouette.union(MultiPoint(art_points))
        outline = _requested_outline(silhouette, offset)
        fitted = _fitted_boundary(outline, cover, clearance_req, count, phase_count)
        if fitted is not None:
            fitted_clearance = float(Polygon(fitted).exterior.distance(cover))
            candidates = _tighter_first((fitted, outline, offset, fitted_clearance), candidates)
    chosen = None
    for samples, ring, d_eff, clearance in candidates:
        poly = Polygon(samples)
        interior = _hex_lattice(poly, interior_spacing, 0.5 * interior_spacing)
        if len(interior) == 0:
            label = polylabel(poly, tolerance=1e-4)
            interior = np.asarray(label.coords, dtype=np.float64).reshape(-1, 2)
            if shapely.distance(poly.exterior, shapely.points(interior))[0] < 1e-3 * np.sqrt(poly.area):
                interior = np.zeros((0, 2))
        verts = np.vstack([samples, interior])
        nb = len(samples)
        seg = np.stack([np.arange(nb), (np.arange(nb) + 1) % nb], axis=1)
        out = tr.triangulate({"vertices": verts, "segments": seg}, "pQY")
        tv = np.asarray(out["vertices"], dtype=np.float64)
        if len(tv) != len(verts) or not np.array_equal(tv, verts):
            continue  # Triangle merged or added vertices: try the next candidate
        tris = np.asarray(out["triangles"], dtype=np.int64)
        p = verts[tris]
        area = 0.5 * (
            (p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
            - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0])
        )
        neg = area < 0
        tris[neg] = tris[neg][:, [0, 2, 1]]
        area = np.abs(area)
        if np.min(area) < _AREA_TOL:
            continue
        if abs(area.sum() - poly.area) > 1e-9 * max(poly.area, 1.0):
            continue  # the triangulation does not tile the polygon
        chosen = (samples, ring, d_eff, clearance, verts, tris)
        break
    if chosen is None:
        raise RuntimeError(f"could not build a covering slice for element {element.name!r}")
    samples, ring, d_eff, clearance, verts, tris = chosen
    nb = len(samples)

    edges = _triangle_edges(tris)
    shear = shear_edges_of(tris)
    negative = negative_space_edges_of(verts, nb, np.concatenate([edges, shear]))

    # artwork binding
    bound_paths = []
    for path, loops in zip(element.paths, loops_unit):
        bound_paths.append(
            BoundPath(
                name=path.name,
                color=np.asarray(path.color, dtype=np.float64).copy(),
                loops=[bind_points(l, verts, tris) for l in loops],
            )
        )
    parts = sorted(polygon_parts(silhouette), key=lambda g: -g.area)
    sil_loops = [_ring_coords(orient(g, 1.0).exterior) for g in parts]
    sil_loops += [_ring_coords(r) for g in parts for r in orient(g, 1.0).interiors]
    silhouette_bound = [bind_points(l, verts, tris) for l in sil_loops]

    fpts, ffaces, fcols = _build_fill(regions, [p.color for p in element.paths])
    fill = BoundFill(points=bind_points(fpts, verts, tris), faces=ffaces, face_colors=fcols)

    slice_poly = Polygon(samples)
    return SliceMesh(
        rest_vertices=verts,
        triangles=tris,
        boundary_count=nb,
        edges=edges,
        shear_edges=shear,
        negative_space_edges=negative,
        paths=bound_paths,
        silhouette=silhouette_bound,
        fill=fill,
        unit_scale=float(unit_scale),
        unit_offset=np.asarray(unit_offset, dtype=np.float64),
        rest_centroid=np.asarray(slice_poly.centroid.coords[0], dtype=np.float64),
        offset=offset,
        effective_offset=float(d_eff),
        offset_outline=ring,
        boundary_clearance=float(clearance),
        silhouette_loops=sil_loops,
        path_loops=loops_unit,
        requested_boundary_samples=requested,
        sampling_outside_share=float(share_used),
        requested_outside_share=float(share_requested),
    )
