"""The solver in an animated container: the boundary force at each point's own time,
conservative clearance grids, placement inside the container at every time, packs that follow a
shrinking or growing container, the secondary pass's free space, checkpoints and mirror.

Scenes are squares (side 20 = the 500-unit box) with small discs, 6 slices, a few hundred
iterations. A vertex at slice s has z = t_s * 500 (box units), which picks its container keys.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import shapely
import warp as wp
from scenes import circle, element  # noqa: E402
from shapely.geometry import Polygon

from apak_scene.scene import Container, ContainerKeys, Guide, Options, Scene  # noqa: E402
from solver.kernels import boundary as B  # noqa: E402
from solver.model_build import build_model, layout_scene  # noqa: E402
from solver.model_build.container import animated_clearance, container_clearance  # noqa: E402
from solver.model_build.placement import (
    PlacementError,
    container_key_segments,
    container_polygon,
    container_segments,
    slice_polygons,
)
from solver.run.checkpoint import scene_digest  # noqa: E402
from solver.run.loop import pack  # noqa: E402
from solver.run.mirror import MirrorError, half_scene  # noqa: E402
from solver.run.negative_space import find_tubes  # noqa: E402
from solver.types import CLEARANCE_CELL, CLEARANCE_ORIGIN, BoxFrame  # noqa: E402

wp.init()
ORIGIN = wp.vec2(CLEARANCE_ORIGIN, CLEARANCE_ORIGIN)
IDENTITY = BoxFrame(origin=np.zeros(2), scale=1.0)  # scene units are box units


def square(side: float, centre=(0.0, 0.0)) -> np.ndarray:
    h = side / 2.0
    return np.array([[-h, -h], [h, -h], [h, h], [-h, h]]) + np.asarray(centre, dtype=np.float64)


def animated(outers: list[np.ndarray], times: list[float], periodic: bool = True) -> Container:
    keys = ContainerKeys(times=np.array(times, dtype=np.float64), outer=np.stack(outers), periodic=periodic)
    return Container(prim_path="/Scene/Container", outer=keys.at(0.0)[0], keys=keys)


def disc_scene(container: Container, **options) -> Scene:
    base = Options(
        slices=6,
        frames=12,
        element_count=6,
        growth_rate=0.2,
        max_iterations=400,
        coarse_slices=0,
        stall_window=0,
        boundary_samples=10,
        auto_boundary_samples=False,
    )
    return Scene(
        path="",
        container=container,
        library=[element("disc", circle(1.0, 16))],
        guides=[],
        options=replace(base, **options),
    )


def outline(e, s: int) -> np.ndarray:
    return e.slice_vertices[s][e.boundary]


def farthest_outside(packing, s: int) -> float:
    """How far the farthest outline vertex of slice s lies outside the container at that slice's time."""
    region = Polygon(*packing.container_at(packing.elements[0].slice_times[s]))
    worst = 0.0
    for e in packing.elements:
        points = shapely.points(outline(e, s))
        out = ~shapely.contains(region, points)
        if out.any():
            worst = max(worst, float(shapely.distance(region.exterior, points[out]).max()))
    return worst


def mean_area(packing, s: int) -> float:
    return float(np.mean([Polygon(outline(e, s)).area for e in packing.elements]))


# -- the kernel ---------------------------------------------------------------------------------------


def boundary_launch(container: Container, points, k: float = 10.0, use_clearance: bool = True):
    """Forces and outside flags of `boundary_kernel` at spacetime points (box units, period 500)."""
    segments = container_key_segments(container, IDENTITY)
    clearance = animated_clearance(container, IDENTITY, segments)
    if not use_clearance:
        clearance = -np.ones_like(clearance)
    forces = wp.zeros(len(points), dtype=wp.vec3)
    outside = wp.full(len(points), 7, dtype=wp.int32)
    wp.launch(
        B.boundary_kernel,
        len(points),
        inputs=[
            0,
            wp.array(segments[:, :, 0].reshape(-1, 2).astype(np.float32), dtype=wp.vec2),
            wp.array(segments[:, :, 1].reshape(-1, 2).astype(np.float32), dtype=wp.vec2),
            wp.array((container.keys.times * 500.0).astype(np.float32), dtype=wp.float32),
            500.0,
            int(container.keys.periodic),
            wp.array(clearance.astype(np.float32), dtype=wp.float32),
            ORIGIN,
            CLEARANCE_CELL,
            k,
            wp.array(np.asarray(points, np.float32), dtype=wp.vec3),
        ],
        outputs=[forces, outside],
    )
    return forces.numpy(), outside.numpy()


