"""Scripted element animation on the slices of a spacetime element (paper Sect. 3.2).

`animate_slices(element, mesh, slice_times)` returns every slice's rest shape, (n_s, nv, 2), in the
element's unit-square coordinates. Two kinds of animation, which combine:

**Keyframed outlines.** The artist keys the vector path points, not the slice vertices, so:

1. *Key times.* The union of the key times of all animated paths (paths with more than one key).
   At a key time where a path has no key of its own, its points are interpolated linearly between
   its neighbouring keys (held beyond its first and last key); static paths keep their rest points.
2. *Keyframe slices.* At every key time the slice is fitted to the artwork: ARAP with every bound
   rest path point as a soft barycentric handle (no hard handles), targets the key's points, so the
   bound points land on the keyed points in the least-squares sense while the triangles stay as
   rigid as possible where the artwork says nothing (e.g. the offset channel). The per-point
   weight is ``fit_weight * (3 m) / N`` (m triangles, N points): the points outweigh the rigidity
   terms ``fit_weight`` to one. A key whose points equal the rest points gives the rest slice exactly.
3. *Handles.* The boundary vertices of the keyframe slices are the keyed handles. Each is
   interpolated through the key times by a natural cubic spline (linear for two keys); when the first
   and last keyframe slices coincide (a looping animation, three keys or more) by a periodic cubic
   spline, so velocity is continuous across the loop. Before the first and after the last key time
   the handles hold.
4. *Interior.* At every slice ARAP (hard handles: the boundary vertices at their interpolated
   positions; factorised once) places the interior vertices. So that the keyframe slices are
   reproduced, the difference between each keyframe slice's interior and ARAP's answer for its
   boundary is interpolated with the same spline and added (zero for rigid keys). Slices at a key
   time (within 1e-12) are the keyframe slices exactly.

**Transform animation.** Per slice, about the slice's rest centroid (`mesh.rest_centroid`): scale,
then rotate, then translate, each op's keys interpolated linearly in t and held beyond the ends
(`TransformKeys`); translations are in the element's authored units and are converted with
`mesh.unit_scale`. A transform op with a single key is applied as a constant. Slices whose
transform is the identity are left untouched, so an unanimated element gives slices that are
exactly the rest vertices.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from scipy.interpolate import CubicSpline

from solver.elements.arap import ARAP
from solver.elements.bound_art import BoundPoints

if TYPE_CHECKING:  # annotations only: importing apak_scene pulls in USD
    from apak_scene.scene import Element, TransformKeys
    from solver.elements.slice_mesh import SliceMesh

_KEY_TOL = 1e-12  # slice times this close to a key time are that keyframe slice


def _stack_bound(mesh: SliceMesh) -> BoundPoints:
    tri = [l.triangle for p in mesh.paths for l in p.loops]
    bar = [l.bary for p in mesh.paths for l in p.loops]
    if not tri:
        return BoundPoints(np.zeros(0, dtype=np.int64), np.zeros((0, 3)))
    return BoundPoints(np.concatenate(tri).astype(np.int64), np.vstack(bar))


def _path_loops_at(path, t: float) -> list[np.ndarray]:
    """A path's loops at time t: linear between its keys, held beyond the ends."""
    keys = sorted(path.keys, key=lambda k: k.t)
    if len(keys) == 1 or t <= keys[0].t:
        return [np.asarray(l, dtype=np.float64) for l in keys[0].loops]
    if t >= keys[-1].t:
        return [np.asarray(l, dtype=np.float64) for l in keys[-1].loops]
    ts = np.array([k.t for k in keys])
    j = int(np.searchsorted(ts, t, side="right")) - 1
    a, b = keys[j], keys[j + 1]
    if t == a.t:
        return [np.asarray(l, dtype=np.float64) for l in a.loops]
    u = (t - a.t) / (b.t - a.t)
    return [
        (1.0 - u) * np.asarray(la, dtype=np.float64) + u * np.asarray(lb, dtype=np.float64)
        for la, lb in zip(a.loops, b.loops)
    ]


def path_points_at(element: Element, mesh: SliceMesh, t: float) -> np.ndarray:
    """All path points (paths in order, loops in order) at animation time t, unit-square coordinates.

    Animated paths are interpolated linearly between their keys; static paths give their rest points.
    """
    out = []
    for path, bound in zip(element.paths, mesh.paths):
        loops = (
            _path_loops_at(path, t)
            if len(path.keys) > 1
            else [np.asarray(l, dtype=np.float64) for l in path.keys[0].loops]
        )
        if len(loops) != len(bound.loops):
            raise ValueError(f"path {path.name!r}: keys have a different number of loops than the rest key")
        for l, b in zip(loops, bound.loops):
            l = l.reshape(-1, 2)
            if len(l) != len(b.triangle):
                raise ValueError(f"path {path.name!r}: keys have different point counts")
            out.append(l)
    if not out:
        return np.zeros((0, 2))
    return mesh.to_unit(np.vstack(out))


def key_times(element: Element) -> np.ndarray:
    """The union of the key times of the element's animated paths (sorted, unique)."""
    ts = [k.t for p in element.paths if len(p.keys) > 1 for k in p.keys]
    if not ts:
        return np.zeros(0)
    ts = np.sort(np.asarray(ts, dtype=np.float64))
    keep = np.concatenate([[True], np.diff(ts) > _KEY_TOL])
    return ts[keep]


