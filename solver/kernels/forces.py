"""The forces of paper Sect. 5, one Warp kernel each, and the `eval_*` functions that launch them.

Every kernel runs one thread per vertex (or probe, or slice) and gathers what acts on it, adding
into `forces`; no kernel scatters into another vertex, so results do not depend on thread order.
That is also why every launch here goes through the Workspace's launcher, which may split it
over CPU threads (solver.kernels.launch): each kernel takes `offset` first for that.
Units are the simulation box's (see `solver.model_build.placement`). The boundary force (Eq. 4) is in
`solver.kernels.boundary`, collision between elements in
`solver.kernels.collision`.

Kernel parameters come in groups, as in MuJoCo Warp: `# Model:` the static arrays and options,
`# State in:` what changes during a pack (the State's arrays and this step's scratch in the
Workspace), `# Out:` what the kernel writes (its launch's outputs).
"""

from __future__ import annotations

import warp as wp

from solver.elements.spacetime import SpringClass
from solver.kernels.boundary import eval_boundary_forces, eval_probe_boundary_forces
from solver.kernels.collision import gather_probes_kernel, probe_collision_kernel, vertex_collision_kernel
from solver.kernels.launch import SplitFrom
from solver.kernels.workspace import Workspace
from solver.types import LENGTH_EPSILON, NOT_IN_FIELD, TIE_TOLERANCE, Model, State

TORSION_BAND = 0.1  # radians


@wp.kernel
def overlap_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    slice_triangles: wp.array(dtype=wp.vec3i),
    vertex_triangle_offsets: wp.array(dtype=wp.int32),
    vertex_triangles: wp.array(dtype=wp.int32),
    k_overlap: float,
    # State in:
    positions: wp.array(dtype=wp.vec3),
    vertex_overlap: wp.array(dtype=wp.int32),
    # Out:
    forces: wp.array(dtype=wp.vec3),
):
    """Eq. 3: an overlapping vertex moves toward the centroids of its incident slice triangles."""
    v = wp.tid() + offset
    if vertex_overlap[v] == 0:
        return
    x = positions[v]
    total = wp.vec3(0.0)
    for i in range(vertex_triangle_offsets[v], vertex_triangle_offsets[v + 1]):
        tri = slice_triangles[vertex_triangles[i]]
        centroid = (positions[tri[0]] + positions[tri[1]] + positions[tri[2]]) / 3.0
        total += centroid - x
    forces[v] = forces[v] + k_overlap * total


@wp.func
def scaled_reference(
    v: int,
    reference: wp.array(dtype=wp.vec3),
    vertex_slice: wp.array(dtype=wp.int32),
    slice_reference_centroid: wp.array(dtype=wp.vec2),
    slice_scale: wp.array(dtype=wp.float32),
) -> wp.vec3:
    """The reference vertex with its slice scaled by g about the slice centroid (Sect. 5.3)."""
    s = vertex_slice[v]
    r = reference[v]
    c = slice_reference_centroid[s]
    g = slice_scale[s]
    return wp.vec3(c[0] + g * (r[0] - c[0]), c[1] + g * (r[1] - c[1]), r[2])


