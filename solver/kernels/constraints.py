"""Integration, the hard slice constraints of Sect. 5.2, and growth (Sect. 5.3), as Warp kernels.

Kernel parameters are grouped as in solver.kernels.forces: `# Model:`, `# State in:`, `# Out:`.
"""

from __future__ import annotations

import warp as wp

from solver.kernels.forces import ESCAPE_SHARE, share_inside, slice_centroid_kernel
from solver.kernels.launch import SplitFrom
from solver.kernels.workspace import Workspace
from solver.types import NO_NEIGHBOUR, Model, SliceKind, State


@wp.kernel
def integrate_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    dt: float,
    velocity_cap: float,
    # State in:
    forces: wp.array(dtype=wp.vec3),
    # Out:
    positions: wp.array(dtype=wp.vec3),
    velocities: wp.array(dtype=wp.vec3),
):
    """Explicit Euler with unit mass, velocities capped to dissipate energy (Sect. 5)."""
    v = wp.tid() + offset
    vel = velocities[v] + dt * forces[v]
    speed = wp.length(vel)
    if speed > velocity_cap:
        vel = vel * (velocity_cap / speed)
    velocities[v] = vel
    positions[v] = positions[v] + dt * vel


@wp.kernel
def slice_time_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    slice_first_vertex: wp.array(dtype=wp.int32),
    slice_vertex_count: wp.array(dtype=wp.int32),
    slice_kind: wp.array(dtype=wp.int32),
    t_end: float,
    # Out:
    positions: wp.array(dtype=wp.vec3),
    velocities: wp.array(dtype=wp.vec3),
):
    """End-to-end (first slice at t = 0, last at t = 1) and simultaneity (inner slices flat at their mean t).

    Velocities are projected the same way: otherwise the t components the constraint keeps
    undoing pile up to the velocity cap and leave no room for motion in x and y.
    """
    s = wp.tid() + offset
    first = slice_first_vertex[s]
    n = slice_vertex_count[s]
    kind = slice_kind[s]
    t = float(0.0)
    vt = float(0.0)
    if kind == SliceKind.LAST:
        t = t_end
    elif kind != SliceKind.FIRST:
        total = float(0.0)
        total_v = float(0.0)
        for k in range(n):
            total += positions[first + k][2]
            total_v += velocities[first + k][2]
        t = total / float(n)
        vt = total_v / float(n)
    for k in range(n):
        x = positions[first + k]
        positions[first + k] = wp.vec3(x[0], x[1], t)
        v = velocities[first + k]
        velocities[first + k] = wp.vec3(v[0], v[1], vt)


@wp.kernel
def loop_kernel(
    # Model:
    loop_a: wp.array(dtype=wp.int32),
    loop_b: wp.array(dtype=wp.int32),
    # Out:
    positions: wp.array(dtype=wp.vec3),
    velocities: wp.array(dtype=wp.vec3),
):
    """Loop constraint: a t = 1 vertex and its t = 0 partner both move to their xy midpoint, keeping their t;
    their xy velocities are averaged too, so the pair moves as one point."""
    i = wp.tid()
    a = loop_a[i]
    b = loop_b[i]
    pa = positions[a]
    pb = positions[b]
    positions[a] = wp.vec3(0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1]), pa[2])
    positions[b] = wp.vec3(0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1]), pb[2])
    va = velocities[a]
    vb = velocities[b]
    velocities[a] = wp.vec3(0.5 * (va[0] + vb[0]), 0.5 * (va[1] + vb[1]), va[2])
    velocities[b] = wp.vec3(0.5 * (va[0] + vb[0]), 0.5 * (va[1] + vb[1]), vb[2])


# Gauss-Seidel sweeps of the drift limit a step, alternately forward and back along t: one Jacobi
# pass only halves the excess of a run of jumps, and four sweeps bring the inner pairs close to the
# limit (the loop constraint, which runs after and averages an element's first and last slices,
# leaves its end pairs a little further; tests/e2e/test_solver.py bounds both).
DRIFT_SWEEPS = wp.constant(4)


