"""Collision between elements (paper Sect. 5.1): repulsion from, and overlap with, other elements'
envelopes, for slice-boundary vertices and then for the probes on time edges and outline edges
(which read the vertices' clear radii), found through the collision grid (solver.kernels.spatial) or
through a point's neighbour list of grid cells and elements, kept across iterations
(solver.kernels.neighbours); and the gather that hands each probe's results to its vertices.
Each kernel writes only its own point's (or vertex's) slots and reads nothing its launch writes,
so solver.kernels.launch may split them over CPU threads; each takes `offset` first for that.

Kernel parameters come in groups, as in MuJoCo Warp: `# Model:` the static arrays and options,
`# State in:` what changes during a pack (the State's arrays and this step's scratch: the
collision grid, the probe results), `# Out:` what the kernel writes (its launch's outputs).
"""

from __future__ import annotations

import warp as wp

from solver.kernels.spatial import SHELL, cell_coords, cell_index
from solver.types import LENGTH_EPSILON, NO_NEIGHBOUR, TIE_TOLERANCE

# Neighbour lists (solver.kernels.neighbours), box units: a cell's list holds every (cell, element) pair of
# its block that a triangle may reach before any vertex has moved more than NEIGHBOUR_SKIN / 2 since
# the list was made; 0 turns them off (a walk over the grid's cells every step, with the same bits).
# Some vertex always moves at the velocity cap, velocityCap x timestep = 0.5 a step by default,
# so the lists last about NEIGHBOUR_SKIN steps; a longer skin lengthens every list, as each
# cell is widened by NEIGHBOUR_SKIN / 2 on each side (a quarter of a 20-unit cell at 10): a wider
# skin rebuilds less often but walks more pairs every step (benchmarks/results/HISTORY.md, "Neighbour lists").
NEIGHBOUR_SKIN = 10.0
# Models with fewer collision points (slice-boundary vertices and probes) than this walk the grid
# unless told otherwise: the lists' dozen launches a step cost more than they save on small models
# (benchmarks/results/HISTORY.md, "Neighbour lists").
NEIGHBOUR_MIN_POINTS = 16384
# A probe skips a segment whose box is this much farther than the nearest triangle found so far,
# and its whole search where it lies this much inside an end vertex's clear radius: far more than
# float32 rounding of distances in the 500-unit box (a few 1e-4), far less than any gap.
PROBE_PRUNE_MARGIN = wp.constant(0.01)


@wp.func
def closest_point_in_frame(p: wp.vec3, a: wp.vec3, ab: wp.vec3, ac: wp.vec3, dots: wp.vec3) -> wp.vec3:
    """The point of a triangle nearest p (Ericson, Real-Time Collision Detection, 5.1.5: by the
    Voronoi regions of the triangle), from the triangle's frame (solver.kernels.spatial): corner a,
    edges ab and ac, dots = (ab.ab, ab.ac, ac.ac). Of Ericson's six dot products four come from the
    other two (ab.bp = ab.ap - ab.ab, and so on), and b, c from a plus an edge. The collision search
    runs a hundred of these per vertex, and they are most of its time
    (benchmarks/results/collision_aquatic_step.md)."""
    ap = p - a
    d1 = wp.dot(ab, ap)
    d2 = wp.dot(ac, ap)
    if d1 <= 0.0 and d2 <= 0.0:
        return a
    d3 = d1 - dots[0]
    d4 = d2 - dots[1]
    if d3 >= 0.0 and d4 <= d3:
        return a + ab
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        return a + ab * (d1 / (d1 - d3))
    d5 = d1 - dots[1]
    d6 = d2 - dots[2]
    if d6 >= 0.0 and d5 <= d6:
        return a + ac
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        return a + ac * (d2 / (d2 - d6))
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        return a + ab + (ac - ab) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)))
    denom = 1.0 / (va + vb + vc)
    return a + ab * (vb * denom) + ac * (vc * denom)


@wp.func
def repulsion_at(u: wp.vec3, d: float, softness: float) -> wp.vec3:
    """One term of Eq. 1, u/|u| * 1/(eps + |u|^2), given d = |u| (the exact loop has it already)."""
    if d < LENGTH_EPSILON:
        return wp.vec3(0.0)
    return u / (d * (softness + d * d))


@wp.func
def repulsion_term(u: wp.vec3, softness: float) -> wp.vec3:
    """One term of Eq. 1: u/|u| * 1/(eps + |u|^2)."""
    return repulsion_at(u, wp.length(u), softness)


