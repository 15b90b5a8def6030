"""The crossing measure the full stage settles on (solver.result.crossing), against hand-derived shares."""

import numpy as np
import pytest
from scenes import circle, element

from apak_scene.polygon import even_odd_shape
from apak_scene.scene import Container, Guide, Options, Scene
from solver.model_build import build_model
from solver.result.crossing import worst_crossing


def _two_diamonds(slices: int = 8):
    """Two guided diamonds (|x| + |y| <= 1) far apart; their layout and initial (V, 3) positions."""
    diamond = circle(1.0, 4)  # corners on the axes
    a = np.array([[-5.0, 0.0, 0.0], [-5.0, 0.0, 1.0]])
    b = np.array([[5.0, 0.0, 0.0], [5.0, 0.0, 1.0]])
    guides = [
        Guide(element=element("guide_a", diamond), targets=a),
        Guide(element=element("guide_b", diamond), targets=b),
    ]
    for g in guides:
        g.element.prim_path = f"/Scene/Guides/{g.name}"
    scene = Scene(
        path="",
        container=Container(prim_path="/Scene/Container", outer=circle(10.0, 64)),
        library=[],
        guides=guides,
        options=Options(slices=slices, frames=24, element_count=0),
    )
    _, state, layout = build_model(scene)
    return layout, state.positions.numpy().astype(np.float64)


def _slices(layout, positions, e):
    st = layout.placed[e].spacetime
    base = int(layout.vertex_base[e])
    return positions[base : base + st.slices * st.vertices_per_slice].reshape(st.slices, st.vertices_per_slice, 3)


def _corner(layout, positions, e, k):
    """Instance e's silhouette at slice k: its centroid and the vector to its farthest corner."""
    st = layout.placed[e].spacetime
    xy = _slices(layout, positions, e)[k, :, :2]
    loop = st.mesh.silhouette[0].replay(xy, st.mesh.triangles)
    centre = np.asarray(even_odd_shape([loop]).centroid.coords[0])
    far = loop[np.argmax(np.linalg.norm(loop - centre, axis=1))]
    return centre, far - centre


def test_apart_nothing_crosses():
    layout, positions = _two_diamonds()
    times = np.linspace(0.0, _slices(layout, positions, 0)[-1, 0, 2], 50)
    share, _, pair = worst_crossing(layout, positions, times)
    assert (share, pair) == (0.0, (-1, -1))


@pytest.mark.parametrize("offset", [0.0, 0.5, 1.2])
def test_a_diamond_moved_along_its_diagonal_shares_the_derived_area(offset):
    # Two diamonds of half-diagonal R, one moved by d along a diagonal: their intersection is a
    # diamond of diagonals 2R - d, area (2R - d)^2 / 2, against 2R^2: share (2 - d/R)^2 / 4.
    layout, positions = _two_diamonds()
    a, b = _slices(layout, positions, 0), _slices(layout, positions, 1)
    _, corner = _corner(layout, positions, 0, 3)
    radius = float(np.linalg.norm(corner))
    moved = positions.copy()
    on_b = _slices(layout, moved, 1)
    on_b[:, :, :2] = a[:, :, :2] + 50.0  # far from a on every slice ...
    on_b[3, :, :2] = a[3, :, :2] + corner / radius * offset * radius  # ... but on slice 3
    assert np.allclose(b[:, 0, 2], on_b[:, 0, 2])  # the slices keep their times
    times = a[:, 0, 2]
    share, at, pair = worst_crossing(layout, moved, times)
    assert share == pytest.approx((2.0 - offset) ** 2 / 4.0, rel=1e-6)
    assert (at, pair) == (pytest.approx(times[3]), (0, 1))


def test_two_tubes_that_pass_through_each_other_between_slices_cross_at_the_midpoint():
    # b lies a diameter and more to one side of a up to slice 3 and to the other from slice 4: no
    # slice shows them touching, but halfway between slices 3 and 4 b lies exactly on a.
    layout, positions = _two_diamonds()
    a = _slices(layout, positions, 0)
    _, corner = _corner(layout, positions, 0, 3)
    moved = positions.copy()
    on_b = _slices(layout, moved, 1)
    side = np.where(np.arange(len(a)) <= 3, 1.0, -1.0)[:, None, None]
    on_b[:, :, :2] = a[:, :, :2] + side * 3.0 * corner
    times = a[:, 0, 2]
    assert worst_crossing(layout, moved, times)[0] == 0.0
    between = 0.5 * (times[3] + times[4])
    share, at, pair = worst_crossing(layout, moved, np.sort(np.append(times, between)))
    assert share == pytest.approx(1.0)
    assert (at, pair) == (pytest.approx(between), (0, 1))
    # 5/12 of the way, b is 3 (1 - 2 * 5/12) = 1/2 a half-diagonal off a: share (2 - 1/2)^2 / 4 (above).
    on_the_way = (7.0 * times[3] + 5.0 * times[4]) / 12.0
    assert worst_crossing(layout, moved, [on_the_way])[0] == pytest.approx(1.5**2 / 4.0, rel=1e-6)