@wp.kernel
def slice_drift_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    element_first_slice: wp.array(dtype=wp.int32),
    element_slice_count: wp.array(dtype=wp.int32),
    slice_reference_centroid: wp.array(dtype=wp.vec2),
    max_drift: float,
    # State in:
    slice_centroid: wp.array(dtype=wp.vec2),
    # Out: each slice's offset from its scripted path as the sweeps leave it, and its move
    slice_drift: wp.array(dtype=wp.vec2),
    slice_shift: wp.array(dtype=wp.vec2),
):
    """The drift limit of one element: how far each of its slices moves so that its offset from
    its scripted path differs from its neighbours' in time by at most max_drift. A pair over the
    limit splits the excess, each side moving half of it toward the other."""
    e = wp.tid() + offset
    first = element_first_slice[e]
    n = element_slice_count[e]
    for k in range(n):
        slice_drift[first + k] = slice_centroid[first + k] - slice_reference_centroid[first + k]
        slice_shift[first + k] = wp.vec2(0.0)
    for sweep in range(DRIFT_SWEEPS):
        for j in range(n - 1):
            k = j
            if sweep % 2 == 1:
                k = n - 2 - j
            a = first + k
            apart = slice_drift[a + 1] - slice_drift[a]
            d = wp.length(apart)
            if d > max_drift:
                move = (0.5 * (d - max_drift) / d) * apart
                slice_drift[a] = slice_drift[a] + move
                slice_drift[a + 1] = slice_drift[a + 1] - move
                slice_shift[a] = slice_shift[a] + move
                slice_shift[a + 1] = slice_shift[a + 1] - move


@wp.kernel
def slice_shift_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    vertex_slice: wp.array(dtype=wp.int32),
    # State in:
    slice_shift: wp.array(dtype=wp.vec2),
    # Out:
    positions: wp.array(dtype=wp.vec3),
):
    v = wp.tid() + offset
    shift = slice_shift[vertex_slice[v]]
    x = positions[v]
    positions[v] = wp.vec3(x[0] + shift[0], x[1] + shift[1], x[2])


@wp.kernel
def mirror_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    axis: int,
    cut: float,
    # Out:
    positions: wp.array(dtype=wp.vec3),
):
    """With mirror symmetry no vertex crosses the mirror line: the reflected half then cannot overlap."""
    v = wp.tid() + offset
    x = positions[v]
    if x[axis] > cut:
        x[axis] = cut
        positions[v] = x


@wp.kernel
def element_min_scale_kernel(
    # Model:
    element_first_slice: wp.array(dtype=wp.int32),
    element_slice_count: wp.array(dtype=wp.int32),
    # State in:
    slice_scale: wp.array(dtype=wp.float32),
    # Out:
    element_min_scale: wp.array(dtype=wp.float32),
):
    e = wp.tid()
    first = element_first_slice[e]
    smallest = slice_scale[first]
    for k in range(1, element_slice_count[e]):
        smallest = wp.min(smallest, slice_scale[first + k])
    element_min_scale[e] = smallest


@wp.func
def growth_cap(
    s: int,
    slice_element: wp.array(dtype=wp.int32),
    element_min_scale: wp.array(dtype=wp.float32),
    growth_spread: float,
    max_scale: float,
) -> float:
    """The largest g slice s may grow to now: its element's smallest g plus the allowed spread."""
    return wp.min(element_min_scale[slice_element[s]] * (1.0 + growth_spread), max_scale)


@wp.func
def crowd_scale(element_guided: wp.array(dtype=wp.int32), element_min_scale: wp.array(dtype=wp.float32)) -> float:
    """The mean over the unguided elements of their smallest g, in element order; -1 with none."""
    total = float(0.0)
    counted = int(0)
    for e in range(element_min_scale.shape[0]):
        if element_guided[e] == 0:
            total += element_min_scale[e]
            counted += 1
    if counted == 0:
        return -1.0
    return total / float(counted)


