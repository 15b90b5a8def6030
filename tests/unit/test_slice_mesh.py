"""Slices (paper Sect. 3.1): offset, sampling, coverage, triangulation, springs, barycentric binding, fill."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import shapely
from shapely.geometry import LinearRing, LineString, Point, Polygon

from apak_scene.scene import Element, PathKey, VectorPath
from solver.elements.slice_mesh import (
    DEFAULT_OUTSIDE_THRESHOLD,
    SliceMesh,
    art_outside_share,
    art_region,
    bind_points,
    boundary_sample_ladder,
    build_slice,
    outside_share,
    sampling_outside_share,
    shear_edges_of,
)
from solver.elements.spacetime import end_caps, extrude

# --------------------------------------------------------------------------------------------- shapes


def circle(n=64, r=1.0, c=(0.0, 0.0)):
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.stack([c[0] + r * np.cos(a), c[1] + r * np.sin(a)], axis=1)


def star(n=5, ro=1.0, ri=0.4):
    a = np.linspace(0, 2 * np.pi, 2 * n, endpoint=False) + np.pi / 2
    r = np.where(np.arange(2 * n) % 2 == 0, ro, ri)
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)


def fish():
    t = np.linspace(0, 2 * np.pi, 48, endpoint=False)
    body = np.stack([np.cos(t), 0.45 * np.sin(t)], axis=1)
    keep = body[:, 0] > -0.85  # the left end is replaced by the tail
    upper, lower = body[:24][keep[:24]], body[24:][keep[24:]]
    tail = np.array([[-0.85, 0.2], [-1.5, 0.55], [-1.3, 0.0], [-1.5, -0.55], [-0.85, -0.2]])
    return np.vstack([upper, tail, lower])


def ushape():
    return np.array([[0, 0], [3, 0], [3, 3], [2, 3], [2, 1], [1, 1], [1, 3], [0, 3]], float)


def square():
    return np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)


def element(paths, name="e", offset=0.04):
    out = []
    for i, loops in enumerate(paths):
        if isinstance(loops, np.ndarray):
            loops = [loops]
        color = np.array([0.2 * i % 1.0, 0.5, 1.0 - 0.1 * i])
        out.append(VectorPath(name=f"p{i}", prim_path=f"/{name}/p{i}", color=color, keys=[PathKey(0.0, loops)]))
    return Element(name=name, prim_path=f"/{name}", paths=out, offset=offset)


SHAPES = {
    "circle": [circle()],
    "star": [star()],
    "fish": [fish(), circle(16, 0.08, (0.6, 0.1))],  # body and an eye painted on top
    "u": [ushape()],
    "square": [square()],
    "ring": [[circle(), circle(32, 0.5)[::-1]]],  # one path with a hole
    "two_parts": [circle(), circle(32, 1.0, (3.0, 0.0))],
    "thin": [np.array([[0, 0], [5, 0], [5, 0.3], [0, 0.3]], float)],
    "overlap": [square(), square() + 0.5, circle(24, 0.3, (0.5, 0.5))],
}


@pytest.fixture(scope="module")
def meshes() -> dict[str, SliceMesh]:
    """The paper's even sampling, the default (its count, spacing and offset inflation are tested below)."""
    return {k: build_slice(element(v, name=k)) for k, v in SHAPES.items()}


@pytest.fixture(scope="module")
def fitted_meshes() -> dict[str, SliceMesh]:
    """Chords fitted to the art on the Δs outline, or the even samples where tighter."""
    return {k: build_slice(element(v, name=k), boundary_sampling="fitted") for k, v in SHAPES.items()}


@pytest.fixture(params=["even", "fitted"])
def any_meshes(request, meshes, fitted_meshes) -> dict[str, SliceMesh]:
    """What holds for a slice whichever way its boundary was sampled."""
    return meshes if request.param == "even" else fitted_meshes


def tri_areas(v, t):
    p = v[t]
    return 0.5 * (
        (p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1]) - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0])
    )


