"""The container in box units: its boundary segments, the coarse clearance grid the boundary force
looks up first, and the mirror line of a mirrored packing."""

from __future__ import annotations

import numpy as np
import shapely

from apak_scene.scene import Scene
from solver.model import CLEARANCE_CELL, CLEARANCE_ORIGIN
from solver.placement import BOX, BoxFrame, container_polygon, container_segments

def container_clearance(region) -> np.ndarray:
    """Per cell of the clearance grid: distance from the cell to the container boundary when the
    whole cell is inside, else a value <= 0."""
    n = int(np.ceil((BOX - 2.0 * CLEARANCE_ORIGIN) / CLEARANCE_CELL))
    centres = CLEARANCE_ORIGIN + (np.arange(n) + 0.5) * CLEARANCE_CELL
    gx, gy = np.meshgrid(centres, centres, indexing="ij")
    points = shapely.points(gx.ravel(), gy.ravel())
    distance = shapely.distance(region.boundary, points)
    inside = shapely.contains(region, points)
    half_diagonal = CLEARANCE_CELL / np.sqrt(2.0)
    return np.where(inside, distance - half_diagonal, -1.0).reshape(n, n)


def mirror_cut(scene: Scene, frame: BoxFrame) -> float:
    """The mirror line in box units: the simulated half's high side along the mirror axis."""
    if scene.options.mirror == "none":
        return 0.0
    column = 0 if scene.options.mirror == "x" else 1
    return float(frame.to_box(scene.container.outer)[:, column].max())


def container_arrays(scene: Scene, frame: BoxFrame) -> dict[str, np.ndarray | int | float]:
    segments = container_segments(scene.container, frame)
    return {
        "container_a": segments[:, 0],
        "container_b": segments[:, 1],
        "container_clearance": container_clearance(container_polygon(scene.container, frame)),
        "mirror_axis": {"none": -1, "x": 0, "y": 1}[scene.options.mirror],
        "mirror_cut": mirror_cut(scene, frame),
    }