@wp.func
def deep_overlap(
    s: int,
    slice_first_vertex: wp.array(dtype=wp.int32),
    slice_boundary_count: wp.array(dtype=wp.int32),
    slice_element: wp.array(dtype=wp.int32),
    element_first_slice: wp.array(dtype=wp.int32),
    element_slice_count: wp.array(dtype=wp.int32),
    vertex_inside_element: wp.array(dtype=wp.int32),
    min_share: float,
) -> int:
    """1 where `min_share` or more of the outline of another element's slice of the same index lies
    inside slice s's element: s has grown round it."""
    own = slice_element[s]
    index = s - element_first_slice[own]
    for e in range(element_first_slice.shape[0]):
        if e == own or index >= element_slice_count[e]:
            continue
        o = element_first_slice[e] + index
        if share_inside(vertex_inside_element, slice_first_vertex[o], slice_boundary_count[o], own) >= min_share:
            return 1
    return 0


@wp.kernel
def growth_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    slice_first_vertex: wp.array(dtype=wp.int32),
    slice_vertex_count: wp.array(dtype=wp.int32),
    slice_boundary_count: wp.array(dtype=wp.int32),
    slice_element: wp.array(dtype=wp.int32),
    slice_grows: wp.array(dtype=wp.int32),
    element_first_slice: wp.array(dtype=wp.int32),
    element_slice_count: wp.array(dtype=wp.int32),
    element_guided: wp.array(dtype=wp.int32),
    growth_step: float,
    growth_threshold: float,
    growth_spread: float,
    max_scale: float,
    min_share: float,
    # State in:
    element_min_scale: wp.array(dtype=wp.float32),
    vertex_inside_element: wp.array(dtype=wp.int32),
    vertex_gap: wp.array(dtype=wp.float32),
    vertex_overlap: wp.array(dtype=wp.int32),
    vertex_outside: wp.array(dtype=wp.int32),
    # Out:
    slice_scale: wp.array(dtype=wp.float32),
    slice_gap: wp.array(dtype=wp.float32),
):
    """A slice grows while none of its vertices overlaps and its closest gap exceeds the threshold,
    up to `growth_cap`.

    A vertex outside the container counts as an overlap with the container: the paper pauses growth
    only on element overlaps, and then a slice pressed against the wall keeps growing through it
    until the boundary force balances its springs, poking out of the container. Such a slice is
    also touching, so its gap is zero for the stop criterion.

    The cap couples growth along the tube: each slice growing on its own (the paper) lets slices
    with room swell while their neighbours in time are held back, and the element pulses in size
    over the loop.

    A guided element's slice grows with the crowd instead: by the step up to the crowd's mean
    smallest g (`crowd_scale`) and the cap, whatever its gaps and its own overlaps, pausing only
    while another element lies deep in it (`deep_overlap`, the share at which the right-of-way
    push starts); it counts as touching for the stop criterion. It has
    right of way (solver.kernels.forces.escape_kernel) and the crowd makes way; paused by every
    overlap (its tube crossing the crowd between slices, which is what the crowd has to clear), it
    stayed near its initial size and, thinner than it moves in a slice, passed through the crowd
    (benchmarks/results/guided_growth.md); grown on its gaps alone, a lone beam whose way the crowd
    clears outgrew everything; grown without the deep pause, a large guided element swallowed an
    element it had pinned against the wall. Its guide's scales set its size relative to the crowd."""
    s = wp.tid() + offset
    first = slice_first_vertex[s]
    if element_guided[slice_element[s]] != 0 and slice_grows[s] != 0:
        crowd = crowd_scale(element_guided, element_min_scale)
        if crowd > 0.0:
            slice_gap[s] = 0.0
            deep = deep_overlap(
                s,
                slice_first_vertex,
                slice_boundary_count,
                slice_element,
                element_first_slice,
                element_slice_count,
                vertex_inside_element,
                min_share,
            )
            if deep == 0:
                cap = wp.min(growth_cap(s, slice_element, element_min_scale, growth_spread, max_scale), crowd)
                slice_scale[s] = wp.max(slice_scale[s], wp.min(slice_scale[s] + growth_step, cap))
            return
    gap = float(NO_NEIGHBOUR)
    overlapping = int(0)
    for k in range(slice_vertex_count[s]):
        gap = wp.min(gap, vertex_gap[first + k])
        overlapping = overlapping | vertex_overlap[first + k]
        if vertex_outside[first + k] != 0:
            overlapping = 1
            gap = 0.0
    slice_gap[s] = gap
    if overlapping == 0 and gap > growth_threshold and slice_grows[s] != 0:
        cap = growth_cap(s, slice_element, element_min_scale, growth_spread, max_scale)
        slice_scale[s] = wp.max(slice_scale[s], wp.min(slice_scale[s] + growth_step, cap))