def test_a_point_between_keys_is_pulled_to_the_interpolated_edge():
    # A square about (250, 250) shrinking from side 200 (t = 0) to side 100 (t = 0.5), then back (periodic).
    shrinking = animated([square(200.0, (250, 250)), square(100.0, (250, 250))], [0.0, 0.5])
    # At z = 125 and z = 375 (w = 1/2 either way) the side is 150: the right edge at x = 325.
    # (340, 250) is 15 outside it: k * 15 to the left; (320, 250) is inside at those times.
    # At z = 250 (the small key) (280, 250) is inside and (310, 250) 10 outside; at z = 0 (the large key)
    # (340, 250) is inside.
    points = [
        [340, 250, 125],
        [340, 250, 375],
        [320, 250, 125],
        [280, 250, 250],
        [310, 250, 250],
        [340, 250, 0],
        [250, 330, 125],
        [250, 330, 500],
    ]
    f, outside = boundary_launch(shrinking, points)
    np.testing.assert_allclose(f[0], [-150, 0, 0], rtol=1e-5)
    np.testing.assert_allclose(f[1], [-150, 0, 0], rtol=1e-5)
    np.testing.assert_allclose(f[4], [-100, 0, 0], rtol=1e-5)
    np.testing.assert_allclose(f[6], [0, -50, 0], rtol=1e-5)  # the top edge at y = 325
    for i in (2, 3, 5, 7):  # z = 500 wraps to the first key: inside
        np.testing.assert_array_equal(f[i], 0.0)
    np.testing.assert_array_equal(outside, [1, 1, 0, 0, 1, 0, 1, 0])


def test_keys_that_do_not_loop_hold_their_ends():
    held = animated([square(200.0, (250, 250)), square(100.0, (250, 250))], [0.2, 0.5], periodic=False)
    # Before t = 0.2 the side is 200 (x up to 350); at t = 0.35 it is 150; after 0.5, 100 (x up to 300).
    f, outside = boundary_launch(held, [[340, 250, 50], [340, 250, 175], [340, 250, 450], [360, 250, 0]])
    np.testing.assert_array_equal(f[0], 0.0)
    np.testing.assert_allclose(f[1], [-150, 0, 0], rtol=1e-5)
    np.testing.assert_allclose(f[2], [-400, 0, 0], rtol=1e-5)
    np.testing.assert_allclose(f[3], [-100, 0, 0], rtol=1e-5)
    np.testing.assert_array_equal(outside, [0, 1, 1, 1])


@wp.kernel
def _keys_at_kernel(
    z: wp.array(dtype=wp.float32),
    key_t: wp.array(dtype=wp.float32),
    periodic: int,
    k0: wp.array(dtype=wp.int32),
    k1: wp.array(dtype=wp.int32),
    w: wp.array(dtype=wp.float32),
):
    i = wp.tid()
    a, b, blend = B.container_keys_at(z[i], key_t, 500.0, periodic)
    k0[i] = a
    k1[i] = b
    w[i] = blend