@wp.func
def collision_point(
    i: int,
    positions: wp.array(dtype=wp.vec3),
    vertex_element: wp.array(dtype=wp.int32),
    boundary_vertices: wp.array(dtype=wp.int32),
    probe_a: wp.array(dtype=wp.int32),
    probe_b: wp.array(dtype=wp.int32),
    probe_w: wp.array(dtype=wp.float32),
):
    """Collision point i: a slice-boundary vertex for i < B, else probe i - B on a time edge or an
    outline edge ((1 - w) x_a + w x_b). Returns its position and its element."""
    count = boundary_vertices.shape[0]
    if i < count:
        v = boundary_vertices[i]
        return positions[v], vertex_element[v]
    j = i - count
    w = probe_w[j]
    return (1.0 - w) * positions[probe_a[j]] + w * positions[probe_b[j]], vertex_element[probe_a[j]]


@wp.func
def box_distance(p: wp.vec3, lo: wp.vec3, hi: wp.vec3) -> float:
    """How far p lies from the box [lo, hi] (0 inside it)."""
    return wp.length(wp.max(wp.max(lo - p, p - hi), wp.vec3(0.0)))


@wp.func
def segment_contact(
    s: int,
    near: bool,
    p: wp.vec3,
    is_vertex: bool,
    sorted_frames: wp.array(dtype=wp.vec3),
    sorted_normals: wp.array(dtype=wp.vec3),
    segment_start: wp.array(dtype=wp.int32),
    segment_end: wp.array(dtype=wp.int32),
    segment_point: wp.array(dtype=wp.vec3),
    segment_weight: wp.array(dtype=wp.float32),
    segment_lo: wp.array(dtype=wp.vec3),
    segment_hi: wp.array(dtype=wp.vec3),
    segment_element: wp.array(dtype=wp.int32),
    cell_width: float,
    softness: float,
    push: wp.vec3,
    nearest: float,
    nearest_side: float,
    nearest_point: wp.vec3,
    nearest_element: int,
    clear: float,
):
    """Segment s (another element's triangles in one cell) seen from p, added to the running push
    and nearest surface point (and that point's element). `near`: the cell is in the inner 3x3x3
    block around p's cell. For a vertex, `clear` is the least box distance of the segments it
    counts without testing their triangles: with the nearest tested triangle, how far from p the
    search saw no other surface.

    A probe needs only the nearest triangle, so it skips a segment whose box is farther than the
    nearest found so far: none of its triangles could pass the tie test below (d < nearest + 1e-6),
    as every one is at least the box's distance away (PROBE_PRUNE_MARGIN covers float rounding).
    Skipping a test that would change nothing keeps the result bit for bit."""
    exact = near
    box = float(0.0)
    if exact:
        box = box_distance(p, segment_lo[s], segment_hi[s])
        exact = box <= cell_width
    if not exact:
        if is_vertex:
            push += segment_weight[s] * repulsion_term(p - segment_point[s], softness)
            if not near:
                box = box_distance(p, segment_lo[s], segment_hi[s])
            clear = wp.min(clear, box)
        return push, nearest, nearest_side, nearest_point, nearest_element, clear
    if not is_vertex and box > nearest + PROBE_PRUNE_MARGIN:
        return push, nearest, nearest_side, nearest_point, nearest_element, clear
    for k in range(segment_start[s], segment_end[s]):
        q = closest_point_in_frame(
            p, sorted_frames[4 * k], sorted_frames[4 * k + 1], sorted_frames[4 * k + 2], sorted_frames[4 * k + 3]
        )
        u = p - q
        d = wp.length(u)
        if is_vertex:  # a probe's push is never used
            push += repulsion_at(u, d, softness)
        # A triangle no nearer than the nearest so far (within the tie margin) changes nothing: most
        # tested triangles are farther (a running minimum), so the tie rule's branch is rarely taken.
        if d < nearest + TIE_TOLERANCE:
            # At a shared edge or corner prefer the face whose plane is farther.
            side = wp.dot(u, sorted_normals[k])
            if d < nearest - TIE_TOLERANCE or wp.abs(side) > wp.abs(nearest_side):
                nearest = wp.min(d, nearest)
                nearest_side = side
                nearest_point = q
                nearest_element = segment_element[s]
    return push, nearest, nearest_side, nearest_point, nearest_element, clear