def even_odd(loops):
    region = Polygon()
    for l in loops:
        region = region.symmetric_difference(Polygon(l))
    return region


def silhouette_of(mesh: SliceMesh):
    return shapely.union_all([even_odd(loops) for loops in mesh.path_loops])


def all_points(mesh: SliceMesh):
    return np.vstack([l for loops in mesh.path_loops for l in loops])


# --------------------------------------------------------------------------------------------- tests

NAMES = list(SHAPES)
# 14 samples on the Δs outline leave more than 1 % of these artworks outside: the count is raised
AUTO_COUNT = {"star": 20, "u": 20}


@pytest.mark.parametrize("name", NAMES)
def test_triangles_ccw_and_not_degenerate(any_meshes, name):
    m = any_meshes[name]
    assert m.triangles.dtype == np.int64 and m.triangles.shape[1] == 3
    a = tri_areas(m.rest_vertices, m.triangles)
    assert np.all(a > 1e-12)
    used = np.unique(m.triangles)
    assert np.array_equal(used, np.arange(m.vertex_count))  # no orphan vertices
    assert m.rest_vertices.dtype == np.float64


@pytest.mark.parametrize("name", NAMES)
def test_boundary_first_ccw_and_tiles_polygon(any_meshes, meshes, name):
    m = any_meshes[name]
    nb = m.boundary_count
    if m is meshes[name]:
        assert nb == AUTO_COUNT.get(name, 14)
    else:  # fitted chords span at most 1 / 14 of the outline (rounded up to its 512 positions)
        assert nb >= 14 - 1
    assert m.requested_boundary_samples == 14
    poly = Polygon(m.rest_vertices[:nb])
    assert poly.is_valid
    assert poly.exterior.is_ccw
    a = tri_areas(m.rest_vertices, m.triangles)
    assert abs(a.sum() - poly.area) < 1e-12
    # boundary segments are triangulation edges, no interior vertex on the boundary
    es = {tuple(e) for e in m.edges.tolist()}
    for i in range(nb):
        assert tuple(sorted((i, (i + 1) % nb))) in es
    interior = m.rest_vertices[nb:]
    d = shapely.distance(poly.exterior, shapely.points(interior))
    if name == "thin":  # no lattice point fits: one interior vertex at the pole of inaccessibility
        assert len(interior) == 1 and d[0] > 0.05
    else:
        assert np.all(d >= 0.5 * 0.2 - 1e-9)
    assert np.all(shapely.contains_xy(poly, interior[:, 0], interior[:, 1]))
    assert np.allclose(m.rest_centroid, poly.centroid.coords[0], atol=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_boundary_samples_on_offset_outline_evenly_spaced(meshes, name):
    m = meshes[name]
    nb = m.boundary_count
    ring = LinearRing(m.offset_outline)
    b = m.rest_vertices[:nb]
    assert np.max(shapely.distance(ring, shapely.points(b))) < 1e-9
    # the stored outline is the offset silhouette at the effective offset
    assert m.effective_offset >= m.offset - 1e-15
    sil = silhouette_of(m)
    ref = sil.buffer(m.effective_offset, quad_segs=32)
    if ref.geom_type == "Polygon":
        assert ring.hausdorff_distance(ref.exterior) < 2e-3
    # evenly spaced by arc length, counter-clockwise along the outline
    s = np.array([ring.project(Point(p)) for p in b])
    gaps = np.diff(np.concatenate([s, [s[0] + ring.length]]))
    gaps = np.mod(gaps, ring.length)
    assert np.allclose(gaps, ring.length / nb, atol=1e-9)


@pytest.mark.parametrize("name", NAMES)
def test_slice_covers_artwork(any_meshes, name):
    m = any_meshes[name]
    cover = shapely.union_all([Polygon(p) for p in m.rest_vertices[m.triangles]])
    sil = silhouette_of(m)
    assert sil.difference(cover).area < 1e-9
    pts = all_points(m)
    assert np.max(shapely.distance(cover, shapely.points(pts))) <= 1e-12
    assert m.boundary_clearance >= 0.0


@pytest.mark.parametrize("name", NAMES)
def test_replay_reproduces_artwork(any_meshes, name):
    m = any_meshes[name]
    v, t = m.rest_vertices, m.triangles
    assert len(m.paths) == len(SHAPES[name])
    for bp, loops in zip(m.paths, m.path_loops):
        assert len(bp.loops) == len(loops)
        for b, l in zip(bp.loops, loops):
            assert np.abs(b.replay(v, t) - l).max() < 1e-9
            assert np.allclose(b.bary.sum(axis=1), 1.0, atol=1e-12)
    assert len(m.silhouette) == len(m.silhouette_loops) >= 1
    for b, l in zip(m.silhouette, m.silhouette_loops):
        assert np.abs(b.replay(v, t) - l).max() < 1e-9
    # the path points in scene units map back exactly
    el = element(SHAPES[name])
    for path, loops in zip(el.paths, m.path_loops):
        for raw, l in zip(path.keys[0].loops, loops):
            assert np.allclose(m.from_unit(l), raw, atol=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_normalised_to_unit_square(any_meshes, name):
    m = any_meshes[name]
    pts = all_points(m)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    assert abs(np.max(hi - lo) - 1.0) < 1e-12
    assert np.allclose((lo + hi) / 2, 0.0, atol=1e-12)


def test_silhouette_loops_outer_then_holes(meshes):
    m = meshes["ring"]
    assert len(m.silhouette_loops) == 2
    assert LinearRing(m.silhouette_loops[0]).is_ccw
    assert not LinearRing(m.silhouette_loops[1]).is_ccw
    # the hole is not a hole of the slice
    cover = shapely.union_all([Polygon(p) for p in m.rest_vertices[m.triangles]])
    assert cover.contains(Point(0.0, 0.0))


def test_two_parts_one_slice(meshes):
    m = meshes["two_parts"]
    assert len(m.silhouette_loops) == 2  # two outer rings, no holes
    cover = shapely.union_all([Polygon(p) for p in m.rest_vertices[m.triangles]])
    assert cover.geom_type == "Polygon"


@pytest.mark.parametrize("name", NAMES)
def test_fill_is_planar_partition(any_meshes, name):
    m = any_meshes[name]
    f = m.fill
    pts = f.points.replay(m.rest_vertices, m.triangles)
    assert f.faces.dtype == np.int64 and f.faces.max() < len(pts)
    assert f.face_colors.shape == (len(f.faces), 3)
    a = tri_areas(pts, f.faces)
    assert np.all(a > 0)
    sil = silhouette_of(m)
    assert abs(a.sum() - sil.area) < 1e-9  # no overlaps, no gaps
    union = shapely.union_all([Polygon(p) for p in pts[f.faces]])
    assert abs(union.area - sil.area) < 1e-9
    # each face is coloured by the topmost path covering it
    regions = [even_odd(loops) for loops in m.path_loops]
    colors = [p.color for p in m.paths]
    for face, col in zip(pts[f.faces], f.face_colors):
        c = face.mean(axis=0)
        top = max(i for i, r in enumerate(regions) if r.buffer(1e-9).contains(Point(c)))
        assert np.allclose(col, colors[top])


def test_fill_colours_overlap(meshes):
    m = meshes["overlap"]
    cols = {tuple(c) for c in m.fill.face_colors.tolist()}
    assert len(cols) == 3


def test_shear_edge_two_triangles():
    tris = np.array([[0, 1, 2], [2, 1, 3]])
    assert shear_edges_of(tris).tolist() == [[0, 3]]
    # a fan of three triangles around vertex 0: shear edges between the outer vertices
    fan = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4]])
    assert shear_edges_of(fan).tolist() == [[1, 3], [2, 4]]


