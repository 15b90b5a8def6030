"""Per-vertex arrays: reference positions, which slice, element and boundary each vertex is on, and
the boundary rings' order."""

from __future__ import annotations

import numpy as np

from apak_scene.scene import Options
from solver.model_build.layout import instances, slice_rest_times
from solver.types import Layout


def vertex_arrays(layout: Layout, options: Options) -> dict[str, np.ndarray | int]:
    """The reference (x, y at the initial scale, t at the slice's own time) and the owners of every vertex."""
    reference, vertex_slice, vertex_element, on_boundary, rings = [], [], [], [], []
    base = 0
    for e, (p, _, slice_base) in enumerate(instances(layout)):
        st = p.spacetime
        n_s, nv = st.slices, st.vertices_per_slice
        times = np.broadcast_to(slice_rest_times(p, options)[:, None, None], (n_s, nv, 1))
        reference.append(np.concatenate([p.positions, times], axis=2).reshape(-1, 3))
        vertex_slice.append(np.repeat(np.arange(n_s) + slice_base, nv))
        vertex_element.append(np.full(n_s * nv, e))
        on_boundary.append(np.tile(np.arange(nv) < st.boundary_count, n_s))
        rings.append(boundary_rings(base, n_s, nv, st.boundary_count))
        base += n_s * nv
    prev, following = (np.concatenate([r[k] for r in rings]) for k in (0, 1))
    return {
        "vertex_count": layout.vertex_count,
        "element_count": len(layout.placed),
        "reference": np.concatenate(reference),
        "vertex_slice": np.concatenate(vertex_slice),
        "vertex_element": np.concatenate(vertex_element),
        "boundary_vertices": np.flatnonzero(np.concatenate(on_boundary)),
        "boundary_prev": prev,
        "boundary_next": following,
    }


def boundary_rings(base: int, n_s: int, nv: int, nb: int) -> tuple[np.ndarray, np.ndarray]:
    """For each slice's outer boundary vertices (the first nb of its nv, counter-clockwise), in the
    order of `boundary_vertices`: the global index of the vertex before and after it on its ring."""
    ring = np.arange(nb)
    firsts = base + nv * np.arange(n_s)[:, None]
    return (firsts + np.roll(ring, 1)).ravel(), (firsts + np.roll(ring, -1)).ravel()
