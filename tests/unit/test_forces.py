"""Each force kernel against values worked out by hand on two- or three-vertex configurations."""

import numpy as np
import pytest
import warp as wp
from shapely.geometry import Polygon

from solver.elements.spacetime import envelope_faces
from solver.kernels import boundary as B
from solver.kernels import collision as Col
from solver.kernels import constraints as C
from solver.kernels import forces as F
from solver.kernels.spatial import CollisionGrid
from solver.model_build import container_clearance
from solver.types import CLEARANCE_CELL, CLEARANCE_ORIGIN, NOT_IN_FIELD

wp.init()


def vec3s(rows):
    return wp.array(np.asarray(rows, dtype=np.float32), dtype=wp.vec3)


def ints(values):
    return wp.array(np.asarray(values, dtype=np.int32), dtype=wp.int32)


def floats(values):
    return wp.array(np.asarray(values, dtype=np.float32), dtype=wp.float32)


# No neighbour lists (where each cell's list starts, the lists, their lengths): the kernel walks the grid.
NO_LISTS = tuple(wp.zeros(0, dtype=wp.int32) for _ in range(3))


def launch_collision(
    positions,
    vertex_element,
    boundary,
    envelope,
    grid,
    k=10.0,
    softness=1.0,
    k_penetration=0.0,
    probes=((), (), ()),
    with_inside=False,
    with_clear=False,
):
    """The collision kernels over `boundary` vertices, then `probes` (a, b, w); returns the per-vertex
    forces, gaps and overlap flags and the per-probe forces and overlap flags (and, `with_inside`,
    the element each vertex is inside: -1 for none, -2 where the kernel wrote nothing; `with_clear`,
    each vertex's clear radius)."""
    n = positions.shape[0]
    forces = wp.zeros(n, dtype=wp.vec3)
    gap = wp.zeros(n, dtype=wp.float32)
    overlap = wp.zeros(n, dtype=wp.int32)
    clear = wp.zeros(n, dtype=wp.float32)
    probe_a, probe_b = ints(probes[0]), ints(probes[1])
    probe_w = wp.array(np.asarray(probes[2], dtype=np.float32), dtype=wp.float32)
    count = len(probes[0])
    probe_force = wp.zeros(count, dtype=wp.vec3)
    probe_overlap = wp.zeros(count, dtype=wp.int32)
    inside_element = wp.full(n, -2, dtype=wp.int32)  # -2: never written
    grid_arrays = [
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
        *NO_LISTS,
    ]
    cells = [grid.origin, grid.inv_cell, grid.dims, 1]
    wp.launch(
        Col.vertex_collision_kernel,
        len(boundary),
        inputs=[0, ints(vertex_element), ints(boundary), *cells, k, softness, k_penetration, positions, *grid_arrays],
        outputs=[forces, gap, overlap, inside_element, clear],
    )
    if count:
        wp.launch(
            Col.probe_collision_kernel,
            count,
            inputs=[0, ints(vertex_element), probe_a, probe_b, probe_w, *cells, k_penetration, positions, clear]
            + grid_arrays,
            outputs=[probe_force, probe_overlap],
        )
    out = (forces.numpy(), gap.numpy(), overlap.numpy()), (probe_force.numpy(), probe_overlap.numpy())
    if with_inside:
        out = (*out, inside_element.numpy())
    return (*out, clear.numpy()) if with_clear else out


def run_collision(points, triangle, k=10.0, softness=1.0, cell=20.0, k_penetration=0.0):
    """Vertex 0 belongs to element 0; the triangle (vertices 1..3) to element 1."""
    positions = vec3s(points)
    envelope = wp.array(np.array([triangle], dtype=np.int32), dtype=wp.vec3i)
    grid = CollisionGrid(1, 2, cell, 500.0, 500.0, "cpu")
    grid.build(positions, envelope, ints([1]))
    (forces, gap, overlap), _ = launch_collision(
        positions, [0, 1, 1, 1], [0], envelope, grid, k, softness, k_penetration
    )
    return forces[0], gap[0], overlap[0]


# A triangle in the plane x = 13 whose outward normal (counter-clockwise order) points to -x.
FACING_VERTEX = [[10, 10, 10], [13, 9, 9], [13, 10, 12], [13, 11, 9]]


def test_repulsion_from_closest_point_eq1():
    force, gap, overlap = run_collision(FACING_VERTEX, [1, 2, 3])
    # u = x - x_i = (-3, 0, 0); k u/|u| / (eps + |u|^2) = 10 * (-1, 0, 0) / 10.
    np.testing.assert_allclose(force, [-1.0, 0.0, 0.0], rtol=1e-6, atol=1e-7)
    assert gap == pytest.approx(3.0)
    assert overlap == 0


def test_repulsion_soft_factor():
    force, _, _ = run_collision(FACING_VERTEX, [1, 2, 3], softness=7.0)
    np.testing.assert_allclose(force, [-10.0 / 16.0, 0.0, 0.0], rtol=1e-6, atol=1e-7)


def test_closest_point_on_triangle_edge_region():
    # The vertex lies beyond edge (13,9,9)-(13,11,9) below the triangle: closest point (13, 10, 9).
    points = [[10, 10, 5], [13, 9, 9], [13, 10, 12], [13, 11, 9]]
    _, gap, _ = run_collision(points, [1, 2, 3])
    assert gap == pytest.approx(5.0, rel=1e-6)


@wp.func
def closest_point_on_triangle(p: wp.vec3, a: wp.vec3, b: wp.vec3, c: wp.vec3) -> wp.vec3:
    """The oracle: Ericson, Real-Time Collision Detection, 5.1.5, as printed, from the three corners."""
    ab = b - a
    ac = c - a
    ap = p - a
    d1 = wp.dot(ab, ap)
    d2 = wp.dot(ac, ap)
    if d1 <= 0.0 and d2 <= 0.0:
        return a
    bp = p - b
    d3 = wp.dot(ab, bp)
    d4 = wp.dot(ac, bp)
    if d3 >= 0.0 and d4 <= d3:
        return b
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        return a + ab * (d1 / (d1 - d3))
    cp = p - c
    d5 = wp.dot(ab, cp)
    d6 = wp.dot(ac, cp)
    if d6 >= 0.0 and d5 <= d6:
        return c
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        return a + ac * (d2 / (d2 - d6))
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)))
    denom = 1.0 / (va + vb + vc)
    v = vb * denom
    w = vc * denom
    return a + ab * v + ac * w


@wp.kernel
def closest_points_kernel(
    frames: wp.array(dtype=wp.vec3),
    corners: wp.array(dtype=wp.vec3),
    points: wp.array(dtype=wp.vec3),
    in_frame: wp.array(dtype=wp.vec3),
    on_triangle: wp.array(dtype=wp.vec3),
):
    i = wp.tid()
    p = points[i]
    in_frame[i] = Col.closest_point_in_frame(p, frames[0], frames[1], frames[2], frames[3])
    on_triangle[i] = closest_point_on_triangle(p, corners[0], corners[1], corners[2])