@pytest.mark.parametrize("name", NAMES)
def test_spring_sets(any_meshes, name):
    m = any_meshes[name]
    sets = [m.edges, m.shear_edges, m.negative_space_edges]
    for s in sets:
        assert s.dtype == np.int64 and s.ndim == 2 and s.shape[1] == 2
        if len(s):
            assert np.all(s[:, 0] < s[:, 1])
            assert len(np.unique(s, axis=0)) == len(s)
    keys = [{tuple(r) for r in s.tolist()} for s in sets]
    assert not (keys[0] & keys[1]) and not (keys[0] & keys[2]) and not (keys[1] & keys[2])
    # every shear edge joins the far corners of two triangles sharing an edge
    tri_sets = [set(t) for t in m.triangles.tolist()]
    for a, d in m.shear_edges.tolist():
        ok = any(
            a in t1 and d in t2 and len(t1 & t2) == 2 and a not in t2 and d not in t1
            for t1 in tri_sets
            for t2 in tri_sets
        )
        assert ok


def test_negative_space_edges_u_shape(meshes):
    m = meshes["u"]
    nb = m.boundary_count
    assert len(m.negative_space_edges) > 0
    poly = Polygon(m.rest_vertices[:nb])
    hull = poly.convex_hull
    for i, j in m.negative_space_edges.tolist():
        assert i < nb and j < nb
        seg = LineString(m.rest_vertices[[i, j]])
        assert hull.buffer(1e-9).contains(seg)
        assert not poly.contains(seg.interpolate(0.5, normalized=True))  # it crosses the concavity
    # at least one edge spans the mouth of the U (top, between the arms)
    mids = np.array([m.rest_vertices[[i, j]].mean(axis=0) for i, j in m.negative_space_edges.tolist()])
    assert np.any(np.abs(mids[:, 0]) < 0.15)


