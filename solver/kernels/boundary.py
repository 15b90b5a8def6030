"""The boundary force of paper Eq. 4: a vertex or time-edge probe outside the container is pulled
to the closest boundary point and flagged (its slice pauses growth, solver.kernels.constraints).

The container's edges are kept at K keys (K = 1: static) and tested at each point's own time:
the point's z (box units, the slices' t * time_extent) picks the two keys around it, as
apak_scene.scene.ContainerKeys.weights does, and every edge's ends blend linearly between them;
one key is used as it is, so a static pack computes what it did with edges of its own. The
container is also a hard wall (`contain`). Launches go through the
Workspace's launcher (solver.kernels.launch), as in solver.kernels.forces.
"""

from __future__ import annotations

import warp as wp

from solver.kernels.launch import SplitFrom
from solver.kernels.workspace import Workspace
from solver.types import (
    AREA_EPSILON,
    CLEARANCE_CELL,
    CLEARANCE_ORIGIN,
    LENGTH_EPSILON,
    NO_NEIGHBOUR,
    REFLEX_MARGIN,
    Model,
    State,
)

# The largest margin a corner has (solver.model_build.container), for the kernels.
MOST_MARGIN = wp.constant(REFLEX_MARGIN)


@wp.func
def closest_on_segment(p: wp.vec2, a: wp.vec2, b: wp.vec2) -> wp.vec2:
    ab = b - a
    denom = wp.dot(ab, ab)
    t = float(0.0)
    if denom > 0.0:
        t = wp.clamp(wp.dot(p - a, ab) / denom, 0.0, 1.0)
    return a + t * ab


@wp.func
def keyed_point(points: wp.array(dtype=wp.vec2), k0: int, k1: int, w: float, count: int, i: int) -> wp.vec2:
    """Point i of `count` per key, blended from key k0 toward key k1 by w (exactly key k0 at w = 0)."""
    a = points[k0 * count + i]
    if w == 0.0:
        return a
    return (1.0 - w) * a + w * points[k1 * count + i]


@wp.func
def segments_pull(
    p: wp.vec2,
    container_a: wp.array(dtype=wp.vec2),
    container_b: wp.array(dtype=wp.vec2),
    k0: int,
    k1: int,
    w: float,
    count: int,
    k_boundary: float,
):
    """Eq. 4 against the container's `count` edges blended between keys k0 and k1: k times the way to
    the closest boundary point when p is outside (even crossings to its right), and 1; else zero and 0."""
    crossings = int(0)
    best = float(NO_NEIGHBOUR)
    closest = p
    for i in range(count):
        a = keyed_point(container_a, k0, k1, w, count, i)
        b = keyed_point(container_b, k0, k1, w, count, i)
        if (a[1] > p[1]) != (b[1] > p[1]):
            x_cross = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
            if p[0] < x_cross:
                crossings += 1
        q = closest_on_segment(p, a, b)
        d = wp.length_sq(p - q)
        if d < best:
            best = d
            closest = q
    if crossings % 2 == 1:
        return wp.vec2(0.0), int(0)
    return k_boundary * (closest - p), int(1)


@wp.func
def container_keys_at(z: float, key_t: wp.array(dtype=wp.float32), period: float, periodic: int):
    """The two keys of an animated container that bound time z (box units) and the blend toward the
    second, as apak_scene.scene.ContainerKeys.weights: looping keys run on from the last to the first
    at its time + period; keys that do not loop hold the first before it and the last after it."""
    count = key_t.shape[0]
    if count == 1:  # a static container: its one key, exactly
        return 0, 0, 0.0
    if periodic != 0:
        t = z - period * wp.floor(z / period)
        after = int(0)  # keys at or before t: the keys are sorted
        for k in range(count):
            if key_t[k] <= t:
                after = k + 1
        k0 = (after - 1 + count) % count
        k1 = after % count
        t0 = key_t[k0]
        if t < t0:
            t0 = t0 - period
        t1 = key_t[k1]
        if t1 <= t0:
            t1 = t1 + period
        return k0, k1, (t - t0) / (t1 - t0)
    if z <= key_t[0]:
        return 0, 0, 0.0
    if z >= key_t[count - 1]:
        return count - 1, count - 1, 0.0
    after = int(1)
    for k in range(count):
        if key_t[k] <= z:
            after = k + 1
    return after - 1, after, (z - key_t[after - 1]) / (key_t[after] - key_t[after - 1])