@wp.kernel
def loop_growth_kernel(
    # Model:
    loop_slice_a: wp.array(dtype=wp.int32),
    loop_slice_b: wp.array(dtype=wp.int32),
    # Out:
    slice_scale: wp.array(dtype=wp.float32),
    slice_gap: wp.array(dtype=wp.float32),
):
    """A t = 1 slice and the t = 0 slice the loop constraint ties it to are one frame: they keep one
    g, the smaller (so they grow only when both may), and one gap, the smaller. Grown apart, the pair
    would be pulled to one place with two rest sizes, and the larger would bulge out of its frame."""
    i = wp.tid()
    a = loop_slice_a[i]
    b = loop_slice_b[i]
    g = wp.min(slice_scale[a], slice_scale[b])
    gap = wp.min(slice_gap[a], slice_gap[b])
    slice_scale[a] = g
    slice_scale[b] = g
    slice_gap[a] = gap
    slice_gap[b] = gap


@wp.kernel
def progress_kernel(
    # Model:
    max_scale: float,
    stop_distance: float,
    slice_grows: wp.array(dtype=wp.int32),
    slice_element: wp.array(dtype=wp.int32),
    element_guided: wp.array(dtype=wp.int32),
    # State in:
    slice_scale: wp.array(dtype=wp.float32),
    slice_gap: wp.array(dtype=wp.float32),
    velocities: wp.array(dtype=wp.vec3),
    positions: wp.array(dtype=wp.vec3),
    # Out:
    figures: wp.array(dtype=wp.float32),
):
    """The few numbers the host reads: min, mean g; largest gap among slices still growing;
    how many slices are still free to grow; and whether any velocity or position is not finite.
    A slice held at its growth cap with room around it counts as free: its element's tightest
    slice may still be pushed clear and let the whole element grow on. Slices that keep their
    size (slice_grows 0) are left out: the figures are those of the slices that grow. So are a
    guided element's where there is a crowd: they follow the crowd's growth (`growth_kernel`), and
    the pack stops on the crowd's."""
    crowd = int(0)
    for e in range(element_guided.shape[0]):
        if element_guided[e] == 0:
            crowd = 1
    total = float(0.0)
    smallest = float(NO_NEIGHBOUR)
    widest = float(0.0)
    open_slices = int(0)
    n = int(0)
    for s in range(slice_scale.shape[0]):
        if slice_grows[s] == 0 or (crowd == 1 and element_guided[slice_element[s]] != 0):
            continue
        n += 1
        g = slice_scale[s]
        total += g
        smallest = wp.min(smallest, g)
        if g < max_scale:
            widest = wp.max(widest, slice_gap[s])
            if slice_gap[s] >= stop_distance:
                open_slices += 1
    bad = int(0)
    for v in range(velocities.shape[0]):
        x = velocities[v]
        p = positions[v]
        if not (wp.isfinite(x[0]) and wp.isfinite(x[1]) and wp.isfinite(x[2])):
            bad = 1
        if not (wp.isfinite(p[0]) and wp.isfinite(p[1]) and wp.isfinite(p[2])):
            bad = 1
    figures[0] = smallest
    figures[1] = total / float(wp.max(n, 1))
    figures[2] = widest
    figures[3] = float(open_slices)
    figures[4] = float(bad)


def integrate(model: Model, state: State, work: Workspace, dt: float) -> None:
    work.launcher.launch(
        integrate_kernel,
        model.vertex_count,
        inputs=[dt, model.options.velocity_cap, work.forces],
        outputs=[state.positions, state.velocities],
        device=model.device,
    )