@wp.func
def collision_search(
    p: wp.vec3,
    own: int,
    is_vertex: bool,
    # Model:
    origin: wp.vec3,
    inv_cell: wp.vec3,
    dims: wp.vec3i,
    element_bits: int,
    softness: float,
    # State in:
    sorted_frames: wp.array(dtype=wp.vec3),
    sorted_normals: wp.array(dtype=wp.vec3),
    segment_start: wp.array(dtype=wp.int32),
    segment_end: wp.array(dtype=wp.int32),
    segment_point: wp.array(dtype=wp.vec3),
    segment_weight: wp.array(dtype=wp.float32),
    segment_element: wp.array(dtype=wp.int32),
    segment_lo: wp.array(dtype=wp.vec3),
    segment_hi: wp.array(dtype=wp.vec3),
    cell_start: wp.array(dtype=wp.int32),
    list_begin: wp.array(dtype=wp.int32),
    resolved: wp.array(dtype=wp.int32),
    resolved_count: wp.array(dtype=wp.int32),
):
    """Every other element's segment around p, through `segment_contact`: a vertex's 5x5x5 block,
    a probe's 3x3x3. Returns Eq. 1's sum (vertices only), the nearest surface point, its distance,
    side and element, and the clear radius (vertices only; see segment_contact).

    The segments come from the neighbour list of the point's cell when there is one
    (solver.kernels.neighbours), else from a walk over the grid's cells; both visit the same segments in
    the same order, so the results are the same bits."""
    shell = int(1)
    if is_vertex:
        shell = SHELL
    home = cell_coords(p, origin, inv_cell, dims)
    cell_width = 1.0 / inv_cell[0]  # x and y; the exact zone is a distance
    push = wp.vec3(0.0)
    nearest = float(NO_NEIGHBOUR)
    nearest_side = float(0.0)
    nearest_point = p
    nearest_element = int(-1)
    clear = float(NO_NEIGHBOUR)
    # The list of the point's cell (for vertices, then for probes), if the cell kept one at the last rebuild.
    part = int(-1)
    begin = int(-1)
    if list_begin.shape[0] > 0:
        part = 2 * cell_index(home, dims)
        if not is_vertex:
            part += 1
        begin = list_begin[part]
    if begin >= 0:
        element_mask = (1 << element_bits) - 1
        for k in range(begin, begin + resolved_count[part]):
            entry = resolved[k]  # ((segment << element_bits) | element) * 2 + inner-block bit
            if ((entry >> 1) & element_mask) == own:
                continue
            push, nearest, nearest_side, nearest_point, nearest_element, clear = segment_contact(
                entry >> (element_bits + 1),
                (entry & 1) == 1,
                p,
                is_vertex,
                sorted_frames,
                sorted_normals,
                segment_start,
                segment_end,
                segment_point,
                segment_weight,
                segment_lo,
                segment_hi,
                segment_element,
                cell_width,
                softness,
                push,
                nearest,
                nearest_side,
                nearest_point,
                nearest_element,
                clear,
            )
    else:
        # A row of the block along x is one run of segments, in the order of a cell-by-cell walk
        # (cell, then element), so the sums keep their bits; its inner 3 cells are a run inside it.
        x_first = wp.max(home[0] - shell, 0)
        x_last = wp.min(home[0] + shell, dims[0] - 1)
        for dz in range(-shell, shell + 1):
            z = home[2] + dz
            if z < 0 or z >= dims[2]:
                continue
            for dy in range(-shell, shell + 1):
                y = home[1] + dy
                if y < 0 or y >= dims[1]:
                    continue
                row = cell_index(wp.vec3i(0, y, z), dims)
                row_end = cell_start[row + x_last + 1]
                near_first = row_end
                near_end = row_end
                if wp.abs(dy) <= 1 and wp.abs(dz) <= 1:
                    near_first = cell_start[row + wp.max(home[0] - 1, 0)]
                    near_end = cell_start[row + wp.min(home[0] + 1, dims[0] - 1) + 1]
                for s in range(cell_start[row + x_first], row_end):
                    if segment_element[s] == own:
                        continue
                    push, nearest, nearest_side, nearest_point, nearest_element, clear = segment_contact(
                        s,
                        s >= near_first and s < near_end,
                        p,
                        is_vertex,
                        sorted_frames,
                        sorted_normals,
                        segment_start,
                        segment_end,
                        segment_point,
                        segment_weight,
                        segment_lo,
                        segment_hi,
                        segment_element,
                        cell_width,
                        softness,
                        push,
                        nearest,
                        nearest_side,
                        nearest_point,
                        nearest_element,
                        clear,
                    )
    # Beyond the visited segments: a triangle whose centroid lies two cells away or more reaches
    # at most two thirds of a cell toward p (its edges are shorter than a cell: the grid's premise).
    reach = wp.min(cell_width, 1.0 / inv_cell[2])
    clear = wp.min(wp.min(clear, nearest), reach)
    return push, nearest, nearest_side, nearest_point, nearest_element, clear