@wp.func
def cell_clearance(
    p: wp.vec2, interval: int, clearance: wp.array2d(dtype=wp.float32), clearance_origin: wp.vec2, clearance_cell: float
) -> float:
    """How far p's clearance cell lies inside the container over key interval `interval` (<= 0 where
    it is not, or off the grid)."""
    n = clearance.shape[1]
    gx = int(wp.floor((p[0] - clearance_origin[0]) / clearance_cell))
    gy = int(wp.floor((p[1] - clearance_origin[1]) / clearance_cell))
    if gx >= 0 and gy >= 0 and gx < n and gy < n:
        return clearance[interval * n + gx, gy]
    return -1.0


@wp.func
def container_pull(
    x: wp.vec3,
    container_a: wp.array(dtype=wp.vec2),
    container_b: wp.array(dtype=wp.vec2),
    key_t: wp.array(dtype=wp.float32),
    period: float,
    periodic: int,
    clearance: wp.array2d(dtype=wp.float32),
    clearance_origin: wp.vec2,
    clearance_cell: float,
    k_boundary: float,
):
    """Eq. 4 at spacetime point x, against the container at x's own time: k times the way to the
    closest boundary point when x is outside the container (or inside a hole), and 1 for outside;
    zero and 0 inside. The edges blend between the two keys around x (a static container's one key
    is used as it is). `clearance` stacks one grid per key interval (n rows each): how far each
    whole cell is inside over the interval (<= 0 where it is not), so most points are settled by
    one look-up (solver.model_build.container)."""
    k0, k1, w = container_keys_at(x[2], key_t, period, periodic)
    p = wp.vec2(x[0], x[1])
    if cell_clearance(p, k0, clearance, clearance_origin, clearance_cell) > 0.0:
        return wp.vec2(0.0), int(0)
    return segments_pull(p, container_a, container_b, k0, k1, w, container_a.shape[0] // key_t.shape[0], k_boundary)


@wp.kernel
def boundary_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    container_a: wp.array(dtype=wp.vec2),
    container_b: wp.array(dtype=wp.vec2),
    key_t: wp.array(dtype=wp.float32),
    period: float,
    periodic: int,
    clearance: wp.array2d(dtype=wp.float32),
    clearance_origin: wp.vec2,
    clearance_cell: float,
    k_boundary: float,
    # State in:
    positions: wp.array(dtype=wp.vec3),
    # Out:
    forces: wp.array(dtype=wp.vec3),
    vertex_outside: wp.array(dtype=wp.int32),
):
    """Eq. 4: a vertex outside the container (or inside a hole) at its own time moves toward the
    closest boundary point, and is flagged: its slice pauses growth, as it would on an overlap
    (solver.kernels.constraints.growth_kernel)."""
    v = wp.tid() + offset
    x = positions[v]
    pull, outside = container_pull(
        x, container_a, container_b, key_t, period, periodic, clearance, clearance_origin, clearance_cell, k_boundary
    )
    vertex_outside[v] = outside
    forces[v] = forces[v] + wp.vec3(pull[0], pull[1], 0.0)


