"""As-rigid-as-possible shape interpolation on a 2D triangle mesh (Igarashi, Moscovich, Hughes 2005).

Two quadratic energies over the free vertices, each with a matrix that depends only on the rest
mesh, on which vertices are hard handles and on the (optional) soft points, so both are factorised
once (`scipy.sparse.linalg.splu`) and every solve costs two back-substitutions plus a per-triangle
rigid fit:

1. **Similarity step.** For every triangle and each of its three edges (v0, v1) as a base, the
   opposite vertex v2 is expressed in the rest frame of the base, v2 = v0 + x e + y R90 e with
   e = v1 - v0. The energy sum |v2 - (v0 + x e + y R90 e)|^2 lets every triangle rotate and scale
   uniformly but not shear; the x and y coordinates are coupled (one 2nf x 2nf system).
2. **Scale adjustment.** Each triangle's rest shape is fitted rigidly (optimal rotation, the
   normalised rotation part of the best similarity) to its step-1 positions; then the vertex
   positions minimising sum |(vi - vj) - R (ri - rj)|^2 over all triangle edges are found (x and y
   decouple: one nf x nf matrix, two right-hand sides).

Hard handles are vertices with prescribed positions. Soft points are barycentric points (a
`BoundPoints` in the same triangulation) with target positions: both energies gain the term
``soft_weight * sum_k |sum_j b_kj v_j - p_k|^2``. With soft points the mesh needs no hard handle at
all (this is how a slice is fitted to keyframed artwork); without soft points it needs at least two
hard handles at distinct positions.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from solver.elements.bound_art import BoundPoints


def _rest_frames(rest: np.ndarray, tris: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For every triangle and base edge: (a, b, c) vertex ids and the (x, y) of c in the frame of a->b."""
    a = np.concatenate([tris[:, 0], tris[:, 1], tris[:, 2]])
    b = np.concatenate([tris[:, 1], tris[:, 2], tris[:, 0]])
    c = np.concatenate([tris[:, 2], tris[:, 0], tris[:, 1]])
    e = rest[b] - rest[a]
    d = rest[c] - rest[a]
    ee = np.sum(e * e, axis=1)
    x = np.sum(d * e, axis=1) / ee
    y = (e[:, 0] * d[:, 1] - e[:, 1] * d[:, 0]) / ee  # d . R90(e), R90(e) = (-ey, ex)
    return np.stack([a, b, c], axis=1), x, y


