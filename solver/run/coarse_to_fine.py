"""Coarse in time early, full resolution late: the paper's own suggestion for speed (Sect. 7).

Most of a pack is growth, and growth depends little on how finely time is sliced. So the
instances are first packed with only a few of their slices (`coarse_layout`), which costs a
fraction per iteration, and the grown coarse packing is then carried onto every slice
(`lift_positions`), where a shorter run at full resolution settles what the coarse slices could
not see. Both stages share one placement: the coarse slices are a subset of the full ones.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import warp as wp
from shapely.geometry import MultiPoint

from apak_scene.scene import AUTO_COARSE, AUTO_COARSE_MIN_SLICES, AUTO_COARSE_SLICES, Options
from solver.elements.spacetime import subsample
from solver.model_build import layout_from_placed
from solver.types import Layout, State

# The share of the container the elements are expected to cover when grown, for the growth estimate
# of `expected_growth`: about what a finished packing covers.
EXPECTED_COVERAGE = 0.5


def coarse_options(options: Options) -> Options:
    """The options the coarse stage simulates with: the scene's, without outline probes.

    Outline probes catch the X of two thin slices. At the coarse stage two per outline edge are
    twice the slice vertices again as collision points, and an iteration costs about half as much
    again; the Xs they would catch there are pushed apart in the full stage's settle iterations,
    where they act (benchmarks/results/HISTORY.md, "Fitted aquatic on the quick route")."""
    return replace(options, outline_probes=0)


def chord_error(path: np.ndarray, indices: np.ndarray) -> float:
    """How far `path` ((n_s, ..., 2) points on every slice) strays from the straight line in time
    between its positions at the slices `indices` (sorted, first and last slice included): the
    largest distance over the slices in between and over the points."""
    full = np.arange(len(path))
    upper = np.clip(np.searchsorted(indices, full, side="left"), 1, len(indices) - 1)
    a, b = indices[upper - 1], indices[upper]
    w = ((full - a) / (b - a)).reshape((-1,) + (1,) * (path.ndim - 1))
    straight = (1.0 - w) * path[a] + w * path[b]
    return float(np.max(np.linalg.norm(path - straight, axis=-1)))


def expected_growth(layout: Layout, container_area: float) -> float:
    """About the scale g the elements grow to: the factor that makes their slice-0 areas at the
    initial scale (convex hulls) cover EXPECTED_COVERAGE of the container."""
    placed_area = sum(MultiPoint(p.positions[0]).convex_hull.area for p in layout.placed)
    return float(np.sqrt(EXPECTED_COVERAGE * container_area / placed_area)) if placed_area > 0 else 1.0


def scripted_chord_error(
    layout: Layout, indices: np.ndarray, growth: float, container_path: np.ndarray | None = None
) -> float:
    """The largest `chord_error` between the coarse slices `indices` of what the script moves: a
    guided element's anchor path, every element's scripted shape (turns, pulses, keyframes) about
    its anchor (a guided one's) or centroid at `growth`, and an animated container's outline
    (`container_path`, (n_s, N, 2) box units on every slice)."""
    error = 0.0 if container_path is None else chord_error(container_path, indices)
    for p in layout.placed:
        if p.guide is None:
            shape = p.positions - p.positions.mean(axis=1, keepdims=True)
            error = max(error, growth * chord_error(shape, indices))
            continue
        anchor = p.positions[:, p.anchor]
        shape = p.positions - anchor[:, None, :]
        error = max(error, chord_error(anchor, indices) + growth * chord_error(shape, indices))
    return error


def auto_coarse_slices(
    layout: Layout, options: Options, container_area: float, container_path: np.ndarray | None = None
) -> int:
    """The coarse stage's slice count for coarseSlices -1 (automatic): AUTO_COARSE_SLICES, or more where
    the script would stray further than half a grid cell (cellSize / 2, box units) from the straight
    line between two coarse slices (`scripted_chord_error`). Between coarse slices a tube is
    straight and the container's wall moves in a straight line, and the coarse stage sees the script
    only at its slices: a guide that sweeps far between two of them or a container that beats would
    cross or squeeze the elements between the coarse slices, where nothing pushes them apart. None
    (0) below AUTO_COARSE_MIN_SLICES slices, or where even half the slices cannot follow the script
    (a coarse stage would then save little)."""
    slices = options.slices
    if slices < AUTO_COARSE_MIN_SLICES:
        return 0
    tolerance = options.cell_size / 2.0
    growth = expected_growth(layout, container_area)
    for count in range(AUTO_COARSE_SLICES, slices // 2 + 1):
        indices = coarse_slice_indices(slices, count)
        if scripted_chord_error(layout, indices, growth, container_path) <= tolerance:
            return count
    return 0


def coarse_stage_slices(
    layout: Layout, options: Options, container_area: float, container_path: np.ndarray | None = None
) -> int:
    """Slices of the coarse stage, 0 for none: coarseSlices as set, or `auto_coarse_slices`."""
    if options.coarse_slices == AUTO_COARSE:
        return auto_coarse_slices(layout, options, container_area, container_path)
    return options.coarse_stage_slices()


def coarse_slice_indices(slices: int, coarse_slices: int) -> np.ndarray:
    """`coarse_slices` of the `slices` slice indices, evenly spread, first and last included."""
    if not 2 <= coarse_slices < slices:
        raise ValueError(f"coarse slices must be from 2 to {slices - 1}, got {coarse_slices}")
    return np.unique(np.round(np.linspace(0, slices - 1, coarse_slices)).astype(np.int64))


def coarse_layout(layout: Layout, indices: np.ndarray) -> Layout:
    """The same instances with only the slices at `indices` (every instance has the same slice count)."""
    cache: dict[int, object] = {}
    placed = []
    for p in layout.placed:
        key = id(p.spacetime)
        if key not in cache:  # instances of one library element share their spacetime element
            cache[key] = subsample(p.spacetime, indices)
        placed.append(
            replace(
                p,
                spacetime=cache[key],
                positions=p.positions[indices],
                targets=None if p.targets is None else p.targets[indices],
            )
        )
    return layout_from_placed(layout.frame, placed)


def _fit_rotation(rest: np.ndarray, current: np.ndarray) -> float:
    """The angle of the rotation that best maps centred `rest` points onto centred `current` ones (2D Kabsch)."""
    cross = np.sum(rest[:, 0] * current[:, 1] - rest[:, 1] * current[:, 0])
    dot = np.sum(rest[:, 0] * current[:, 0] + rest[:, 1] * current[:, 1])
    return float(np.arctan2(cross, dot))


def _lerp(values: np.ndarray, lower: np.ndarray, upper: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Per-slice values (first axis) interpolated between rows lower and upper, at weights w."""
    w = w.reshape((-1,) + (1,) * (values.ndim - 1))
    return (1.0 - w) * values[lower] + w * values[upper]


def lift_positions(
    coarse: Layout,
    coarse_positions: np.ndarray,
    coarse_scale: np.ndarray,
    fine: Layout,
    indices: np.ndarray,
    time_extent: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Full-resolution positions (V, 3) and slice scales (S,) from a coarse packing.

    Each coarse slice is its reference slice, scaled by its g about its centroid, rotated and moved
    (the rigid part, fitted), plus a per-vertex residual (the deformation). A fine slice between two
    coarse slices takes its *own* reference shape and place, so the scripted animation stays
    intact, with the rotation, the move, g and the residual interpolated linearly in time. t is
    the fine slice's own.
    """
    positions = np.zeros((fine.vertex_count, 3))
    scales = np.ones(fine.slice_count)
    for e, (p, q) in enumerate(zip(fine.placed, coarse.placed)):
        st, n_c = p.spacetime, q.spacetime.slices
        nv = st.vertices_per_slice
        cb, cs = int(coarse.vertex_base[e]), int(coarse.slice_base[e])
        current = coarse_positions[cb : cb + n_c * nv].reshape(n_c, nv, 3)[:, :, :2].astype(np.float64)
        g = coarse_scale[cs : cs + n_c].astype(np.float64)
        rest_centroid = p.positions.mean(axis=1)  # (n_f, 2): the reference slices' centroids
        rest_local = p.positions - rest_centroid[:, None, :]
        centre = current.mean(axis=1)
        angle = np.array([_fit_rotation(g[j] * rest_local[indices[j]], current[j] - centre[j]) for j in range(n_c)])
        angle = np.unwrap(angle)
        cos, sin = np.cos(angle), np.sin(angle)
        rigid = (
            np.einsum(
                "jab,jkb->jka",
                np.stack([np.stack([cos, -sin], -1), np.stack([sin, cos], -1)], 1),
                g[:, None, None] * rest_local[indices],
            )
            + centre[:, None, :]
        )
        residual = current - rigid
        # Where each fine slice sits between its two coarse neighbours.
        fine_index = np.arange(st.slices)
        upper = np.clip(np.searchsorted(indices, fine_index, side="right"), 1, n_c - 1)
        lower = upper - 1
        w = (fine_index - indices[lower]) / (indices[upper] - indices[lower])
        # The move of the centroid is interpolated, not the centroid: a fine slice keeps its own
        # place on the scripted path (a guide's trajectory, an animation's drift) plus that move.
        shift = centre - rest_centroid[indices]
        g_f, angle_f, shift_f, residual_f = (_lerp(a, lower, upper, w) for a in (g, angle, shift, residual))
        cos_f, sin_f = np.cos(angle_f), np.sin(angle_f)
        local = g_f[:, None, None] * rest_local
        xy = np.stack(
            [
                cos_f[:, None] * local[:, :, 0] - sin_f[:, None] * local[:, :, 1],
                sin_f[:, None] * local[:, :, 0] + cos_f[:, None] * local[:, :, 1],
            ],
            axis=-1,
        )
        xy += (rest_centroid + shift_f)[:, None, :] + residual_f
        fb, fs = int(fine.vertex_base[e]), int(fine.slice_base[e])
        block = positions[fb : fb + st.slices * nv].reshape(st.slices, nv, 3)
        block[:, :, :2] = xy
        block[:, :, 2] = st.slice_times[:, None] * time_extent
        scales[fs : fs + st.slices] = g_f
    return positions, scales


def lift_into(
    state: State,
    coarse: Layout,
    coarse_positions: np.ndarray,
    coarse_scale: np.ndarray,
    fine: Layout,
    indices: np.ndarray,
    time_extent: float,
) -> None:
    """Set a full-resolution State to `lift_positions` of a coarse packing, at rest (zero velocities)."""
    positions, scales = lift_positions(coarse, coarse_positions, coarse_scale, fine, indices, time_extent)
    device = state.positions.device
    wp.copy(state.positions, wp.array(positions.astype(np.float32), dtype=wp.vec3, device=device))
    wp.copy(state.slice_scale, wp.array(scales.astype(np.float32), dtype=wp.float32, device=device))
    state.velocities.zero_()
