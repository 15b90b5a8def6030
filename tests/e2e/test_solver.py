"""The solver on small scenes: constraints after every step, the packing bounds, determinism and resume."""

import os
import signal
import threading

import numpy as np
import pytest
import shapely
import warp as wp
from packings import assert_packing_bounds, shapes_at
from scenes import small_scene
from shapely.geometry import Polygon

from solver.model_build import build_model, layout_scene
from solver.model_build.placement import PlacementError
from solver.run.loop import FINISHED, SolverError, pack
from solver.run.step import Solver
from solver.types import BOX

wp.init()


def slice_block(positions, layout, e):
    p = layout.placed[e]
    base, n_s, nv = int(layout.vertex_base[e]), p.spacetime.slices, p.spacetime.vertices_per_slice
    return positions[base : base + n_s * nv].reshape(n_s, nv, 3)


def test_constraints_hold_after_every_step():
    scene = small_scene(count=4, slices=8)
    model, state, layout = build_model(scene)
    solver = Solver(model)
    pairs = {p.name: i for i, p in enumerate(layout.placed)}
    for _ in range(40):
        solver.step(state, scene.options.timestep)
        positions = state.positions.numpy()
        for e, p in enumerate(layout.placed):
            block = slice_block(positions, layout, e)
            assert np.all(block[0, :, 2] == 0.0)
            assert np.all(block[-1, :, 2] == BOX)
            # Inner slices are flat in t.
            assert np.all(block[1:-1, :, 2] == block[1:-1, :1, 2])
            partner = slice_block(positions, layout, p.loop_partner)
            np.testing.assert_allclose(block[-1, :, :2], partner[0, :, :2], atol=1e-6)
    # The two guided discs close a permutation loop across elements.
    assert layout.placed[pairs["guide_a"]].loop_partner == pairs["guide_b"]
    assert layout.placed[pairs["guide_b"]].loop_partner == pairs["guide_a"]


def worst_neighbour_drift(model, state):
    """The largest difference, between two neighbouring slices of one element, of their centroids'
    offsets from the scripted path (box units)."""
    positions = state.positions.numpy()
    first, count = model.slice_first_vertex.numpy(), model.slice_vertex_count.numpy()
    drift = np.array([positions[f : f + n, :2].mean(axis=0) for f, n in zip(first, count)])
    drift -= model.slice_reference_centroid.numpy()
    element = model.slice_element.numpy()
    same = element[1:] == element[:-1]
    return float(np.linalg.norm(np.diff(drift, axis=0), axis=1)[same].max())


def slice_rings(model, state, element: int) -> list[np.ndarray]:
    """Element `element`'s slice outlines (x, y), one per slice."""
    positions = state.positions.numpy()
    first, boundary = model.slice_first_vertex.numpy(), model.slice_boundary_count.numpy()
    slices = np.flatnonzero(model.slice_element.numpy() == element)
    return [positions[first[s] : first[s] + boundary[s], :2] for s in slices]


def worst_shared_area(model, state) -> float:
    """The largest share of the smaller slice that elements 0 and 1 cover together, over the slices."""
    pairs = zip(slice_rings(model, state, 0), slice_rings(model, state, 1))
    return max(Polygon(a).intersection(Polygon(b)).area / min(Polygon(a).area, Polygon(b).area) for a, b in pairs)


@pytest.mark.parametrize("shrink", [1.0, 0.4])
@pytest.mark.parametrize(
    "outline_probes",
    [
        0,
        pytest.param(
            2,
            marks=pytest.mark.xfail(
                strict=True, reason="outline probes hold a thin slice lying wholly on another in place (a known defect)"
            ),
        ),
    ],
)
def test_an_element_put_wholly_on_another_is_freed(shrink, outline_probes):
    # Element 1 (the star)'s every slice moved onto element 0's (the disc; 4 units off centre, of about
    # 18; at 0.4 of its size it lies wholly inside): within 900 steps no slice of one covers any of the
    # other. The penetration push does it, toward the nearest surface point (solver.kernels.collision): the
    # overlap force of Eq. 3 only contracts a slice. With outline probes on the thin star it does not.
    scene = small_scene(count=2, slices=4, guided=False, outline_probes=outline_probes)
    model, state, _ = build_model(scene)
    positions = state.positions.numpy()
    first, count = model.slice_first_vertex.numpy(), model.slice_vertex_count.numpy()
    element = model.slice_element.numpy()
    for a, b in zip(np.flatnonzero(element == 0), np.flatnonzero(element == 1)):
        under, over = positions[first[a] : first[a] + count[a], :2], positions[first[b] : first[b] + count[b], :2]
        positions[first[b] : first[b] + count[b], :2] = (
            under.mean(axis=0) + shrink * (over - over.mean(axis=0)) + np.array([4.0, 0.0])
        )
    state.positions.assign(positions)
    assert worst_shared_area(model, state) > 0.9
    solver = Solver(model)
    for _ in range(900):
        solver.step(state, scene.options.timestep)
    assert worst_shared_area(model, state) < 0.01