@pytest.mark.parametrize("periodic", [True, False])
def test_the_kernel_picks_the_keys_that_ContainerKeys_picks(periodic):
    times = np.array([0.1, 0.35, 0.4, 0.8])
    keys = ContainerKeys(times=times, outer=np.zeros((4, 3, 2)), periodic=periodic)
    t = np.concatenate([np.linspace(-0.2, 1.2, 57), times, [0.0, 1.0]])
    n = len(t)
    k0, k1, w = (wp.zeros(n, dtype=wp.int32), wp.zeros(n, dtype=wp.int32), wp.zeros(n, dtype=wp.float32))
    wp.launch(
        _keys_at_kernel,
        n,
        inputs=[
            wp.array((t * 500).astype(np.float32), dtype=wp.float32),
            wp.array((times * 500).astype(np.float32), dtype=wp.float32),
            int(periodic),
        ],
        outputs=[k0, k1, w],
    )
    for i, ti in enumerate(t):
        e0, e1, ew = keys.weights(float(np.clip(ti, 0, 1)) if not periodic else float(ti))
        # A blend of 1 toward the next key is that key: either reading is the same shape.
        got = (1 - w.numpy()[i]) * np.eye(4)[k0.numpy()[i]] + w.numpy()[i] * np.eye(4)[k1.numpy()[i]]
        want = (1 - ew) * np.eye(4)[e0] + ew * np.eye(4)[e1]
        np.testing.assert_allclose(got, want, atol=1e-5, err_msg=f"t = {ti}")


def test_the_clearance_grids_are_conservative_over_each_interval():
    # A square that moves right and shrinks, with a hole that moves up: a point settled by an interval's
    # grid must be inside at every time of it, so the grids change no force and no flag.
    outers = [square(300.0, (230, 250)), square(200.0, (300, 250)), square(260.0, (250, 260))]
    holes = [square(40.0, (230, 200))[::-1], square(40.0, (300, 260))[::-1], square(40.0, (250, 300))[::-1]]
    keys = ContainerKeys(times=np.array([0.0, 0.3, 0.7]), outer=np.stack(outers), holes=[np.stack(holes)])
    moving = Container(prim_path="/C", outer=outers[0], holes=[holes[0]], keys=keys)
    rng = np.random.default_rng(5)
    points = np.column_stack([rng.uniform(50, 450, (3000, 2)), rng.uniform(0, 500, 3000)])
    with_grid, flags = boundary_launch(moving, points)
    without, flags_without = boundary_launch(moving, points, use_clearance=False)
    np.testing.assert_array_equal(with_grid, without)
    np.testing.assert_array_equal(flags, flags_without)
    # Each interval's grid still settles a good part of the inside (10-unit cells, a square of side 200
    # or more inside throughout): the look-up is worth having.
    clearance = animated_clearance(moving, IDENTITY, container_key_segments(moving, IDENTITY))
    n = clearance.shape[1]
    assert clearance.shape == (3 * n, n)
    assert all((clearance[k * n : (k + 1) * n] > 0).sum() > 150 for k in range(3))


# -- the model ----------------------------------------------------------------------------------------


def test_a_static_container_is_one_key_with_todays_arrays():
    scene = disc_scene(Container(prim_path="/Scene/Container", outer=square(20.0)))
    model, _, layout = build_model(scene)
    segments = container_segments(scene.container, layout.frame)
    np.testing.assert_array_equal(model.container_a.numpy(), segments[:, 0].astype(np.float32))
    np.testing.assert_array_equal(model.container_key_t.numpy(), [0.0])
    np.testing.assert_array_equal(
        model.container_clearance.numpy(),
        container_clearance(container_polygon(scene.container, layout.frame)).astype(np.float32),
    )
    assert model.container_key_t.shape[0] == 1


def test_an_animated_model_holds_every_key_in_box_units():
    scene = disc_scene(animated([square(20.0), square(10.0, (2, 0))], [0.0, 0.5]))
    model, _, layout = build_model(scene)
    # The box frames the union over the keys: side 20, so the frame is the large key's.
    assert layout.frame.scale == pytest.approx(25.0)
    a = model.container_a.numpy().reshape(2, 4, 2)
    np.testing.assert_allclose(a[1], layout.frame.to_box(square(10.0, (2, 0))), rtol=1e-6)
    np.testing.assert_allclose(model.container_key_t.numpy(), [0.0, 250.0])
    assert model.container_periodic == 1 and model.container_key_t.shape[0] == 2


# -- placement ----------------------------------------------------------------------------------------


