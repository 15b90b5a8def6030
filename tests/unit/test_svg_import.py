"""SVG import: path grammar, arcs, transforms, viewBox, fill rules, colours, safety, errors."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LinearRing, Point, Polygon

from apak_scene.errors import SceneError
from apak_scene.svg import parse_path_data as _parse_path_data
from apak_scene.svg import parse_transform as _parse_transform
from apak_scene.svg import (
    read_svg_container,
    read_svg_element,
)
from apak_scene.svg import tokenize_path as _tokenize_path

SVG = '<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" {attrs}>{body}</svg>'


def write(tmp_path, body, attrs='viewBox="0 0 100 100"', name="shape.svg"):
    p = tmp_path / name
    p.write_text(SVG.format(attrs=attrs, body=body))
    return p


def element(tmp_path, body, attrs='viewBox="0 0 100 100"', **kw):
    return read_svg_element(write(tmp_path, body, attrs), **kw)


def area(loops):
    """Even-odd area of a path's loops."""
    geom = Polygon()
    for lp in loops:
        geom = geom.symmetric_difference(Polygon(lp))
    return geom.area


def point_set(loop, digits=9):
    return {(round(float(x), digits) + 0.0, round(float(y), digits) + 0.0) for x, y in loop}


def srgb_to_linear(c):
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


# --------------------------------------------------------------------------- path grammar


def test_square_absolute_exact(tmp_path):
    e = element(tmp_path, '<path id="sq" d="M10 10 L60 10 L60 60 L10 60 Z"/>')
    assert len(e.paths) == 1
    (loop,) = e.paths[0].rest_loops
    assert loop.shape == (4, 2) and loop.dtype == np.float64
    # y flipped in the 100-high viewport: y_out = 100 - y_svg
    assert point_set(loop) == {(10, 90), (60, 90), (60, 40), (10, 40)}
    assert area([loop]) == 2500.0
    assert LinearRing(loop).is_ccw
    assert e.paths[0].name == "sq"
    assert len(e.paths[0].keys) == 1 and e.paths[0].keys[0].t == 0.0


@pytest.mark.parametrize(
    "d",
    [
        "m10 10 h50 v50 h-50 z",
        "M10,10 H60 V60 H10 Z",
        "m10,10 l50,0 0,50 -50,0z",  # implicit repeated relative lineto
        "M10 10 60 10 60 60 10 60z",  # implicit lineto after moveto
        "m10 10 50 0 0 50 -50 0 z",
        "M1e1,1e1h5e1v.5e2H10z",
        "M 10 , 10 L 60 , 10 , 60 , 60 , 10 , 60 Z",
    ],
)
def test_square_relative_and_hv(tmp_path, d):
    e = element(tmp_path, f'<path d="{d}"/>')
    (loop,) = e.paths[0].rest_loops
    assert point_set(loop) == {(10, 90), (60, 90), (60, 40), (10, 40)}
    assert area([loop]) == pytest.approx(2500.0, abs=1e-9)


def test_number_syntax():
    toks = _tokenize_path("M1.5.5L-1e-3-2 .5e1,+3")
    assert [(c, a) for c, a, _ in toks] == [("M", [1.5, 0.5]), ("L", [-0.001, -2.0]), ("L", [5.0, 3.0])]
    toks = _tokenize_path("M0,0a1 1 0 011 1 2 2 30 1 0 -4 -4")
    assert [(c, a) for c, a, _ in toks] == [
        ("M", [0.0, 0.0]),
        ("a", [1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0]),
        ("a", [2.0, 2.0, 30.0, 1.0, 0.0, -4.0, -4.0]),
    ]


def test_packed_arc_flags_match_spaced(tmp_path):
    c = _parse_path_data("M0 0a1 1 0 011 1")
    d = _parse_path_data("M0 0a1,1 0 0,1 1,1")
    assert c[0].segments == d[0].segments
    e = _parse_path_data("M0 0a5 5 0 1010 0")  # flags 1, 0 then x = 10, y = 0
    f = _parse_path_data("M0 0 a5 5 0 1 0 10 0")
    assert e[0].segments == f[0].segments


