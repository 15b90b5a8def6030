"""The loop constraint: each instance's last slice meets its loop partner's first slice."""

from __future__ import annotations

import numpy as np

from solver.model_build.layout import instances
from solver.types import Layout


def loop_arrays(layout: Layout) -> dict[str, np.ndarray]:
    vertex_a, vertex_b, slice_a, slice_b = [], [], [], []
    for p, vertex_base, slice_base in instances(layout):
        if p.loop_partner < 0:
            continue
        st = p.spacetime
        n_s, nv = st.slices, st.vertices_per_slice
        vertex_a.append(vertex_base + (n_s - 1) * nv + np.arange(nv))
        vertex_b.append(int(layout.vertex_base[p.loop_partner]) + np.arange(nv))
        slice_a.append(slice_base + n_s - 1)
        slice_b.append(int(layout.slice_base[p.loop_partner]))
    return {
        "loop_a": np.concatenate(vertex_a) if vertex_a else np.zeros(0, dtype=np.int64),
        "loop_b": np.concatenate(vertex_b) if vertex_b else np.zeros(0, dtype=np.int64),
        "loop_slice_a": np.asarray(slice_a, dtype=np.int64),
        "loop_slice_b": np.asarray(slice_b, dtype=np.int64),
    }