@wp.kernel
def probe_boundary_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    probe_a: wp.array(dtype=wp.int32),
    probe_b: wp.array(dtype=wp.int32),
    probe_w: wp.array(dtype=wp.float32),
    container_a: wp.array(dtype=wp.vec2),
    container_b: wp.array(dtype=wp.vec2),
    key_t: wp.array(dtype=wp.float32),
    period: float,
    periodic: int,
    clearance: wp.array2d(dtype=wp.float32),
    clearance_origin: wp.vec2,
    clearance_cell: float,
    k_boundary: float,
    # State in:
    positions: wp.array(dtype=wp.vec3),
    # Out:
    probe_force: wp.array(dtype=wp.vec3),
    probe_outside: wp.array(dtype=wp.int32),
):
    """Eq. 4 for the time-edge probes, at each probe's own time: in a container that is not convex,
    or one that moves, a tube can leave it between two slices whose vertices are all inside."""
    j = wp.tid() + offset
    w = probe_w[j]
    x = (1.0 - w) * positions[probe_a[j]] + w * positions[probe_b[j]]
    pull, outside = container_pull(
        x, container_a, container_b, key_t, period, periodic, clearance, clearance_origin, clearance_cell, k_boundary
    )
    probe_outside[j] = outside
    probe_force[j] = probe_force[j] + wp.vec3(pull[0], pull[1], 0.0)


@wp.func
def corner_depth(c: wp.vec2, a: wp.vec2, b: wp.vec2, margin: float) -> float:
    """How far container corner c lies on the element's side of its edge a -> b (the element on the
    edge's left), plus `margin`, where c is over the edge and that is more than 0 and less than the
    edge's length: the edge cuts the corner off the container, or passes within `margin` of it.
    Zero where c is not there."""
    e = b - a
    length_sq = wp.dot(e, e)
    if length_sq < AREA_EPSILON:
        return 0.0
    s = wp.dot(c - a, e) / length_sq
    if s <= 0.0 or s >= 1.0:
        return 0.0
    length = wp.sqrt(length_sq)
    depth = wp.dot(c - a, wp.vec2(-e[1], e[0]) / length) + margin
    if depth <= 0.0 or depth >= length:
        return 0.0
    return depth


@wp.func
def corner_share(c: wp.vec2, a: wp.vec2, b: wp.vec2, at_a: int, depth: float) -> wp.vec2:
    """How far end a (at_a = 1) or b of the element edge a -> b must move for the edge to pass its
    margin clear of corner c, `depth` (`corner_depth`, margin included) in front of it: the
    least-norm move of the ends that carries the edge's point over c that far inward."""
    if depth == 0.0:
        return wp.vec2(0.0)
    e = b - a
    s = wp.dot(c - a, e) / wp.dot(e, e)
    weight = s
    if at_a == 1:
        weight = 1.0 - s
    inward = wp.vec2(-e[1], e[0]) / wp.length(e)
    return inward * (depth * weight / ((1.0 - s) * (1.0 - s) + s * s))


@wp.func
def ring_point(positions: wp.array(dtype=wp.vec3), first: int, count: int, k: int) -> wp.vec2:
    """Vertex k (modulo count) of the closed ring of `count` vertices from `first`, in x and y."""
    x = positions[first + k % count]
    return wp.vec2(x[0], x[1])


@wp.func
def crosses_right_of(c: wp.vec2, a: wp.vec2, b: wp.vec2) -> int:
    """1 where edge a -> b crosses the ray from c to +x (the even-odd test's count), else 0."""
    if (a[1] > c[1]) != (b[1] > c[1]):
        if c[0] < a[0] + (c[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]):
            return 1
    return 0


@wp.func
def ring_nearest(c: wp.vec2, positions: wp.array(dtype=wp.vec3), first: int, count: int):
    """Whether c lies inside the closed ring of `count` vertices from `first` (1; even crossings to
    its right: 0), and the least depth of c in front of one of its edges (`corner_depth`, no margin):
    the edge c came in through."""
    crossings = int(0)
    nearest = float(NO_NEIGHBOUR)
    for k in range(count):
        a = ring_point(positions, first, count, k)
        b = ring_point(positions, first, count, k + 1)
        crossings += crosses_right_of(c, a, b)
        depth = corner_depth(c, a, b, 0.0)
        if depth > 0.0:
            nearest = wp.min(nearest, depth)
    return crossings % 2, nearest


