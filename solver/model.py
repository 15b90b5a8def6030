"""Scene -> Model + State: the static arrays of a packing and its mutable state (MuJoCo's MjModel / MjData split).

Every element instance is laid out slice-major in one vertex array: instance e, slice i, vertex k
has the global index vertex_base[e] + i * nv_e + k. Per-vertex adjacency (incident springs and
slice triangles) is stored as CSR so that every force kernel gathers instead of scattering:
no atomics, so a run is bit-identical on any device.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
import warp as wp

from apak_scene.scene import Options, Scene
from solver.budget import check_budget
from solver.placement import (
    BOX,
    BoxFrame,
    PlacedElement,
    assign_loops,
    check_initial_configuration,
    container_polygon,
    container_segments,
    field_directions,
    place_guided,
    place_unguided,
    unguided_count,
)
from solver.spacetime import SPRING_CLASSES, SpacetimeElement, element_sizes, extrude, total_sizes

SPRING_CLASS_IDS = {name: i for i, name in enumerate(SPRING_CLASSES)}
SLICE_FIRST, SLICE_INNER, SLICE_LAST = 0, 1, 2
# A static packing (slices = 1) simulates a thin slab of two identical slices this far apart in t,
# closed by the loop constraint, so that the spacetime forces act as RepulsionPak's 2D ones.
STATIC_THICKNESS = 10.0
# slice_field_angle of a slice that does not follow the orientation field.
NOT_IN_FIELD = 1.0e9
# Samples per side of the orientation-field grid the torsion kernel reads.
FIELD_GRID = 64
# Time-edge probes: at most this far apart along an element's fastest step between two slices (box
# units, half a collision cell), and at most this many per edge.
PROBE_SPACING = 10.0
MAX_PROBES_PER_EDGE = 8
# The coarse grid of container clearance the boundary force looks up first (box units).
CLEARANCE_CELL = 10.0
CLEARANCE_ORIGIN = -60.0


@dataclass
class Layout:
    """Host-side description of the instances, shared by Model building and Packing output."""

    frame: BoxFrame
    placed: list[PlacedElement]
    vertex_base: np.ndarray  # (E,) first global vertex of each instance
    slice_base: np.ndarray  # (E,) first global slice of each instance
    sizes: dict  # `apak stats` figures: per element and total


@dataclass
class Model:
    """Static arrays on the simulation device."""

    device: str
    options: Options
    vertex_count: int
    slice_count: int
    element_count: int
    time_extent: float  # t runs from 0 to this, box units
    slice_spacing: float  # the largest t gap between consecutive slices of an element, box units
    mirror_axis: int  # -1, or 0 / 1: no vertex may pass mirror_cut along x / y
    mirror_cut: float  # the mirror line, box units
    reference: wp.array  # vec3 (V): the shrunken reference element, box units (x, y, t)
    vertex_slice: wp.array  # int32 (V)
    vertex_element: wp.array  # int32 (V)
    boundary_vertices: wp.array  # int32 (B): the vertices on slice outer boundaries
    vertex_target: wp.array  # int32 (V): index into target_points, or -1
    target_points: wp.array  # vec3 (G)
    slice_first_vertex: wp.array  # int32 (S)
    slice_vertex_count: wp.array  # int32 (S)
    slice_kind: wp.array  # int32 (S): first, inner or last slice of its element
    slice_rest_t: wp.array  # float32 (S): the slice's own time, box units
    slice_reference_centroid: wp.array  # vec2 (S)
    slice_torsion: wp.array  # int32 (S): torsional forces on for this slice's element
    slice_field_angle: wp.array  # float32 (S): the field's angle at the reference centroid, or NOT_IN_FIELD
    field_grid: wp.array  # vec2 2D (rows, cols): the orientation field sampled over the container's box
    field_lo: wp.vec2  # box units: where the field grid's first row and column lie
    field_span: wp.vec2  # box units: the extent the grid covers
    spring_a: wp.array  # int32 (K)
    spring_b: wp.array  # int32 (K)
    spring_class: wp.array  # int32 (K)
    vertex_spring_offsets: wp.array  # int32 (V+1)
    vertex_springs: wp.array  # int32 (2K)
    slice_triangles: wp.array  # vec3i (T) global vertex indices
    vertex_triangle_offsets: wp.array  # int32 (V+1)
    vertex_triangles: wp.array  # int32 (3T)
    envelope: wp.array  # vec3i (F) global vertex indices
    envelope_element: wp.array  # int32 (F)
    container_a: wp.array  # vec2 (C) segment starts, box units
    container_b: wp.array  # vec2 (C) segment ends
    container_clearance: wp.array  # float32 2D: how far each clearance cell lies inside the container
    loop_a: wp.array  # int32 (L): vertex on a t = 1 slice
    loop_b: wp.array  # int32 (L): its partner on a t = 0 slice
    loop_slice_a: wp.array  # int32 (P): a t = 1 slice under the loop constraint
    loop_slice_b: wp.array  # int32 (P): the t = 0 slice it meets (the same frame: they grow as one)
    # Collision probes between slices: probe j sits at (1 - probe_w[j]) x_a + probe_w[j] x_b on the
    # time edge from boundary vertex a to its copy b on the next slice (apak:option:timeProbes per edge).
    probe_a: wp.array  # int32 (Q)
    probe_b: wp.array  # int32 (Q)
    probe_w: wp.array  # float32 (Q)
    vertex_probe_offsets: wp.array  # int32 (V+1): CSR of the probes on each vertex's time edges
    vertex_probes: wp.array  # int32 (2Q)
    slice_element: wp.array  # int32 (S)
    element_first_slice: wp.array  # int32 (E)
    element_slice_count: wp.array  # int32 (E)


@dataclass
class State:
    """What changes during a pack."""

    positions: wp.array  # vec3 (V)
    velocities: wp.array  # vec3 (V)
    slice_scale: wp.array  # float32 (S): growth factor g, relative to the initial scale

    def copy(self) -> "State":
        return State(wp.clone(self.positions), wp.clone(self.velocities), wp.clone(self.slice_scale))

    def assign(self, other: "State") -> None:
        wp.copy(self.positions, other.positions)
        wp.copy(self.velocities, other.velocities)
        wp.copy(self.slice_scale, other.slice_scale)


def is_static(options: Options) -> bool:
    return options.slices == 1


def time_extent(options: Options) -> float:
    return STATIC_THICKNESS if is_static(options) else BOX


def _extrude(element, o: Options) -> SpacetimeElement:
    if not is_static(o):
        return extrude(element, o.slices, o.boundary_samples, o.interior_spacing, o.auto_boundary_samples)
    # A static packing: two copies of the t = 0 shape.
    st = extrude(element, 2, o.boundary_samples, o.interior_spacing, o.auto_boundary_samples)
    st.rest_slices[1] = st.rest_slices[0]
    return st


def build_spacetime_elements(scene: Scene) -> tuple[list[SpacetimeElement], list[SpacetimeElement]]:
    """Extrude every library element and every guided element once."""
    o = scene.options
    library = [_extrude(e, o) for e in scene.library]
    guided = [_extrude(g.element, o) for g in scene.guides]
    return library, guided


def layout_scene(scene: Scene, seed: int | None = None) -> Layout:
    """Placement: everything about the instances that is decided on the host, before simulating."""
    options = scene.options
    rng = np.random.default_rng(options.seed if seed is None else seed)
    frame = BoxFrame.for_container(scene.container)
    region = container_polygon(scene.container, frame)
    size = options.initial_scale * BOX
    count = unguided_count(scene, region.area / frame.scale**2)
    check_budget(scene, count + len(scene.guides))
    library, guided_st = build_spacetime_elements(scene)
    guided = [place_guided(g, st, frame, size) for g, st in zip(scene.guides, guided_st)]
    unguided = place_unguided(scene, frame, library, region, size, guided, count, rng)
    placed = guided + unguided
    assign_loops(placed, options.loop or is_static(options))
    check_initial_configuration(placed, region)
    return layout_from_placed(frame, placed)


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


def _field_angles(scene: Scene, frame: BoxFrame, centroids: np.ndarray) -> np.ndarray:
    """The field's angle at each slice's reference centroid (box units in)."""
    d = field_directions(scene.container, frame.to_scene(centroids))
    return np.arctan2(d[:, 1], d[:, 0])


def _mirror_cut(scene: Scene, frame: BoxFrame) -> float:
    """The mirror line in box units: the simulated half's high side along the mirror axis."""
    if scene.options.mirror == "none":
        return 0.0
    column = 0 if scene.options.mirror == "x" else 1
    return float(frame.to_box(scene.container.outer)[:, column].max())


