"""ARAP interpolation and the animation of slices (paper Sect. 3.2)."""

from __future__ import annotations

import numpy as np
import pytest

from apak_scene.scene import Element, PathKey, TransformKeys, VectorPath
from solver.elements.animation import animate_slices, key_times, keyframe_slices, path_points_at
from solver.elements.arap import ARAP
from solver.elements.slice_mesh import build_slice


def fish():
    t = np.linspace(0, 2 * np.pi, 48, endpoint=False)
    body = np.stack([np.cos(t), 0.45 * np.sin(t)], axis=1)
    keep = body[:, 0] > -0.85
    upper, lower = body[:24][keep[:24]], body[24:][keep[24:]]
    tail = np.array([[-0.85, 0.2], [-1.5, 0.55], [-1.3, 0.0], [-1.5, -0.55], [-0.85, -0.2]])
    return np.vstack([upper, tail, lower])


def circle(n=48, r=1.0, c=(0.0, 0.0)):
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.stack([c[0] + r * np.cos(a), c[1] + r * np.sin(a)], axis=1)


def rot(p, angle, c=(0.0, 0.0)):
    c = np.asarray(c, dtype=float)
    ca, sa = np.cos(angle), np.sin(angle)
    q = p - c
    return np.stack([ca * q[..., 0] - sa * q[..., 1], sa * q[..., 0] + ca * q[..., 1]], axis=-1) + c


def flick(p, angle):
    """Bend the fish's tail about its root, blending into the body."""
    w = np.clip((-p[:, 0] - 0.5) / 0.4, 0.0, 1.0)[:, None]
    return (1 - w) * p + w * rot(p, angle, (-0.8, 0.0))


def element(keys_per_path, transform=None, name="e"):
    """keys_per_path: list of lists of (t, loops)."""
    paths = []
    for i, keys in enumerate(keys_per_path):
        pk = [PathKey(t, [np.asarray(l, dtype=float) for l in loops]) for t, loops in keys]
        paths.append(VectorPath(name=f"p{i}", prim_path=f"/{name}/p{i}", color=np.array([0.5, 0.5, 0.5]), keys=pk))
    return Element(name=name, prim_path=f"/{name}", paths=paths, transform=transform or TransformKeys())


def areas(v, t):
    p = v[..., t, :]
    return 0.5 * (
        (p[..., 1, 0] - p[..., 0, 0]) * (p[..., 2, 1] - p[..., 0, 1])
        - (p[..., 1, 1] - p[..., 0, 1]) * (p[..., 2, 0] - p[..., 0, 0])
    )


@pytest.fixture(scope="module")
def fish_mesh():
    return build_slice(element([[(0.0, [fish()])]]))


# --------------------------------------------------------------------------------------------- ARAP


def test_arap_handles_at_rest_give_rest(fish_mesh):
    v, t, nb = fish_mesh.rest_vertices, fish_mesh.triangles, fish_mesh.boundary_count
    a = ARAP(v, t, np.arange(nb))
    assert np.abs(a.solve(v[:nb]) - v).max() < 1e-12
    # a few scattered handles too
    h = np.array([0, 5, 9, nb + 1])
    assert np.abs(ARAP(v, t, h).solve(v[h]) - v).max() < 1e-12


def test_arap_rigid_motion_is_reproduced(fish_mesh):
    v, t, nb = fish_mesh.rest_vertices, fish_mesh.triangles, fish_mesh.boundary_count
    moved = rot(v, 1.1, (0.2, -0.1)) + np.array([0.7, -0.3])
    for h in (np.arange(nb), np.array([0, 7])):
        out = ARAP(v, t, h).solve(moved[h])
        assert np.abs(out - moved).max() < 1e-6
    # similarity step alone also reproduces a uniform scale
    scaled = 1.5 * v + 0.2
    out = ARAP(v, t, np.arange(nb)).solve(scaled[:nb], similarity_only=True)
    assert np.abs(out - scaled).max() < 1e-9


def test_arap_batched_solve_matches_single(fish_mesh):
    v, t, nb = fish_mesh.rest_vertices, fish_mesh.triangles, fish_mesh.boundary_count
    a = ARAP(v, t, np.arange(nb))
    rng = np.random.default_rng(1)
    hs = v[None, :nb] + 0.02 * rng.standard_normal((4, nb, 2))
    batch = a.solve(hs)
    assert batch.shape == (4, len(v), 2)
    for k in range(4):
        assert np.abs(batch[k] - a.solve(hs[k])).max() < 1e-12
        assert np.array_equal(batch[k, :nb], hs[k])