def sideways() -> Container:
    """A 20 x 10 rectangle that moves 6 to the right by t = 0.5 and back."""
    rect = np.array([[-10.0, -5.0], [10.0, -5.0], [10.0, 5.0], [-10.0, 5.0]])
    return animated([rect, rect + [6.0, 0.0]], [0.0, 0.5])


def test_every_initial_slice_lies_inside_the_container_at_its_time():
    container = sideways()
    # A guide that rides along with the container, at its middle.
    targets = np.array([[0.0, 0.0, 0.0], [6.0, 0.0, 0.5], [0.0, 0.0, 1.0]])
    guide = Guide(element=element("rider", circle(1.0, 16)), targets=targets)
    scene = replace(disc_scene(container, element_count=8), guides=[guide])
    layout = layout_scene(scene)
    assert len(layout.placed) == 9
    times = layout.placed[0].spacetime.slice_times
    for p in layout.placed:
        for s, poly in enumerate(slice_polygons(p)):
            assert container_polygon(container, layout.frame, times[s]).contains(poly), (p.name, s)
    # The guided element keeps its targets: its anchor sits on them at every slice.
    rider = layout.placed[0]
    np.testing.assert_allclose(rider.positions[:, rider.anchor], rider.targets)
    np.testing.assert_allclose(layout.frame.to_scene(rider.targets)[:, 0], [0, 2.4, 4.8, 4.8, 2.4, 0], atol=1e-9)


def test_a_guide_left_behind_by_the_container_is_refused():
    # Standing at x = -8 while the container moves 6 to the right: outside at t = 0.5.
    targets = np.array([[-8.0, 0.0, 0.0], [-8.0, 0.0, 1.0]])
    guide = Guide(element=element("stay", circle(1.0, 16)), targets=targets)
    scene = replace(disc_scene(sideways(), element_count=0), library=[], guides=[guide])
    with pytest.raises(PlacementError, match="stay leaves the container at slice"):
        layout_scene(scene)


def test_no_common_region_leaves_no_room_for_unguided_elements():
    jumping = animated([square(4.0), square(4.0, (10, 0))], [0.0, 0.5])
    with pytest.raises(PlacementError, match="no part of the animated container"):
        layout_scene(disc_scene(jumping))


# -- packs --------------------------------------------------------------------------------------------


def test_a_shrinking_square_pushes_the_elements_inward():
    # Side 20 at t = 0 to side 10 at t = 1 (no loop). The elements start as placed in the static side-20
    # square (the same box), so at the late slices they start far outside the container.
    shrinking = disc_scene(animated([square(20.0), square(10.0)], [0.0, 1.0], periodic=False), loop=False)
    start = layout_scene(disc_scene(Container(prim_path="/Scene/Container", outer=square(20.0)), loop=False))
    small = Polygon(square(10.0))
    last = [start.frame.to_scene(p.positions[-1][: p.spacetime.boundary_count]) for p in start.placed]
    assert (
        max(
            float(shapely.distance(small.exterior, shapely.points(o)).max())
            for o in last
            if not small.contains(Polygon(o))
        )
        > 3.0
    )
    packing = pack(shrinking, layout=start)
    areas = [Polygon(*packing.container_at(t)).area for t in packing.elements[0].slice_times]
    assert areas[-1] == pytest.approx(areas[0] / 4)
    for s in range(6):
        assert farthest_outside(packing, s) < 0.25, s  # 2.5 % of the small square's side


def test_a_growing_container_lets_the_elements_grow():
    # Side 10 at t = 0 and t = 1, side 20 at t = 0.5. Slices may differ in g by up to growth_spread = 1
    # (the default 0.05 holds every slice of an element to nearly one size).
    options = dict(element_count=10, growth_spread=1.0, max_iterations=500)
    growing = pack(disc_scene(animated([square(10.0), square(20.0)], [0.0, 0.5]), **options))
    still = pack(disc_scene(Container(prim_path="/Scene/Container", outer=square(10.0)), **options))
    grown = (mean_area(growing, 2) + mean_area(growing, 3)) / (mean_area(growing, 0) + mean_area(growing, 5))
    held = (mean_area(still, 2) + mean_area(still, 3)) / (mean_area(still, 0) + mean_area(still, 5))
    assert grown > 1.08 and held < 1.06
    for s in (0, 5):
        assert farthest_outside(growing, s) < 0.1