def keyframe_slices(element: Element, mesh: SliceMesh, fit_weight: float = 100.0) -> tuple[np.ndarray, np.ndarray]:
    """Key times (K,) and the slice fitted to the artwork at each, (K, nv, 2) (module docstring, step 2)."""
    times = key_times(element)
    rest = mesh.rest_vertices
    if len(times) == 0:
        return times, np.zeros((0,) + rest.shape)
    bound = _stack_bound(mesh)
    rest_pts = mesh.to_unit(
        np.vstack([np.asarray(l, dtype=np.float64).reshape(-1, 2) for p in element.paths for l in p.keys[0].loops])
    )
    targets = np.stack([path_points_at(element, mesh, t) for t in times])  # (K, N, 2)
    slices = np.repeat(rest[None], len(times), axis=0)
    moved = [k for k in range(len(times)) if not np.array_equal(targets[k], rest_pts)]
    if moved:
        n = max(len(bound.triangle), 1)
        weight = fit_weight * 3.0 * len(mesh.triangles) / n
        fit = ARAP(rest, mesh.triangles, handles=None, soft_points=bound, soft_weight=weight)
        slices[moved] = fit.solve(None, targets[moved])
    return times, slices


def _spline(times: np.ndarray, values: np.ndarray, periodic: bool):
    """A callable t -> values (natural or periodic cubic through the keys), held beyond the ends."""
    if len(times) == 1:
        v0 = values[0]
        return lambda t: np.broadcast_to(v0, (len(t),) + v0.shape).copy()
    cs = CubicSpline(times, values, axis=0, bc_type="periodic" if periodic else "natural")
    lo, hi = times[0], times[-1]
    return lambda t: cs(np.clip(t, lo, hi))


def _deformed(element: Element, mesh: SliceMesh, t: np.ndarray, fit_weight: float) -> np.ndarray:
    rest = mesh.rest_vertices
    out = np.repeat(rest[None], len(t), axis=0)
    times, keys = keyframe_slices(element, mesh, fit_weight)
    if len(times) == 0 or all(np.array_equal(k, rest) for k in keys):
        return out
    nb = mesh.boundary_count
    periodic = len(times) >= 3 and np.max(np.abs(keys[0] - keys[-1])) < 1e-9
    if periodic:
        keys = keys.copy()
        keys[-1] = keys[0]
    boundary = _spline(times, keys[:, :nb], periodic)(t)  # (n_s, nb, 2)
    out[:, :nb] = boundary
    if len(rest) > nb:
        arap = ARAP(rest, mesh.triangles, handles=np.arange(nb))
        at_keys = arap.solve(keys[:, :nb])
        residual = keys[:, nb:] - at_keys[:, nb:]
        out[:, nb:] = arap.solve(boundary)[:, nb:] + _spline(times, residual, periodic)(t)
    for k, tk in enumerate(times):
        hit = np.abs(t - tk) <= _KEY_TOL
        out[hit] = keys[k]
    # held beyond the ends: exactly the end keyframes
    out[t < times[0]] = keys[0]
    out[t > times[-1]] = keys[-1]
    return out


def _interp_op(keys: np.ndarray, t: np.ndarray, identity: np.ndarray) -> np.ndarray:
    """Linear interpolation of one xformOp's samples (rows t, values...), held beyond the ends."""
    keys = np.asarray(keys, dtype=np.float64).reshape(-1, len(identity) + 1)
    if len(keys) == 0:
        return np.broadcast_to(identity, (len(t), len(identity))).copy()
    order = np.argsort(keys[:, 0], kind="stable")
    keys = keys[order]
    return np.stack([np.interp(t, keys[:, 0], keys[:, 1 + d]) for d in range(len(identity))], axis=1)


def transform_at(transform: TransformKeys, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(angle degrees (n,), scale (n, 2), translation in authored units (n, 2)) at times t."""
    t = np.asarray(t, dtype=np.float64).ravel()
    rot = _interp_op(transform.rotate, t, np.zeros(1))[:, 0]
    scl = _interp_op(transform.scale, t, np.ones(2))
    trn = _interp_op(transform.translate, t, np.zeros(2))
    return rot, scl, trn


def apply_transform(element: Element, mesh: SliceMesh, t: np.ndarray, slices: np.ndarray) -> np.ndarray:
    """The element's transform animation applied to slices (n_s, nv, 2) at times t, about the rest centroid."""
    rot, scl, trn = transform_at(element.transform, t)
    out = np.array(slices, dtype=np.float64, copy=True)
    c = mesh.rest_centroid
    for i in range(len(out)):
        if rot[i] == 0.0 and scl[i, 0] == 1.0 and scl[i, 1] == 1.0 and trn[i, 0] == 0.0 and trn[i, 1] == 0.0:
            continue
        a = np.deg2rad(rot[i])
        ca, sa = np.cos(a), np.sin(a)
        p = (out[i] - c) * scl[i]
        p = np.stack([ca * p[:, 0] - sa * p[:, 1], sa * p[:, 0] + ca * p[:, 1]], axis=1)
        out[i] = p + c + trn[i] * mesh.unit_scale
    return out


def animate_slices(
    element: Element, mesh: SliceMesh, slice_times: np.ndarray, *, fit_weight: float = 100.0
) -> np.ndarray:
    """Every slice's rest shape, (n_s, nv, 2), unit-square coordinates (module docstring)."""
    t = np.asarray(slice_times, dtype=np.float64).ravel()
    slices = _deformed(element, mesh, t, fit_weight)
    return apply_transform(element, mesh, t, slices)