@wp.kernel
def spring_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    reference: wp.array(dtype=wp.vec3),
    vertex_slice: wp.array(dtype=wp.int32),
    slice_reference_centroid: wp.array(dtype=wp.vec2),
    spring_a: wp.array(dtype=wp.int32),
    spring_b: wp.array(dtype=wp.int32),
    spring_class: wp.array(dtype=wp.int32),
    vertex_spring_offsets: wp.array(dtype=wp.int32),
    vertex_springs: wp.array(dtype=wp.int32),
    k_edge: float,
    k_edge_end: float,
    k_shear: float,
    k_negative_space: float,
    k_time: float,
    max_scale: float,
    # State in:
    positions: wp.array(dtype=wp.vec3),
    slice_scale: wp.array(dtype=wp.float32),
    # Out:
    forces: wp.array(dtype=wp.vec3),
):
    """Eq. 2, the non-physical quadratic spring, k * u/|u| * s * (|u| - l)^2, for every spring at v.

    Rest lengths come from the reference scaled by each endpoint's slice g. Edge and shear
    stiffness ease linearly from k to k * k_edge_end / k_edge as the slice grows to max scale.
    """
    v = wp.tid() + offset
    x = positions[v]
    rv = scaled_reference(v, reference, vertex_slice, slice_reference_centroid, slice_scale)
    g = slice_scale[vertex_slice[v]]
    ease = wp.clamp((g - 1.0) / wp.max(max_scale - 1.0, TIE_TOLERANCE), 0.0, 1.0)
    soften = 1.0 + ease * (k_edge_end / k_edge - 1.0)
    total = wp.vec3(0.0)
    for i in range(vertex_spring_offsets[v], vertex_spring_offsets[v + 1]):
        s = vertex_springs[i]
        other = spring_a[s]
        if other == v:
            other = spring_b[s]
        cls = spring_class[s]
        k = k_time
        if cls == SpringClass.EDGE:
            k = k_edge * soften
        elif cls == SpringClass.SHEAR:
            k = k_shear * soften
        elif cls == SpringClass.NEGATIVE_SPACE:
            k = k_negative_space
        u = positions[other] - x
        d = wp.length(u)
        if d < LENGTH_EPSILON:
            continue
        rest = wp.length(scaled_reference(other, reference, vertex_slice, slice_reference_centroid, slice_scale) - rv)
        stretch = d - rest
        total += (k * stretch * wp.abs(stretch) / d) * u
    forces[v] = forces[v] + total


@wp.kernel
def target_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    vertex_target: wp.array(dtype=wp.int32),
    target_points: wp.array(dtype=wp.vec3),
    k_target: float,
    # State in:
    positions: wp.array(dtype=wp.vec3),
    # Out:
    forces: wp.array(dtype=wp.vec3),
):
    """The target-point spring of a guided anchor: linear, k * distance toward its target (paper-facts)."""
    v = wp.tid() + offset
    i = vertex_target[v]
    if i < 0:
        return
    forces[v] = forces[v] + k_target * (target_points[i] - positions[v])


@wp.func
def slice_xy_centroid(positions: wp.array(dtype=wp.vec3), first: int, n: int) -> wp.vec2:
    """The mean x, y of the n vertices of a slice from `first` on."""
    total = wp.vec2(0.0)
    for k in range(n):
        x = positions[first + k]
        total += wp.vec2(x[0], x[1])
    return total / float(n)


@wp.kernel
def slice_centroid_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    slice_first_vertex: wp.array(dtype=wp.int32),
    slice_vertex_count: wp.array(dtype=wp.int32),
    # State in:
    positions: wp.array(dtype=wp.vec3),
    # Out:
    centroids: wp.array(dtype=wp.vec2),
):
    s = wp.tid() + offset
    centroids[s] = slice_xy_centroid(positions, slice_first_vertex[s], slice_vertex_count[s])


# The whole-slice push (`escape_kernel`) acts on a slice once this share of its outline vertices
# lies inside one other element: past the grazing contacts of a tight packing (a vertex or two), at
# about the crossing the frame checks call a failure (10 % of the smaller element's area): a larger
# share lets a guided element drag a slice past that before the push starts (benchmarks/results/HISTORY.md).
ESCAPE_SHARE = 0.1


@wp.func
def direction_away(centre: wp.vec2, other: wp.vec2) -> wp.vec2:
    """The unit vector from `other` to `centre` (+x where they coincide)."""
    away = centre - other
    length = wp.length(away)
    if length < TIE_TOLERANCE:
        return wp.vec2(1.0, 0.0)
    return away / length


@wp.func
def share_inside(vertex_inside_element: wp.array(dtype=wp.int32), first: int, count: int, element: int) -> float:
    """The share of the `count` outline vertices from `first` on that lie inside `element`."""
    inside = int(0)
    for k in range(count):
        if vertex_inside_element[first + k] == element:
            inside += 1
    return float(inside) / float(count)


