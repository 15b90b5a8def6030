"""Triangles: every slice's triangulation (with each vertex's incident triangles as CSR, for the
overlap force) and the envelope faces the collision grid holds."""

from __future__ import annotations

import numpy as np

from solver.model_build.csr import csr
from solver.model_build.layout import instances, slice_first_vertices
from solver.types import Layout


def slice_triangle_arrays(layout: Layout) -> dict[str, np.ndarray]:
    triangles = []
    for p, vertex_base, _ in instances(layout):
        per_slice = p.spacetime.mesh.triangles[None, :, :] + slice_first_vertices(p, vertex_base)[:, None, None]
        triangles.append(per_slice.reshape(-1, 3))
    slice_triangles = np.concatenate(triangles).astype(np.int64)
    # Row 3 f + k of the flattened triangles is corner k of triangle f.
    offsets, rows = csr(slice_triangles.reshape(-1), layout.vertex_count)
    return {
        "slice_triangles": slice_triangles,
        "vertex_triangle_offsets": offsets,
        "vertex_triangles": rows // 3,
    }


def envelope_arrays(layout: Layout) -> dict[str, np.ndarray]:
    faces, owners = [], []
    for e, (p, vertex_base, _) in enumerate(instances(layout)):
        envelope = p.spacetime.envelope_faces
        faces.append(envelope + vertex_base)
        owners.append(np.full(len(envelope), e))
    return {"envelope": np.concatenate(faces), "envelope_element": np.concatenate(owners)}