@given(
    st.lists(
        st.tuples(st.floats(-1e4, 1e4, allow_nan=False), st.floats(-1e4, 1e4, allow_nan=False)), min_size=1, max_size=6
    ),
    st.sampled_from([" ", ",", " , ", "\n", "\t"]),
)
@settings(max_examples=60, deadline=None)
def test_tokenizer_roundtrip(points, sep):
    d = "M" + sep.join(f"{x!r}{sep}{y!r}" for x, y in points)
    toks = _tokenize_path(d)
    got = [tuple(a) for _, a, _ in toks]
    assert got == [(float(x), float(y)) for x, y in points]
    assert [c for c, _, _ in toks] == ["M"] + ["L"] * (len(points) - 1)


def test_smooth_commands_equal_explicit():
    s = _parse_path_data("M0 0 C10 0 20 10 20 20 S30 40 40 40")
    c = _parse_path_data("M0 0 C10 0 20 10 20 20 C20 30 30 40 40 40")
    assert s[0].segments == c[0].segments
    t = _parse_path_data("M0 0 Q10 0 10 10 T20 20 t10 10")
    q = _parse_path_data("M0 0 Q10 0 10 10 Q10 20 20 20 Q30 20 30 30")
    assert t[0].segments == q[0].segments
    # S after a non-curve takes the current point as its first control point
    s2 = _parse_path_data("M0 0 L5 5 S10 10 20 0")
    assert s2[0].segments[1] == ("C", (5.0, 5.0), (10.0, 10.0), (20.0, 0.0))


def test_close_then_relative_moves_from_subpath_start():
    sps = _parse_path_data("M10 10 h10 v10 z m5 5 h1 v1 z l1 0 0 1")
    assert [sp.start for sp in sps] == [(10.0, 10.0), (15.0, 15.0), (15.0, 15.0)]


# --------------------------------------------------------------------------- arcs and curves


def test_circle_from_two_arcs(tmp_path):
    tol = 0.05
    e = element(tmp_path, '<path d="M 10 50 A 40 40 0 0 1 90 50 A 40 40 0 0 1 10 50 Z"/>', tolerance=tol)
    (loop,) = e.paths[0].rest_loops
    r = np.hypot(loop[:, 0] - 50, loop[:, 1] - 50)
    assert np.allclose(r, 40.0, atol=1e-9)  # vertices on the circle
    # chord midpoints within the tolerance of the circle
    mid = (loop + np.roll(loop, -1, axis=0)) / 2
    assert np.all(40.0 - np.hypot(mid[:, 0] - 50, mid[:, 1] - 50) <= tol + 1e-12)
    a = area([loop])
    assert math.pi * 1600 - 2 * math.pi * 40 * tol <= a <= math.pi * 1600


def test_arc_radius_correction(tmp_path):
    # radius 1 cannot span a chord of 10: it is scaled up to 5, a half circle about (5, 0)
    e = element(tmp_path, '<path d="M0 0 A 1 1 0 0 1 10 0 Z"/>', attrs="", tolerance=0.01)
    (loop,) = e.paths[0].rest_loops
    r = np.hypot(loop[:, 0] - 5, loop[:, 1])
    assert np.allclose(r, 5.0, atol=1e-9)
    # flattening only cuts inside the curve, by at most the tolerance
    assert math.pi * 25 / 2 - math.pi * 5 * 0.01 <= area([loop]) <= math.pi * 25 / 2
    # sweep 1 goes through positive angles in SVG's y-down frame: the half below y=0 in SVG,
    # above it after the flip to y up
    assert 5.0 - 0.01 <= loop[:, 1].max() <= 5.0 + 1e-9 and loop[:, 1].min() >= -1e-9


def test_arc_large_flag_and_rotation(tmp_path):
    # large arc of a radius-10 circle through (0,0) and (10,10): three quarters of the circle
    e = element(tmp_path, '<path d="M0 0 A10 10 0 1 0 10 10 Z"/>', attrs="", tolerance=0.01)
    a = area(e.paths[0].rest_loops)
    assert a == pytest.approx(0.75 * math.pi * 100 + 50, rel=2e-3)
    # a rotated ellipse arc keeps its area
    e = element(tmp_path, '<path d="M0 0 A20 10 30 1 1 0 0.001 Z"/>', attrs="", tolerance=0.01)
    assert area(e.paths[0].rest_loops) == pytest.approx(math.pi * 200, rel=3e-3)