@wp.kernel
def escape_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    slice_first_vertex: wp.array(dtype=wp.int32),
    slice_vertex_count: wp.array(dtype=wp.int32),
    slice_boundary_count: wp.array(dtype=wp.int32),
    slice_element: wp.array(dtype=wp.int32),
    element_first_slice: wp.array(dtype=wp.int32),
    element_slice_count: wp.array(dtype=wp.int32),
    guided_elements: wp.array(dtype=wp.int32),
    k_penetration: float,
    min_share: float,
    # State in:
    positions: wp.array(dtype=wp.vec3),
    vertex_inside_element: wp.array(dtype=wp.int32),
    slice_centroid: wp.array(dtype=wp.vec2),
    # Out:
    forces: wp.array(dtype=wp.vec3),
):
    """A guided slice deep in another element is pushed out whole, away from that element's
    slice of the same index, by k_penetration x its mean radius x the share of its outline
    inside. The per-vertex pushes toward the nearest surface point (solver.kernels.collision) cancel for a
    slice inside a larger one, and even hold it at the larger one's middle, while the guide pulls
    it on. And a guided slice has right of way: a slice that a guided element's slice of the same
    index lies in by `min_share` or more is pushed away from it, and so is a slice with a part inside
    the guided one (by that part's share of its outline: a fish's fin sweeping across a guided
    penguin holds no penguin vertex, and springs back from per-vertex pushes), so the crowd makes
    way along the guide's path rather than letting the guide drag its element through a neighbour.

    Unguided pairs get neither: pushed whole, the slices of a full packing press each other out of
    their places, which stalls growth early and presses elements through the container's wall.
    Each slice writes only its own vertices."""
    s = wp.tid() + offset
    first = slice_first_vertex[s]
    outline = slice_boundary_count[s]
    own = slice_element[s]
    index = s - element_first_slice[own]  # every element has the same slice times
    guided = int(0)
    for g in range(guided_elements.shape[0]):
        if guided_elements[g] == own:
            guided = 1
    push = wp.vec2(0.0)
    centre = slice_centroid[s]
    if guided == 1:
        # The element its first inside outline vertex is in; a slice deep in one element is mostly there.
        other = int(-1)
        for k in range(outline):
            if other < 0:
                other = vertex_inside_element[first + k]
        if other >= 0 and index < element_slice_count[other]:
            share = share_inside(vertex_inside_element, first, outline, other)
            if share >= min_share:
                push += share * direction_away(centre, slice_centroid[element_first_slice[other] + index])
    for g in range(guided_elements.shape[0]):
        guide = guided_elements[g]
        if guide == own or index >= element_slice_count[guide]:
            continue
        o = element_first_slice[guide] + index
        share = share_inside(vertex_inside_element, slice_first_vertex[o], slice_boundary_count[o], own)
        if share < min_share:
            share = 0.0
        # A part of this slice inside the guided one (a fin across the guide's path) makes way too.
        share += share_inside(vertex_inside_element, first, outline, guide)
        if share > 0.0:
            push += share * direction_away(centre, slice_centroid[o])
    if push[0] == 0.0 and push[1] == 0.0:
        return
    radius = float(0.0)
    for k in range(outline):
        x = positions[first + k]
        radius += wp.length(wp.vec2(x[0], x[1]) - centre)
    push = (k_penetration * radius / float(outline)) * push
    for k in range(slice_vertex_count[s]):
        forces[first + k] = forces[first + k] + wp.vec3(push[0], push[1], 0.0)


