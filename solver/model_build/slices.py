"""Per-slice and per-element arrays: where each slice's vertices lie, its kind and time, and its
rest orientation."""

from __future__ import annotations

import numpy as np

from apak_scene.scene import Scene
from solver.model_build.field import field_angles
from solver.model_build.layout import instances, slice_first_vertices, slice_rest_times
from solver.types import NOT_IN_FIELD, Layout, SliceKind


def slice_kinds(slices: int) -> np.ndarray:
    kinds = np.full(slices, SliceKind.INNER, dtype=np.int32)
    kinds[0], kinds[-1] = SliceKind.FIRST, SliceKind.LAST
    return kinds


# The drift limit is at least this many times the fastest step a guided element takes from one
# slice to the next, up to the thinnest element's width.
DRIFT_PER_GUIDE_STEP = 2.0
# Directions over a half turn along which an element's width is measured (`thinnest_width`).
WIDTH_DIRECTIONS = 36


def thinnest_width(layout: Layout) -> float:
    """The smallest width of any instance's outline at the initial scale (g = 1), over its slices and
    WIDTH_DIRECTIONS directions, box units."""
    angles = np.linspace(0.0, np.pi, WIDTH_DIRECTIONS, endpoint=False)
    directions = np.stack([np.cos(angles), np.sin(angles)])  # (2, D)
    widths = [
        np.ptp(p.positions[:, : p.spacetime.boundary_count] @ directions, axis=1).min()
        for p in layout.placed
        if p.spacetime.boundary_count
    ]
    return float(min(widths, default=0.0))


def slice_drift_limit(layout: Layout, max_slice_drift: float) -> float:
    """How far neighbouring slices' offsets from their scripted path may differ (box units): the
    option (0 keeps it off), raised to DRIFT_PER_GUIDE_STEP times the fastest step of a guided
    element's anchor between two slices, so that the crowd can step aside as fast as a guide comes,
    but never above the thinnest element's width (`thinnest_width`): a slice that steps further than
    that from one slice to the next can pass through a neighbour between the two, and relaxed that
    far, tubes cross (benchmarks/results/drift_near_guides.md)."""
    if max_slice_drift <= 0.0:
        return 0.0
    steps = [
        np.linalg.norm(np.diff(p.positions[:, p.anchor], axis=0), axis=1).max()
        for p in layout.placed
        if p.guide is not None and len(p.positions) > 1
    ]
    relaxed = min(DRIFT_PER_GUIDE_STEP * max(steps, default=0.0), thinnest_width(layout))
    return float(max(max_slice_drift, relaxed))


def slice_arrays(scene: Scene, layout: Layout) -> dict[str, np.ndarray | int | float]:
    """Each slice's vertex range, kind and own time, and each element's range of slices."""
    first, count, boundary, kind, rest_t, grows = [], [], [], [], [], []
    for p, vertex_base, _ in instances(layout):
        st = p.spacetime
        first.append(slice_first_vertices(p, vertex_base))
        count.append(np.full(st.slices, st.vertices_per_slice))
        boundary.append(np.full(st.slices, st.boundary_count))
        kind.append(slice_kinds(st.slices))
        grows.append(np.full(st.slices, int(p.grows)))
        rest_t.append(slice_rest_times(p, scene.options))
    element_slices = [p.spacetime.slices for p in layout.placed]
    return {
        "slice_count": layout.slice_count,
        "slice_spacing": float(max(np.diff(t).max() for t in rest_t)),
        "slice_drift_limit": slice_drift_limit(layout, scene.options.max_slice_drift),
        "slice_first_vertex": np.concatenate(first),
        "slice_vertex_count": np.concatenate(count),
        "slice_boundary_count": np.concatenate(boundary),
        "slice_kind": np.concatenate(kind),
        "slice_grows": np.concatenate(grows).astype(np.int32),
        "slice_rest_t": np.concatenate(rest_t),
        "slice_element": np.repeat(np.arange(len(layout.placed)), element_slices),
        "element_first_slice": layout.slice_base,
        "element_slice_count": np.asarray(element_slices),
    }


def slice_orientation_arrays(scene: Scene, layout: Layout) -> dict[str, np.ndarray]:
    """What the torsion forces turn each slice back to: its reference centroid, whether its element
    has torsion on, and the field's angle there for an element that follows the field."""
    centroid, torsion, field_angle = [], [], []
    for p in layout.placed:
        element, slices = p.spacetime.element, p.spacetime.slices
        centroids = p.positions.mean(axis=1)
        centroid.append(centroids)
        torsion.append(np.full(slices, int(element.torsion)))
        field_angle.append(
            field_angles(scene, layout.frame, centroids)
            if element.orientation == "field"
            else np.full(slices, NOT_IN_FIELD)
        )
    return {
        "slice_reference_centroid": np.concatenate(centroid),
        "slice_torsion": np.concatenate(torsion),
        "slice_field_angle": np.concatenate(field_angle),
    }