def test_cubic_within_tolerance(tmp_path):
    tol = 0.02
    e = element(tmp_path, '<path d="M0 0 C 0 100 100 100 100 0 Z"/>', attrs="", tolerance=tol)
    (loop,) = e.paths[0].rest_loops
    t = np.linspace(0, 1, 2001)[:, None]
    p0, p1, p2, p3 = (np.array(v, float) for v in ((0, 0), (0, 100), (100, 100), (100, 0)))
    curve = (1 - t) ** 3 * p0 + 3 * (1 - t) ** 2 * t * p1 + 3 * (1 - t) * t**2 * p2 + t**3 * p3
    curve[:, 1] *= -1  # the flip (no viewport size given: y_out = -y_svg)
    ring = LinearRing(loop)
    assert max(ring.distance(Point(*c)) for c in curve[::20]) <= tol + 1e-9
    # default tolerance: 0.002 of the drawing's size (control box 100)
    e2 = element(tmp_path, '<path d="M0 0 C 0 100 100 100 100 0 Z"/>', attrs="")
    ring2 = LinearRing(e2.paths[0].rest_loops[0])
    assert max(ring2.distance(Point(*c)) for c in curve[::20]) <= 0.2 + 1e-9
    assert len(e2.paths[0].rest_loops[0]) < len(loop)


def test_quadratic(tmp_path):
    e = element(tmp_path, '<path d="M0 0 Q 50 100 100 0 Z"/>', attrs="", tolerance=0.01)
    # area under a parabola: 2/3 base * height (height 50)
    assert area(e.paths[0].rest_loops) == pytest.approx(2 / 3 * 100 * 50, rel=1e-3)


def test_tolerance_is_in_output_units(tmp_path):
    # a scaled-up circle keeps the same chord error in output units
    e = element(tmp_path, '<g transform="scale(10)"><circle cx="5" cy="5" r="4"/></g>', attrs="", tolerance=0.05)
    (loop,) = e.paths[0].rest_loops
    mid = (loop + np.roll(loop, -1, axis=0)) / 2
    assert np.all(40.0 - np.hypot(mid[:, 0] - 50, mid[:, 1] + 50) <= 0.05 + 1e-9)


# --------------------------------------------------------------------------- transforms


def test_rotated_group(tmp_path):
    e = element(tmp_path, '<g transform="rotate(90)"><path d="M1 0 L3 0 L3 1 Z"/></g>', attrs="")
    # rotate(90): (x, y) -> (-y, x); then y up: (x, y) -> (x, -y)
    assert point_set(e.paths[0].rest_loops[0]) == {(0, -1), (0, -3), (-1, -3)}
    e = element(tmp_path, '<g transform="rotate(90 5 5)"><path d="M1 0 L3 0 L3 1 Z"/></g>', attrs="")
    # about (5, 5): (x, y) -> (10 - y, x)
    assert point_set(e.paths[0].rest_loops[0]) == {(10, -1), (10, -3), (9, -3)}


def test_nested_translate_scale(tmp_path):
    body = '<g transform="translate(10,20)"><g transform="scale(2)"><rect x="1" y="1" width="2" height="3"/></g></g>'
    e = element(tmp_path, body, attrs="")
    assert point_set(e.paths[0].rest_loops[0]) == {(12, -22), (16, -22), (16, -28), (12, -28)}
    e2 = element(tmp_path, '<rect transform="translate(10 20), scale(2)" x="1" y="1" width="2" height="3"/>', attrs="")
    assert point_set(e2.paths[0].rest_loops[0]) == point_set(e.paths[0].rest_loops[0])


def test_transform_functions():
    p = np.array([2.0, 3.0, 1.0])
    assert _parse_transform("matrix(1 2 3 4 5 6)") @ p == pytest.approx([1 * 2 + 3 * 3 + 5, 2 * 2 + 4 * 3 + 6, 1])
    assert _parse_transform("skewX(45)") @ p == pytest.approx([5, 3, 1])
    assert _parse_transform("skewY(45)") @ p == pytest.approx([2, 5, 1])
    assert _parse_transform("scale(2,-1)") @ p == pytest.approx([4, -3, 1])
    assert _parse_transform("translate(5)") @ p == pytest.approx([7, 3, 1])
    # lists apply right to left to the point
    assert _parse_transform("translate(1,1) rotate(90)") @ p == pytest.approx([1 - 3, 1 + 2, 1])


def test_bad_transform_names_attribute(tmp_path):
    with pytest.raises(SceneError) as ei:
        element(tmp_path, '<g id="grp" transform="rotate(1 2)"><rect width="1" height="1"/></g>')
    assert ei.value.attribute == "transform" and ei.value.prim == "grp"


