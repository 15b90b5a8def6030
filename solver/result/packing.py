"""The result of a pack, and the replay data that lets exporters rebuild deformed artwork.

This module is the whole of the solver that exporters may import: plain dataclasses over
numpy arrays, no Warp arrays.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from apak_scene.scene import ContainerKeys
from solver.elements.bound_art import BoundFill, BoundPath, BoundPoints


@dataclass
class PackedElement:
    """One element of a finished packing: its slices in the scene's units, and how to replay its artwork."""

    name: str
    source_prim: str
    guided: bool
    slice_times: np.ndarray  # (n_s,) float64, animation time in [0, 1], increasing
    slice_vertices: np.ndarray  # (n_s, nv, 2) float64, scene units
    triangles: np.ndarray  # (m, 3) int64, the slice triangulation (same for every slice)
    boundary: np.ndarray  # (nb,) int64, outer boundary vertex indices, counter-clockwise
    paths: list[BoundPath]
    silhouette: list[BoundPoints]  # outer silhouette first, then holes
    fill: BoundFill
    envelope_faces: np.ndarray  # (F, 3) int64 into slice_vertices.reshape(-1, 2) (slice-major), outward
    # The scripted animation alone, as the solver started it (every slice at growth 1), scene units:
    # what size steadiness is measured against. None when the source did not keep it (a stage read back).
    rest_slice_vertices: np.ndarray | None = None  # (n_s, nv, 2) float64
    secondary: bool = False  # placed by the secondary pass, in a tube of negative space the main pack left
    slice_scales: np.ndarray | None = None  # (n_s,) float64: each slice's growth g, relative to the initial scale


@dataclass
class Packing:
    """What `solver.pack` returns: every element's slices, plus how the run went."""

    scene_path: str
    container_outer: np.ndarray  # (N, 2) scene units
    container_holes: list[np.ndarray]  # container_outer and container_holes: the container at t = 0
    elements: list[PackedElement]
    loop: bool
    frames: int
    frames_per_second: float
    iterations: int
    stop_reason: str  # a solver.types.StopReason value
    wall_time_s: float
    seed: int
    device: str
    options: dict = field(default_factory=dict)  # the options the run used, by USD attribute name
    sizes: dict = field(default_factory=dict)  # model sizes (the `apak stats` totals)
    start_time_code: float = 0.0
    end_time_code: float = 1.0
    guides: dict = field(default_factory=dict)  # name -> {"targets": [[x, y, t], ...]} in scene units
    loop_partners: dict = field(default_factory=dict)  # name -> the element whose t=0 slice its t=1 slice meets
    # The scene stage's metadata (apak_scene.scene.Scene), for the packed stage to carry on.
    meters_per_unit: float = 0.01
    up_axis: str = "Z"
    time_codes_per_second: float = 24.0
    container_keys: ContainerKeys | None = None  # an animated container's shape over the loop; None: static

    def container_at(self, t: float) -> tuple[np.ndarray, list[np.ndarray]]:
        """The container's outer loop and holes at loop time t."""
        if self.container_keys is None:
            return self.container_outer, list(self.container_holes)
        return self.container_keys.at(t)