# -- secondary pass, checkpoints, mirror ---------------------------------------------------------------


def test_free_space_per_slice_is_inside_that_slice_container():
    # No occupied polygons: the widest still tube through a square that shrinks from half side 40 to 20
    # and back is as wide as the smallest square allows.
    halves = [40, 30, 20, 30]
    outer = np.stack([square(2.0 * h, (50, 50)) for h in halves])
    tube = find_tubes(outer, [], [[] for _ in halves], min_radius=5.0, max_step=2.0, loop=True, cell=2.0)[0]
    assert abs(tube.radius - 20.0) <= 2.0 * (1 / np.sqrt(2) + 0.25)
    assert abs(tube.radii[0] - 40.0) <= 2.0 * (1 / np.sqrt(2) + 0.25)
    with pytest.raises(ValueError, match="needs 4 outlines"):
        find_tubes(outer[:3], [], [[] for _ in halves], min_radius=5.0, max_step=2.0, loop=True)


def test_the_checkpoint_digest_includes_the_keys():
    a = disc_scene(animated([square(20.0), square(10.0)], [0.0, 0.5]))
    b = disc_scene(animated([square(20.0), square(12.0)], [0.0, 0.5]))
    static = disc_scene(Container(prim_path="/Scene/Container", outer=square(20.0)))
    assert scene_digest(a, 1) != scene_digest(b, 1)
    assert scene_digest(a, 1) != scene_digest(static, 1)


def test_mirror_refuses_an_animated_container():
    scene = disc_scene(animated([square(20.0), square(10.0)], [0.0, 0.5]), mirror="x")
    with pytest.raises(MirrorError, match="/Scene/Container: apak:option:mirror needs a static container"):
        half_scene(scene)
    assert issubclass(MirrorError, ValueError)


def test_coarse_stage_secondary_pass_and_threads_in_an_animated_container():
    scene = disc_scene(
        animated([square(20.0), square(14.0, (1, 0))], [0.0, 0.5]),
        slices=12,
        coarse_slices=4,
        refine_iterations=100,
        secondary_elements=2,
        element_count=5,
        max_iterations=300,
    )
    one, two = pack(scene, threads=1), pack(scene, threads=2)
    assert [e.secondary for e in one.elements].count(True) == 2
    for a, b in zip(one.elements, two.elements, strict=True):
        np.testing.assert_array_equal(a.slice_vertices, b.slice_vertices)  # bit-identical for any thread count
    for s in range(12):
        assert farthest_outside(one, s) < 0.1, s


# -- the hard wall: corners and projection ---------------------------------------------------------------


@wp.kernel
def _corner_share_kernel(c: wp.vec2, a: wp.vec2, b: wp.vec2, margin: float, out: wp.array(dtype=wp.vec2)):
    depth = B.corner_depth(c, a, b, margin)
    out[0] = B.corner_share(c, a, b, 1, depth)
    out[1] = B.corner_share(c, a, b, 0, depth)


def corner_shares(c, a, b, margin: float = 0.0) -> np.ndarray:
    out = wp.zeros(2, dtype=wp.vec2, device="cpu")
    wp.launch(_corner_share_kernel, dim=1, inputs=[wp.vec2(*c), wp.vec2(*a), wp.vec2(*b), margin, out], device="cpu")
    return out.numpy()