# --------------------------------------------------------------------------- viewBox


def test_viewbox_meet_centres(tmp_path):
    e = element(tmp_path, '<path d="M0 0 H100 V100 H0 Z"/>', attrs='width="200" height="100" viewBox="0 0 100 100"')
    # uniform scale 1, centred horizontally: x in [50, 150]; y up in the 100-high viewport
    assert point_set(e.paths[0].rest_loops[0]) == {(50, 100), (150, 100), (150, 0), (50, 0)}


def test_viewbox_scaling_and_offset(tmp_path):
    e = element(tmp_path, '<path d="M10 10 H60 V60 H10 Z"/>', attrs='width="200" height="200" viewBox="0 0 100 100"')
    assert point_set(e.paths[0].rest_loops[0]) == {(20, 180), (120, 180), (120, 80), (20, 80)}
    e = element(
        tmp_path, '<path d="M10 10 H60 V60 H10 Z"/>', attrs='width="100mm" height="100mm" viewBox="10 10 50 50"'
    )
    s = 100 * 96 / 25.4 / 50
    h = 100 * 96 / 25.4
    assert point_set(e.paths[0].rest_loops[0], 6) == point_set(
        np.array([(0, h), (50 * s, h), (50 * s, h - 50 * s), (0, h - 50 * s)]), 6
    )


def test_viewbox_preserve_aspect_ratio(tmp_path):
    body = '<path d="M0 0 H100 V100 H0 Z"/>'
    e = element(tmp_path, body, attrs='width="200" height="100" viewBox="0 0 100 100" preserveAspectRatio="none"')
    assert point_set(e.paths[0].rest_loops[0]) == {(0, 100), (200, 100), (200, 0), (0, 0)}
    e = element(
        tmp_path, body, attrs='width="200" height="100" viewBox="0 0 100 100" preserveAspectRatio="xMaxYMin meet"'
    )
    assert point_set(e.paths[0].rest_loops[0]) == {(100, 100), (200, 100), (200, 0), (100, 0)}


# --------------------------------------------------------------------------- fill rules


OUTER = "M0 0 H10 V10 H0 Z"  # one direction
INNER_SAME = "M2 2 H8 V8 H2 Z"  # same direction as OUTER
INNER_OPPOSITE = "M2 2 V8 H8 V2 Z"


def test_evenodd_hole(tmp_path):
    for inner in (INNER_SAME, INNER_OPPOSITE):
        e = element(tmp_path, f'<path fill-rule="evenodd" d="{OUTER} {inner}"/>')
        loops = e.paths[0].rest_loops
        assert len(loops) == 2
        assert area(loops) == pytest.approx(64.0)
        assert LinearRing(loops[0]).is_ccw and not LinearRing(loops[1]).is_ccw


def test_nonzero_same_winding_fills(tmp_path):
    e = element(tmp_path, f'<path d="{OUTER} {INNER_SAME}"/>')  # nonzero is the default
    loops = e.paths[0].rest_loops
    assert len(loops) == 1 and area(loops) == pytest.approx(100.0)


def test_nonzero_opposite_winding_hole(tmp_path):
    e = element(tmp_path, f'<path style="fill-rule:nonzero" d="{OUTER} {INNER_OPPOSITE}"/>')
    loops = e.paths[0].rest_loops
    assert len(loops) == 2 and area(loops) == pytest.approx(64.0)


def test_fill_rule_self_overlap(tmp_path):
    # a pentagram: the centre is wound twice, filled under nonzero and empty under evenodd
    # (which leaves the five tips, touching at the corners of the empty pentagon)
    pts = [(50 + 40 * math.sin(k * 4 * math.pi / 5), 50 - 40 * math.cos(k * 4 * math.pi / 5)) for k in range(5)]
    d = "M" + " L".join(f"{x} {y}" for x, y in pts) + " Z"
    nz = element(tmp_path, f'<path d="{d}"/>').paths[0].rest_loops
    eo = element(tmp_path, f'<path fill-rule="evenodd" d="{d}"/>').paths[0].rest_loops
    assert len(nz) == 1 and len(eo) == 5
    assert area(nz) > area(eo) > 0
    for loops in (nz, eo):
        for lp in loops:
            assert LinearRing(lp).is_simple