def _csr(owner: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Offsets and entries listing, for each of `count` owners, the row indices that name it."""
    order = np.argsort(owner, kind="stable")
    offsets = np.zeros(count + 1, dtype=np.int32)
    np.cumsum(np.bincount(owner, minlength=count), out=offsets[1:])
    return offsets, order.astype(np.int32)


def probes_per_edge(positions: np.ndarray, requested: int) -> int:
    """Probes on each time edge of an element placed at `positions` (n_s, nv, 2): at least the requested
    count (0 keeps it at 0), and one per PROBE_SPACING of the longest step its slice centroid takes from
    one slice to the next, so that a guide sweeping along its targets cannot slip a neighbour between
    two probes. (A guide turning in place, the blender's beam, keeps the requested count.)"""
    if requested == 0 or len(positions) < 2:
        return requested
    steps = np.linalg.norm(np.diff(positions.mean(axis=1), axis=0), axis=1)
    return int(min(max(requested, np.ceil(steps.max() / PROBE_SPACING) - 1), MAX_PROBES_PER_EDGE))


def time_edge_probes(base: int, n_s: int, nv: int, nb: int, per_edge: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`per_edge` evenly spaced probes on each time edge of one element (boundary vertex i of slice j
    to vertex i of slice j + 1): their two end vertices (global indices) and the weight of the second."""
    a = (base + np.arange(n_s - 1)[:, None] * nv + np.arange(nb)[None, :]).reshape(-1)
    weights = np.arange(1, per_edge + 1) / (per_edge + 1)
    return np.repeat(a, per_edge), np.repeat(a + nv, per_edge), np.tile(weights, len(a))


def layout_from_placed(frame: BoxFrame, placed: list[PlacedElement]) -> Layout:
    """Global vertex and slice numbering, and the `apak stats` sizes, of placed instances."""
    counts = np.array([p.spacetime.vertex_count for p in placed], dtype=np.int64)
    slices = np.array([p.spacetime.slices for p in placed], dtype=np.int64)
    per_element = [dict(name=p.name, **element_sizes(p.spacetime, p.guide is not None)) for p in placed]
    return Layout(
        frame=frame,
        placed=placed,
        vertex_base=np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64),
        slice_base=np.concatenate([[0], np.cumsum(slices)[:-1]]).astype(np.int64),
        sizes={"elements": per_element, "total": total_sizes(per_element)},
    )


def build_model(scene: Scene, device: str = "cpu", seed: int | None = None,
                layout: Layout | None = None) -> tuple[Model, State, Layout]:
    """The Model and initial State of a scene; `layout` (default: `layout_scene`'s) fixes the instances."""
    if layout is None:
        layout = layout_scene(scene, seed)
    o = scene.options
    placed = layout.placed
    ref_xyt, v_slice, v_elem, v_bnd = [], [], [], []
    s_first, s_count, s_kind, s_t, s_centroid, s_torsion, s_field = [], [], [], [], [], [], []
    springs, classes, tris, env, env_elem = [], [], [], [], []
    target_vertex, target_xyt = [], []
    loop_a, loop_b, loop_slice_a, loop_slice_b = [], [], [], []
    probe_a, probe_b, probe_w = [], [], []
    for e, p in enumerate(placed):
        st = p.spacetime
        n_s, nv, nb = st.slices, st.vertices_per_slice, st.boundary_count
        base, sbase = int(layout.vertex_base[e]), int(layout.slice_base[e])
        t_box = st.slice_times * time_extent(o)
        xyt = np.concatenate([p.positions, np.broadcast_to(t_box[:, None, None], (n_s, nv, 1))], axis=2)
        ref_xyt.append(xyt.reshape(-1, 3))
        v_slice.append(np.repeat(np.arange(n_s) + sbase, nv))
        v_elem.append(np.full(n_s * nv, e))
        v_bnd.append(np.tile(np.arange(nv) < nb, n_s))
        s_first.append(base + np.arange(n_s) * nv)
        s_count.append(np.full(n_s, nv))
        kinds = np.full(n_s, SLICE_INNER)
        kinds[0], kinds[-1] = SLICE_FIRST, SLICE_LAST
        s_kind.append(kinds)
        s_t.append(t_box)
        s_centroid.append(p.positions.mean(axis=1))
        s_torsion.append(np.full(n_s, int(st.element.torsion)))
        s_field.append(_field_angles(scene, layout.frame, p.positions.mean(axis=1))
                       if st.element.orientation == "field" else np.full(n_s, NOT_IN_FIELD))
        for name in SPRING_CLASSES:
            springs.append(st.springs[name] + base)
            classes.append(np.full(len(st.springs[name]), SPRING_CLASS_IDS[name]))
        tris.append((st.mesh.triangles[None, :, :] + (np.arange(n_s) * nv)[:, None, None]).reshape(-1, 3) + base)
        env.append(st.envelope_faces + base)
        env_elem.append(np.full(len(st.envelope_faces), e))
        a, b, w = time_edge_probes(base, n_s, nv, nb, probes_per_edge(p.positions, o.time_probes))
        probe_a.append(a)
        probe_b.append(b)
        probe_w.append(w)
        if p.guide is not None:
            target_vertex.append(base + np.arange(n_s) * nv + p.anchor)
            target_xyt.append(np.concatenate([p.targets, t_box[:, None]], axis=1))
        if p.loop_partner >= 0:
            partner_base = int(layout.vertex_base[p.loop_partner])
            loop_a.append(base + (n_s - 1) * nv + np.arange(nv))
            loop_b.append(partner_base + np.arange(nv))
            loop_slice_a.append(sbase + n_s - 1)
            loop_slice_b.append(int(layout.slice_base[p.loop_partner]))

    cat = np.concatenate
    vertex_count = int(sum(len(r) for r in ref_xyt))
    slice_count = int(sum(len(k) for k in s_kind))
    spring_pairs = cat(springs).astype(np.int64)
    spring_offsets, spring_rows = _csr(cat([spring_pairs[:, 0], spring_pairs[:, 1]]), vertex_count)
    vertex_springs = (spring_rows % len(spring_pairs)).astype(np.int32)
    slice_tris = cat(tris).astype(np.int64)
    tri_offsets, tri_rows = _csr(slice_tris.reshape(-1), vertex_count)
    vertex_tris = (tri_rows // 3).astype(np.int32)
    vertex_target = -np.ones(vertex_count, dtype=np.int32)
    targets = np.zeros((0, 3))
    if target_vertex:
        tv = cat(target_vertex)
        vertex_target[tv] = np.arange(len(tv), dtype=np.int32)
        targets = cat(target_xyt)
    segments = container_segments(scene.container, layout.frame)
    field_grid, field_lo, field_span = sampled_field(scene, layout.frame)
    loops_a = cat(loop_a) if loop_a else np.zeros(0, dtype=np.int64)
    loops_b = cat(loop_b) if loop_b else np.zeros(0, dtype=np.int64)
    probes_a, probes_b = cat(probe_a).astype(np.int64), cat(probe_b).astype(np.int64)
    probe_offsets, probe_rows = _csr(cat([probes_a, probes_b]), vertex_count)

    def arr(values, dtype):
        return wp.array(np.ascontiguousarray(values), dtype=dtype, device=device)

    i32 = lambda values: arr(np.asarray(values, dtype=np.int32), wp.int32)  # noqa: E731
    f32 = lambda values, dtype: arr(np.asarray(values, dtype=np.float32), dtype)  # noqa: E731
    reference = cat(ref_xyt)
    model = Model(
        device=device,
        options=o,
        vertex_count=vertex_count,
        slice_count=slice_count,
        element_count=len(placed),
        time_extent=time_extent(o),
        slice_spacing=float(max(np.diff(t).max() for t in s_t)),
        mirror_axis={"none": -1, "x": 0, "y": 1}[o.mirror],
        mirror_cut=_mirror_cut(scene, layout.frame),
        reference=f32(reference, wp.vec3),
        vertex_slice=i32(cat(v_slice)),
        vertex_element=i32(cat(v_elem)),
        boundary_vertices=i32(np.flatnonzero(cat(v_bnd))),
        vertex_target=i32(vertex_target),
        target_points=f32(targets.reshape(-1, 3), wp.vec3),
        slice_first_vertex=i32(cat(s_first)),
        slice_vertex_count=i32(cat(s_count)),
        slice_kind=i32(cat(s_kind)),
        slice_rest_t=f32(cat(s_t), wp.float32),
        slice_reference_centroid=f32(cat(s_centroid), wp.vec2),
        slice_torsion=i32(cat(s_torsion)),
        slice_field_angle=f32(cat(s_field), wp.float32),
        field_grid=wp.array(field_grid.astype(np.float32), dtype=wp.vec2, device=device),
        field_lo=wp.vec2(*field_lo),
        field_span=wp.vec2(*field_span),
        spring_a=i32(spring_pairs[:, 0]),
        spring_b=i32(spring_pairs[:, 1]),
        spring_class=i32(cat(classes)),
        vertex_spring_offsets=i32(spring_offsets),
        vertex_springs=i32(vertex_springs),
        slice_triangles=arr(slice_tris.astype(np.int32), wp.vec3i),
        vertex_triangle_offsets=i32(tri_offsets),
        vertex_triangles=i32(vertex_tris),
        envelope=arr(cat(env).astype(np.int32), wp.vec3i),
        envelope_element=i32(cat(env_elem)),
        container_a=f32(segments[:, 0], wp.vec2),
        container_b=f32(segments[:, 1], wp.vec2),
        container_clearance=wp.array(container_clearance(container_polygon(scene.container, layout.frame))
                                     .astype(np.float32), dtype=wp.float32, device=device),
        loop_a=i32(loops_a),
        loop_b=i32(loops_b),
        loop_slice_a=i32(loop_slice_a),
        loop_slice_b=i32(loop_slice_b),
        probe_a=i32(probes_a),
        probe_b=i32(probes_b),
        probe_w=f32(cat(probe_w), wp.float32),
        vertex_probe_offsets=i32(probe_offsets),
        vertex_probes=i32(probe_rows % max(len(probes_a), 1)),
        slice_element=i32(np.repeat(np.arange(len(placed)), [p.spacetime.slices for p in placed])),
        element_first_slice=i32(layout.slice_base),
        element_slice_count=i32([p.spacetime.slices for p in placed]),
    )
    state = State(
        positions=f32(reference, wp.vec3),
        velocities=wp.zeros(vertex_count, dtype=wp.vec3, device=device),
        slice_scale=wp.ones(slice_count, dtype=wp.float32, device=device),
    )
    return model, state, layout
