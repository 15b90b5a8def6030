"""Artwork bound to a slice triangulation: points, paths and fills carried by barycentric
coordinates, so that a deformed copy of the slice's vertices replays the art on it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class BoundPoints:
    """Points expressed in a slice triangulation: point i = sum_k bary[i, k] * vertex[triangles[triangle[i], k]]."""

    triangle: np.ndarray  # (N,) int64, index into the slice's triangles
    bary: np.ndarray  # (N, 3) float64, barycentric coordinates, each row sums to 1

    def replay(self, vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
        """The bound points on a (possibly deformed) copy of the slice vertices, (N, 2)."""
        corners = vertices[triangles[self.triangle]]  # (N, 3, 2)
        return np.einsum("nk,nkd->nd", self.bary, corners)


@dataclass
class BoundPath:
    """One vector path of the artwork, bound to the slice: its loops filled even-odd."""

    name: str
    color: np.ndarray  # (3,) linear RGB
    loops: list[BoundPoints]


@dataclass
class BoundFill:
    """A planar triangulation of the visible artwork (paths painted in order), with a colour per face."""

    points: BoundPoints
    faces: np.ndarray  # (F, 3) int64 into points
    face_colors: np.ndarray  # (F, 3) linear RGB
