"""The types of a packing: its static Model and mutable State (MuJoCo's MjModel / MjData split),
the host-side Layout of its instances, and the named values kernels and host share.

Every element instance is laid out slice-major in one vertex array: instance e, slice i, vertex k
has the global index vertex_base[e] + i * nv_e + k. Per-vertex adjacency (incident springs and
slice triangles) is stored as CSR so that every force kernel gathers instead of scattering:
no atomics, so a run is bit-identical on any device. `solver.model_build` makes these from a scene.
"""

from __future__ import annotations

from dataclasses import Field, dataclass, field
from enum import IntEnum, StrEnum
from typing import TYPE_CHECKING

import numpy as np
import warp as wp

if TYPE_CHECKING:
    from apak_scene.scene import Container, Guide, Options
    from solver.elements.spacetime import SpacetimeElement


class SliceKind(IntEnum):
    """Where a slice sits in its element (`Model.slice_kind`): the end-to-end constraint pins the
    first and last in t."""

    FIRST = 0
    INNER = 1
    LAST = 2


class StopReason(StrEnum):
    """Why a stage or a pack stopped; the value is what packed stages, checkpoints and reports carry."""

    STOP_DISTANCE = "stop-distance"  # every slice's closest gap fell below stopDistance
    MAX_SCALE = "max-scale"  # every slice reached maxScale
    GROWTH_STALLED = "growth-stalled"  # mean g grew by less than stallGrowth over a stall window
    REFINED = "refined"  # the full stage after a coarse one ran its refine iterations
    MAX_ITERATIONS = "max-iterations"
    INTERRUPTED = "interrupted"  # a signal: the checkpoint holds the state to resume from
    BASELINE = "cavd"  # a baseline packing (solver.run.baselines), not simulated


# The simulation box is the authors' (paper-facts.md): the container's larger side spans BOX units
# and t runs from 0 to BOX, so every force constant means what it meant in the paper.
BOX = 500.0
# A gap or distance with nothing near, and the start of every running minimum: larger than any
# length in the simulation box.
NO_NEIGHBOUR = 1.0e9
# slice_field_angle of a slice that does not follow the orientation field.
NOT_IN_FIELD = 1.0e9
# The coarse grid of container clearance the boundary force looks up first (box units).
CLEARANCE_CELL = 10.0
CLEARANCE_ORIGIN = -60.0
# How far element edges keep clear of the container's reflex corners (box units, 0.4 % of the box):
# a frame between two slices interpolates both ends of an edge, and an edge that only touches a
# cusp at two slices cuts it in between.
REFLEX_MARGIN = 2.0
# Kernel tolerances, box units. Below LENGTH_EPSILON a length counts as zero (a degenerate edge, a
# vertex on a segment), below AREA_EPSILON a squared length; distances within TIE_TOLERANCE of each
# other tie (the nearest of two surfaces), and a vector shorter than it gives no direction.
LENGTH_EPSILON = 1.0e-9
AREA_EPSILON = 1.0e-12
TIE_TOLERANCE = 1.0e-6


def device_array(dtype) -> Field:
    """A Model field that `solver.model_build.upload` makes a Warp array of `dtype` (its shape: the host array's)."""
    return field(metadata={"warp_array": dtype})


def device_vector(dtype) -> Field:
    """A Model field that `solver.model_build.upload` makes one Warp vector of `dtype`."""
    return field(metadata={"warp_vector": dtype})


@dataclass
class BoxFrame:
    """Scene units <-> simulation box: box = (scene - origin) * scale."""

    origin: np.ndarray  # (2,)
    scale: float

    @classmethod
    def for_container(cls, container: Container) -> BoxFrame:
        """The box around the container, over every key of an animated one: the box spans it at every time."""
        points = container.outer if container.keys is None else container.keys.outer.reshape(-1, 2)
        lo, hi = points.min(axis=0), points.max(axis=0)
        side = float(np.max(hi - lo))
        centre = (lo + hi) / 2.0
        scale = BOX / side
        return cls(origin=centre - side / 2.0, scale=scale)

    def to_box(self, xy: np.ndarray) -> np.ndarray:
        return (np.asarray(xy, dtype=np.float64) - self.origin) * self.scale

    def to_scene(self, xy: np.ndarray) -> np.ndarray:
        return np.asarray(xy, dtype=np.float64) / self.scale + self.origin


