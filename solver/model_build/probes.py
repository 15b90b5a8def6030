"""Collision probes on the time edges between slices and on the edges of each slice's outline, with
each vertex's probes as CSR."""

from __future__ import annotations

import numpy as np
from shapely.geometry import Polygon

from apak_scene.scene import Options
from solver.model_build.csr import csr
from solver.model_build.layout import instances
from solver.types import Layout

# Time-edge probes: at most this far apart along an element's fastest step between two slices (box
# units, half a collision cell), and at most this many per edge.
PROBE_SPACING = 10.0
MAX_PROBES_PER_EDGE = 8


def probes_per_edge(positions: np.ndarray, requested: int) -> int:
    """Probes on each time edge of an element placed at `positions` (n_s, nv, 2): at least the requested
    count (0 keeps it at 0), and one per PROBE_SPACING of the longest step its slice centroid takes from
    one slice to the next, so that a guide sweeping along its targets cannot slip a neighbour between
    two probes. (A guide turning in place, the blender's beam, keeps the requested count.)"""
    if requested == 0 or len(positions) < 2:
        return requested
    steps = np.linalg.norm(np.diff(positions.mean(axis=1), axis=0), axis=1)
    return int(min(max(requested, np.ceil(steps.max() / PROBE_SPACING) - 1), MAX_PROBES_PER_EDGE))


def probes_on_edges(a: np.ndarray, b: np.ndarray, per_edge: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`per_edge` evenly spaced probes on each edge a[k] -> b[k]: their two end vertices and the
    weight of the second."""
    weights = np.arange(1, per_edge + 1) / (per_edge + 1)
    return np.repeat(a, per_edge), np.repeat(b, per_edge), np.tile(weights, len(a))


def time_edge_probes(base: int, n_s: int, nv: int, nb: int, per_edge: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`per_edge` evenly spaced probes on each time edge of one element (boundary vertex i of slice j
    to vertex i of slice j + 1): their two end vertices (global indices) and the weight of the second."""
    a = (base + np.arange(n_s - 1)[:, None] * nv + np.arange(nb)[None, :]).reshape(-1)
    return probes_on_edges(a, a + nv, per_edge)


def outline_edge_probes(
    base: int, n_s: int, nv: int, nb: int, per_edge: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`per_edge` evenly spaced probes on each edge of every slice outline of one element (boundary
    vertex i of slice j to vertex i + 1, the last to the first): their two end vertices (global
    indices) and the weight of the second. A thin slice (a snake, a fitted fish) is narrower than
    its neighbour's outline edges are long, so an edge can lie across it with both ends outside,
    where no vertex is inside anything; a probe on the edge is."""
    first = base + np.arange(n_s)[:, None] * nv
    a = (first + np.arange(nb)[None, :]).reshape(-1)
    b = (first + (np.arange(nb)[None, :] + 1) % nb).reshape(-1)
    return probes_on_edges(a, b, per_edge)


def outline_rings(layout: Layout) -> list[np.ndarray]:
    """Every instance's slice-0 outline at the initial scale (box units)."""
    return [p.positions[0, : p.spacetime.boundary_count] for p in layout.placed]


# An instance is thin where opening its outline by half the longest edge (erosion, then dilation
# by as much) takes away more than this share of its area: a part narrower than an edge.
THIN_SHARE = 0.05


def thin_instances(rings: list[np.ndarray]) -> list[bool]:
    """Which instances have a part (a snake's body, a fish's tail, a star's points) narrower than the
    longest outline edge of any instance, where an edge can lie across them with both its ends
    outside: the morphological opening by half that edge's length takes more than THIN_SHARE of
    the outline's area away. Outlines are compared at the initial scale, where every instance has
    its size relative to the others."""
    longest = max(float(np.max(np.linalg.norm(np.roll(r, -1, axis=0) - r, axis=1))) for r in rings)
    thin = []
    for ring in rings:
        outline = Polygon(ring).buffer(0)
        opened = outline.buffer(-longest / 2.0).buffer(longest / 2.0)
        thin.append(outline.area > 0 and (outline.area - opened.intersection(outline).area) > THIN_SHARE * outline.area)
    return thin


def probe_arrays(layout: Layout, options: Options) -> dict[str, np.ndarray]:
    """Time-edge probes on every instance; outline-edge probes (options.outline_probes per edge) on
    the thin ones only (`thin_instances`): on a wide slice no edge can lie across it unseen, and
    there the probes would only hold a slice lying on another in place."""
    probe_a, probe_b, probe_w = [], [], []
    thin = thin_instances(outline_rings(layout)) if options.outline_probes else [False] * len(layout.placed)
    for (p, vertex_base, _), is_thin in zip(instances(layout), thin):
        st = p.spacetime
        per_edge = probes_per_edge(p.positions, options.time_probes)
        shape = (vertex_base, st.slices, st.vertices_per_slice, st.boundary_count)
        outline_per_edge = options.outline_probes if is_thin else 0
        for a, b, w in (time_edge_probes(*shape, per_edge), outline_edge_probes(*shape, outline_per_edge)):
            probe_a.append(a)
            probe_b.append(b)
            probe_w.append(w)
    probes_a = np.concatenate(probe_a).astype(np.int64)
    probes_b = np.concatenate(probe_b).astype(np.int64)
    # Each probe is listed at both its end vertices: row j < Q at its a end, row Q + j at its b end.
    offsets, rows = csr(np.concatenate([probes_a, probes_b]), layout.vertex_count)
    return {
        "probe_a": probes_a,
        "probe_b": probes_b,
        "probe_w": np.concatenate(probe_w),
        "vertex_probe_offsets": offsets,
        "vertex_probes": rows % max(len(probes_a), 1),
    }