@wp.kernel
def vertex_collision_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    vertex_element: wp.array(dtype=wp.int32),
    boundary_vertices: wp.array(dtype=wp.int32),
    origin: wp.vec3,
    inv_cell: wp.vec3,
    dims: wp.vec3i,
    element_bits: int,  # of a resolved list entry (solver.kernels.neighbours)
    k_repulsion: float,
    softness: float,
    k_penetration: float,
    # State in:
    positions: wp.array(dtype=wp.vec3),
    sorted_frames: wp.array(dtype=wp.vec3),
    sorted_normals: wp.array(dtype=wp.vec3),
    segment_start: wp.array(dtype=wp.int32),
    segment_end: wp.array(dtype=wp.int32),
    segment_point: wp.array(dtype=wp.vec3),
    segment_weight: wp.array(dtype=wp.float32),
    segment_element: wp.array(dtype=wp.int32),
    segment_lo: wp.array(dtype=wp.vec3),
    segment_hi: wp.array(dtype=wp.vec3),
    cell_start: wp.array(dtype=wp.int32),
    list_begin: wp.array(dtype=wp.int32),
    resolved: wp.array(dtype=wp.int32),
    resolved_count: wp.array(dtype=wp.int32),
    # Out:
    forces: wp.array(dtype=wp.vec3),
    vertex_gap: wp.array(dtype=wp.float32),
    vertex_overlap: wp.array(dtype=wp.int32),
    vertex_inside_element: wp.array(dtype=wp.int32),
    vertex_clear: wp.array(dtype=wp.float32),
):
    """Repulsion (Eq. 1) and overlap detection from other elements' envelopes (Sect. 5.1), for the
    slice-boundary vertices (repulsion acts on them; the interior follows through the springs).

    Triangles whose centroid lies in the 3x3x3 cell block around the vertex count exactly
    (closest point on the triangle) and decide overlap; those in the outer shell of the 5x5x5
    block count through their cell's weighted mean centroid (see solver.kernels.spatial).
    A vertex inside another envelope gets no repulsion: it is pushed toward the nearest point of
    that envelope's surface (in x and y), and gets the overlap force of Eq. 3; it also says which
    element it is inside (`vertex_inside_element`, -1 for none), for the whole-slice push of
    solver.kernels.forces.escape_kernel. `vertex_clear`: how far around the vertex no other
    surface lies (0 inside one), which spares most probes their search (probe_collision_kernel).
    """
    i = wp.tid() + offset
    v = boundary_vertices[i]
    p = positions[v]
    push, nearest, nearest_side, nearest_point, nearest_element, clear = collision_search(
        p,
        vertex_element[v],
        True,
        origin,
        inv_cell,
        dims,
        element_bits,
        softness,
        sorted_frames,
        sorted_normals,
        segment_start,
        segment_end,
        segment_point,
        segment_weight,
        segment_element,
        segment_lo,
        segment_hi,
        cell_start,
        list_begin,
        resolved,
        resolved_count,
    )
    vertex_inside_element[v] = -1
    # An overlapping vertex is touching: its gap is zero, whatever the distance to the surface.
    if nearest < NO_NEIGHBOUR and nearest_side < 0.0:
        out = k_penetration * (nearest_point - p)
        vertex_overlap[v] = 1
        vertex_inside_element[v] = nearest_element
        vertex_gap[v] = 0.0
        vertex_clear[v] = 0.0
        forces[v] = forces[v] + wp.vec3(out[0], out[1], 0.0)
    else:
        vertex_overlap[v] = 0
        vertex_gap[v] = nearest
        vertex_clear[v] = clear
        forces[v] = forces[v] + k_repulsion * push