@wp.func
def field_at(p: wp.vec2, grid: wp.array2d(dtype=wp.vec2), lo: wp.vec2, span: wp.vec2) -> wp.vec2:
    """The orientation field at p, bilinear in the grid over [lo, lo + span] (row 0 at the bottom),
    clamped to its edge outside; the host's solver.model_build.placement.field_directions, sampled."""
    rows = grid.shape[0]
    cols = grid.shape[1]
    ux = wp.clamp((p[0] - lo[0]) / wp.max(span[0], LENGTH_EPSILON), 0.0, 1.0) * float(cols - 1)
    uy = wp.clamp((p[1] - lo[1]) / wp.max(span[1], LENGTH_EPSILON), 0.0, 1.0) * float(rows - 1)
    c0 = wp.min(int(wp.floor(ux)), cols - 2)
    r0 = wp.min(int(wp.floor(uy)), rows - 2)
    fx = ux - float(c0)
    fy = uy - float(r0)
    bottom = (1.0 - fx) * grid[r0, c0] + fx * grid[r0, c0 + 1]
    top = (1.0 - fx) * grid[r0 + 1, c0] + fx * grid[r0 + 1, c0 + 1]
    return (1.0 - fy) * bottom + fy * top


@wp.kernel
def torsion_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    reference: wp.array(dtype=wp.vec3),
    vertex_slice: wp.array(dtype=wp.int32),
    slice_torsion: wp.array(dtype=wp.int32),
    slice_reference_centroid: wp.array(dtype=wp.vec2),
    slice_field_angle: wp.array(dtype=wp.float32),
    field_grid: wp.array2d(dtype=wp.vec2),
    field_lo: wp.vec2,
    field_span: wp.vec2,
    k_torsion: float,
    # State in:
    positions: wp.array(dtype=wp.vec3),
    slice_centroid: wp.array(dtype=wp.vec2),
    # Out:
    forces: wp.array(dtype=wp.vec3),
):
    """Eq. 5: a push of k u_perp, u = x - c turned a quarter turn, back toward the slice's rest
    orientation u_r = x_r - c_r (theta measured from u to u_r). u_perp is as long as u: the push
    grows with the lever arm, so a slice's restoring torque scales with its size the way the
    repulsion and spring torques that turn it do.

    A slice of an element oriented along the container's field follows the field where the slice
    is now: its rest orientation turns by how much the field's direction there differs from the
    direction at its reference centroid (Fig. 14: elements keep along the field as they move)."""
    v = wp.tid() + offset
    s = vertex_slice[v]
    if slice_torsion[s] == 0:
        return
    x = positions[v]
    r = reference[v]
    c = slice_centroid[s]
    cr = slice_reference_centroid[s]
    u = wp.vec2(x[0] - c[0], x[1] - c[1])
    ur = wp.vec2(r[0] - cr[0], r[1] - cr[1])
    if slice_field_angle[s] < NOT_IN_FIELD:
        here = field_at(c, field_grid, field_lo, field_span)
        if wp.length(here) > TIE_TOLERANCE:
            turn = wp.atan2(here[1], here[0]) - slice_field_angle[s]
            cs = wp.cos(turn)
            sn = wp.sin(turn)
            ur = wp.vec2(cs * ur[0] - sn * ur[1], sn * ur[0] + cs * ur[1])
    length = wp.length(u)
    if length < LENGTH_EPSILON or wp.length(ur) < LENGTH_EPSILON:
        return
    theta = wp.atan2(u[0] * ur[1] - u[1] * ur[0], wp.dot(u, ur))
    perp = wp.vec2(-u[1], u[0])
    # Eq. 5 is +-k by the sign of theta; within TORSION_BAND of the rest orientation the push
    # fades linearly, so that an undamped slice settles instead of chattering across it.
    push = k_torsion * wp.clamp(theta / TORSION_BAND, -1.0, 1.0) * perp
    forces[v] = forces[v] + wp.vec3(push[0], push[1], 0.0)