def test_an_edge_over_a_corner_moves_to_pass_through_it():
    # Edge (0, 0) -> (2, 0), the element above it (on its left). A corner 0.5 deep at s = 1/2: both
    # ends move 0.5 up (weight (1 - s) / ((1 - s)^2 + s^2) = 1). At s = 1/4 (x = 0.5): weights 1.2 and 0.4,
    # and the edge's point at s then moves 0.75 * 1.2 * 0.5 + 0.25 * 0.4 * 0.5 = 0.5, onto the corner.
    np.testing.assert_allclose(corner_shares((1.0, 0.5), (0.0, 0.0), (2.0, 0.0)), [[0.0, 0.5], [0.0, 0.5]], atol=1e-6)
    np.testing.assert_allclose(corner_shares((0.5, 0.5), (0.0, 0.0), (2.0, 0.0)), [[0.0, 0.6], [0.0, 0.2]], atol=1e-6)
    # Below the edge (outside the element), beyond its ends, or deeper than its length: no move.
    for corner in ((1.0, -0.5), (-0.5, 0.5), (2.5, 0.5), (1.0, 2.5)):
        np.testing.assert_array_equal(corner_shares(corner, (0.0, 0.0), (2.0, 0.0)), np.zeros((2, 2)))
    # With a margin the edge keeps that far clear: a corner 0.5 below it moves it 1.5 up at margin 2.
    np.testing.assert_allclose(
        corner_shares((1.0, -0.5), (0.0, 0.0), (2.0, 0.0), margin=2.0), [[0.0, 1.5], [0.0, 1.5]], atol=1e-6
    )


def test_every_outline_point_is_a_corner_and_reflex_ones_keep_a_margin():
    from solver.model_build.container import container_corners
    from solver.types import REFLEX_MARGIN

    ell = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], dtype=np.float64)  # counter-clockwise
    hole = square(0.2, (0.5, 0.5))[::-1]  # clockwise: every corner of a hole juts into the region
    points, margins = container_corners([[ell, hole]], IDENTITY)
    assert points.shape == (1, 10, 2)
    np.testing.assert_array_equal(points[0, :6], ell)
    np.testing.assert_array_equal(margins, [0, 0, 0, REFLEX_MARGIN, 0, 0] + [REFLEX_MARGIN] * 4)
    # A corner reflex at one key only keeps its margin at every key, and every point blends key to key.
    bent = ell.copy()
    bent[3] = [1.5, 1.5]  # convex at this key
    points, margins = container_corners([[bent], [ell]], IDENTITY)
    np.testing.assert_array_equal(points[:, 3], [[1.5, 1.5], [1.0, 1.0]])
    assert margins[3] == REFLEX_MARGIN
    assert not container_corners([[square(1.0)]], IDENTITY)[1].any()


def test_no_vertex_is_left_outside_a_moving_container():
    # A square sliding 4 units right over the loop and back: at every slice every outline vertex is
    # inside the container at that slice's time (the hard wall), not merely near it.
    sliding = animated([square(20.0), square(20.0, (4.0, 0.0))], [0.0, 0.5])
    packing = pack(disc_scene(sliding, element_count=8))
    for s in range(6):
        assert farthest_outside(packing, s) < 1e-3, s


def corner_pushes(ring: np.ndarray, corner, margin: float = 2.0) -> np.ndarray:
    """corner_push_kernel on one slice whose outline is `ring` (counter-clockwise), one static corner
    keeping `margin` (a reflex one's)."""
    n = len(ring)
    out = wp.zeros(n, dtype=wp.vec2, device="cpu")
    index = np.arange(n)
    wp.launch(
        B.corner_push_kernel,
        n,
        device="cpu",
        inputs=[
            0,
            wp.array(index.astype(np.int32), dtype=wp.int32),
            wp.array(np.roll(index, 1).astype(np.int32), dtype=wp.int32),
            wp.array(np.roll(index, -1).astype(np.int32), dtype=wp.int32),
            wp.zeros(n, dtype=wp.int32),
            wp.zeros(1, dtype=wp.int32),
            wp.full(1, n, dtype=wp.int32),
            wp.array(np.array([corner], np.float32), dtype=wp.vec2),
            wp.full(1, margin, dtype=wp.float32),
            wp.zeros(1, dtype=wp.float32),
            500.0,
            1,
            wp.full((1, 1), -1.0, dtype=wp.float32),
            ORIGIN,
            CLEARANCE_CELL,
            wp.array(np.column_stack([ring, np.zeros(n)]).astype(np.float32), dtype=wp.vec3),
        ],  # no cell settled
        outputs=[out],
    )
    return out.numpy()


