"""How deep two elements lie on each other, measured on the run's own state as `apak check` measures frames.

The crossing of a pair at one time is the area their silhouettes share (even-odd fill, as the
frames show them) as a share of the smaller of the two. The solver pushes vertices out of other
elements' envelopes, and a vertex test cannot see two outlines that cross between their vertices
or between slices; this measure sees both, at the output frames' times, so the full stage of a
pack settles on until it holds (solver.run.loop).
"""

from __future__ import annotations

import numpy as np
import shapely

from apak_scene.polygon import areal, even_odd_shape
from solver.result.frames import interpolate_slices
from solver.types import Layout


def _slices_at(layout: Layout, positions: np.ndarray, e: int, times: np.ndarray) -> np.ndarray:
    """Instance e's slice vertices at each time (T, nv, 2), box units, interpolated between its
    slices by their own times (slices drift in t) as the frames are."""
    st = layout.placed[e].spacetime
    base = int(layout.vertex_base[e])
    xyt = positions[base : base + st.slices * st.vertices_per_slice].reshape(st.slices, st.vertices_per_slice, 3)
    xyt = xyt.astype(np.float64)
    return interpolate_slices(xyt[:, 0, 2], xyt[:, :, :2], times)


def _silhouettes(layout: Layout, positions: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Every instance's silhouette at each time, (E, T) shapely geometries, box units."""
    out = np.empty((len(layout.placed), len(times)), dtype=object)
    for e, placed in enumerate(layout.placed):
        mesh = placed.spacetime.mesh
        at = _slices_at(layout, positions, e, times)
        if len(mesh.silhouette) == 1:
            # One loop: all times at once, mending only the loops that cross themselves (a wing over
            # a body). "structure" mends them as the union of their parts, within a few per cent
            # of the area the frames fill and six times faster than the default.
            corners = mesh.triangles[mesh.silhouette[0].triangle]  # (N, 3)
            loops = np.einsum("nk,tnkd->tnd", mesh.silhouette[0].bary, at[:, corners])
            shapes = shapely.polygons(loops)
            broken = ~shapely.is_valid(shapes)
            shapes[broken] = [areal(shapely.make_valid(s, method="structure")) for s in shapes[broken]]
            out[e] = shapes
        else:
            out[e] = [even_odd_shape(loop.replay(v, mesh.triangles) for loop in mesh.silhouette) for v in at]
    return out


def worst_crossing(layout: Layout, positions: np.ndarray, times) -> tuple[float, float, tuple[int, int]]:
    """The largest crossing of any pair at any of `times` (box-unit t, as the positions' third
    coordinate): (share of the smaller element, its time, (instance a, instance b)); (0, -1, (-1, -1))
    where no two silhouettes overlap."""
    times = np.asarray(times, dtype=np.float64)
    shapes = _silhouettes(layout, positions, times)
    bounds = shapely.bounds(shapes)  # (E, T, 4)
    first, second = np.triu_indices(len(layout.placed), k=1)
    lo_a, hi_a = bounds[first][..., :2], bounds[first][..., 2:]
    lo_b, hi_b = bounds[second][..., :2], bounds[second][..., 2:]
    touching = np.all((lo_a <= hi_b) & (lo_b <= hi_a), axis=-1)  # (pairs, T)
    pair, k = np.nonzero(touching)
    if not len(pair):
        return 0.0, -1.0, (-1, -1)
    a, b = shapes[first[pair], k], shapes[second[pair], k]
    smaller = np.minimum(shapely.area(a), shapely.area(b))
    shared = shapely.area(shapely.intersection(a, b))
    share = np.where(smaller > 0.0, np.minimum(shared / np.where(smaller > 0.0, smaller, 1.0), 1.0), 0.0)
    best = int(np.argmax(share))
    if share[best] <= 0.0:
        return 0.0, -1.0, (-1, -1)
    return float(share[best]), float(times[k[best]]), (int(first[pair[best]]), int(second[pair[best]]))