@wp.func
def corner_is_over(depth: float, margin: float, inside: int, nearest: float) -> int:
    """Whether an edge `depth` in front of a corner (negative: the corner is outside the edge; the
    margin left out) is the one to push off it: the corner outside the outline, or inside it with
    this edge the one it is least deep in front of (to round-off)."""
    if depth <= -margin:
        return 0
    if depth <= 0.0:
        return int(inside == 0)
    return int(inside == 1 and depth <= nearest + 1.0e-3)


@wp.kernel
def corner_push_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    boundary_vertices: wp.array(dtype=wp.int32),
    boundary_prev: wp.array(dtype=wp.int32),
    boundary_next: wp.array(dtype=wp.int32),
    vertex_slice: wp.array(dtype=wp.int32),
    slice_first_vertex: wp.array(dtype=wp.int32),
    slice_boundary_count: wp.array(dtype=wp.int32),
    container_corners: wp.array(dtype=wp.vec2),
    container_corner_margin: wp.array(dtype=wp.float32),
    key_t: wp.array(dtype=wp.float32),
    period: float,
    periodic: int,
    clearance: wp.array2d(dtype=wp.float32),
    clearance_origin: wp.vec2,
    clearance_cell: float,
    # State in:
    positions: wp.array(dtype=wp.vec3),
    # Out:
    corner_push: wp.array(dtype=wp.vec2),
):
    """Boundary vertex i's move off the container's outline points, from its two boundary edges:
    the boundary force holds vertices inside, but an edge between two of them can still pass over
    outline points that jut into the element (the lobes beside the heart's cusp), and keeps a
    reflex corner's margin clear. Read here, applied in contain_kernel, so no index reads a
    position another index writes."""
    i = wp.tid() + offset
    v = boundary_vertices[i]
    x = positions[v]
    p = wp.vec2(x[0], x[1])
    before = wp.vec2(positions[boundary_prev[i]][0], positions[boundary_prev[i]][1])
    after = wp.vec2(positions[boundary_next[i]][0], positions[boundary_next[i]][1])
    k0, k1, w = container_keys_at(x[2], key_t, period, periodic)
    push = wp.vec2(0.0)
    # A corner an edge of v cuts off lies within 1.5 edge lengths and the margin of v (over the edge,
    # less than its length deep): a vertex deeper inside than that, most of them, has none to test.
    reach = 1.5 * wp.max(wp.length(after - p), wp.length(p - before)) + MOST_MARGIN
    if cell_clearance(p, k0, clearance, clearance_origin, clearance_cell) > reach:
        corner_push[v] = push
        return
    count = container_corners.shape[0] // key_t.shape[0]
    s = vertex_slice[v]
    for r in range(count):
        c = keyed_point(container_corners, k0, k1, w, count, r)
        margin = container_corner_margin[r]
        ahead = corner_depth(c, p, after, margin)
        behind = corner_depth(c, before, p, margin)
        if ahead == 0.0 and behind == 0.0:
            continue
        # An edge is pushed off a corner outside the outline that it passes within the margin of, or
        # off one inside the outline that it is the nearest edge to: in front of an edge of a thin
        # element a corner can lie beyond the element's far side, or nearer another of its edges.
        inside, nearest = ring_nearest(c, positions, slice_first_vertex[s], slice_boundary_count[s])
        if corner_is_over(ahead - margin, margin, inside, nearest):
            push += corner_share(c, p, after, 1, ahead)
        if corner_is_over(behind - margin, margin, inside, nearest):
            push += corner_share(c, before, p, 0, behind)
    corner_push[v] = push


@wp.func
def cross2(a: wp.vec2, b: wp.vec2) -> float:
    return a[0] * b[1] - a[1] * b[0]