def test_closest_point_in_the_grids_frame_in_every_voronoi_region():
    # Triangle (0,0,0), (4,0,0), (0,4,0); one point in each region: corners a, b, c, edges ab, ac, bc, face.
    corners = [[0, 0, 0], [4, 0, 0], [0, 4, 0]]
    points = [[-1, -1, 2], [5, -1, 1], [-1, 5, -1], [2, -3, 1], [-2, 1, 3], [3, 3, 2], [1, 1, 5]]
    expected = [[0, 0, 0], [4, 0, 0], [0, 4, 0], [2, 0, 0], [0, 1, 0], [2, 2, 0], [1, 1, 0]]
    rng = np.random.default_rng(7)
    points += rng.uniform(-20.0, 20.0, (200, 3)).tolist()
    grid = CollisionGrid(1, 1, 20.0, 500.0, 500.0, "cpu")
    grid.build(vec3s(corners), wp.array(np.array([[0, 1, 2]], dtype=np.int32), dtype=wp.vec3i), ints([0]))
    np.testing.assert_allclose(grid.sorted_frames.numpy(), [[0, 0, 0], [4, 0, 0], [0, 4, 0], [16, 0, 16]])
    np.testing.assert_allclose(grid.sorted_normals.numpy(), [[0, 0, 1]])  # counter-clockwise: +t
    in_frame, on_triangle = wp.zeros(len(points), dtype=wp.vec3), wp.zeros(len(points), dtype=wp.vec3)
    wp.launch(
        closest_points_kernel,
        len(points),
        inputs=[grid.sorted_frames, vec3s(corners), vec3s(points), in_frame, on_triangle],
    )
    np.testing.assert_allclose(in_frame.numpy()[:7], expected, atol=1e-6)
    # Ericson's corner form's point, to within rounding, wherever the point lies.
    np.testing.assert_allclose(in_frame.numpy(), on_triangle.numpy(), atol=1e-5)


def test_overlap_switches_repulsion_off():
    # Same triangle, opposite winding: the vertex is behind the face, inside the other element.
    force, gap, overlap = run_collision(FACING_VERTEX, [1, 3, 2])
    assert overlap == 1
    np.testing.assert_array_equal(force, [0.0, 0.0, 0.0])
    assert gap == 0.0


def test_far_shell_uses_centroid_only():
    # Centroid at x = 50 lies two cells (of 20) from the vertex's cell: centroid term, no gap.
    points = [[10, 10, 10], [50, 5, 5], [50, 10, 20], [50, 15, 5]]
    force, gap, overlap = run_collision(points, [1, 2, 3])
    u = np.array([10, 10, 10]) - np.array([50, 10, 10])
    expected = 10.0 * u / np.linalg.norm(u) / (1.0 + u @ u)
    np.testing.assert_allclose(force, expected, rtol=1e-5)
    assert gap > 1e8 and overlap == 0


def vertex_clear(points, triangle):
    """The clear radius of vertex 0 (element 0) beside one triangle of element 1 (vertices 1..3)."""
    positions = vec3s(points)
    envelope = wp.array(np.array([triangle], dtype=np.int32), dtype=wp.vec3i)
    grid = CollisionGrid(1, 2, 20.0, 500.0, 500.0, "cpu")
    grid.build(positions, envelope, ints([1]))
    *_, clear = launch_collision(positions, [0, 1, 1, 1], [0], envelope, grid, with_clear=True)
    return clear[0]


def test_clear_radius_is_the_nearest_tested_surface_or_an_untested_box_or_the_reach():
    assert vertex_clear(FACING_VERTEX, [1, 2, 3]) == pytest.approx(3.0)  # the nearest triangle
    assert vertex_clear(FACING_VERTEX, [1, 3, 2]) == 0.0  # inside it (facing away)
    # The centroid (41, 10, 10) is two cells from the vertex's (the grid starts at -60): a far-shell
    # segment, counted by its centroid, whose box reaches to x = 30, 11 from the vertex.
    assert vertex_clear([[19, 10, 10], [30, 5, 5], [47, 10, 20], [46, 15, 5]], [1, 2, 3]) == pytest.approx(11.0)
    # Only a triangle 40 away in the shell: no nearer than the search's reach, one cell (20).
    assert vertex_clear([[10, 10, 10], [50, 5, 5], [50, 10, 20], [50, 15, 5]], [1, 2, 3]) == pytest.approx(20.0)


def test_a_probe_inside_an_end_vertexs_clear_ball_is_outside_whatever_its_own_search_finds():
    # One triangle of element 1 in the plane x = 13 over y in [9, 11], t in [9, 12], facing -x.
    # Element 0's edge runs at t = 30 from (10, 10, 30), in front of the plane, to (20, 10, 30)
    # behind it. The first vertex's nearest point is the corner (13, 10, 12), sqrt(333) = 18.25
    # away: its clear radius. The probe at w = 0.5, (15, 10, 30), is 5 from it, so it is outside.
    # Its own search finds the same corner nearest, with the probe behind the plane: a lone open
    # triangle reads as "inside" there, and does when neither end is a slice-boundary vertex
    # (no clear radius).
    points = [[10, 10, 30], [20, 10, 30], [13, 9, 9], [13, 10, 12], [13, 11, 9]]
    positions = vec3s(points)
    envelope = wp.array(np.array([[2, 3, 4]], dtype=np.int32), dtype=wp.vec3i)
    grid = CollisionGrid(1, 2, 20.0, 500.0, 500.0, "cpu")
    grid.build(positions, envelope, ints([1]))
    probe = ([0], [1], [0.5])
    elements = [0, 0, 1, 1, 1]
    _, (_, with_ends) = launch_collision(positions, elements, [0, 1], envelope, grid, k_penetration=5.0, probes=probe)
    _, (_, alone) = launch_collision(positions, elements, [], envelope, grid, k_penetration=5.0, probes=probe)
    assert with_ends[0] == 0
    assert alone[0] == 1


def test_beyond_far_shell_ignored():
    points = [[10, 10, 10], [90, 5, 5], [90, 10, 20], [90, 15, 5]]
    force, _, _ = run_collision(points, [1, 2, 3])
    np.testing.assert_array_equal(force, [0.0, 0.0, 0.0])


def run_spring(positions, reference, scale=1.0, spring_class=0, k_edge=20.0, k_edge_end=5.0, max_scale=15.0):
    forces = wp.zeros(2, dtype=wp.vec3)
    centroid = np.mean(np.asarray(reference)[:, :2], axis=0)
    wp.launch(
        F.spring_kernel,
        2,
        inputs=[
            0,
            vec3s(reference),
            ints([0, 0]),
            wp.array(np.array([centroid], dtype=np.float32), dtype=wp.vec2),
            ints([0]),
            ints([1]),
            ints([spring_class]),
            ints([0, 1, 2]),
            ints([0, 0]),
            k_edge,
            k_edge_end,
            20.0,
            0.1,
            0.002,
            max_scale,
            vec3s(positions),
            wp.array(np.array([scale], dtype=np.float32), dtype=wp.float32),
        ],
        outputs=[forces],
    )
    return forces.numpy()