def test_overlapping_subpaths_nonzero_union(tmp_path):
    e = element(tmp_path, '<path d="M0 0 H10 V10 H0 Z M5 0 H15 V10 H5 Z"/>')
    loops = e.paths[0].rest_loops
    assert len(loops) == 1 and area(loops) == pytest.approx(150.0)
    e = element(tmp_path, '<path fill-rule="evenodd" d="M0 0 H10 V10 H0 Z M5 0 H15 V10 H5 Z"/>')
    assert area(e.paths[0].rest_loops) == pytest.approx(100.0)


@given(
    st.lists(
        st.tuples(st.integers(0, 20), st.integers(0, 20), st.integers(1, 10), st.integers(1, 10), st.booleans()),
        min_size=1,
        max_size=5,
    )
)
@settings(max_examples=30, deadline=None)
def test_fill_rules_match_winding_definition(rects):
    """Rectangles in one path: nonzero fills where the signed winding sum is non-zero,
    evenodd where the number of covering rectangles is odd (checked on a grid of cell centres)."""
    from apak_scene.svg import fill_region as _fill_region

    loops = []
    for x, y, w, h, ccw in rects:
        lp = np.array([(x, y), (x + w, y), (x + w, y + h), (x, y + h)], float)
        loops.append(lp if ccw else lp[::-1].copy())
    gx, gy = np.meshgrid(np.arange(0.5, 31), np.arange(0.5, 31))
    wind = np.zeros_like(gx)
    count = np.zeros_like(gx)
    for x, y, w, h, ccw in rects:
        inside = (gx > x) & (gx < x + w) & (gy > y) & (gy < y + h)
        wind += np.where(inside, 1 if ccw else -1, 0)
        count += inside
    for rule, want in (("nonzero", wind != 0), ("evenodd", count % 2 == 1)):
        region = _fill_region(loops, rule)
        assert region.area == pytest.approx(float(want.sum()), abs=1e-6)
        got = shapely.contains_xy(region, gx, gy) if not region.is_empty else np.zeros_like(want)
        assert np.array_equal(got, want)


# --------------------------------------------------------------------------- basic shapes


def test_rect_with_rx(tmp_path):
    e = element(tmp_path, '<rect x="10" y="10" width="60" height="40" rx="8"/>', tolerance=0.01)
    (loop,) = e.paths[0].rest_loops
    assert area([loop]) == pytest.approx(60 * 40 - (4 - math.pi) * 64, rel=1e-3)
    assert loop[:, 0].min() == pytest.approx(10) and loop[:, 0].max() == pytest.approx(70)
    # rx alone sets ry; rx is clamped to half the width
    e = element(tmp_path, '<rect width="10" height="40" rx="50" ry="5"/>', tolerance=0.01)
    assert area(e.paths[0].rest_loops) == pytest.approx(400 - (4 - math.pi) * 25, rel=1e-3)


def test_circle_ellipse_polygon_polyline(tmp_path):
    body = (
        '<circle id="c" cx="20" cy="20" r="10"/>'
        '<ellipse id="e" cx="50" cy="50" rx="20" ry="5"/>'
        '<polygon id="tri" points="0,0 10,0 0,10"/>'
        '<polyline id="pl" points="20 0 30 0 20 10"/>'
        '<line x1="0" y1="0" x2="100" y2="100"/>'
    )
    e = element(tmp_path, body, tolerance=0.01)
    by = {p.name: p for p in e.paths}
    assert set(by) == {"c", "e", "tri", "pl"}
    assert area(by["c"].rest_loops) == pytest.approx(math.pi * 100, rel=2e-3)
    assert area(by["e"].rest_loops) == pytest.approx(math.pi * 100, rel=2e-3)
    assert area(by["tri"].rest_loops) == pytest.approx(50)
    assert area(by["pl"].rest_loops) == pytest.approx(50)  # polylines are closed for fill


# --------------------------------------------------------------------------- colours