@wp.func
def ring_exit(c: wp.vec2, d: wp.vec2, positions: wp.array(dtype=wp.vec3), first: int, count: int):
    """Whether c lies inside the closed ring of `count` vertices from `first` (1; even crossings to
    its right: 0), and how far c must go along unit direction d to leave it: the nearest crossing
    of the ray from c with an edge of the ring."""
    crossings = int(0)
    exit = float(NO_NEIGHBOUR)
    for k in range(count):
        a = ring_point(positions, first, count, k)
        b = ring_point(positions, first, count, k + 1)
        crossings += crosses_right_of(c, a, b)
        e = b - a
        denominator = cross2(d, e)
        if wp.abs(denominator) > AREA_EPSILON:
            t = cross2(a - c, e) / denominator
            u = cross2(a - c, d) / denominator
            if t > 0.0 and u >= 0.0 and u <= 1.0:
                exit = wp.min(exit, t)
    return crossings % 2, exit


@wp.func
def ring_contains(c: wp.vec2, positions: wp.array(dtype=wp.vec3), first: int, count: int) -> int:
    """1 where c lies inside the closed ring of `count` vertices from `first` (even-odd), else 0."""
    crossings = int(0)
    for k in range(count):
        crossings += crosses_right_of(
            c, ring_point(positions, first, count, k), ring_point(positions, first, count, k + 1)
        )
    return crossings % 2


@wp.func
def moves_off(c: wp.vec2, inward: wp.vec2, lo: wp.vec2, hi: wp.vec2) -> bool:
    """Whether container point c, looking into the room along `inward`, is one slices move off
    (its direction not zero) and lies within a slice's box lo..hi."""
    if c[0] <= lo[0] or c[1] <= lo[1] or c[0] >= hi[0] or c[1] >= hi[1]:
        return False
    return wp.length(inward) >= LENGTH_EPSILON


@wp.func
def clears_the_others(
    r: int,
    step: wp.vec2,
    container_corners: wp.array(dtype=wp.vec2),
    container_corner_inward: wp.array(dtype=wp.vec2),
    k0: int,
    k1: int,
    w: float,
    corners: int,
    positions: wp.array(dtype=wp.vec3),
    first: int,
    count: int,
    lo: wp.vec2,
    hi: wp.vec2,
) -> bool:
    """Whether the slice (box lo..hi), moved by `step`, holds none of the points it moves off but r."""
    for k in range(corners):
        other = keyed_point(container_corners, k0, k1, w, corners, k) - step
        inward = keyed_point(container_corner_inward, k0, k1, w, corners, k)
        if k != r and moves_off(other, inward, lo, hi):
            if ring_contains(other, positions, first, count) == 1:
                return False
    return True