REFERENCE = [[0, 0, 0], [5, 0, 0]]


def test_edge_spring_stretched_pulls_quadratically_eq2():
    f = run_spring([[0, 0, 0], [7, 0, 0]], REFERENCE)
    # stretch 2: k * s * (|u| - l)^2 = 20 * 4 toward the other vertex, equal and opposite.
    np.testing.assert_allclose(f, [[80, 0, 0], [-80, 0, 0]], rtol=1e-6)


def test_edge_spring_compressed_pushes_sign_rule():
    f = run_spring([[0, 0, 0], [3, 0, 0]], REFERENCE)
    np.testing.assert_allclose(f, [[-80, 0, 0], [80, 0, 0]], rtol=1e-6)


def test_rest_length_follows_slice_growth():
    # g = 2 about the centroid (2.5, 0): rest length 10, so |u| = 10 is at rest.
    f = run_spring([[0, 0, 0], [10, 0, 0]], REFERENCE, scale=2.0)
    np.testing.assert_allclose(f, 0.0, atol=1e-5)


def test_edge_stiffness_eases_to_end_value_at_max_scale():
    f = run_spring([[0, 0, 0], [77, 0, 0]], REFERENCE, scale=15.0)
    # rest 75 at g = 15; stretch 2; k eased to 5.
    np.testing.assert_allclose(f[0], [20, 0, 0], rtol=1e-5)


def test_time_spring_uses_its_own_constant():
    f = run_spring([[0, 0, 0], [7, 0, 0]], REFERENCE, spring_class=3)
    np.testing.assert_allclose(f[0], [0.002 * 4, 0, 0], rtol=1e-5)


def test_target_spring_is_linear():
    forces = wp.zeros(2, dtype=wp.vec3)
    wp.launch(
        F.target_kernel,
        2,
        inputs=[0, ints([0, -1]), vec3s([[4, 6, 3]]), 0.1, vec3s([[1, 2, 3], [0, 0, 0]])],
        outputs=[forces],
    )
    np.testing.assert_allclose(forces.numpy(), [[0.3, 0.4, 0.0], [0, 0, 0]], rtol=1e-6)


def square(lo, hi, clockwise=False):
    pts = np.array([[lo, lo], [hi, lo], [hi, hi], [lo, hi]], dtype=np.float32)
    return pts[::-1] if clockwise else pts


def static_container(a, b, clearance) -> list:
    """The container inputs of the boundary kernels for a static container: one key at t = 0."""
    return [
        wp.array(a, dtype=wp.vec2),
        wp.array(b, dtype=wp.vec2),
        floats([0.0]),
        500.0,
        1,
        wp.array(clearance.astype(np.float32), dtype=wp.float32),
        wp.vec2(CLEARANCE_ORIGIN, CLEARANCE_ORIGIN),
        CLEARANCE_CELL,
    ]


def run_boundary(points, loops, k=10.0, use_clearance=True, outside_flags=False):
    a = np.concatenate(loops)
    b = np.concatenate([np.roll(loop, -1, axis=0) for loop in loops])
    clearance = container_clearance(Polygon(loops[0], loops[1:]))
    if not use_clearance:
        clearance = -np.ones_like(clearance)
    forces = wp.zeros(len(points), dtype=wp.vec3)
    outside = wp.full(len(points), 7, dtype=wp.int32)  # every entry is rewritten
    wp.launch(
        B.boundary_kernel,
        len(points),
        inputs=[0, *static_container(a, b, clearance), k, vec3s(points)],
        outputs=[forces, outside],
    )
    return (forces.numpy(), outside.numpy()) if outside_flags else forces.numpy()


def test_clearance_grid_changes_nothing():
    rng = np.random.default_rng(3)
    points = np.column_stack([rng.uniform(-20, 520, (400, 2)), np.zeros(400)])
    loops = [square(0, 500), square(200, 260, clockwise=True)]
    np.testing.assert_array_equal(run_boundary(points, loops), run_boundary(points, loops, use_clearance=False))


def test_boundary_force_eq4_outside_and_inside():
    f = run_boundary([[110, 50, 7], [50, 50, 7], [-5, -5, 0]], [square(0, 100)])
    np.testing.assert_allclose(f[0], [-100, 0, 0], rtol=1e-6)
    np.testing.assert_array_equal(f[1], [0, 0, 0])
    np.testing.assert_allclose(f[2], [50, 50, 0], rtol=1e-6)


def test_boundary_kernel_flags_exactly_the_vertices_outside():
    loops = [square(0, 100), square(40, 60, clockwise=True)]
    points = [[110, 50, 7], [50, 50, 7], [-5, -5, 0], [20, 20, 0], [50, 30, 0], [99, 1, 3]]
    _, outside = run_boundary(points, loops, outside_flags=True)
    # Outside, in the hole, outside, inside, inside (below the hole), inside near a corner.
    np.testing.assert_array_equal(outside, [1, 1, 1, 0, 0, 0])


def test_boundary_force_pushes_out_of_a_hole():
    f = run_boundary([[48, 50, 0]], [square(0, 100), square(40, 60, clockwise=True)])
    np.testing.assert_allclose(f[0], [-80, 0, 0], rtol=1e-6)