@wp.kernel
def slice_turn_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    reference: wp.array(dtype=wp.vec3),
    slice_first_vertex: wp.array(dtype=wp.int32),
    slice_vertex_count: wp.array(dtype=wp.int32),
    slice_reference_centroid: wp.array(dtype=wp.vec2),
    # State in:
    positions: wp.array(dtype=wp.vec3),
    slice_centroid: wp.array(dtype=wp.vec2),
    # Out:
    slice_turn: wp.array(dtype=wp.float32),
):
    """How far each slice has turned from its scripted shape: the least-squares rotation angle
    from x_r - c_r to x - c over its vertices."""
    s = wp.tid() + offset
    first = slice_first_vertex[s]
    c = slice_centroid[s]
    cr = slice_reference_centroid[s]
    cross_sum = float(0.0)
    dot_sum = float(0.0)
    for k in range(slice_vertex_count[s]):
        x = positions[first + k]
        r = reference[first + k]
        u = wp.vec2(x[0] - c[0], x[1] - c[1])
        ur = wp.vec2(r[0] - cr[0], r[1] - cr[1])
        cross_sum += ur[0] * u[1] - ur[1] * u[0]
        dot_sum += wp.dot(ur, u)
    slice_turn[s] = wp.atan2(cross_sum, dot_sum)


@wp.func
def wrapped(angle: float) -> float:
    return wp.atan2(wp.sin(angle), wp.cos(angle))


@wp.func
def time_neighbour(s: int, step: int, slice_count: int, slice_element: wp.array(dtype=wp.int32)) -> int:
    """Slice s + step where it is a slice of the same element, else -1: the first and last slices
    have a neighbour in time on one side only, and never one of the next element."""
    n = s + step
    if n < 0 or n >= slice_count:
        return -1
    if slice_element[n] != slice_element[s]:
        return -1
    return n


@wp.kernel
def time_torsion_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    vertex_slice: wp.array(dtype=wp.int32),
    slice_element: wp.array(dtype=wp.int32),
    k_time_torsion: float,
    # State in:
    positions: wp.array(dtype=wp.vec3),
    slice_centroid: wp.array(dtype=wp.vec2),
    slice_turn: wp.array(dtype=wp.float32),
    # Out:
    forces: wp.array(dtype=wp.vec3),
):
    """A slice turns toward the mean turn of its neighbours in time: k * dphi * u_perp, u = x - c.

    Frames between two slices interpolate vertices linearly, and two slices turned apart by an
    angle a are drawn shrunk by about cos^2(a / 2) halfway between them: an element that spins
    from slice to slice pulses in size. The time springs hold slices together only weakly; this
    holds their relative turn, whatever the element's absolute orientation (Eq. 5 holds that)."""
    v = wp.tid() + offset
    s = vertex_slice[v]
    total = float(0.0)
    count = float(0.0)
    for step in range(-1, 2, 2):
        n = time_neighbour(s, step, slice_element.shape[0], slice_element)
        if n >= 0:
            total += wrapped(slice_turn[n] - slice_turn[s])
            count += 1.0
    if count == 0.0:
        return
    x = positions[v]
    c = slice_centroid[s]
    push = k_time_torsion * (total / count) * wp.vec2(c[1] - x[1], x[0] - c[0])
    forces[v] = forces[v] + wp.vec3(push[0], push[1], 0.0)


@wp.kernel
def temporal_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    vertex_slice: wp.array(dtype=wp.int32),
    slice_rest_t: wp.array(dtype=wp.float32),
    k_temporal: float,
    # State in:
    positions: wp.array(dtype=wp.vec3),
    # Out:
    forces: wp.array(dtype=wp.vec3),
):
    """Eq. 6: k * (t - t') along the time axis, back toward the slice's own time."""
    v = wp.tid() + offset
    dt = slice_rest_t[vertex_slice[v]] - positions[v][2]
    forces[v] = forces[v] + wp.vec3(0.0, 0.0, k_temporal * dt)


def collision_grid_arguments(work: Workspace) -> list:
    """The collision grid and neighbour lists as both collision kernels read them (after positions)."""
    grid, lists = work.grid, work.neighbours
    return [
        grid.sorted_frames,
        grid.sorted_normals,
        grid.segment_start,
        grid.segment_end,
        grid.segment_point,
        grid.segment_weight,
        grid.segment_element,
        grid.segment_lo,
        grid.segment_hi,
        grid.cell_start,
        lists.list_begin,
        lists.resolved,
        lists.resolved_count,
    ]


