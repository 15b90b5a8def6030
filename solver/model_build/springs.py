"""The springs of every instance, by class, with each vertex's incident springs as CSR."""

from __future__ import annotations

import numpy as np

from solver.elements.spacetime import SpringClass
from solver.model_build.csr import csr
from solver.model_build.layout import instances
from solver.types import Layout


def spring_arrays(layout: Layout) -> dict[str, np.ndarray]:
    pairs, classes = [], []
    for p, vertex_base, _ in instances(layout):
        for spring_class in SpringClass:
            springs = p.spacetime.springs[spring_class.label]
            pairs.append(springs + vertex_base)
            classes.append(np.full(len(springs), int(spring_class)))
    spring_pairs = np.concatenate(pairs).astype(np.int64)
    # Each spring is listed at both its ends: row k < K is spring k at its a end, row K + k at its b end.
    offsets, rows = csr(np.concatenate([spring_pairs[:, 0], spring_pairs[:, 1]]), layout.vertex_count)
    return {
        "spring_a": spring_pairs[:, 0],
        "spring_b": spring_pairs[:, 1],
        "spring_class": np.concatenate(classes),
        "vertex_spring_offsets": offsets,
        "vertex_springs": rows % len(spring_pairs),
    }
