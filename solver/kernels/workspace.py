"""The per-run scratch of a pack: the arrays every step's kernels write, the collision grid and
its neighbour lists, and the launcher they go through."""

from __future__ import annotations

import warp as wp

from solver.kernels.collision import NEIGHBOUR_MIN_POINTS, NEIGHBOUR_SKIN
from solver.kernels.launch import Launcher
from solver.kernels.neighbours import MAX_NEIGHBOURS, NeighbourLists
from solver.kernels.spatial import CollisionGrid
from solver.types import BOX, NO_NEIGHBOUR, Model


class Workspace:
    """Per-run scratch arrays, the collision grid and its neighbour lists (solver.kernels.neighbours;
    `neighbour_skin` 0: none; by default NEIGHBOUR_SKIN on models of NEIGHBOUR_MIN_POINTS
    collision points or more), and the launcher every step's kernels go through (a serial one
    unless the run gives one with threads: solver.kernels.launch)."""

    def __init__(
        self,
        model: Model,
        launcher: Launcher | None = None,
        neighbour_skin: float | None = None,
        neighbour_capacity: int = MAX_NEIGHBOURS,
    ):
        device = model.device
        self.launcher = launcher or Launcher(1)
        # An earlier workspace's recorded launches (a run's coarse stage) hold its arrays: let them go.
        self.launcher.forget()
        V, S = model.vertex_count, model.slice_count
        self.forces = wp.zeros(V, dtype=wp.vec3, device=device)
        # Interior vertices never get a gap or an overlap: they keep these values.
        self.vertex_gap = wp.full(V, NO_NEIGHBOUR, dtype=wp.float32, device=device)
        self.vertex_overlap = wp.zeros(V, dtype=wp.int32, device=device)
        # How far around each slice-boundary vertex no other surface lies; interior vertices keep 0,
        # so a probe never skips its search on their account.
        self.vertex_clear = wp.zeros(V, dtype=wp.float32, device=device)
        self.vertex_inside_element = wp.full(V, -1, dtype=wp.int32, device=device)  # interior vertices keep -1
        self.vertex_outside = wp.zeros(V, dtype=wp.int32, device=device)
        # An animated container's corners push on element edges (solver.kernels.boundary.contain); interior
        # vertices never get a push: they keep zero.
        self.corner_push = wp.zeros(V, dtype=wp.vec2, device=device)
        self.slice_corner_move = wp.zeros(S, dtype=wp.vec2, device=device)
        self.slice_centroid = wp.zeros(S, dtype=wp.vec2, device=device)
        self.slice_turn = wp.zeros(S, dtype=wp.float32, device=device)
        # The drift limit's (solver.kernels.constraints.limit_slice_drift): slice offsets from the scripted
        # path as its sweeps move them, and each slice's move.
        self.slice_drift = wp.zeros(S, dtype=wp.vec2, device=device)
        self.slice_shift = wp.zeros(S, dtype=wp.vec2, device=device)
        P = model.probe_a.shape[0]
        self.probe_force = wp.zeros(P, dtype=wp.vec3, device=device)
        self.probe_overlap = wp.zeros(P, dtype=wp.int32, device=device)
        self.probe_outside = wp.zeros(P, dtype=wp.int32, device=device)
        # Per element, the smallest g of its slices (solver.kernels.constraints.grow): the steady-size bound.
        self.element_min_scale = wp.ones(model.element_count, dtype=wp.float32, device=device)
        cell = model.options.cell_size
        self.grid = CollisionGrid(
            model.envelope.shape[0],
            model.element_count,
            cell,
            BOX,
            model.time_extent,
            device,
            time_cell=max(cell, model.slice_spacing),
            launcher=self.launcher,
        )
        if neighbour_skin is None:
            points = model.boundary_vertices.shape[0] + P
            neighbour_skin = NEIGHBOUR_SKIN if points >= NEIGHBOUR_MIN_POINTS else 0.0
        self.neighbours = NeighbourLists(model, self.grid, neighbour_skin, neighbour_capacity, self.launcher)