def vertex_collision_arguments(model: Model, state: State, work: Workspace) -> tuple[list, list]:
    """`vertex_collision_kernel`'s inputs (after its offset) and outputs, for this step's grid and lists."""
    o, grid = model.options, work.grid
    inputs = [
        model.vertex_element,
        model.boundary_vertices,
        grid.origin,
        grid.inv_cell,
        grid.dims,
        work.neighbours.element_bits,
        o.k_repulsion,
        o.repulsion_softness,
        o.k_penetration,
        state.positions,
        *collision_grid_arguments(work),
    ]
    outputs = [work.forces, work.vertex_gap, work.vertex_overlap, work.vertex_inside_element, work.vertex_clear]
    return inputs, outputs


def probe_collision_arguments(model: Model, state: State, work: Workspace) -> tuple[list, list]:
    """`probe_collision_kernel`'s inputs (after its offset) and outputs, for this step's grid and lists."""
    grid = work.grid
    inputs = [
        model.vertex_element,
        model.probe_a,
        model.probe_b,
        model.probe_w,
        grid.origin,
        grid.inv_cell,
        grid.dims,
        work.neighbours.element_bits,
        model.options.k_penetration,
        state.positions,
        work.vertex_clear,
        *collision_grid_arguments(work),
    ]
    return inputs, [work.probe_force, work.probe_overlap]


def eval_collision_forces(model: Model, state: State, work: Workspace) -> None:
    """Repulsion, penetration and overlap flags for slice vertices, then for probes (which read
    the vertices' clear radii); run after `eval_boundary_forces`, whose outside flags the probes'
    add to."""
    work.grid.build(state.positions, model.envelope, model.envelope_element)
    work.neighbours.update(model, state.positions, work.grid)
    inputs, outputs = vertex_collision_arguments(model, state, work)
    work.launcher.launch(
        vertex_collision_kernel,
        model.boundary_vertices.shape[0],
        inputs=inputs,
        outputs=outputs,
        device=model.device,
        min_split_dim=SplitFrom.SEARCH,
    )
    probes = model.probe_a.shape[0]
    if probes == 0:
        return
    inputs, outputs = probe_collision_arguments(model, state, work)
    work.launcher.launch(
        probe_collision_kernel,
        probes,
        inputs=inputs,
        outputs=outputs,
        device=model.device,
        min_split_dim=SplitFrom.HEAVY,
    )
    eval_probe_boundary_forces(model, state, work)
    work.launcher.launch(
        gather_probes_kernel,
        model.vertex_count,
        inputs=[
            model.probe_a,
            model.probe_w,
            model.vertex_probe_offsets,
            model.vertex_probes,
            work.probe_force,
            work.probe_overlap,
            work.probe_outside,
        ],
        outputs=[work.forces, work.vertex_overlap, work.vertex_outside],
        device=model.device,
    )


def eval_slice_centroids(model: Model, state: State, work: Workspace) -> None:
    """Every slice's centroid into work.slice_centroid, for the whole-slice push and the torsion
    forces (positions do not change while the forces are summed)."""
    work.launcher.launch(
        slice_centroid_kernel,
        model.slice_count,
        inputs=[model.slice_first_vertex, model.slice_vertex_count, state.positions],
        outputs=[work.slice_centroid],
        device=model.device,
        min_split_dim=SplitFrom.MEDIUM,
    )


def eval_escape_forces(model: Model, state: State, work: Workspace) -> None:
    """The whole-slice push out of another element (`escape_kernel`); after the collision pass,
    whose inside flags it reads, and `eval_slice_centroids`. Nothing to push without guided
    elements."""
    if model.guided_elements.shape[0] == 0:
        return
    work.launcher.launch(
        escape_kernel,
        model.slice_count,
        inputs=[
            model.slice_first_vertex,
            model.slice_vertex_count,
            model.slice_boundary_count,
            model.slice_element,
            model.element_first_slice,
            model.element_slice_count,
            model.guided_elements,
            model.options.k_penetration,
            ESCAPE_SHARE,
            state.positions,
            work.vertex_inside_element,
            work.slice_centroid,
        ],
        outputs=[work.forces],
        device=model.device,
    )


