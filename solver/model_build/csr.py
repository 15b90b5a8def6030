"""Compressed rows of per-vertex adjacency, so that kernels gather what acts on a vertex."""

from __future__ import annotations

import numpy as np


def csr(owner: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Offsets and entries listing, for each of `count` owners, the row indices that name it."""
    order = np.argsort(owner, kind="stable")
    offsets = np.zeros(count + 1, dtype=np.int32)
    np.cumsum(np.bincount(owner, minlength=count), out=offsets[1:])
    return offsets, order.astype(np.int32)