def test_torsion_restores_rest_orientation_eq5():
    # A slice of two vertices 3 units from its centre (at 10, 20), turned 30 degrees counter-clockwise.
    reference = [[-1, 0, 0], [1, 0, 0]]
    a = np.radians(30.0)
    current = [[10 - 3 * np.cos(a), 20 - 3 * np.sin(a), 0], [10 + 3 * np.cos(a), 20 + 3 * np.sin(a), 0]]
    forces = wp.zeros(2, dtype=wp.vec3)
    centroid = wp.zeros(1, dtype=wp.vec2)
    wp.launch(F.slice_centroid_kernel, 1, inputs=[0, ints([0]), ints([2]), vec3s(current)], outputs=[centroid])
    wp.launch(
        F.torsion_kernel,
        2,
        inputs=[
            0,
            vec3s(reference),
            ints([0, 0]),
            ints([1]),
            wp.array(np.zeros((1, 2), np.float32), dtype=wp.vec2),
            *NO_FIELD,
            0.2,
            vec3s(current),
            centroid,
        ],
        outputs=[forces],
    )
    f = forces.numpy()
    # k u_perp, clockwise: u = 3 (cos a, sin a), so 0.2 * 3 * (sin a, -cos a), as long as the lever arm.
    np.testing.assert_allclose(f[1], [0.6 * np.sin(a), -0.6 * np.cos(a), 0], rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(f[0], -f[1], rtol=1e-5, atol=1e-7)


def test_torsion_off_for_elements_without_it():
    forces = wp.zeros(1, dtype=wp.vec3)
    centroid = wp.zeros(1, dtype=wp.vec2)
    wp.launch(
        F.torsion_kernel,
        1,
        inputs=[
            0,
            vec3s([[1, 0, 0]]),
            ints([0]),
            ints([0]),
            wp.array(np.zeros((1, 2), np.float32), dtype=wp.vec2),
            *NO_FIELD,
            0.2,
            vec3s([[0, 1, 0]]),
            centroid,
        ],
        outputs=[forces],
    )
    np.testing.assert_array_equal(forces.numpy(), 0.0)


def field_inputs(angles, grid):
    return [
        wp.array(np.asarray(angles, np.float32), dtype=wp.float32),
        wp.array(np.asarray(grid, np.float32), dtype=wp.vec2),
        wp.vec2(0.0, 0.0),
        wp.vec2(100.0, 100.0),
    ]


NO_FIELD = field_inputs([NOT_IN_FIELD], np.zeros((2, 2, 2)))


def test_torsion_follows_the_field_where_the_slice_is():
    # A slice at its reference orientation; the field pointed along +x at its reference centroid
    # (angle 0) and points along +y where the slice is now: its rest orientation turns by 90 degrees,
    # so every vertex is pushed counter-clockwise, k u_perp.
    reference = [[-1, 0, 0], [1, 0, 0]]
    current = [[48, 50, 0], [52, 50, 0]]
    forces = wp.zeros(2, dtype=wp.vec3)
    centroid = wp.array(np.array([[50, 50]], np.float32), dtype=wp.vec2)
    up = np.tile([0.0, 1.0], (2, 2, 1))
    wp.launch(
        F.torsion_kernel,
        2,
        inputs=[
            0,
            vec3s(reference),
            ints([0, 0]),
            ints([1]),
            wp.array(np.zeros((1, 2), np.float32), dtype=wp.vec2),
            *field_inputs([0.0], up),
            0.5,
            vec3s(current),
            centroid,
        ],
        outputs=[forces],
    )
    np.testing.assert_allclose(forces.numpy(), [[0, -1, 0], [0, 1, 0]], atol=1e-5)
    # Where the field still points along +x the slice is at rest: no push.
    along = np.tile([3.0, 0.0], (2, 2, 1))
    forces.zero_()
    wp.launch(
        F.torsion_kernel,
        2,
        inputs=[
            0,
            vec3s(reference),
            ints([0, 0]),
            ints([1]),
            wp.array(np.zeros((1, 2), np.float32), dtype=wp.vec2),
            *field_inputs([0.0], along),
            0.5,
            vec3s(current),
            centroid,
        ],
        outputs=[forces],
    )
    np.testing.assert_allclose(forces.numpy(), 0.0, atol=1e-6)


def test_field_grid_is_bilinear_and_clamped():
    @wp.kernel
    def sample(points: wp.array(dtype=wp.vec2), grid: wp.array2d(dtype=wp.vec2), out: wp.array(dtype=wp.vec2)):
        i = wp.tid()
        out[i] = F.field_at(points[i], grid, wp.vec2(10.0, 20.0), wp.vec2(100.0, 50.0))

    # 2 rows x 3 columns over x 10..110, y 20..70: value = (column, row).
    grid = np.array([[[0, 0], [1, 0], [2, 0]], [[0, 1], [1, 1], [2, 1]]], np.float32)
    points = wp.array(np.array([[10, 20], [35, 32.5], [110, 70], [500, -100]], np.float32), dtype=wp.vec2)
    out = wp.zeros(4, dtype=wp.vec2)
    wp.launch(sample, 4, inputs=[points, wp.array(grid, dtype=wp.vec2)], outputs=[out])
    np.testing.assert_allclose(out.numpy(), [[0, 0], [0.5, 0.25], [2, 1], [2, 0]], atol=1e-6)


def test_temporal_force_eq6():
    forces = wp.zeros(1, dtype=wp.vec3)
    wp.launch(
        F.temporal_kernel,
        1,
        inputs=[0, ints([0]), wp.array(np.array([100.0], np.float32), dtype=wp.float32), 1.0, vec3s([[3, 4, 102.5]])],
        outputs=[forces],
    )
    np.testing.assert_allclose(forces.numpy()[0], [0, 0, -2.5], rtol=1e-6)


def test_overlap_force_eq3_toward_incident_centroids():
    # Vertex 0 at the origin shared by triangles (0,1,2) and (0,2,3).
    positions = [[0, 0, 0], [3, 0, 0], [0, 3, 0], [-3, 0, 0]]
    tris = wp.array(np.array([[0, 1, 2], [0, 2, 3]], np.int32), dtype=wp.vec3i)
    forces = wp.zeros(4, dtype=wp.vec3)
    wp.launch(
        F.overlap_kernel,
        4,
        inputs=[0, tris, ints([0, 2, 3, 5, 6]), ints([0, 1, 0, 0, 1, 1]), 5.0, vec3s(positions), ints([1, 0, 0, 0])],
        outputs=[forces],
    )
    # Centroids (1, 1) and (-1, 1): sum (0, 2), times k = 5.
    np.testing.assert_allclose(forces.numpy()[0], [0, 10, 0], rtol=1e-6)
    np.testing.assert_array_equal(forces.numpy()[1:], 0.0)


def test_integration_caps_velocity():
    positions = vec3s([[0, 0, 0]])
    velocities = vec3s([[0, 0, 0]])
    wp.launch(C.integrate_kernel, 1, inputs=[0, 0.05, 10.0, vec3s([[1000, 0, 0]])], outputs=[positions, velocities])
    np.testing.assert_allclose(velocities.numpy()[0], [10, 0, 0], rtol=1e-6)
    np.testing.assert_allclose(positions.numpy()[0], [0.5, 0, 0], rtol=1e-6)


def test_slice_constraints_end_to_end_and_simultaneity():
    # Three slices of two vertices: first, inner, last.
    positions = vec3s([[0, 0, 3], [1, 0, -2], [0, 1, 240], [1, 1, 250], [0, 2, 490], [1, 2, 503]])
    velocities = vec3s([[1, 2, 3], [1, 2, -3], [0, 0, 1], [0, 0, 3], [4, 5, 6], [0, 0, 1]])
    wp.launch(
        C.slice_time_kernel,
        3,
        inputs=[0, ints([0, 2, 4]), ints([2, 2, 2]), ints([0, 1, 2]), 500.0],
        outputs=[positions, velocities],
    )
    t = positions.numpy()[:, 2]
    np.testing.assert_array_equal(t, [0, 0, 245, 245, 500, 500])
    # End slices lose their t velocity; an inner slice moves in t as one.
    np.testing.assert_array_equal(
        velocities.numpy(), [[1, 2, 0], [1, 2, 0], [0, 0, 2], [0, 0, 2], [4, 5, 0], [0, 0, 0]]
    )


def test_loop_constraint_moves_both_to_midpoint():
    positions = vec3s([[2, 4, 500], [6, 8, 0]])
    velocities = vec3s([[1, 0, 0], [3, 2, 0]])
    wp.launch(C.loop_kernel, 1, inputs=[ints([0]), ints([1])], outputs=[positions, velocities])
    np.testing.assert_array_equal(positions.numpy(), [[4, 6, 500], [4, 6, 0]])
    np.testing.assert_array_equal(velocities.numpy(), [[2, 1, 0], [2, 1, 0]])


def launch_growth(
    scale,
    gap_out,
    slice_element,
    *,
    step,
    min_scale,
    vertex_gap,
    vertex_overlap=None,
    vertex_outside=None,
    vertex_inside=None,
    slice_grows=None,
    element_guided=None,
    spread=0.05,
):
    """growth_kernel over every slice of two outline vertices (threshold 3, maxScale 15): an
    element's slices consecutive, every slice growing, no element guided, no vertex overlapping,
    outside or inside another element, unless told otherwise."""
    elements = np.asarray(slice_element)
    n, count = len(elements), 2 * len(elements)
    element_count = int(elements.max()) + 1 if element_guided is None else len(element_guided)
    first_slice = [int(np.argmax(elements == e)) for e in range(element_count)]
    slice_count = [int(np.sum(elements == e)) for e in range(element_count)]
    wp.launch(
        C.growth_kernel,
        n,
        inputs=[
            0,
            ints(range(0, count, 2)),
            ints([2] * n),
            ints([2] * n),
            ints(elements),
            ints([1] * n if slice_grows is None else slice_grows),
            ints(first_slice),
            ints(slice_count),
            ints([0] * element_count if element_guided is None else element_guided),
            step,
            3.0,
            spread,
            15.0,
            F.ESCAPE_SHARE,
            floats(min_scale),
            ints([-1] * count if vertex_inside is None else vertex_inside),
            floats(vertex_gap),
            ints([0] * count if vertex_overlap is None else vertex_overlap),
            ints([0] * count if vertex_outside is None else vertex_outside),
        ],
        outputs=[scale, gap_out],
    )


def progress_of(scales, gaps, element_guided, slice_grows=None):
    """progress_kernel's figures (maxScale 15, stopDistance 3) over slices that are each their own element."""
    figures = wp.zeros(5, dtype=wp.float32)
    n = len(scales)
    grows = [1] * n if slice_grows is None else slice_grows
    inputs = [15.0, 3.0, ints(grows), ints(range(n)), ints(element_guided), floats(scales), floats(gaps)]
    wp.launch(C.progress_kernel, 1, inputs=inputs + [vec3s([[0, 0, 0]])] * 2, outputs=[figures])
    return figures.numpy()


def test_growth_pauses_on_overlap_and_near_neighbours():
    scale = wp.array(np.ones(3, np.float32), dtype=wp.float32)
    gap_out = wp.zeros(3, dtype=wp.float32)
    # Slice 0 free (gap 10), slice 1 overlapping, slice 2 too close (gap 2 < 3).
    # Each slice its own element, so the steady-size cap does not bind.
    launch_growth(
        scale,
        gap_out,
        slice_element=[0, 1, 2],
        step=0.01,
        min_scale=[1, 1, 1],
        vertex_gap=[10, 20, 10, 20, 2, 20],
        vertex_overlap=[0, 0, 1, 0, 0, 0],
    )
    np.testing.assert_allclose(scale.numpy(), [1.01, 1.0, 1.0], rtol=1e-6)
    np.testing.assert_allclose(gap_out.numpy(), [10, 10, 2])


def test_a_slice_that_keeps_its_size_does_not_grow_and_leaves_the_progress_figures():
    # Two free slices, each its own element; slice 1 keeps its size (slice_grows 0, the main pack's
    # elements in the secondary pass). Only slice 0 grows, and the figures are slice 0's alone.
    scale = floats([1.0, 2.0])
    gap_out = wp.zeros(2, dtype=wp.float32)
    launch_growth(
        scale,
        gap_out,
        slice_element=[0, 1],
        step=0.01,
        min_scale=[1, 2],
        vertex_gap=np.full(4, 50),
        slice_grows=[1, 0],
    )
    np.testing.assert_allclose(scale.numpy(), [1.01, 2.0], rtol=1e-6)
    figures = progress_of(scale.numpy(), [40.0, 80.0], [0, 0], slice_grows=[1, 0])
    np.testing.assert_allclose(figures, [1.01, 1.01, 40.0, 1.0, 0.0], rtol=1e-6)


def test_the_progress_figures_are_the_crowds_where_there_is_one():
    # Slice 1's element is guided: it follows the crowd's growth, so the figures (min, mean g, widest
    # gap, open slices) are slices 0 and 2's. With every element guided they are all three's.
    np.testing.assert_allclose(progress_of([1.0, 3.0, 2.0], [5.0, 0.0, 4.0], [0, 1, 0]), [1.0, 1.5, 5.0, 2.0, 0.0])
    np.testing.assert_allclose(progress_of([1.0, 3.0, 2.0], [5.0, 0.0, 4.0], [1, 1, 1]), [1.0, 2.0, 5.0, 2.0, 0.0])


def test_growth_pauses_for_a_slice_outside_the_container():
    scale = wp.array(np.ones(2, np.float32), dtype=wp.float32)
    gap_out = wp.zeros(2, dtype=wp.float32)
    # Both slices far from any neighbour; one vertex of slice 1 lies outside the container.
    launch_growth(
        scale,
        gap_out,
        slice_element=[0, 1],
        step=0.01,
        min_scale=[1, 1],
        vertex_gap=np.full(4, 50),
        vertex_outside=[0, 0, 0, 1],
    )
    np.testing.assert_allclose(scale.numpy(), [1.01, 1.0], rtol=1e-6)
    # The slice against the wall is touching: it no longer counts as open for the stop criterion.
    np.testing.assert_allclose(gap_out.numpy(), [50, 0])


def test_far_cell_counts_once_with_the_weight_of_its_triangles():
    # Two triangles of element 1 with centroids in the same far cell: 2 x the term at their mean centroid.
    points = [[10, 10, 10], [50, 5, 5], [50, 10, 20], [50, 15, 5], [54, 5, 5], [54, 10, 20], [54, 15, 5]]
    positions = vec3s(points)
    envelope = wp.array(np.array([[1, 2, 3], [4, 5, 6]], dtype=np.int32), dtype=wp.vec3i)
    grid = CollisionGrid(2, 2, 20.0, 500.0, 500.0, "cpu")
    grid.build(positions, envelope, ints([1, 1]))
    (forces, _, _), _ = launch_collision(positions, [0] + [1] * 6, [0], envelope, grid)
    u = np.array([10, 10, 10]) - np.array([52, 10, 10])
    np.testing.assert_allclose(forces[0], 2 * 10.0 * u / np.linalg.norm(u) / (1 + u @ u), rtol=1e-5)


def test_own_element_is_ignored():
    force, gap, overlap = run_collision(FACING_VERTEX, [1, 2, 3], k=10.0)
    positions = vec3s(FACING_VERTEX)
    envelope = wp.array(np.array([[1, 2, 3]], dtype=np.int32), dtype=wp.vec3i)
    grid = CollisionGrid(1, 2, 20.0, 500.0, 500.0, "cpu")
    grid.build(positions, envelope, ints([0]))  # the triangle belongs to the vertex's own element
    (forces, gaps, _), _ = launch_collision(positions, [0, 0, 0, 0], [0], envelope, grid)
    np.testing.assert_array_equal(forces[0], 0.0)
    assert gaps[0] > 1e8 and gap == pytest.approx(3.0)


def test_loop_partner_slices_keep_one_scale_and_one_gap():
    # Slices 1 (t = 1) and 2 (t = 0) are one frame under the loop constraint; slice 0 is free.
    scale = wp.array(np.array([1.5, 1.2, 1.7], np.float32), dtype=wp.float32)
    gap = wp.array(np.array([9.0, 8.0, 2.5], np.float32), dtype=wp.float32)
    wp.launch(C.loop_growth_kernel, 1, inputs=[ints([1]), ints([2])], outputs=[scale, gap])
    np.testing.assert_allclose(scale.numpy(), [1.5, 1.2, 1.2])
    np.testing.assert_allclose(gap.numpy(), [9.0, 2.5, 2.5])


def test_penetration_pushes_an_inside_vertex_to_the_nearest_surface_point():
    # Inside (reversed winding), 3 units behind the face: nearest point (13, 10, 10), push 5 * (3, 0, 0).
    force, gap, overlap = run_collision(FACING_VERTEX, [1, 3, 2], k_penetration=5.0)
    assert overlap == 1 and gap == 0.0
    np.testing.assert_allclose(force, [15.0, 0.0, 0.0], rtol=1e-6, atol=1e-6)


def test_a_probe_between_slices_finds_what_both_end_vertices_miss():
    # Element 1 is a static tube over the rectangle [6, 14] x [9, 12], slices at t = 0 and 20.
    # Element 0's time edge teleports across it, from (4, 10, 0) to (16, 10, 20): both ends lie
    # outside, its midpoint (10, 10, 10) inside, 1 unit from the face y = 9 (the nearest).
    rectangle = [[6, 9], [14, 9], [14, 12], [6, 12]]
    tube = [[x, y, t] for t in (0, 20) for x, y in rectangle]
    positions = vec3s([[4, 10, 0], [16, 10, 20]] + tube)
    faces = envelope_faces(4, 2, 4) + 2
    envelope = wp.array(faces.astype(np.int32), dtype=wp.vec3i)
    grid = CollisionGrid(len(faces), 2, 20.0, 500.0, 500.0, "cpu")
    grid.build(positions, envelope, ints([1] * len(faces)))
    (_, gaps, overlaps), (probe_force, probe_overlap) = launch_collision(
        positions, [0, 0] + [1] * 8, [0, 1], envelope, grid, k_penetration=5.0, probes=([0], [1], [0.5])
    )
    assert list(overlaps[:2]) == [0, 0] and min(gaps[:2]) > 1.0  # the vertices alone see no overlap
    assert probe_overlap[0] == 1
    np.testing.assert_allclose(probe_force[0], [0.0, -5.0, 0.0], rtol=1e-6, atol=1e-6)


def test_gather_hands_each_end_vertex_its_share_of_a_probe():
    # Probe 0 at w = 0.25 on the edge 0 -> 1; probe 1 at w = 0.5 on the edge 1 -> 2 (the gather needs
    # only each probe's first vertex: the other end takes the weight w).
    probe_a, probe_w = ints([0, 1]), floats([0.25, 0.5])
    offsets, rows = np.array([0, 1, 3, 4]), np.array([0, 0, 1, 1])
    forces = vec3s([[1, 0, 0], [0, 0, 0], [0, 0, 0]])
    overlap, outside = ints([0, 0, 0]), ints([0, 0, 0])
    wp.launch(
        Col.gather_probes_kernel,
        3,
        inputs=[
            0,
            probe_a,
            probe_w,
            ints(offsets),
            ints(rows),
            vec3s([[8, 0, 0], [0, 4, 0]]),
            ints([1, 0]),
            ints([0, 1]),
        ],
        outputs=[forces, overlap, outside],
    )
    np.testing.assert_allclose(forces.numpy(), [[1 + 0.75 * 8, 0, 0], [0.25 * 8, 0.5 * 4, 0], [0, 0.5 * 4, 0]])
    assert list(overlap.numpy()) == [1, 1, 0] and list(outside.numpy()) == [0, 1, 1]


def test_growth_cap_holds_a_slice_near_its_elements_smallest_scale():
    # One element of three slices at g = 1.0, 1.04, 1.06 with spread 0.05: the cap is 1.05. Slice 0
    # grows by the step, slice 1 only to the cap, slice 2 is above it and keeps its g.
    scale = floats([1.0, 1.04, 1.06])
    minimum = wp.zeros(1, dtype=wp.float32)
    wp.launch(C.element_min_scale_kernel, 1, inputs=[ints([0]), ints([3]), scale], outputs=[minimum])
    assert minimum.numpy()[0] == pytest.approx(1.0)
    gap_out = wp.zeros(3, dtype=wp.float32)
    launch_growth(
        scale,
        gap_out,
        slice_element=[0, 0, 0],
        step=0.02,
        min_scale=minimum.numpy(),
        vertex_gap=np.full(6, 50),
    )
    np.testing.assert_allclose(scale.numpy(), [1.02, 1.05, 1.06], rtol=1e-6)


def test_a_guided_slice_grows_toward_the_crowds_mean_smallest_scale_whatever_its_gaps():
    # Element 0 is guided (slices 0, 1, 2; smallest g 1.9, spread 0.1: cap 2.09); elements 1 and 2 are
    # the crowd, smallest g 1.5 and 2.5: the crowd's scale is 2.0. Slice 0 grazes another element
    # (overlap, no gap), yet grows by the step; slice 1 grows only to the crowd's 2.0; slice 2, above
    # it, keeps its g. Slice 3 (element 1) is free and grows as before, to at most 1.65.
    # Every guided slice counts as touching (gap 0) for the stop criterion.
    scale = floats([1.9, 1.99, 2.1, 1.5])
    gap_out = wp.zeros(4, dtype=wp.float32)
    launch_growth(
        scale,
        gap_out,
        slice_element=[0, 0, 0, 1],
        step=0.02,
        spread=0.1,
        min_scale=[1.9, 1.5, 2.5],
        vertex_gap=[0, 0, 50, 50, 50, 50, 50, 50],
        vertex_overlap=[1, 1, 0, 0, 0, 0, 0, 0],
        element_guided=[1, 0, 0],
    )
    np.testing.assert_allclose(scale.numpy(), [1.92, 2.0, 2.1, 1.52], rtol=1e-6)
    np.testing.assert_allclose(gap_out.numpy(), [0, 0, 0, 50])


def test_a_guided_slice_pauses_while_another_element_lies_deep_in_it():
    # Guided element 0 and crowd element 1 (smallest g 2.0), three slices each, two outline vertices
    # a slice. Index 0: a vertex of crowd slice 3 lies inside element 0 (half its outline, past the
    # 10 % share): guided slice 0 pauses. Index 1: a vertex of guided slice 1 lies inside element 1,
    # its own overlap, which does not pause it. Index 2 is clear. The crowd grows as its gaps allow.
    scale = floats([1.0, 1.0, 1.0, 2.0, 2.0, 2.0])
    gap_out = wp.zeros(6, dtype=wp.float32)
    inside = [-1] * 12
    inside[6] = 0  # slice 3's first vertex, inside element 0
    inside[2] = 1  # slice 1's first vertex, inside element 1
    launch_growth(
        scale,
        gap_out,
        slice_element=[0, 0, 0, 1, 1, 1],
        step=0.01,
        min_scale=[1.0, 2.0],
        vertex_gap=[50] * 12,
        vertex_inside=inside,
        element_guided=[1, 0],
    )
    np.testing.assert_allclose(scale.numpy(), [1.0, 1.01, 1.01, 2.01, 2.01, 2.01], rtol=1e-6)


def test_with_no_crowd_a_guided_slice_grows_on_its_own_gaps():
    # Every element guided: there is no crowd to follow, and the usual pause and cap apply.
    scale = floats([1.0, 1.0])
    gap_out = wp.zeros(2, dtype=wp.float32)
    launch_growth(
        scale,
        gap_out,
        slice_element=[0, 1],
        step=0.01,
        min_scale=[1, 1],
        vertex_gap=[50, 50, 50, 2],
        element_guided=[1, 1],
    )
    np.testing.assert_allclose(scale.numpy(), [1.01, 1.0], rtol=1e-6)
    np.testing.assert_allclose(gap_out.numpy(), [50, 2])


def test_time_torsion_turns_a_slice_toward_its_neighbour_in_time():
    # One element, two slices of two vertices each, scripted alike; slice 1 has turned a quarter turn.
    reference = vec3s([[1, 0, 0], [-1, 0, 0], [1, 0, 500], [-1, 0, 500]])
    positions = vec3s([[1, 0, 0], [-1, 0, 0], [0, 1, 500], [0, -1, 500]])
    centroids = wp.array(np.zeros((2, 2), np.float32), dtype=wp.vec2)
    turn = wp.zeros(2, dtype=wp.float32)
    wp.launch(
        F.slice_turn_kernel,
        2,
        inputs=[0, reference, ints([0, 2]), ints([2, 2]), centroids, positions, centroids],
        outputs=[turn],
    )
    np.testing.assert_allclose(turn.numpy(), [0.0, np.pi / 2], atol=1e-6)
    forces = wp.zeros(4, dtype=wp.vec3)
    wp.launch(
        F.time_torsion_kernel,
        4,
        inputs=[0, ints([0, 0, 1, 1]), ints([0, 0]), 2.0, positions, centroids, turn],
        outputs=[forces],
    )
    # Slice 0 is pushed a quarter turn forward (counter-clockwise), slice 1 as far back:
    # k * dphi * u_perp with u_perp = (-u_y, u_x).
    q = 2.0 * np.pi / 2
    np.testing.assert_allclose(forces.numpy(), [[0, q, 0], [0, -q, 0], [q, 0, 0], [-q, 0, 0]], atol=1e-5)
    # The same two slices as the ends of two elements: neither is the other's neighbour in time, so
    # neither turns toward the other.
    forces.zero_()
    wp.launch(
        F.time_torsion_kernel,
        4,
        inputs=[0, ints([0, 0, 1, 1]), ints([0, 1]), 2.0, positions, centroids, turn],
        outputs=[forces],
    )
    np.testing.assert_array_equal(forces.numpy(), np.zeros((4, 3)))


def test_the_drift_limit_pulls_a_slice_that_jumped_back_toward_its_neighbours():
    # Element 0 has three slices, element 1 two, one vertex each. References sit at the origin except
    # element 0's middle slice, scripted at (5, 0): drift is the centroid minus the reference.
    # Drifts: element 0 (0, 0), (30, 0), (0, 0); element 1 (0, 0), (0, 8). Limit 10.
    reference = wp.array(np.array([[0, 0], [5, 0], [0, 0], [0, 0], [0, 0]], np.float32), dtype=wp.vec2)
    positions = vec3s([[0, 0, 0], [35, 0, 250], [0, 0, 500], [0, 0, 0], [0, 8, 500]])
    centroids = wp.array(np.array([[0, 0], [35, 0], [0, 0], [0, 0], [0, 8]], np.float32), dtype=wp.vec2)
    shift = wp.full(5, wp.vec2(7.0, 7.0), dtype=wp.vec2)  # stale values: the kernel starts from zero
    drift = wp.zeros(5, dtype=wp.vec2)
    wp.launch(
        C.slice_drift_kernel,
        2,
        inputs=[0, ints([0, 3]), ints([3, 2]), reference, 10.0, centroids],
        outputs=[drift, shift],
    )
    # Forward sweep: pair (0, 1) is 30 apart, 20 over: each side moves 10, drifts (10, 20, 0); pair
    # (1, 2) is then 20 apart, 10 over: 5 each, drifts (10, 15, 5). The backward sweep finds both
    # pairs within the limit. Element 1's pair is within it and asks nothing.
    np.testing.assert_allclose(shift.numpy(), [[10, 0], [-15, 0], [5, 0], [0, 0], [0, 0]], atol=1e-5)
    wp.launch(C.slice_shift_kernel, 5, inputs=[0, ints([0, 1, 2, 3, 4]), shift], outputs=[positions])
    np.testing.assert_allclose(
        positions.numpy(), [[10, 0, 0], [20, 0, 250], [5, 0, 500], [0, 0, 0], [0, 8, 500]], atol=1e-5
    )


def test_a_probe_sees_a_tube_leave_the_container_between_two_slices():
    # A square container with a square hole [40, 60]^2; a time edge from (30, 50, 0) to (70, 50, 20)
    # has both ends inside, its midpoint (50, 50, 10) in the hole, 10 from each of the hole's sides:
    # pulled k * 10 toward one of them (which one is a tie). A second probe sits well inside.
    loops = [square(0, 100), square(40, 60, clockwise=True)]
    a = np.concatenate(loops)
    b = np.concatenate([np.roll(loop, -1, axis=0) for loop in loops])
    clearance = container_clearance(Polygon(loops[0], loops[1:]))
    force = vec3s([[1, 2, 0], [0, 0, 0]])  # what the collision kernel left: added to, not replaced
    outside = wp.full(2, 7, dtype=wp.int32)
    wp.launch(
        B.probe_boundary_kernel,
        2,
        inputs=[
            0,
            ints([0, 2]),
            ints([1, 2]),
            floats([0.5, 0.5]),
            *static_container(a, b, clearance),
            10.0,
            vec3s([[30, 50, 0], [70, 50, 20], [10, 10, 0]]),
        ],
        outputs=[force, outside],
    )
    np.testing.assert_array_equal(outside.numpy(), [1, 0])
    pull = force.numpy()[0] - np.array([1, 2, 0])
    assert np.linalg.norm(pull) == pytest.approx(100.0, rel=1e-6) and pull[2] == 0.0
    np.testing.assert_array_equal(force.numpy()[1], [0, 0, 0])


def test_fast_elements_get_more_probes_per_time_edge():
    from solver.model_build import MAX_PROBES_PER_EDGE, PROBE_SPACING, probes_per_edge, time_edge_probes

    still = np.zeros((4, 3, 2))
    # A guide stepping 67 units from slice to slice (the reduced snake chasing the bird) needs probes
    # at most 10 apart: 6 between the ends of each time edge.
    moving = still.copy()
    moving[:, :, 0] += (np.arange(4) * 67.0)[:, None]
    assert probes_per_edge(still, 1) == 1 and probes_per_edge(still, 0) == 0
    assert probes_per_edge(moving, 1) == int(np.ceil(67.0 / PROBE_SPACING)) - 1 == 6
    assert probes_per_edge(moving * 10, 1) == MAX_PROBES_PER_EDGE
    a, b, w = time_edge_probes(100, 3, 5, 2, 3)  # 2 boundary vertices of 5, 3 slices, 3 probes per edge
    assert list(a) == [100] * 3 + [101] * 3 + [105] * 3 + [106] * 3
    np.testing.assert_array_equal(b, a + 5)
    np.testing.assert_allclose(w, [0.25, 0.5, 0.75] * 4)


def test_outline_probes_lie_on_every_edge_of_every_slice_outline():
    from solver.model_build.probes import outline_edge_probes

    # 3 boundary vertices of 5, 2 slices, 2 probes per edge: edges 0-1, 1-2 and 2-0 of each slice.
    a, b, w = outline_edge_probes(100, 2, 5, 3, 2)
    assert list(a) == [100, 100, 101, 101, 102, 102, 105, 105, 106, 106, 107, 107]
    assert list(b) == [101, 101, 102, 102, 100, 100, 106, 106, 107, 107, 105, 105]
    np.testing.assert_allclose(w, [1 / 3, 2 / 3] * 6)
    assert [len(x) for x in outline_edge_probes(0, 4, 9, 6, 0)] == [0, 0, 0]


def test_grid_segments_are_runs_of_one_cell_and_element_in_key_order():
    # Cell 20, one time cell of 20. Five triangles (centroids given): element 1 twice in cell (1, 1, 1)
    # and once in (2, 1, 1); element 0 once in (1, 1, 1) and once in (2, 1, 1). Sorted by (cell, element):
    # [(1,1,1) e0], [(1,1,1) e1 x2], [(2,1,1) e0], [(2,1,1) e1].
    offsets = np.array([[-1, -1, 0], [1, -1, 0], [0, 2, 0]], dtype=np.float64)  # centroid at the origin
    centroids = [(30, 30, 30), (32, 34, 30), (26, 24, 36), (50, 30, 30), (52, 28, 30)]
    elements = [1, 0, 1, 1, 0]
    points = np.concatenate([c + offsets for c in np.array(centroids, dtype=np.float64)])
    envelope = wp.array(np.arange(15, dtype=np.int32).reshape(5, 3), dtype=wp.vec3i)
    grid = CollisionGrid(5, 2, 20.0, 500.0, 500.0, "cpu")
    grid.build(vec3s(points), envelope, ints(elements))
    assert grid.segment_count.numpy()[0] == 4
    np.testing.assert_array_equal(grid.segment_start.numpy()[:4], [0, 1, 3, 4])
    np.testing.assert_array_equal(grid.segment_end.numpy()[:4], [1, 3, 4, 5])
    np.testing.assert_array_equal(grid.segment_element.numpy()[:4], [0, 1, 0, 1])
    np.testing.assert_array_equal(grid.segment_weight.numpy()[:4], [1, 2, 1, 1])
    np.testing.assert_allclose(
        grid.segment_point.numpy()[:4], [[32, 34, 30], [28, 27, 33], [52, 28, 30], [50, 30, 30]], rtol=1e-6
    )
    # The box of segment 1 holds both of its triangles' corners.
    np.testing.assert_allclose(grid.segment_lo.numpy()[1], [25, 23, 30], rtol=1e-6)
    np.testing.assert_allclose(grid.segment_hi.numpy()[1], [31, 32, 36], rtol=1e-6)
    # MARGIN (3) cells of slack: box (1, 1, 1) is grid cell (4, 4, 2) (one time cell of slack).
    dims = grid.dims
    start = grid.cell_start.numpy()
    assert start.shape[0] == dims[0] * dims[1] * dims[2] + 1
    for cell_xyz, (a, b) in (((4, 4, 2), (0, 2)), ((5, 4, 2), (2, 4))):
        cell = (cell_xyz[2] * dims[1] + cell_xyz[1]) * dims[0] + cell_xyz[0]
        assert (start[cell], start[cell + 1]) == (a, b)
    # Every cell before the first holds nothing and starts at 0, every cell after the last at 4.
    assert (np.diff(start) > 0).sum() == 2 and start[0] == 0 and start[-1] == 4


def test_the_collision_pass_says_which_element_a_vertex_is_inside():
    # Vertex 0 (element 0) behind the face of element 1's triangle (reversed winding: inside),
    # then in front of it (outside); interior vertices are never written.
    for triangle, expected in (([1, 3, 2], 1), ([1, 2, 3], -1)):
        positions = vec3s(FACING_VERTEX)
        envelope = wp.array(np.array([triangle], dtype=np.int32), dtype=wp.vec3i)
        grid = CollisionGrid(1, 2, 20.0, 500.0, 500.0, "cpu")
        grid.build(positions, envelope, ints([1]))
        _, _, inside = launch_collision(
            positions, [0, 1, 1, 1], [0], envelope, grid, k_penetration=5.0, with_inside=True
        )
        assert list(inside) == [expected, -2, -2, -2]