class ARAP:
    """ARAP interpolation of one mesh with a fixed set of handles (see the module docstring).

    `rest_vertices` (nv, 2), `triangles` (m, 3); `handles`: hard handle vertex indices (may be
    empty when `soft_points` are given); `soft_points`: a `BoundPoints` whose targets are passed to
    `solve`; `soft_weight`: the weight of each soft point's squared error relative to one
    triangle-edge term of the ARAP energies.
    """

    def __init__(
        self,
        rest_vertices: np.ndarray,
        triangles: np.ndarray,
        handles=None,
        soft_points: BoundPoints | None = None,
        soft_weight: float = 1.0,
    ) -> None:
        rest = np.asarray(rest_vertices, dtype=np.float64)
        tris = np.asarray(triangles, dtype=np.int64)
        nv = len(rest)
        self.rest = rest
        self.triangles = tris
        self.nv = nv
        h = np.zeros(0, dtype=np.int64) if handles is None else np.asarray(handles, dtype=np.int64).ravel()
        if len(np.unique(h)) != len(h):
            raise ValueError("duplicate handle indices")
        self.handles = h
        is_h = np.zeros(nv, dtype=bool)
        is_h[h] = True
        self.free = np.nonzero(~is_h)[0]
        nf = len(self.free)
        self.soft = soft_points
        ns = 0 if soft_points is None else len(soft_points.triangle)
        self.soft_count = ns
        if nf and len(h) < 2 and ns == 0:
            raise ValueError("ARAP needs at least two hard handles or some soft points")
        w = float(np.sqrt(soft_weight))

        # --- step 1: similarity energy, unknowns interleaved (x0, y0, x1, y1, ...)
        abc, x, y = _rest_frames(rest, tris)
        self._abc, self._x, self._y = abc, x, y
        na, nb_, nc = abc[:, 0], abc[:, 1], abc[:, 2]
        k = len(abc)
        rows_x = np.arange(k) * 2
        rows_y = rows_x + 1
        # r_x = vcx - vax - x (vbx - vax) + y (vby - vay)
        # r_y = vcy - vay - x (vby - vay) - y (vbx - vax)
        r = np.concatenate([rows_x] * 5 + [rows_y] * 5)
        cidx = np.concatenate(
            [2 * nc, 2 * na, 2 * nb_, 2 * nb_ + 1, 2 * na + 1, 2 * nc + 1, 2 * na + 1, 2 * nb_ + 1, 2 * nb_, 2 * na]
        )
        vals = np.concatenate([np.ones(k), -1.0 + x, -x, y, -y, np.ones(k), -1.0 + x, -x, -y, y])
        A1 = sp.csr_matrix((vals, (r, cidx)), shape=(2 * k, 2 * nv))
        # --- step 2: edge-vector energy, one coordinate at a time
        ei = np.concatenate([tris[:, 0], tris[:, 1], tris[:, 2]])
        ej = np.concatenate([tris[:, 1], tris[:, 2], tris[:, 0]])
        self._ei, self._ej = ei, ej
        ke = len(ei)
        A2 = sp.csr_matrix(
            (
                np.concatenate([np.ones(ke), -np.ones(ke)]),
                (np.concatenate([np.arange(ke)] * 2), np.concatenate([ej, ei])),
            ),
            shape=(ke, nv),
        )
        if ns:
            st, sb = soft_points.triangle, np.asarray(soft_points.bary, dtype=np.float64)
            sv = tris[st]  # (ns, 3)
            srow = np.repeat(np.arange(ns), 3)
            S = sp.csr_matrix((w * sb.ravel(), (srow, sv.ravel())), shape=(ns, nv))
            S2d = sp.csr_matrix(
                (
                    np.concatenate([w * sb.ravel()] * 2),
                    (np.concatenate([2 * srow, 2 * srow + 1]), np.concatenate([2 * sv.ravel(), 2 * sv.ravel() + 1])),
                ),
                shape=(2 * ns, 2 * nv),
            )
            A1 = sp.vstack([A1, S2d]).tocsr()
            A2 = sp.vstack([A2, S]).tocsr()
        self._w = w
        self._k1 = 2 * k  # rows of A1 that are ARAP terms (the rest are soft rows)
        self._k2 = ke

        free2 = np.stack([2 * self.free, 2 * self.free + 1], axis=1).ravel()
        hand2 = np.stack([2 * h, 2 * h + 1], axis=1).ravel()
        A1c = A1.tocsc()
        A2c = A2.tocsc()
        self._A1f_T = A1c[:, free2].T.tocsr()
        self._A1h = A1c[:, hand2].tocsr()
        self._A2f_T = A2c[:, self.free].T.tocsr()
        self._A2h = A2c[:, h].tocsr()
        if nf:
            G1 = (self._A1f_T @ A1c[:, free2]).tocsc()
            G2 = (self._A2f_T @ A2c[:, self.free]).tocsc()
            try:
                self._lu1 = splu(G1)
                self._lu2 = splu(G2)
            except RuntimeError as exc:  # exactly singular
                raise ValueError("ARAP system is singular: not enough handles or soft points") from exc

    # -----------------------------------------------------------------------------------------
    def _soft_targets(self, soft_targets, batch: int) -> np.ndarray | None:
        if not self.soft_count:
            return None
        if soft_targets is None:
            raise ValueError("this ARAP has soft points: pass soft_targets")
        st = np.asarray(soft_targets, dtype=np.float64)
        if st.ndim == 2:
            st = np.broadcast_to(st, (batch,) + st.shape)
        if st.shape[0] != batch or st.shape[1:] != (self.soft_count, 2):
            raise ValueError(f"soft_targets must be ({self.soft_count}, 2) or ({batch}, {self.soft_count}, 2)")
        return st

    def solve(self, handle_positions=None, soft_targets=None, *, similarity_only: bool = False) -> np.ndarray:
        """Vertex positions (nv, 2) for handle positions (nh, 2); batched: (B, nh, 2) -> (B, nv, 2).

        `soft_targets` (ns, 2) or (B, ns, 2) are the soft points' target positions.
        """
        nh = len(self.handles)
        hp = np.zeros((0, 2)) if handle_positions is None else np.asarray(handle_positions, dtype=np.float64)
        if hp.size == 0 and nh == 0:
            hp = hp.reshape(hp.shape[:-2] + (0, 2)) if hp.ndim >= 2 else np.zeros((0, 2))
        sta = None if soft_targets is None else np.asarray(soft_targets, dtype=np.float64)
        single = hp.ndim == 2 and (sta is None or sta.ndim == 2)
        if hp.ndim == 3:
            batch = hp.shape[0]
        elif sta is not None and sta.ndim == 3:
            batch = sta.shape[0]
        else:
            batch = 1
        if hp.ndim == 2:
            hp = np.broadcast_to(hp, (batch,) + hp.shape)
        if hp.ndim != 3 or hp.shape != (batch, nh, 2):
            raise ValueError(f"handle_positions must be ({nh}, 2) or (B, {nh}, 2)")
        st = self._soft_targets(soft_targets, batch)
        out = np.empty((batch, self.nv, 2))
        out[:, self.handles] = hp
        if len(self.free) == 0:
            return out[0] if single else out

        # step 1: rhs = A1f^T (b1 - A1h u_h), b1 = [0; w p]
        uh = hp.reshape(batch, -1).T  # (2nh, B)
        b1 = -(self._A1h @ uh) if nh else np.zeros((self._A1h.shape[0], batch))
        if st is not None:
            b1[self._k1 :] += self._w * st.reshape(batch, -1).T
        uf = self._lu1.solve(np.ascontiguousarray(self._A1f_T @ b1))  # (2nf, B)
        step1 = out.copy()
        step1[:, self.free] = uf.T.reshape(batch, -1, 2)
        if similarity_only:
            return step1[0] if single else step1

        # per-triangle rigid fit of the rest triangle to the step-1 triangle
        tris = self.triangles
        q = step1[:, tris]  # (B, m, 3, 2)
        rr = self.rest[tris]  # (m, 3, 2)
        qc = q - q.mean(axis=2, keepdims=True)
        rc = rr - rr.mean(axis=1, keepdims=True)
        dot = np.einsum("mkd,bmkd->bm", rc, qc)
        crs = np.einsum("mk,bmk->bm", rc[..., 0], qc[..., 1]) - np.einsum("mk,bmk->bm", rc[..., 1], qc[..., 0])
        nrm = np.hypot(dot, crs)
        ok = nrm > 1e-300
        cos = np.where(ok, dot / np.where(ok, nrm, 1.0), 1.0)
        sin = np.where(ok, crs / np.where(ok, nrm, 1.0), 0.0)
        # fitted edge vectors for edges (t0->t1), (t1->t2), (t2->t0), same order as _ei/_ej
        m = len(tris)
        e_rest = self.rest[self._ej] - self.rest[self._ei]  # (3m, 2)
        cos3 = np.concatenate([cos, cos, cos], axis=1)  # (B, 3m)
        sin3 = np.concatenate([sin, sin, sin], axis=1)
        ex = cos3 * e_rest[None, :, 0] - sin3 * e_rest[None, :, 1]
        ey = sin3 * e_rest[None, :, 0] + cos3 * e_rest[None, :, 1]
        assert ex.shape[1] == 3 * m

        # step 2: per coordinate, rhs = A2f^T (b2 - A2h u_h)
        res = np.empty((batch, len(self.free), 2))
        for dim, target in enumerate((ex, ey)):
            b2 = np.zeros((self._A2h.shape[0], batch))
            b2[: self._k2] = target.T
            if st is not None:
                b2[self._k2 :] = self._w * st[:, :, dim].T
            if nh:
                b2 -= self._A2h @ hp[:, :, dim].T
            res[:, :, dim] = self._lu2.solve(np.ascontiguousarray(self._A2f_T @ b2)).T
        out[:, self.free] = res
        return out[0] if single else out