def test_only_a_corner_inside_the_outline_or_near_it_pushes_it():
    # A bar 20 long and 10 wide (box units; the margin is 2): a corner 1 above its bottom edge is
    # inside it, 3 deep with the margin, and moves that edge's ends 3 up (s = 1/2: weight 1 each); one
    # 1 below the bottom edge is outside but within the margin: 1 up. One 15 above the bottom edge
    # (5 beyond the top) is in front of the bottom edge within its length, but outside the bar, and
    # farther than the margin from the top edge: nothing moves.
    bar = np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 10.0], [0.0, 10.0]])
    np.testing.assert_allclose(corner_pushes(bar, (10.0, 1.0)), [[0, 3], [0, 3], [0, 0], [0, 0]], atol=1e-5)
    np.testing.assert_allclose(corner_pushes(bar, (10.0, -1.0)), [[0, 1], [0, 1], [0, 0], [0, 0]], atol=1e-5)
    np.testing.assert_array_equal(corner_pushes(bar, (10.0, 15.0)), np.zeros((4, 2)))
    # A convex outline point keeps no margin: inside, it moves the edge onto itself; outside, nothing.
    np.testing.assert_allclose(corner_pushes(bar, (10.0, 1.0), margin=0.0), [[0, 1], [0, 1], [0, 0], [0, 0]], atol=1e-5)
    np.testing.assert_array_equal(corner_pushes(bar, (10.0, -1.0), margin=0.0), np.zeros((4, 2)))


def test_a_corners_inward_direction_bisects_the_containers_side_of_it():
    from solver.model_build.container import corner_inward

    # The ell (counter-clockwise): its reflex corner (1, 1) looks into the room diagonally down-left,
    # the convex corner (0, 0) up-right; a point mid-edge on (0, 0) -> (2, 0), as the edge's normal.
    ell = np.array([[0, 0], [1, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], dtype=np.float64)
    inward = corner_inward(ell)
    half = np.sqrt(0.5)
    np.testing.assert_allclose(inward[[0, 1, 4]], [[half, half], [0.0, 1.0], [-half, -half]], atol=1e-12)
    # The model's arrays carry the outer loop's, and zero on a hole's points: slices move whole off
    # the outer loop's corners only.
    from solver.model_build.container import corner_arrays

    hole = square(0.2, (0.5, 0.5))[::-1]
    arrays = corner_arrays([[ell, hole]], IDENTITY)
    # The ell's one reflex corner keeps its direction; its convex points face no container across
    # the outside, and a hole's points are left zero.
    expected = np.zeros((11, 2))
    expected[4] = inward[4]
    np.testing.assert_allclose(arrays["container_corner_inward"], expected, atol=1e-12)


def test_slices_move_off_a_notchs_corner_and_sides_only():
    from solver.model_build.container import corner_inward, slice_move_inward

    # A square with a V notch from the top: the notch's corner (5, 5) is reflex; the points mid-way
    # down its sides, (5.5, 7.5) and (4.5, 7.5), look out across the notch at its other side (from
    # (5.5, 7.5) along -inward = (-5, 1) / sqrt(26), the left side x = 5 - (y - 5) / 5 comes at
    # y = 7.71). The notch's rim (6, 10), (4, 10) looks up out of it, and the square's corners out
    # of the container: their rays meet nothing.
    loop = np.array(
        [[0, 0], [10, 0], [10, 10], [6, 10], [5.5, 7.5], [5, 5], [4.5, 7.5], [4, 10], [0, 10]], dtype=np.float64
    )
    moved = slice_move_inward(loop)
    kept = np.linalg.norm(moved, axis=1) > 0
    np.testing.assert_array_equal(np.flatnonzero(kept), [4, 5, 6])
    np.testing.assert_allclose(moved[kept], corner_inward(loop)[kept], atol=1e-12)
    np.testing.assert_allclose(moved[4], np.array([5.0, -1.0]) / np.sqrt(26.0), atol=1e-12)


def slice_corner_move(ring: np.ndarray, corner, inward) -> np.ndarray:
    """slice_corner_kernel on one slice whose outline is `ring` (counter-clockwise), one static
    container point that slices move off."""
    return slice_corner_moves(ring, [corner], [inward])


def slice_corner_moves(ring: np.ndarray, corners, inward) -> np.ndarray:
    """`slice_corner_move` with several static container points, each looking into the room along
    its `inward`."""
    n = len(ring)
    out = wp.zeros(1, dtype=wp.vec2, device="cpu")
    wp.launch(
        B.slice_corner_kernel,
        1,
        device="cpu",
        inputs=[
            0,
            wp.zeros(1, dtype=wp.int32),
            wp.full(1, n, dtype=wp.int32),
            wp.array(np.array(corners, np.float32), dtype=wp.vec2),
            wp.array(np.array(inward, np.float32), dtype=wp.vec2),
            wp.zeros(1, dtype=wp.float32),
            500.0,
            1,
            wp.array(np.column_stack([ring, np.zeros(n)]).astype(np.float32), dtype=wp.vec3),
        ],
        outputs=[out],
    )
    return out.numpy()[0]


def test_a_slice_over_a_notch_moves_whole_off_its_corner():
    # A notch's corner at (10, 8), its room below (inward (0, -1)), inside a bar 20 by 10: the corner
    # leaves the bar along +y through its top edge, 2 away, so the bar moves 2 + the margin 2 down.
    # Slanted inward (0.6, -0.8): the ray from the corner along (-0.6, 0.8) meets y = 10 after 2.5.
    bar = np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 10.0], [0.0, 10.0]])
    np.testing.assert_allclose(slice_corner_move(bar, (10.0, 8.0), (0.0, -1.0)), [0.0, -4.0], atol=1e-5)
    np.testing.assert_allclose(slice_corner_move(bar, (10.0, 8.0), (0.6, -0.8)), [2.7, -3.6], atol=1e-5)
    # A point outside the bar, or one slices do not move off (its direction zero: a convex point
    # that faces no container across the outside), moves nothing.
    np.testing.assert_array_equal(slice_corner_move(bar, (10.0, 11.0), (0.0, -1.0)), [0.0, 0.0])
    np.testing.assert_array_equal(slice_corner_move(bar, (10.0, 8.0), (0.0, 0.0)), [0.0, 0.0])
    # Two points inside looking the same way: the deeper one's move, which takes both out (the bar's
    # top edge 2 and 1 away), not the sum, nor the shallower one's, which leaves the deeper inside.
    two = slice_corner_moves(bar, [(10.0, 8.0), (12.0, 9.0)], [(0.0, -1.0)] * 2)
    np.testing.assert_allclose(two, [0.0, -4.0], atol=1e-5)