@pytest.mark.parametrize("name", ["circle", "square"])
def test_no_negative_space_edges_when_convex(meshes, name):
    assert len(meshes[name].negative_space_edges) == 0


def test_counts_near_paper(meshes, capsys):
    rows = []
    for name in ("circle", "fish", "star"):
        m = meshes[name]
        rows.append((name, m.vertex_count, m.boundary_count, len(m.triangles), m.spring_count, m.effective_offset))
        assert m.boundary_count == AUTO_COUNT.get(name, 14)
        assert 16 <= m.vertex_count <= 40
        assert 40 <= m.spring_count <= 220
    with capsys.disabled():
        for r in rows:
            name, vertices, boundary, triangles, springs, offset = r
            print(
                f"\n{name:<7s} vertices={vertices} boundary={boundary} triangles={triangles} springs={springs} "
                f"effective_offset={offset:.3f}",
                end="",
            )


def test_star_coverage_needs_larger_offset():
    m = build_slice(element(SHAPES["star"], name="star"), boundary_sampling="even", outside_threshold=None)
    # 14 samples on the 0.04 outline cut the tips: the effective offset grew, and the slice covers
    assert m.boundary_count == 14
    assert m.effective_offset > m.offset
    cover = shapely.union_all([Polygon(p) for p in m.rest_vertices[m.triangles]])
    assert cover.covers(Polygon(m.path_loops[0][0]))


def test_other_sampling_parameters():
    m = build_slice(element([fish()]), boundary_samples=24, interior_spacing=0.1)
    assert m.boundary_count == 24
    assert m.vertex_count > 24 + 20
    assert np.all(tri_areas(m.rest_vertices, m.triangles) > 1e-12)


def test_bind_points_outside_round_off():
    v = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    t = np.array([[0, 1, 2], [1, 3, 2]])
    pts = np.array([[0.5, -1e-13], [0.25, 0.25], [0.5, 0.5], [1.0 + 1e-13, 0.5]])
    b = bind_points(pts, v, t)
    assert np.abs(b.replay(v, t) - pts).max() < 1e-15
    assert b.triangle.tolist()[:2] == [0, 0] and b.triangle[3] == 1


def test_degenerate_input_rejected():
    with pytest.raises(ValueError):
        build_slice(element([np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]])]))
    with pytest.raises(ValueError):
        build_slice(Element(name="x", prim_path="/x", paths=[]))