def crossed_bars(outline_probes: int):
    """Two thin bars (8 x 0.6, two slices each) laid across each other as an X, shifted along their
    length so that no outline vertex of either lies inside the other: the model, its state, and each
    bar's outline vertices (global indices)."""
    from dataclasses import replace

    from scenes import element

    bar = np.array([[-4.0, -0.3], [4.0, -0.3], [4.0, 0.3], [-4.0, 0.3]])
    scene = small_scene(count=2, slices=2, guided=False, outline_probes=outline_probes, boundary_sampling="even")
    scene = replace(scene, library=[element("bar", bar, offset=0.04)])
    model, state, _ = build_model(scene)
    positions = state.positions.numpy()
    first, count = model.slice_first_vertex.numpy(), model.slice_vertex_count.numpy()
    boundary = model.slice_boundary_count.numpy()
    element_of = model.slice_element.numpy()
    quarter = np.array([[0.0, -1.0], [1.0, 0.0]])
    for a, b in zip(np.flatnonzero(element_of == 0), np.flatnonzero(element_of == 1)):
        under = positions[first[a] : first[a] + count[a], :2]
        centre = under.mean(axis=0)
        crossed = (under - centre) @ quarter.T + centre
        ring_a, ring_b = under[: boundary[a]], crossed[: boundary[b]]
        along = ring_a[1] - ring_a[0]  # one outline edge of bar a, along its length
        # Slide the bars along each other until no outline vertex of either lies inside the other.
        shifts = [u * along + v * (quarter @ along) for u in np.linspace(0, 1, 21) for v in np.linspace(0, 1, 21)]
        for shift in shifts:
            moved = ring_b + shift
            if not any(Polygon(ring_a).contains(shapely.Point(q)) for q in moved) and not any(
                Polygon(moved).contains(shapely.Point(q)) for q in ring_a
            ):
                break
        else:
            raise AssertionError("no shift leaves every vertex outside")
        positions[first[b] : first[b] + count[b], :2] = crossed + shift
    state.positions.assign(positions)
    rings = [
        np.concatenate([np.arange(first[s], first[s] + boundary[s]) for s in np.flatnonzero(element_of == e)])
        for e in (0, 1)
    ]
    return model, state, rings


def test_outline_probes_see_two_thin_bars_crossed_with_every_vertex_outside():
    # The X of two thin slices (the reduced snake_bird's crossing, benchmarks/results/HISTORY.md): an outline
    # edge lies across the other bar with both ends outside it, so the vertices alone flag nothing.
    # With a probe on every outline edge both bars are flagged (growth pauses) and pushed.
    from solver.kernels import forces as F

    flagged = {}
    for outline_probes in (0, 1):
        model, state, rings = crossed_bars(outline_probes)
        work = Solver(model).work
        F.eval_forces(model, state, work)
        overlap = work.vertex_overlap.numpy()
        flagged[outline_probes] = [int(overlap[ring].sum()) for ring in rings]
    assert flagged[0] == [0, 0]
    assert min(flagged[1]) > 0, flagged