def test_a_slice_over_a_notch_takes_the_shortest_way_that_clears_every_point():
    # A notch's corner at (10, 2) looking up (its ray down leaves the bar at y = 0: 2 + 2 = 4 up) and
    # a point of its side at (11, 5) looking right (its ray left leaves at x = 0: 11 + 2 = 13 right).
    bar = np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 10.0], [0.0, 10.0]])
    corner, side = ((10.0, 2.0), (0.0, 1.0)), ((11.0, 5.0), (1.0, 0.0))
    # 4 up leaves the side's point inside (at (11, 1) of the bar); 13 right clears both.
    np.testing.assert_allclose(slice_corner_moves(bar, *zip(corner, side)), [13.0, 0.0], atol=1e-5)
    # With the side's point at (11, 1.5), 4 up clears it too (to (11, -2.5)), and is the shorter.
    low = ((11.0, 1.5), (1.0, 0.0))
    np.testing.assert_allclose(slice_corner_moves(bar, *zip(corner, low)), [0.0, 4.0], atol=1e-5)
    # Where no one move clears every point, the deepest point's (the first found of equals): (10, 2)
    # looking up and (10, 8) looking down, 4 each way, each move leaving the other inside.
    both = slice_corner_moves(bar, [(10.0, 2.0), (10.0, 8.0)], [(0.0, 1.0), (0.0, -1.0)])
    np.testing.assert_allclose(both, [0.0, 4.0], atol=1e-5)