@wp.kernel
def slice_corner_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    slice_first_vertex: wp.array(dtype=wp.int32),
    slice_boundary_count: wp.array(dtype=wp.int32),
    container_corners: wp.array(dtype=wp.vec2),
    container_corner_inward: wp.array(dtype=wp.vec2),
    key_t: wp.array(dtype=wp.float32),
    period: float,
    periodic: int,
    # State in:
    positions: wp.array(dtype=wp.vec3),
    # Out:
    slice_corner_move: wp.array(dtype=wp.vec2),
):
    """Slice s's move off the container's outline points that lie inside its outline, of those that
    slices move off (reflex corners and the sides of notches, solver.model_build.container
    .slice_move_inward): the whole slice, along one such point's inward bisector, as far as takes
    that point out of it and REFLEX_MARGIN clear. Such a point inside an element's
    outline is a place where the element crosses the wall though its vertices may all be inside:
    an edge spanning a notch above its corner, between two vertices the wall holds on the notch's
    two sides (a turning bee in the heart's notch, 1 % of it outside over eight frames), or an arm
    spanning the notch with its tip on the far side (a star over the heart's notch). Pushing an
    edge's ends off the point (corner_push_kernel) moves them outside, where the wall puts them
    back; moved whole, into the container, the slice leaves the notch. A hole's points are left
    out: an element wrapped part way round a round hole holds several of its points, each pointing
    another way, and moved off them step after step a snake in a ring was crushed to a seventeenth
    of its size. A guided slice moves too: the wall is hard and the guide is a spring, and a guide
    that leads its element over a notch would otherwise press it across (a penguin over the
    heart's cusp, 9 % of it outside)."""
    s = wp.tid() + offset
    first = slice_first_vertex[s]
    count = slice_boundary_count[s]
    k0, k1, w = container_keys_at(positions[first][2], key_t, period, periodic)
    lo = wp.vec2(positions[first][0], positions[first][1])
    hi = lo
    for k in range(1, count):
        x = positions[first + k]
        lo = wp.vec2(wp.min(lo[0], x[0]), wp.min(lo[1], x[1]))
        hi = wp.vec2(wp.max(hi[0], x[0]), wp.max(hi[1], x[1]))
    corners = container_corners.shape[0] // key_t.shape[0]
    # Of the points' moves, the shortest that takes every such point out of the slice: the
    # points of one notch that lie inside it come out together, by the way that needs least room
    # (off the notch's corner, or sideways into one lobe or the other). Where none does, the
    # deepest point's move.
    deepest = float(0.0)
    deepest_move = wp.vec2(0.0)
    shortest = float(NO_NEIGHBOUR)
    shortest_move = wp.vec2(0.0)
    for r in range(corners):
        c = keyed_point(container_corners, k0, k1, w, corners, r)
        inward = keyed_point(container_corner_inward, k0, k1, w, corners, r)
        if not moves_off(c, inward, lo, hi):
            continue
        inward = wp.normalize(inward)
        inside, exit = ring_exit(c, -inward, positions, first, count)
        if inside == 0 or exit >= NO_NEIGHBOUR:
            continue
        depth = exit + MOST_MARGIN
        if depth > deepest:
            deepest = depth
            deepest_move = depth * inward
        # The others are tested moved by all but the margin: out by the margin along the move, so a
        # shallower point's move clears a deeper one only with room to spare.
        if depth < shortest:
            step = exit * inward
            if clears_the_others(
                r, step, container_corners, container_corner_inward, k0, k1, w, corners, positions, first, count, lo, hi
            ):
                shortest = depth
                shortest_move = depth * inward
    if shortest < NO_NEIGHBOUR:
        slice_corner_move[s] = shortest_move
    else:
        slice_corner_move[s] = deepest_move


@wp.func
def capped(move: wp.vec2, most: float) -> wp.vec2:
    length = wp.length(move)
    if length > most:
        return move * (most / length)
    return move


@wp.kernel
def contain_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    container_a: wp.array(dtype=wp.vec2),
    container_b: wp.array(dtype=wp.vec2),
    key_t: wp.array(dtype=wp.float32),
    period: float,
    periodic: int,
    clearance: wp.array2d(dtype=wp.float32),
    clearance_origin: wp.vec2,
    clearance_cell: float,
    vertex_slice: wp.array(dtype=wp.int32),
    corner_push: wp.array(dtype=wp.vec2),
    slice_corner_move: wp.array(dtype=wp.vec2),
    max_move: float,
    # Out:
    positions: wp.array(dtype=wp.vec3),
    velocities: wp.array(dtype=wp.vec3),
    vertex_outside: wp.array(dtype=wp.int32),
):
    """A vertex moves off the container's corners (corner_push_kernel, and its slice's move off
    them, slice_corner_kernel), and where an animated
    container has left it outside, back onto the boundary at the vertex's own time, losing the part
    of its velocity that carries it outward. Either way it is flagged outside, so its slice pauses
    growth as Eq. 4's pull would make it."""
    v = wp.tid() + offset
    push = capped(corner_push[v] + slice_corner_move[vertex_slice[v]], max_move)
    x = positions[v] + wp.vec3(push[0], push[1], 0.0)
    if push[0] != 0.0 or push[1] != 0.0:
        positions[v] = x
        vertex_outside[v] = 1
    way, outside = container_pull(
        x, container_a, container_b, key_t, period, periodic, clearance, clearance_origin, clearance_cell, 1.0
    )
    if outside == 0:
        return
    way = capped(way, max_move)
    positions[v] = wp.vec3(x[0] + way[0], x[1] + way[1], x[2])
    vertex_outside[v] = 1
    length = wp.length(way)
    if length > 0.0:
        inward = way / length
        vel = velocities[v]
        along = vel[0] * inward[0] + vel[1] * inward[1]
        if along < 0.0:
            velocities[v] = wp.vec3(vel[0] - along * inward[0], vel[1] - along * inward[1], vel[2])