# --------------------------------------------------------------------------------------------- art outside the slice


def square_at(lo, hi):
    return np.array([[lo, lo], [hi, lo], [hi, hi], [lo, hi]], float)


def spiky_star():
    return star(8, 1.0, 0.25)  # 8 thin spikes


def test_outside_share_hand_computed():
    # a unit-square artwork and the square of half its side at its centre: 1 - 1/4 of the art is outside
    art = art_region([[square_at(0.0, 1.0)]])
    assert outside_share(art, square_at(0.25, 0.75)) == pytest.approx(0.75, abs=1e-12)
    assert outside_share(art, square_at(-1.0, 2.0)) == 0.0
    assert outside_share(art, square_at(3.0, 4.0)) == pytest.approx(1.0)
    # even-odd fill: a 2x2 square with a 1x1 hole (area 3); the left half-plane keeps half of it
    ring = art_region([[square_at(0.0, 2.0), square_at(0.5, 1.5)[::-1]]])
    assert ring.area == pytest.approx(3.0)
    left = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 3.0], [-1.0, 3.0]])
    assert outside_share(ring, left) == pytest.approx(1.5 / 3.0, abs=1e-12)
    # the hole lies inside a polygon around it only: that polygon leaves the whole ring outside
    assert outside_share(ring, square_at(0.6, 1.4)) == pytest.approx(1.0)