def eval_overlap_forces(model: Model, state: State, work: Workspace) -> None:
    work.launcher.launch(
        overlap_kernel,
        model.vertex_count,
        inputs=[
            model.slice_triangles,
            model.vertex_triangle_offsets,
            model.vertex_triangles,
            model.options.k_overlap,
            state.positions,
            work.vertex_overlap,
        ],
        outputs=[work.forces],
        device=model.device,
    )


def eval_spring_forces(model: Model, state: State, work: Workspace) -> None:
    o = model.options
    work.launcher.launch(
        spring_kernel,
        model.vertex_count,
        inputs=[
            model.reference,
            model.vertex_slice,
            model.slice_reference_centroid,
            model.spring_a,
            model.spring_b,
            model.spring_class,
            model.vertex_spring_offsets,
            model.vertex_springs,
            o.k_edge,
            o.k_edge_end,
            o.k_shear,
            o.k_negative_space,
            o.k_time,
            o.max_scale,
            state.positions,
            state.slice_scale,
        ],
        outputs=[work.forces],
        device=model.device,
        min_split_dim=SplitFrom.HEAVY,
    )


def eval_target_forces(model: Model, state: State, work: Workspace) -> None:
    work.launcher.launch(
        target_kernel,
        model.vertex_count,
        inputs=[model.vertex_target, model.target_points, model.options.k_target, state.positions],
        outputs=[work.forces],
        device=model.device,
    )


def eval_torsion_forces(model: Model, state: State, work: Workspace) -> None:
    """Run after `eval_slice_centroids`, whose centroids it reads."""
    work.launcher.launch(
        torsion_kernel,
        model.vertex_count,
        inputs=[
            model.reference,
            model.vertex_slice,
            model.slice_torsion,
            model.slice_reference_centroid,
            model.slice_field_angle,
            model.field_grid,
            model.field_lo,
            model.field_span,
            model.options.k_torsion,
            state.positions,
            work.slice_centroid,
        ],
        outputs=[work.forces],
        device=model.device,
        min_split_dim=SplitFrom.MEDIUM,
    )


def eval_time_torsion_forces(model: Model, state: State, work: Workspace) -> None:
    """Run after `eval_slice_centroids`, whose centroids it reads."""
    if model.options.k_time_torsion == 0.0:
        return
    work.launcher.launch(
        slice_turn_kernel,
        model.slice_count,
        inputs=[
            model.reference,
            model.slice_first_vertex,
            model.slice_vertex_count,
            model.slice_reference_centroid,
            state.positions,
            work.slice_centroid,
        ],
        outputs=[work.slice_turn],
        device=model.device,
        min_split_dim=SplitFrom.MEDIUM,
    )
    work.launcher.launch(
        time_torsion_kernel,
        model.vertex_count,
        inputs=[
            model.vertex_slice,
            model.slice_element,
            model.options.k_time_torsion,
            state.positions,
            work.slice_centroid,
            work.slice_turn,
        ],
        outputs=[work.forces],
        device=model.device,
        min_split_dim=SplitFrom.MEDIUM,
    )


def eval_temporal_forces(model: Model, state: State, work: Workspace) -> None:
    work.launcher.launch(
        temporal_kernel,
        model.vertex_count,
        inputs=[model.vertex_slice, model.slice_rest_t, model.options.k_temporal, state.positions],
        outputs=[work.forces],
        device=model.device,
    )


def eval_forces(model: Model, state: State, work: Workspace) -> None:
    """F_total of Eq. 7 into work.forces."""
    work.forces.zero_()
    eval_boundary_forces(model, state, work)  # first: the collision probes add their outside flags to it
    eval_collision_forces(model, state, work)
    eval_slice_centroids(model, state, work)
    eval_escape_forces(model, state, work)
    eval_overlap_forces(model, state, work)
    eval_spring_forces(model, state, work)
    eval_target_forces(model, state, work)
    eval_torsion_forces(model, state, work)
    eval_time_torsion_forces(model, state, work)
    eval_temporal_forces(model, state, work)