def test_the_drift_limit_holds_neighbouring_slices_together():
    worst = {}
    for limit in (0.0, 0.5):
        scene = small_scene(count=4, slices=8, max_slice_drift=limit)
        model, state, _ = build_model(scene)
        model.slice_drift_limit = limit
        solver = Solver(model)
        for _ in range(200):
            solver.step(state, scene.options.timestep)
        worst[limit] = worst_neighbour_drift(model, state)
    # Unlimited, slices wander 18 apart; limited to 0.5, within 0.85 (the loop constraint, after the
    # limit, averages each element's first and last slices: constraints.DRIFT_SWEEPS).
    assert worst[0.0] > 10.0
    assert worst[0.5] < 2 * 0.5


def test_the_drift_limit_follows_a_guide_up_to_the_thinnest_width():
    from types import SimpleNamespace

    from solver.model_build.slices import DRIFT_PER_GUIDE_STEP, slice_drift_limit, thinnest_width

    def instance(steps, side, guided=True):
        """A square of `side` box units whose first corner (its anchor) takes `steps` between slices."""
        square = np.array([[0.0, 0.0], [side, 0.0], [side, side], [0.0, side]])
        path = np.cumsum([[0.0, 0.0], *steps], axis=0)
        return SimpleNamespace(
            guide=object() if guided else None,
            anchor=0,
            positions=path[:, None, :] + square,
            spacetime=SimpleNamespace(boundary_count=4),
        )

    # A guide stepping 3, 7, then 4 box units; the thinnest element a 20-unit square (its width along
    # the diagonals is 28); an unguided instance sweeping faster still does not count.
    guided = instance([[3.0, 0.0], [0.0, 7.0], [4.0, 0.0]], side=20.0)
    free = instance([[300.0, 0.0]] * 3, side=30.0, guided=False)
    layout = SimpleNamespace(placed=[guided, free])
    assert thinnest_width(layout) == pytest.approx(20.0)
    assert slice_drift_limit(layout, 10.0) == pytest.approx(DRIFT_PER_GUIDE_STEP * 7.0)
    assert slice_drift_limit(layout, 20.0) == 20.0
    assert slice_drift_limit(layout, 0.0) == 0.0  # off stays off
    assert slice_drift_limit(SimpleNamespace(placed=[free]), 10.0) == 10.0
    # A guide sweeping 15 a slice would ask for 30; the limit stops at the 20-unit square's width.
    fast = SimpleNamespace(placed=[instance([[15.0, 0.0]] * 3, side=20.0), free])
    assert slice_drift_limit(fast, 10.0) == pytest.approx(20.0)


def test_initial_configuration_of_37_elements_has_no_overlap():
    scene = small_scene(count=37, slices=6, guided=False)
    layout = layout_scene(scene)
    assert len(layout.placed) == 37
    n_s = layout.placed[0].spacetime.slices
    for s in range(n_s):
        polys = [Polygon(p.positions[s, : p.spacetime.boundary_count]) for p in layout.placed]
        union_area = shapely.union_all(polys).area
        assert union_area == pytest.approx(sum(poly.area for poly in polys), rel=1e-9)


def test_too_many_elements_is_a_clear_error():
    with pytest.raises(PlacementError, match="cannot seed"):
        layout_scene(small_scene(count=400, slices=4))


def test_small_scene_packs_within_bounds():
    # The whole-slice push lets the crowd make room for the guided discs: growth stalls at about
    # 3,400 iterations (mean g 3.8), past small_scene's 3,000.
    scene = small_scene(count=6, slices=16, k_boundary=40.0, max_iterations=5000)
    packing = pack(scene, check_every=10)
    assert packing.stop_reason in FINISHED
    assert_packing_bounds(scene, packing)


# The demo scene's bounds are checked on every output frame of `apak demo`'s own pack
# (tests/e2e/test_frames_cli.py::test_demo_end_to_end), so the suite packs it once.


def test_same_seed_same_packing_bit_for_bit():
    scene = small_scene(count=4, slices=8, max_iterations=60)
    a = pack(scene)
    b = pack(scene)
    for ea, eb in zip(a.elements, b.elements):
        assert np.array_equal(ea.slice_vertices, eb.slice_vertices)
    c = pack(scene, seed=5)
    assert not all(np.array_equal(ea.slice_vertices, ec.slice_vertices) for ea, ec in zip(a.elements, c.elements))