def test_fill_colours(tmp_path):
    body = (
        "<style>.blue { fill: #0000ff } #styled { fill: red }</style>"
        '<rect id="attr" width="1" height="1" fill="#ff0000"/>'
        '<rect id="grey" width="1" height="1" fill="#808080"/>'
        '<rect id="short" width="1" height="1" fill="#f00"/>'
        '<rect id="style" width="1" height="1" fill="red" style="fill: rgb(0, 0, 255)"/>'
        '<rect id="pct" width="1" height="1" style="fill:rgb(0%,100%,0%)"/>'
        '<g fill="orange"><g><rect id="inherited" width="1" height="1"/></g>'
        '<rect id="override" width="1" height="1" fill="white"/></g>'
        '<rect id="default" width="1" height="1"/>'
        '<rect id="css" class="blue" width="1" height="1" fill="red"/>'
        '<rect id="none" width="1" height="1" fill="none"/>'
        '<g style="fill:none"><rect id="none2" width="1" height="1"/></g>'
        '<g color="lime"><rect id="current" width="1" height="1" fill="currentColor"/></g>'
    )
    e = element(tmp_path, body)
    c = {p.name: p.color for p in e.paths}
    assert "none" not in c and "none2" not in c
    assert c["attr"] == pytest.approx([1, 0, 0])
    g = srgb_to_linear(128 / 255)
    assert c["grey"] == pytest.approx([g, g, g]) and g == pytest.approx(0.2158605, abs=1e-6)
    assert c["short"] == pytest.approx([1, 0, 0])
    assert c["style"] == pytest.approx([0, 0, 1])
    assert c["pct"] == pytest.approx([0, 1, 0])
    assert c["inherited"] == pytest.approx([1, srgb_to_linear(165 / 255), 0])
    assert c["override"] == pytest.approx([1, 1, 1])
    assert c["default"] == pytest.approx([0, 0, 0])
    assert c["css"] == pytest.approx([0, 0, 1])  # a CSS rule beats the presentation attribute
    assert c["current"] == pytest.approx([0, 1, 0])
    for v in c.values():
        assert v.shape == (3,) and v.dtype == np.float64


def test_gradient_fill_averages_stops(tmp_path):
    body = (
        '<defs><linearGradient id="g"><stop offset="0" stop-color="red"/>'
        '<stop offset="1" style="stop-color:#0000ff"/></linearGradient>'
        '<linearGradient id="g2" xlink:href="#g"/></defs>'
        '<rect id="a" width="1" height="1" fill="url(#g)"/>'
        '<rect id="b" width="1" height="1" style="fill:url(#g2)"/>'
        '<rect id="c" width="1" height="1" fill="url(#missing) lime"/>'
    )
    c = {p.name: p.color for p in element(tmp_path, body).paths}
    assert c["a"] == pytest.approx([0.5, 0, 0.5]) and c["b"] == pytest.approx([0.5, 0, 0.5])
    assert c["c"] == pytest.approx([0, 1, 0])


def test_named_colours_match_matplotlib_css4():
    mcolors = pytest.importorskip("matplotlib.colors")
    from apak_scene.svg import parse_color as _parse_color

    for name, hexv in mcolors.CSS4_COLORS.items():
        got = _parse_color(name, (0, 0, 0))
        want = mcolors.to_rgb(hexv)
        assert got == pytest.approx(want, abs=1e-9), name


# --------------------------------------------------------------------------- use, defs


def test_defs_and_use(tmp_path):
    body = (
        '<defs><path id="tri" d="M0 0 H10 V10 Z" fill="red"/></defs>'
        '<clipPath id="cp"><rect width="100" height="100"/></clipPath>'
        '<use xlink:href="#tri" x="20" y="0"/>'
        '<use href="#tri" transform="translate(50 0)"/>'
    )
    e = element(tmp_path, body, attrs="")
    assert len(e.paths) == 2
    xs = sorted(float(p.rest_loops[0][:, 0].min()) for p in e.paths)
    assert xs == [20.0, 50.0]
    assert e.paths[0].color == pytest.approx([1, 0, 0])


def test_use_of_symbol_and_cycle(tmp_path):
    body = '<symbol id="s"><rect width="4" height="4"/></symbol><use href="#s" x="3"/>'
    e = element(tmp_path, body, attrs="")
    assert point_set(e.paths[0].rest_loops[0]) == {(3, 0), (7, 0), (7, -4), (3, -4)}
    with pytest.raises(SceneError):
        element(tmp_path, '<g id="a"><rect width="1" height="1"/><use href="#a"/></g>', attrs="")