@dataclass
class PlacedElement:
    """One element instance in the box: its initial slices, which are also its reference."""

    name: str
    spacetime: SpacetimeElement
    positions: np.ndarray  # (n_s, nv, 2) box xy at the initial scale
    guide: Guide | None = None
    anchor: int = -1  # slice-local anchor vertex (guided only)
    targets: np.ndarray | None = None  # (n_s, 2) box xy of the anchor's target on every slice
    loop_partner: int = -1  # index of the instance whose t=0 slice this one's t=1 slice meets
    grows: bool = True  # False: its slices keep their g (the main pack's elements in the secondary pass)
    secondary: bool = False  # placed by the secondary pass (solver.run.secondary)


@dataclass
class Layout:
    """Host-side description of the instances, shared by Model building and Packing output."""

    frame: BoxFrame
    placed: list[PlacedElement]
    vertex_base: np.ndarray  # (E,) first global vertex of each instance
    slice_base: np.ndarray  # (E,) first global slice of each instance
    sizes: dict  # `apak stats` figures: per element and total

    @property
    def vertex_count(self) -> int:
        return sum(p.spacetime.vertex_count for p in self.placed)

    @property
    def slice_count(self) -> int:
        return sum(p.spacetime.slices for p in self.placed)


@dataclass
class Model:
    """Static arrays on the simulation device; each array field declares the Warp dtype it is uploaded as."""

    device: str
    options: Options
    vertex_count: int
    slice_count: int
    element_count: int
    time_extent: float  # t runs from 0 to this, box units
    slice_spacing: float  # the largest t gap between consecutive slices of an element, box units
    slice_drift_limit: float  # the drift limit in force (apak:option:maxSliceDrift), 0: off
    mirror_axis: int  # -1, or 0 / 1: no vertex may pass mirror_cut along x / y
    mirror_cut: float  # the mirror line, box units
    container_periodic: int  # 1: the container's keys loop (past the last key, the first at its time + time_extent)
    reference: wp.array = device_array(wp.vec3)  # (V): the shrunken reference element, box units (x, y, t)
    vertex_slice: wp.array = device_array(wp.int32)  # (V)
    vertex_element: wp.array = device_array(wp.int32)  # (V)
    boundary_vertices: wp.array = device_array(wp.int32)  # (B): the vertices on slice outer boundaries
    boundary_prev: wp.array = device_array(
        wp.int32
    )  # (B): the vertex before boundary_vertices[i] on its ring (counter-clockwise)
    boundary_next: wp.array = device_array(wp.int32)  # (B): the vertex after it
    vertex_target: wp.array = device_array(wp.int32)  # (V): index into target_points, or -1
    target_points: wp.array = device_array(wp.vec3)  # (G)
    guided_elements: wp.array = device_array(wp.int32)  # (E_g): the elements that follow a guide
    element_guided: wp.array = device_array(wp.int32)  # (E): 1 for an element that follows a guide
    slice_first_vertex: wp.array = device_array(wp.int32)  # (S)
    slice_vertex_count: wp.array = device_array(wp.int32)  # (S)
    slice_boundary_count: wp.array = device_array(
        wp.int32
    )  # (S): its first this many vertices are its outer boundary, counter-clockwise
    slice_kind: wp.array = device_array(wp.int32)  # (S): a SliceKind
    slice_grows: wp.array = device_array(
        wp.int32
    )  # (S): 0 where the slice's element keeps its size (PlacedElement.grows)
    slice_rest_t: wp.array = device_array(wp.float32)  # (S): the slice's own time, box units
    slice_reference_centroid: wp.array = device_array(wp.vec2)  # (S)
    slice_torsion: wp.array = device_array(wp.int32)  # (S): torsional forces on for this slice's element
    # (S): the field's angle at the slice's reference centroid, or NOT_IN_FIELD
    slice_field_angle: wp.array = device_array(wp.float32)
    # 2D (rows, cols): the orientation field sampled over the container's box
    field_grid: wp.array = device_array(wp.vec2)
    field_lo: wp.vec2 = device_vector(wp.vec2)  # box units: where the field grid's first row and column lie
    field_span: wp.vec2 = device_vector(wp.vec2)  # box units: the extent the grid covers
    spring_a: wp.array = device_array(wp.int32)  # (K)
    spring_b: wp.array = device_array(wp.int32)  # (K)
    spring_class: wp.array = device_array(wp.int32)  # (K): a SpringClass
    vertex_spring_offsets: wp.array = device_array(wp.int32)  # (V+1)
    vertex_springs: wp.array = device_array(wp.int32)  # (2K)
    slice_triangles: wp.array = device_array(wp.vec3i)  # (T) global vertex indices
    vertex_triangle_offsets: wp.array = device_array(wp.int32)  # (V+1)
    vertex_triangles: wp.array = device_array(wp.int32)  # (3T)
    envelope: wp.array = device_array(wp.vec3i)  # (F) global vertex indices
    envelope_element: wp.array = device_array(wp.int32)  # (F)
    # The container's edges at each of its K keys (K = 1: static), key-major: edge i at key k is
    # container_a[k * C + i] to container_b[k * C + i]; between keys both ends blend linearly.
    container_a: wp.array = device_array(wp.vec2)  # (K * C) segment starts, box units
    container_b: wp.array = device_array(wp.vec2)  # (K * C) segment ends
    container_key_t: wp.array = device_array(wp.float32)  # (K): each key's time, box units (t * time_extent)
    # The container's outline points at each key, key-major as the edges (an element edge can pass
    # over one with both ends inside), and how far edges keep clear of each (solver.model_build.container).
    container_corners: wp.array = device_array(wp.vec2)  # (K * R), box units
    container_corner_margin: wp.array = device_array(wp.float32)  # (R)
    container_corner_inward: wp.array = device_array(wp.vec2)  # (K * R): unit, into the container; 0 on holes
    # 2D (K * n, n): per key interval (from key k to the next), how far each clearance cell lies inside
    # over the whole interval; rows k * n to (k + 1) * n - 1 are interval k's grid.
    container_clearance: wp.array = device_array(wp.float32)
    loop_a: wp.array = device_array(wp.int32)  # (L): vertex on a t = 1 slice
    loop_b: wp.array = device_array(wp.int32)  # (L): its partner on a t = 0 slice
    loop_slice_a: wp.array = device_array(wp.int32)  # (P): a t = 1 slice under the loop constraint
    loop_slice_b: wp.array = device_array(wp.int32)  # (P): the t = 0 slice it meets (one frame: they grow as one)
    # Collision probes: probe j sits at (1 - probe_w[j]) x_a + probe_w[j] x_b, on the time edge from
    # boundary vertex a to its copy b on the next slice (apak:option:timeProbes per edge), or on the
    # outline edge from boundary vertex a to the next one, b, of its slice (apak:option:outlineProbes).
    probe_a: wp.array = device_array(wp.int32)  # (Q)
    probe_b: wp.array = device_array(wp.int32)  # (Q)
    probe_w: wp.array = device_array(wp.float32)  # (Q)
    vertex_probe_offsets: wp.array = device_array(wp.int32)  # (V+1): CSR of the probes on each vertex's edges
    vertex_probes: wp.array = device_array(wp.int32)  # (2Q)
    slice_element: wp.array = device_array(wp.int32)  # (S)
    element_first_slice: wp.array = device_array(wp.int32)  # (E)
    element_slice_count: wp.array = device_array(wp.int32)  # (E)


@dataclass
class State:
    """What changes during a pack."""

    positions: wp.array  # vec3 (V)
    velocities: wp.array  # vec3 (V)
    slice_scale: wp.array  # float32 (S): growth factor g, relative to the initial scale
    # float32 (S): the closest gap of each slice at the last growth step (solver.kernels.constraints.grow);
    # left out, every slice starts at NO_NEIGHBOUR.
    slice_gap: wp.array | None = None

    def __post_init__(self):
        if self.slice_gap is None:
            self.slice_gap = wp.full(
                self.slice_scale.shape[0], NO_NEIGHBOUR, dtype=wp.float32, device=self.slice_scale.device
            )

    def copy(self) -> State:
        return State(
            wp.clone(self.positions), wp.clone(self.velocities), wp.clone(self.slice_scale), wp.clone(self.slice_gap)
        )

    def assign(self, other: State) -> None:
        wp.copy(self.positions, other.positions)
        wp.copy(self.velocities, other.velocities)
        wp.copy(self.slice_scale, other.slice_scale)
        wp.copy(self.slice_gap, other.slice_gap)