@wp.kernel
def probe_collision_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    vertex_element: wp.array(dtype=wp.int32),
    probe_a: wp.array(dtype=wp.int32),
    probe_b: wp.array(dtype=wp.int32),
    probe_w: wp.array(dtype=wp.float32),
    origin: wp.vec3,
    inv_cell: wp.vec3,
    dims: wp.vec3i,
    element_bits: int,  # of a resolved list entry (solver.kernels.neighbours)
    k_penetration: float,
    # State in:
    positions: wp.array(dtype=wp.vec3),
    vertex_clear: wp.array(dtype=wp.float32),  # this step's, from vertex_collision_kernel
    sorted_frames: wp.array(dtype=wp.vec3),
    sorted_normals: wp.array(dtype=wp.vec3),
    segment_start: wp.array(dtype=wp.int32),
    segment_end: wp.array(dtype=wp.int32),
    segment_point: wp.array(dtype=wp.vec3),
    segment_weight: wp.array(dtype=wp.float32),
    segment_element: wp.array(dtype=wp.int32),
    segment_lo: wp.array(dtype=wp.vec3),
    segment_hi: wp.array(dtype=wp.vec3),
    cell_start: wp.array(dtype=wp.int32),
    list_begin: wp.array(dtype=wp.int32),
    resolved: wp.array(dtype=wp.int32),
    resolved_count: wp.array(dtype=wp.int32),
    # Out:
    probe_force: wp.array(dtype=wp.vec3),
    probe_overlap: wp.array(dtype=wp.int32),
):
    """Overlap between slices, for the probes on time edges and outline edges: a tube crossing
    another between two slices, or across a thin slice that an outline edge spans
    (`gather_probes_kernel` hands the results to the probe's end vertices). A probe inside
    another envelope is pushed toward its nearest surface point (in x and y).

    A probe that lies within an end vertex's clear radius is outside every other envelope: the
    ball around that vertex holds no other surface, and the vertex is outside, so is all of the
    ball. Such a probe skips its search; most do, as an edge is short against the gaps.
    Probes only detect and push out: their repulsion would double the vertices', and their
    closest gaps are no growth pause (slices would stop growing wherever a neighbour's tube passes
    near between slices: 0.04 less coverage on the demo); an overlap between slices is."""
    j = wp.tid() + offset
    a = probe_a[j]
    b = probe_b[j]
    w = probe_w[j]
    p = (1.0 - w) * positions[a] + w * positions[b]
    probe_overlap[j] = 0
    probe_force[j] = wp.vec3(0.0)
    if vertex_clear[a] > wp.length(p - positions[a]) + PROBE_PRUNE_MARGIN:
        return
    if vertex_clear[b] > wp.length(p - positions[b]) + PROBE_PRUNE_MARGIN:
        return
    _push, nearest, nearest_side, nearest_point, _element, _clear = collision_search(
        p,
        vertex_element[a],
        False,
        origin,
        inv_cell,
        dims,
        element_bits,
        1.0,
        sorted_frames,
        sorted_normals,
        segment_start,
        segment_end,
        segment_point,
        segment_weight,
        segment_element,
        segment_lo,
        segment_hi,
        cell_start,
        list_begin,
        resolved,
        resolved_count,
    )
    if nearest < NO_NEIGHBOUR and nearest_side < 0.0:
        out = k_penetration * (nearest_point - p)
        probe_overlap[j] = 1
        probe_force[j] = wp.vec3(out[0], out[1], 0.0)


@wp.kernel
def gather_probes_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    probe_a: wp.array(dtype=wp.int32),
    probe_w: wp.array(dtype=wp.float32),
    vertex_probe_offsets: wp.array(dtype=wp.int32),
    vertex_probes: wp.array(dtype=wp.int32),
    # State in: the probes' results of this step
    probe_force: wp.array(dtype=wp.vec3),
    probe_overlap: wp.array(dtype=wp.int32),
    probe_outside: wp.array(dtype=wp.int32),
    # Out:
    forces: wp.array(dtype=wp.vec3),
    vertex_overlap: wp.array(dtype=wp.int32),
    vertex_outside: wp.array(dtype=wp.int32),
):
    """Every probe on a vertex's edges hands it its share of the push (by the probe's
    weight on it) and its overlap and outside flags: a tube crossing another between two slices
    pauses both slices' growth, as an overlap at a slice does."""
    v = wp.tid() + offset
    total = wp.vec3(0.0)
    overlapping = vertex_overlap[v]
    outside = vertex_outside[v]
    for k in range(vertex_probe_offsets[v], vertex_probe_offsets[v + 1]):
        j = vertex_probes[k]
        share = probe_w[j]
        if probe_a[j] == v:
            share = 1.0 - share
        total += share * probe_force[j]
        overlapping = overlapping | probe_overlap[j]
        outside = outside | probe_outside[j]
    forces[v] = forces[v] + total
    vertex_overlap[v] = overlapping
    vertex_outside[v] = outside