def test_nested_svg_switch_and_anchor(tmp_path):
    body = (
        '<svg x="10" y="10" width="20" height="20" viewBox="0 0 10 10"><rect width="10" height="10"/></svg>'
        '<switch><foreignObject/><rect x="50" width="1" height="1"/><rect x="60" width="1" height="1"/></switch>'
        '<a href="https://example.org"><rect x="70" width="1" height="1"/></a>'
    )
    e = element(tmp_path, body, attrs="")
    assert point_set(e.paths[0].rest_loops[0]) == {(10, -10), (30, -10), (30, -30), (10, -30)}
    assert sorted(float(p.rest_loops[0][:, 0].min()) for p in e.paths) == [10.0, 50.0, 70.0]


def test_hidden_content_skipped(tmp_path):
    body = (
        '<g style="display:none"><rect width="5" height="5"/></g>'
        '<g visibility="hidden"><rect width="6" height="6"/><rect visibility="visible" width="2" height="2"/></g>'
    )
    e = element(tmp_path, body)
    assert len(e.paths) == 1 and area(e.paths[0].rest_loops) == pytest.approx(4)


def test_unknown_elements_ignored(tmp_path):
    body = (
        '<text>hello</text><foo:bar xmlns:foo="urn:x"><path d="M0 0 H5 V5 Z"/></foo:bar>'
        '<unknownThing/><rect width="2" height="2"/>'
    )
    e = element(tmp_path, body)
    assert len(e.paths) == 1 and area(e.paths[0].rest_loops) == pytest.approx(4)


# --------------------------------------------------------------------------- names


def test_element_name_from_file(tmp_path):
    for fname, want in (("kiwi-bird.svg", "kiwi_bird"), ("3d shape.svg", "_3d_shape"), ("fish.v2.svg", "fish_v2")):
        p = write(tmp_path, '<rect width="2" height="2"/>', name=fname)
        e = read_svg_element(p)
        assert e.name == want and e.prim_path == ""
    e = element(
        tmp_path,
        '<rect id="a-b" width="1" height="1"/><rect id="a-b" x="2" width="1" height="1"/>'
        '<rect width="1" height="1" x="4"/>',
    )
    assert [p.name for p in e.paths] == ["a_b", "a_b_1", "rect"]


# --------------------------------------------------------------------------- containers


def test_container_union_with_hole(tmp_path):
    body = (
        '<path fill-rule="evenodd" d="M0 0 H100 V100 H0 Z M40 40 H60 V60 H40 Z"/>'
        '<rect x="90" y="0" width="30" height="10" fill="blue"/>'  # overlaps: joins the outer region
    )
    c = read_svg_container(write(tmp_path, body, attrs=""))
    assert LinearRing(c.outer).is_ccw
    assert len(c.holes) == 1 and not LinearRing(c.holes[0]).is_ccw
    assert Polygon(c.outer, c.holes).area == pytest.approx(100 * 100 - 400 + 20 * 10)
    assert c.mask_asset is None


def test_container_nonzero_and_frame(tmp_path):
    # nonzero, same winding: the inner square does not make a hole
    c = read_svg_container(write(tmp_path, f'<path d="{OUTER} {INNER_SAME}"/>'))
    assert c.holes == [] and Polygon(c.outer).area == pytest.approx(100)
    assert point_set(c.outer) == {(0, 100), (10, 100), (10, 90), (0, 90)}
    c = read_svg_container(write(tmp_path, f'<path d="{OUTER} {INNER_OPPOSITE}"/>'))
    assert len(c.holes) == 1


def test_container_disjoint_refused(tmp_path):
    body = '<rect width="10" height="10"/><rect x="20" width="10" height="10"/>'
    with pytest.raises(SceneError, match="disjoint"):
        read_svg_container(write(tmp_path, body))


# --------------------------------------------------------------------------- safety and errors


def test_entity_bomb_refused_fast(tmp_path):
    lol = '<!ENTITY lol "lol">' + "".join(
        f'<!ENTITY lol{i} "{("&lol%s;" % ("" if i == 1 else i - 1)) * 10}">' for i in range(1, 10)
    )
    text = (
        f'<?xml version="1.0"?><!DOCTYPE svg [{lol}]><svg xmlns="http://www.w3.org/2000/svg"><text>&lol9;</text></svg>'
    )
    p = tmp_path / "bomb.svg"
    p.write_text(text)
    t0 = time.perf_counter()
    with pytest.raises(SceneError) as ei:
        read_svg_element(p)
    assert time.perf_counter() - t0 < 1.0
    assert str(p) in str(ei.value) and "entit" in str(ei.value)


