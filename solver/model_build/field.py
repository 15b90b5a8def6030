"""The container's orientation field as the torsion kernel reads it: sampled on a grid."""

from __future__ import annotations

import numpy as np

from apak_scene.scene import Scene
from solver.model_build.placement import field_directions
from solver.types import BoxFrame

# Samples per side of the orientation-field grid the torsion kernel reads.
FIELD_GRID = 64


def sampled_field(scene: Scene, frame: BoxFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The orientation field on a FIELD_GRID x FIELD_GRID grid over the container's bounding box
    (row 0 at the bottom), with that box in box units; a 2 x 2 grid of zeros without a field."""
    c = scene.container
    lo, hi = c.outer.min(axis=0), c.outer.max(axis=0)
    box_lo, box_span = frame.to_box(lo), frame.to_box(hi) - frame.to_box(lo)
    if c.orientation_field == "none":
        return np.zeros((2, 2, 2)), box_lo, box_span
    gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], FIELD_GRID), np.linspace(lo[1], hi[1], FIELD_GRID))
    grid = field_directions(c, np.stack([gx.ravel(), gy.ravel()], axis=1)).reshape(FIELD_GRID, FIELD_GRID, 2)
    return grid, box_lo, box_span


def field_angles(scene: Scene, frame: BoxFrame, centroids: np.ndarray) -> np.ndarray:
    """The field's angle at each slice's reference centroid (box units in)."""
    d = field_directions(scene.container, frame.to_scene(centroids))
    return np.arctan2(d[:, 1], d[:, 0])


def field_arrays(scene: Scene, frame: BoxFrame) -> dict[str, np.ndarray]:
    grid, lo, span = sampled_field(scene, frame)
    return {"field_grid": grid, "field_lo": lo, "field_span": span}