def test_art_outside_share_of_a_mesh_with_a_known_smaller_boundary():
    # the square artwork fills [-0.5, 0.5]^2 in unit coordinates; put the mesh's boundary on [-0.25, 0.25]^2
    m = build_slice(element([square()], name="sq"))
    assert art_outside_share(m) == pytest.approx(0.0, abs=1e-12)
    verts = np.vstack([square_at(-0.25, 0.25), [[0.0, 0.0]]])
    fan = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    small = replace(m, rest_vertices=verts, boundary_count=4, triangles=fan)
    assert art_outside_share(small) == pytest.approx(0.75, abs=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_built_slices_leave_no_art_outside(any_meshes, name):
    assert art_outside_share(any_meshes[name]) < 1e-9


def test_sample_ladder():
    assert boundary_sample_ladder(14) == [14, 20, 28, 40, 56]
    assert boundary_sample_ladder(10) == [10, 14, 20, 28, 40, 56]
    assert boundary_sample_ladder(56) == [56]
    assert boundary_sample_ladder(80) == [80]
    lad = boundary_sample_ladder(3)
    assert lad[0] == 3 and lad[-1] == 56 and all(b > a for a, b in zip(lad, lad[1:]))


def test_spiky_star_gets_more_samples():
    e = element([spiky_star()], name="spiky")
    fixed = build_slice(e, boundary_sampling="even", outside_threshold=None)
    auto = build_slice(e, boundary_sampling="even")
    sil = art_region(fixed.path_loops)
    # 14 samples on the Δs outline cut the spikes: well above the threshold
    cut14 = sampling_outside_share(sil, fixed.offset, 14)
    assert cut14 > 3 * DEFAULT_OUTSIDE_THRESHOLD
    assert fixed.boundary_count == 14 and fixed.requested_outside_share == pytest.approx(cut14)
    assert not fixed.boundary_samples_raised
    # the automatic count steps up the ladder until the share is under the threshold
    assert auto.requested_boundary_samples == 14
    assert auto.boundary_count in boundary_sample_ladder(14)[1:]
    assert auto.boundary_samples_raised
    assert auto.requested_outside_share == pytest.approx(cut14)
    assert auto.sampling_outside_share <= DEFAULT_OUTSIDE_THRESHOLD
    assert sampling_outside_share(sil, auto.offset, auto.boundary_count) == pytest.approx(auto.sampling_outside_share)
    previous = boundary_sample_ladder(14)[boundary_sample_ladder(14).index(auto.boundary_count) - 1]
    assert sampling_outside_share(sil, auto.offset, previous) > DEFAULT_OUTSIDE_THRESHOLD  # the first that fits
    # both cover the art; the raised count needs less offset inflation, so less empty space
    assert art_outside_share(fixed) < 1e-9 and art_outside_share(auto) < 1e-9
    assert auto.effective_offset < fixed.effective_offset
    assert auto.slice_polygon().area < fixed.slice_polygon().area
    # and the mesh is valid: CCW boundary of that count, tiling triangles, every point bound
    nb = auto.boundary_count
    poly = Polygon(auto.rest_vertices[:nb])
    assert poly.is_valid and poly.exterior.is_ccw
    a = tri_areas(auto.rest_vertices, auto.triangles)
    assert np.all(a > 1e-12) and abs(a.sum() - poly.area) < 1e-12
    for bp, loops in zip(auto.paths, auto.path_loops):
        for b, l in zip(bp.loops, loops):
            assert np.abs(b.replay(auto.rest_vertices, auto.triangles) - l).max() < 1e-9


@pytest.mark.parametrize("name", ["square", "circle"])
def test_round_and_square_art_keep_the_requested_count(meshes, name):
    m = meshes[name]
    assert m.boundary_count == 14 and not m.boundary_samples_raised
    assert m.sampling_outside_share == m.requested_outside_share <= DEFAULT_OUTSIDE_THRESHOLD


def test_requested_count_is_the_minimum_and_the_cap_holds():
    """The even samples' ladder (a fitted boundary takes its span limit from the same count)."""
    e = element([spiky_star()], name="spiky")
    assert (
        build_slice(e, boundary_samples=40, boundary_sampling="even").boundary_count == 40
    )  # under the threshold at 40 already
    assert build_slice(e, boundary_samples=60, boundary_sampling="even").boundary_count == 60  # above the cap: kept
    capped = build_slice(e, boundary_sampling="even", max_boundary_samples=20)
    assert capped.boundary_count == 20 and capped.sampling_outside_share > DEFAULT_OUTSIDE_THRESHOLD
    assert build_slice(e, boundary_sampling="even", outside_threshold=0.5).boundary_count == 14
    with pytest.raises(ValueError):
        build_slice(e, outside_threshold=1.5)


def test_every_slice_of_an_extruded_element_has_the_raised_count():
    e = element([spiky_star()], name="spiky")
    n_s = 5
    st = extrude(e, n_s, boundary_samples=14, interior_spacing=0.2)
    nb, nv = st.boundary_count, st.vertices_per_slice
    assert nb == build_slice(e).boundary_count > 14
    assert st.rest_slices.shape == (n_s, nv, 2)
    assert len(st.springs["time"]) == 3 * nb * (n_s - 1)
    assert len(st.envelope_faces) == 2 * nb * (n_s - 1)
    assert st.vertex_count == n_s * nv
    assert end_caps(st.mesh, n_s).shape == (2 * len(st.mesh.triangles), 3)


# --------------------------------------------------------------------------------------------- fitted boundary


def _chord_lengths(m: SliceMesh) -> np.ndarray:
    b = m.rest_vertices[: m.boundary_count]
    return np.linalg.norm(np.roll(b, -1, axis=0) - b, axis=1)


@pytest.mark.parametrize("name", NAMES)
def test_fitted_slice_is_never_larger_than_the_even_one(meshes, fitted_meshes, name):
    assert fitted_meshes[name].slice_polygon().area <= meshes[name].slice_polygon().area + 1e-12


@pytest.mark.parametrize("name", ["fish", "u", "thin", "square"])
def test_fitted_vertices_lie_on_the_requested_outline_and_chords_keep_the_clearance(fitted_meshes, name):
    m = fitted_meshes[name]
    assert m.effective_offset == m.offset == 0.04  # the offset was not inflated
    sil = silhouette_of(m)
    b = m.rest_vertices[: m.boundary_count]
    # on the Δs outline (a 32-segment buffer sampled at 512 positions: within round-off of it)
    assert np.max(shapely.distance(LinearRing(m.offset_outline), shapely.points(b))) < 1e-9
    assert np.all(np.abs(shapely.distance(sil, shapely.points(b)) - m.offset) < 2e-3)
    # every chord keeps a quarter of Δs from the art, and spans at most 1 / 14 of the outline
    assert m.boundary_clearance >= 0.25 * m.offset - 1e-12
    assert Polygon(b).exterior.distance(sil) >= 0.25 * m.offset - 1e-12
    perimeter = LinearRing(m.offset_outline).length
    assert np.all(_chord_lengths(m) <= perimeter * (-(-512 // 14)) / 512 + 1e-9)


def test_fitted_circle_hand_derived():
    """A circle of diameter 1 (radius 0.5 in the unit square), Δs 0.04: the outline is the circle of
    radius 0.54. A chord at distance h from the centre keeps h - 0.5 from the art, so the clearance
    0.01 allows half-angles up to acos(0.51 / 0.54) = 19.2 degrees; the span limit (1 / 14 of the
    outline, rounded up to 37 of 512 positions: 26.0 degrees) binds first. So 13 chords of 37
    positions and one closing chord of 512 - 13 * 37 = 31, every vertex on the outline: 14 vertices
    and area 0.5 * 0.54^2 * (13 sin(37/512 2 pi) + sin(31/512 2 pi)). The even 14 samples (area
    0.5 * 0.54^2 * 14 sin(2 pi / 14)) are larger, so the fitted ones are kept."""
    m = build_slice(element([circle(256, 0.5)], name="disc"), boundary_sampling="fitted")
    assert m.boundary_count == 14 and m.effective_offset == 0.04
    radii = np.linalg.norm(m.rest_vertices[:14], axis=1)
    assert np.allclose(radii, 0.54, atol=2e-4)
    fitted_area = 0.5 * 0.54**2 * (13 * np.sin(2 * np.pi * 37 / 512) + np.sin(2 * np.pi * 31 / 512))
    even_area = 0.5 * 0.54**2 * 14 * np.sin(2 * np.pi / 14)
    assert m.slice_polygon().area == pytest.approx(fitted_area, rel=1e-3)
    assert fitted_area < even_area
    even = build_slice(element([circle(256, 0.5)], name="disc"), boundary_sampling="even")
    assert even.slice_polygon().area == pytest.approx(even_area, rel=1e-3)
    chords = np.sort(_chord_lengths(m))
    assert chords[0] == pytest.approx(2 * 0.54 * np.sin(np.pi * 31 / 512), rel=1e-3)
    assert np.allclose(chords[1:], 2 * 0.54 * np.sin(np.pi * 37 / 512), rtol=1e-3)


def test_fitted_fish_needs_no_inflation_and_covers_less_empty_space(meshes, fitted_meshes):
    even, fitted = meshes["fish"], fitted_meshes["fish"]
    art = art_region(fitted.path_loops).area
    # the even 14 samples cut the tail's notch: the offset grew, the slice is over 10 % larger
    assert even.effective_offset > even.offset
    assert fitted.effective_offset == fitted.offset
    assert fitted.slice_polygon().area < 0.9 * even.slice_polygon().area
    # and within the Δs-offset silhouette's area (plus what 512 positions cut off)
    assert fitted.slice_polygon().area <= art_region(fitted.path_loops).buffer(0.04, quad_segs=32).area + 1e-3
    assert fitted.slice_polygon().area / art > 1.0


def test_a_star_keeps_the_even_samples_when_they_are_tighter(meshes, fitted_meshes):
    """On a five-pointed star, even samples cut across the concave corners' outline, and end up
    tighter than vertices on it."""
    even, fitted = meshes["star"], fitted_meshes["star"]
    assert np.array_equal(fitted.rest_vertices, even.rest_vertices)


def test_unknown_boundary_sampling_is_refused():
    with pytest.raises(ValueError, match="even, fitted"):
        build_slice(element([square()]), boundary_sampling="uniform")