def apply_slice_constraints(model: Model, state: State, work: Workspace) -> None:
    """Split: a slice writes only its own vertices, a vertex only itself. The loop pairs stay one
    launch: few, and each thread writes its partner's vertex as well as its own. The loop goes
    last, so that a packing's first and last slices leave every step as one."""
    launcher = work.launcher
    launcher.launch(
        slice_time_kernel,
        model.slice_count,
        inputs=[model.slice_first_vertex, model.slice_vertex_count, model.slice_kind, model.time_extent],
        outputs=[state.positions, state.velocities],
        device=model.device,
        min_split_dim=SplitFrom.MEDIUM,
    )
    if model.mirror_axis >= 0:
        launcher.launch(
            mirror_kernel,
            model.vertex_count,
            inputs=[model.mirror_axis, model.mirror_cut],
            outputs=[state.positions],
            device=model.device,
        )
    limit_slice_drift(model, state, work)
    if model.loop_a.shape[0] > 0:
        launcher.launch_whole(
            loop_kernel,
            model.loop_a.shape[0],
            inputs=[model.loop_a, model.loop_b],
            outputs=[state.positions, state.velocities],
            device=model.device,
        )


def limit_slice_drift(model: Model, state: State, work: Workspace) -> None:
    """The drift limit between neighbouring slices in time (model.slice_drift_limit > 0), before the
    loop constraint. Split by element: an element writes only its own slices and then its own vertices."""
    if model.slice_drift_limit <= 0.0:
        return
    work.launcher.launch(
        slice_centroid_kernel,
        model.slice_count,
        inputs=[model.slice_first_vertex, model.slice_vertex_count, state.positions],
        outputs=[work.slice_centroid],
        device=model.device,
        min_split_dim=SplitFrom.MEDIUM,
    )
    work.launcher.launch(
        slice_drift_kernel,
        model.element_count,
        inputs=[
            model.element_first_slice,
            model.element_slice_count,
            model.slice_reference_centroid,
            model.slice_drift_limit,
            work.slice_centroid,
        ],
        outputs=[work.slice_drift, work.slice_shift],
        device=model.device,
        min_split_dim=SplitFrom.MEDIUM,
    )
    work.launcher.launch(
        slice_shift_kernel,
        model.vertex_count,
        inputs=[model.vertex_slice, work.slice_shift],
        outputs=[state.positions],
        device=model.device,
    )


def update_element_min_scale(model: Model, state: State, work: Workspace) -> None:
    work.launcher.launch_whole(
        element_min_scale_kernel,
        model.element_count,
        inputs=[model.element_first_slice, model.element_slice_count, state.slice_scale],
        outputs=[work.element_min_scale],
        device=model.device,
    )


def grow(model: Model, state: State, work: Workspace, slice_gap: wp.array, dt: float) -> None:
    """The element minimum (a reduction over an element's slices, in slice order) and the loop pairs
    stay single launches; growth itself is per slice, each writing only its own g and gap."""
    o = model.options
    update_element_min_scale(model, state, work)
    work.launcher.launch(
        growth_kernel,
        model.slice_count,
        inputs=[
            model.slice_first_vertex,
            model.slice_vertex_count,
            model.slice_boundary_count,
            model.slice_element,
            model.slice_grows,
            model.element_first_slice,
            model.element_slice_count,
            model.element_guided,
            o.growth_rate * dt,
            o.growth_threshold,
            o.growth_spread,
            o.max_scale,
            ESCAPE_SHARE,
            work.element_min_scale,
            work.vertex_inside_element,
            work.vertex_gap,
            work.vertex_overlap,
            work.vertex_outside,
        ],
        outputs=[state.slice_scale, slice_gap],
        device=model.device,
        min_split_dim=SplitFrom.MEDIUM,
    )
    if model.loop_slice_a.shape[0] > 0:
        work.launcher.launch_whole(
            loop_growth_kernel,
            model.loop_slice_a.shape[0],
            inputs=[model.loop_slice_a, model.loop_slice_b],
            outputs=[state.slice_scale, slice_gap],
            device=model.device,
        )


def progress_figures(model: Model, state: State, slice_gap: wp.array, figures: wp.array) -> None:
    o = model.options
    wp.launch(
        progress_kernel,
        dim=1,
        inputs=[
            o.max_scale,
            o.stop_distance,
            model.slice_grows,
            model.slice_element,
            model.element_guided,
            state.slice_scale,
            slice_gap,
            state.velocities,
            state.positions,
        ],
        outputs=[figures],
        device=model.device,
    )