def test_arap_moderate_drag_no_flip(fish_mesh):
    v, t, nb = fish_mesh.rest_vertices, fish_mesh.triangles, fish_mesh.boundary_count
    a = ARAP(v, t, np.arange(nb))
    for k in range(nb):
        h = v[:nb].copy()
        h[k] += 0.1 * (v[k] - fish_mesh.rest_centroid) / np.linalg.norm(v[k] - fish_mesh.rest_centroid)
        out = a.solve(h)
        assert areas(out, t).min() > 0
    # bend one half of the boundary by 20 degrees about the middle
    h = v[:nb].copy()
    left = h[:, 0] < 0
    h[left] = rot(h[left], np.deg2rad(20), (0.0, 0.0))
    assert areas(a.solve(h), t).min() > 0
    # stretching two handles apart: the free vertices follow without folding
    a2 = ARAP(v, t, np.array([0, nb // 2]))
    p = v[[0, nb // 2]].copy()
    p[0, 0] += 0.1
    p[1, 0] -= 0.1
    assert areas(a2.solve(p), t).min() > 0


def test_arap_soft_points(fish_mesh):
    m = fish_mesh
    v, t = m.rest_vertices, m.triangles
    bp = m.paths[0].loops[0]
    pts = bp.replay(v, t)
    soft = ARAP(v, t, soft_points=bp, soft_weight=10.0)
    assert np.abs(soft.solve(None, pts) - v).max() < 1e-12
    moved = rot(v, 0.4, (0.1, 0.0)) + 0.3
    out = soft.solve(None, bp.replay(moved, t))
    assert np.abs(out - moved).max() < 1e-9
    # batched by the soft targets alone: each target set gets its own answer
    both = soft.solve(None, np.stack([pts, bp.replay(moved, t)]))
    assert both.shape == (2, len(v), 2)
    assert np.abs(both[0] - v).max() < 1e-12 and np.abs(both[1] - moved).max() < 1e-9
    # hard handles and soft points together
    mixed = ARAP(v, t, np.array([0, 3]), soft_points=bp, soft_weight=1.0)
    assert np.abs(mixed.solve(moved[[0, 3]], bp.replay(moved, t)) - moved).max() < 1e-9


def test_arap_needs_enough_constraints(fish_mesh):
    with pytest.raises(ValueError):
        ARAP(fish_mesh.rest_vertices, fish_mesh.triangles, np.array([0]))


# --------------------------------------------------------------------------------------------- animation


def test_unanimated_slices_are_rest(fish_mesh):
    el = element([[(0.0, [fish()])]])
    s = animate_slices(el, fish_mesh, np.linspace(0, 1, 7))
    assert s.shape == (7, fish_mesh.vertex_count, 2)
    for k in range(7):
        assert np.array_equal(s[k], fish_mesh.rest_vertices)
    # a path with two identical keys is not a deformation either
    el2 = element([[(0.0, [fish()]), (1.0, [fish()])]])
    s2 = animate_slices(el2, fish_mesh, np.linspace(0, 1, 5))
    assert all(np.array_equal(x, fish_mesh.rest_vertices) for x in s2)


def tail_element(transform=None):
    f = fish()
    return element(
        [[(0.0, [f]), (0.3, [flick(f, np.deg2rad(30))]), (0.6, [flick(f, np.deg2rad(-20))]), (1.0, [f.copy()])]],
        transform=transform,
    )


def test_keyframe_slices_reproduced():
    el = tail_element()
    m = build_slice(el)
    times, keys = keyframe_slices(el, m)
    assert np.allclose(times, [0.0, 0.3, 0.6, 1.0])
    assert np.array_equal(keys[0], m.rest_vertices)
    st = np.linspace(0, 1, 11)  # contains 0.3 and 0.6 up to round-off
    st[3], st[6] = 0.3, 0.6
    s = animate_slices(el, m, st)
    for k, tk in enumerate(times):
        i = int(np.argmin(np.abs(st - tk)))
        assert np.abs(s[i] - keys[k]).max() < 1e-9
    # the keyframe slices carry the keyed artwork (the slice is coarse: a few percent of the unit square)
    for k, tk in enumerate(times):
        target = path_points_at(el, m, tk)
        got = np.vstack([b.replay(keys[k], m.triangles) for b in m.paths[0].loops])
        assert np.abs(got - target).max() < 0.03
    # no slice folds
    dense = animate_slices(el, m, np.linspace(0, 1, 101))
    assert areas(dense, m.triangles).min() > 0


def test_loop_is_smooth_across_the_end():
    el = tail_element()
    m = build_slice(el)
    h = 1e-4
    s = animate_slices(el, m, np.array([0.0, h, 1.0 - h, 1.0]))
    assert np.abs(s[0] - s[3]).max() < 1e-9
    v_start = (s[1] - s[0]) / h
    v_end = (s[3] - s[2]) / h
    assert np.abs(v_start).max() > 0.05  # it does move at the loop point
    assert np.abs(v_start - v_end).max() < 1e-2 * np.abs(v_start).max() + 1e-6


def test_pure_rotation_keyframe_moves_interior_rigidly():
    f = fish()
    c = np.array([0.1, 0.05])
    el = element([[(0.0, [f]), (1.0, [rot(f, 0.6, c)])]])
    m = build_slice(el)
    times, keys = keyframe_slices(el, m)
    expect = rot(m.rest_vertices, 0.6, m.to_unit(c[None])[0])
    assert np.abs(keys[1] - expect).max() < 1e-3
    s = animate_slices(el, m, np.linspace(0, 1, 11))
    assert np.abs(s[-1] - expect).max() < 1e-3
    assert areas(s, m.triangles).min() > 0


def test_rotate_transform_half_angle(fish_mesh):
    tk = TransformKeys(rotate=np.array([[0.0, 0.0], [1.0, 90.0]]))
    el = element([[(0.0, [fish()])]], transform=tk)
    s = animate_slices(el, fish_mesh, np.array([0.0, 0.5, 1.0, 1.5]))
    c = fish_mesh.rest_centroid
    assert np.array_equal(s[0], fish_mesh.rest_vertices)
    assert np.abs(s[1] - rot(fish_mesh.rest_vertices, np.deg2rad(45.0), c)).max() < 1e-12
    assert np.abs(s[2] - rot(fish_mesh.rest_vertices, np.deg2rad(90.0), c)).max() < 1e-12
    assert np.abs(s[3] - s[2]).max() == 0.0  # held beyond the last key


def test_scale_and_translate_transform(fish_mesh):
    m = fish_mesh
    tk = TransformKeys(
        scale=np.array([[0.0, 1.0, 1.0], [1.0, 2.0, 0.5]]), translate=np.array([[0.0, 0.0, 0.0], [1.0, 4.0, -2.0]])
    )
    el = element([[(0.0, [fish()])]], transform=tk)
    s = animate_slices(el, m, np.array([0.5]))[0]
    c = m.rest_centroid
    expect = (m.rest_vertices - c) * np.array([1.5, 0.75]) + c + np.array([2.0, -1.0]) * m.unit_scale
    assert np.abs(s - expect).max() < 1e-12


def test_deformation_and_transform_combine():
    tk = TransformKeys(
        rotate=np.array([[0.0, 0.0], [1.0, 180.0]]), translate=np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    )
    el = tail_element(transform=tk)
    m = build_slice(el)
    times, keys = keyframe_slices(el, m)
    s = animate_slices(el, m, np.array([0.3]))[0]
    expect = rot(keys[1], np.deg2rad(0.3 * 180.0), m.rest_centroid) + np.array([0.3 * m.unit_scale, 0.0])
    assert np.abs(s - expect).max() < 1e-9


def test_paths_with_different_key_times():
    f = fish()
    eye = circle(16, 0.08, (0.6, 0.1))
    el = element(
        [
            [(0.0, [f]), (0.5, [flick(f, np.deg2rad(25))]), (1.0, [f.copy()])],
            [(0.0, [eye]), (0.25, [eye * np.array([1.0, 0.3]) + np.array([0.0, 0.07])]), (1.0, [eye.copy()])],
        ]
    )
    m = build_slice(el)
    assert np.allclose(key_times(el), [0.0, 0.25, 0.5, 1.0])
    # at 0.25 the body is halfway (linearly) between its keys at 0 and 0.5
    pts = path_points_at(el, m, 0.25)
    n_body = len(f)
    assert np.allclose(pts[:n_body], m.to_unit(0.5 * (f + flick(f, np.deg2rad(25)))), atol=1e-12)
    s = animate_slices(el, m, np.linspace(0, 1, 41))
    times, keys = keyframe_slices(el, m)
    assert np.abs(s[10] - keys[1]).max() < 1e-9 and np.abs(s[20] - keys[2]).max() < 1e-9
    assert areas(s, m.triangles).min() > 0


def test_held_before_first_key(fish_mesh):
    f = fish()
    el = element([[(0.2, [f]), (0.8, [flick(f, np.deg2rad(20))])]])
    m = build_slice(el)
    times, keys = keyframe_slices(el, m)
    s = animate_slices(el, m, np.array([0.0, 0.1, 0.9, 1.0]))
    assert np.array_equal(s[0], keys[0]) and np.array_equal(s[1], keys[0])
    assert np.array_equal(s[2], keys[1]) and np.array_equal(s[3], keys[1])