def container_inputs(model: Model) -> list:
    """The Model inputs of `container_pull`, in its order (key times in box units, period time_extent)."""
    return [
        model.container_a,
        model.container_b,
        model.container_key_t,
        model.time_extent,
        model.container_periodic,
        model.container_clearance,
        wp.vec2(CLEARANCE_ORIGIN, CLEARANCE_ORIGIN),
        CLEARANCE_CELL,
        model.options.k_boundary,
    ]


def eval_boundary_forces(model: Model, state: State, work: Workspace) -> None:
    """Eq. 4 for the slice vertices, into work.forces and work.vertex_outside."""
    work.launcher.launch(
        boundary_kernel,
        model.vertex_count,
        inputs=[*container_inputs(model), state.positions],
        outputs=[work.forces, work.vertex_outside],
        device=model.device,
        min_split_dim=SplitFrom.MEDIUM,
    )


def eval_probe_boundary_forces(model: Model, state: State, work: Workspace) -> None:
    """Eq. 4 for the time-edge probes, into work.probe_force and work.probe_outside."""
    inputs = [model.probe_a, model.probe_b, model.probe_w, *container_inputs(model), state.positions]
    work.launcher.launch(
        probe_boundary_kernel,
        model.probe_a.shape[0],
        inputs=inputs,
        outputs=[work.probe_force, work.probe_outside],
        device=model.device,
        min_split_dim=SplitFrom.MEDIUM,
    )


def contain(model: Model, state: State, work: Workspace, dt: float) -> None:
    """The container's hard wall, after integration and the slice constraints: element edges pushed
    off its reflex corners, then vertices left outside put back on it. Eq. 4 alone is a penalty: a
    wall that moves into the elements leaves the ones it meets outside it until their springs yield
    (and stiffer penalties overshoot at the time step), and a static wall yields to the packing's
    pressure at narrow notches. A vertex moves at most as far as its capped velocity takes it in a step
    (velocity cap x dt), so the wall cancels any step outward, and a wall far into the elements
    (a layout made for a larger container) squeezes them in over several steps instead of
    crushing their meshes in one."""
    corners = [
        model.container_corners,
        model.container_corner_margin,
        model.container_key_t,
        model.time_extent,
        model.container_periodic,
        model.container_clearance,
        wp.vec2(CLEARANCE_ORIGIN, CLEARANCE_ORIGIN),
        CLEARANCE_CELL,
    ]
    work.launcher.launch(
        corner_push_kernel,
        model.boundary_vertices.shape[0],
        inputs=[
            model.boundary_vertices,
            model.boundary_prev,
            model.boundary_next,
            model.vertex_slice,
            model.slice_first_vertex,
            model.slice_boundary_count,
            *corners,
            state.positions,
        ],
        outputs=[work.corner_push],
        device=model.device,
        min_split_dim=SplitFrom.MEDIUM,
    )
    work.launcher.launch(
        slice_corner_kernel,
        model.slice_count,
        inputs=[
            model.slice_first_vertex,
            model.slice_boundary_count,
            model.container_corners,
            model.container_corner_inward,
            model.container_key_t,
            model.time_extent,
            model.container_periodic,
            state.positions,
        ],
        outputs=[work.slice_corner_move],
        device=model.device,
        min_split_dim=SplitFrom.MEDIUM,
    )
    # No k_boundary: the projection goes the whole way.
    inputs = [
        *container_inputs(model)[:-1],
        model.vertex_slice,
        work.corner_push,
        work.slice_corner_move,
        model.options.velocity_cap * dt,
    ]
    work.launcher.launch(
        contain_kernel,
        model.vertex_count,
        inputs=inputs,
        outputs=[state.positions, state.velocities, work.vertex_outside],
        device=model.device,
        min_split_dim=SplitFrom.MEDIUM,
    )