def test_external_entity_refused(tmp_path):
    text = (
        '<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY xxe SYSTEM "file:///etc/passwd">]>'
        '<svg xmlns="http://www.w3.org/2000/svg"><path id="&xxe;" d="M0 0 H1 V1 Z"/></svg>'
    )
    p = tmp_path / "xxe.svg"
    p.write_text(text)
    with pytest.raises(SceneError) as ei:
        read_svg_element(p)
    assert ei.value.file == str(p)
    assert "root:" not in str(ei.value)


def test_standard_doctype_accepted(tmp_path):
    text = (
        '<?xml version="1.0"?><!DOCTYPE svg PUBLIC "-//W3C//DTD SVG 1.1//EN" '
        '"http://www.w3.org/Graphics/SVG/1.1/DTD/svg11.dtd">'
        '<svg xmlns="http://www.w3.org/2000/svg"><rect width="3" height="3"/></svg>'
    )
    p = tmp_path / "dt.svg"
    p.write_text(text)
    assert area(read_svg_element(p).paths[0].rest_loops) == pytest.approx(9)


@pytest.mark.parametrize(
    "d, offset",
    [
        ("M0 0 L10 x", 9),
        ("L0 0", 0),
        ("M0 0 L10", 8),
        ("M0 0 Z 5 5", 7),
        ("M0 0 A1 1 0 2 1 5 5", 12),
        ("M0 0 L1 1,", 10),
    ],
)
def test_broken_path_data(tmp_path, d, offset):
    with pytest.raises(SceneError) as ei:
        element(tmp_path, f'<path id="bad" d="{d}"/>')
    err = ei.value
    assert err.attribute == "d" and err.prim == "bad" and err.file.endswith("shape.svg")
    assert f"offset {offset}" in err.message
    assert "shape.svg: bad: d: bad path data" in str(err)


def test_broken_path_without_id_names_tag(tmp_path):
    with pytest.raises(SceneError) as ei:
        element(tmp_path, '<path d="M0 0 Lx"/>')
    assert ei.value.prim == "path" and ei.value.attribute == "d"


def test_empty_svg(tmp_path):
    with pytest.raises(SceneError, match="no filled shapes"):
        element(tmp_path, "")
    with pytest.raises(SceneError, match="no filled shapes"):
        element(tmp_path, '<rect width="10" height="10" fill="none"/><line x1="0" y1="0" x2="5" y2="5"/>')
    with pytest.raises(SceneError):
        read_svg_container(write(tmp_path, ""))
    with pytest.raises(SceneError, match="strokes"):
        element(tmp_path, '<circle r="40" cx="50" cy="50" fill="none" stroke="black" stroke-width="5"/>')


def test_not_xml_not_svg(tmp_path):
    p = tmp_path / "junk.svg"
    p.write_bytes(b"\x89PNG not xml at all <<<")
    with pytest.raises(SceneError, match="XML"):
        read_svg_element(p)
    p.write_text("<html><body/></html>")
    with pytest.raises(SceneError, match="not an SVG"):
        read_svg_element(p)
    with pytest.raises(SceneError):
        read_svg_element(tmp_path / "missing.svg")


def test_enormous_and_non_finite_coordinates(tmp_path):
    with pytest.raises(SceneError, match="beyond") as ei:
        element(tmp_path, '<path id="big" d="M0 0 L2e9 0 L0 1 Z"/>')
    assert ei.value.prim == "big" and ei.value.attribute == "d"
    with pytest.raises(SceneError, match="beyond"):
        element(tmp_path, '<g transform="scale(1e10)"><rect width="1" height="1"/></g>')
    with pytest.raises(SceneError, match="non-finite"):
        element(tmp_path, '<path d="M0 0 L1e999 0 L0 1 Z"/>')


def test_zero_area(tmp_path):
    with pytest.raises(SceneError, match="zero area"):
        element(tmp_path, '<path d="M0 0 L1 1 L2 2 Z"/>')
    with pytest.raises(SceneError, match="zero area"):
        element(tmp_path, '<path d="M0 0 L1 0 L0 0 Z"/><rect width="0" height="5"/><circle r="0"/>')


def test_degenerate_loops_dropped(tmp_path):
    e = element(tmp_path, '<path d="M0 0 H10 V10 H0 Z M20 20 L21 21 Z M30 30 L30 30 Z"/>')
    assert len(e.paths[0].rest_loops) == 1