def test_resume_reproduces_the_uninterrupted_packing(tmp_path):
    scene = small_scene(count=4, slices=8, max_iterations=120)
    whole = pack(scene)
    checkpoint = str(tmp_path / "run.npz")
    first = pack(scene, max_iterations=50, checkpoint=checkpoint, checkpoint_every=50)
    assert first.iterations == 50 and os.path.exists(checkpoint)
    resumed = pack(scene, resume=checkpoint)
    assert resumed.iterations == whole.iterations
    for ea, eb in zip(whole.elements, resumed.elements):
        assert np.array_equal(ea.slice_vertices, eb.slice_vertices)


def test_checkpoint_from_another_scene_is_refused(tmp_path):
    checkpoint = str(tmp_path / "run.npz")
    pack(small_scene(count=4, slices=8), max_iterations=10, checkpoint=checkpoint, checkpoint_every=10)
    with pytest.raises(SolverError, match="another scene"):
        pack(small_scene(count=5, slices=8), resume=checkpoint)


def test_sigint_writes_a_checkpoint_and_resume_finishes(tmp_path):
    scene = small_scene(count=4, slices=8, max_iterations=100000, growth_rate=1e-4, stall_window=0)
    checkpoint = str(tmp_path / "run.npz")
    timer = threading.Timer(3.0, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        interrupted = pack(scene, checkpoint=checkpoint)
    finally:
        timer.cancel()
    assert interrupted.stop_reason == "interrupted"
    assert os.path.exists(checkpoint)
    resumed = pack(scene, resume=checkpoint, max_iterations=interrupted.iterations + 20)
    assert resumed.iterations == interrupted.iterations + 20


def test_divergence_rolls_back_then_stops_with_a_message(tmp_path):
    # A time step this large makes the quadratic springs explode.
    scene = small_scene(count=4, slices=8, timestep=1e6, velocity_cap=1e30, max_iterations=400)
    checkpoint = str(tmp_path / "run.npz")
    with pytest.raises(SolverError, match="diverged"):
        pack(scene, checkpoint=checkpoint)
    assert os.path.exists(checkpoint)


def test_static_packing_with_one_slice():
    """slices = 1 and unanimated elements: a RepulsionPak-style static packing, the same at every frame."""
    from dataclasses import replace

    from scenes import circle, element, star

    scene = small_scene(count=12, slices=1, guided=False, k_boundary=40.0)
    scene = replace(scene, library=[element("disc", circle(1.0, 24)), element("star", star())])
    packing = pack(scene)
    assert packing.stop_reason in FINISHED
    for e in packing.elements:
        np.testing.assert_array_equal(e.slice_vertices[0], e.slice_vertices[1])
    container = Polygon(scene.container.outer)
    polys = shapes_at(packing, 0.0)
    overlap = sum(polys[i].intersection(polys[j]).area for i in range(len(polys)) for j in range(i + 1, len(polys)))
    assert overlap <= 0.005 * container.area
    assert shapely.union_all(polys).area / container.area > 0.25


def test_loop_reads_back_only_progress_figures(monkeypatch):
    """Nothing crosses from the device per iteration: only the five progress figures every check_every
    steps, and the final positions and growth factors once."""
    copies = []
    original = wp.array.numpy

    def counting(self):
        copies.append(self.shape)
        return original(self)

    monkeypatch.setattr(wp.array, "numpy", counting)
    packing = pack(small_scene(count=3, slices=6, max_iterations=40), check_every=10)
    assert packing.iterations == 40
    vertices = sum(e.slice_vertices.shape[0] * e.slice_vertices.shape[1] for e in packing.elements)
    slices = sum(len(e.slice_scales) for e in packing.elements)
    assert copies == [(5,)] * 4 + [(vertices,), (slices,)]


def test_resuming_a_finished_run_returns_it_without_stepping(tmp_path):
    scene = small_scene(count=3, slices=6, max_iterations=3000)
    checkpoint = str(tmp_path / "run.npz")
    done = pack(scene, checkpoint=checkpoint)
    assert done.stop_reason in FINISHED
    again = pack(scene, resume=checkpoint)
    assert (again.iterations, again.stop_reason) == (done.iterations, done.stop_reason)
    for a, b in zip(done.elements, again.elements):
        assert np.array_equal(a.slice_vertices, b.slice_vertices)
