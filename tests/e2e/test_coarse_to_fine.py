"""Coarse to fine: the coarse layout, carrying a coarse packing onto every slice, and packs that use it."""

import os
import signal
from dataclasses import replace

import numpy as np
import pytest
from packings import assert_packing_bounds
from scenes import small_scene

from apak_scene.errors import SceneError
from apak_scene.load import check_options
from apak_scene.scene import Options
from solver.elements.spacetime import envelope_faces, time_edges
from solver.model_build import build_model, layout_scene, time_extent
from solver.run.coarse_to_fine import coarse_layout, coarse_options, coarse_slice_indices, lift_positions
from solver.run.loop import FINISHED, pack, plan_stages


def test_coarse_slice_indices_spread_evenly_with_both_ends():
    np.testing.assert_array_equal(coarse_slice_indices(100, 10), [0, 11, 22, 33, 44, 55, 66, 77, 88, 99])
    np.testing.assert_array_equal(coarse_slice_indices(16, 4), [0, 5, 10, 15])
    np.testing.assert_array_equal(coarse_slice_indices(9, 2), [0, 8])
    for bad in (1, 9, 12):
        with pytest.raises(ValueError):
            coarse_slice_indices(9, bad)


def test_coarse_layout_keeps_the_instances_and_their_animation():
    scene = small_scene(count=3, slices=9)
    fine = layout_scene(scene)
    indices = coarse_slice_indices(9, 3)  # slices 0, 4 and 8
    coarse = coarse_layout(fine, indices)
    assert [p.name for p in coarse.placed] == [p.name for p in fine.placed]
    for p, q in zip(fine.placed, coarse.placed):
        st, cst = p.spacetime, q.spacetime
        nv, nb = st.vertices_per_slice, st.boundary_count
        assert cst.slices == 3 and cst.vertices_per_slice == nv
        np.testing.assert_array_equal(cst.slice_times, [0.0, 0.5, 1.0])
        np.testing.assert_array_equal(cst.rest_slices, st.rest_slices[[0, 4, 8]])
        np.testing.assert_array_equal(q.positions, p.positions[[0, 4, 8]])
        assert (q.targets is None) == (p.targets is None)
        # Springs and envelope as for an element of 3 slices: 3 nb time springs per gap, 2 nb triangles.
        assert len(cst.springs["time"]) == 3 * nb * 2
        np.testing.assert_array_equal(cst.springs["time"], time_edges(nb, 3, nv))
        np.testing.assert_array_equal(cst.envelope_faces, envelope_faces(nb, 3, nv))
        assert len(cst.springs["edge"]) == 3 * len(st.mesh.edges)
    assert coarse.vertex_base[1] == coarse.placed[0].spacetime.vertex_count
    assert coarse.sizes["total"]["slices"] == 3 * len(fine.placed)


def rotate(points, angle, about):
    c, s = np.cos(angle), np.sin(angle)
    local = points - about
    return np.stack([c * local[..., 0] - s * local[..., 1], s * local[..., 0] + c * local[..., 1]], -1) + about


def test_lifting_a_rigidly_moved_packing_moves_every_fine_slice_alike():
    scene = small_scene(count=3, slices=9)
    fine = layout_scene(scene)
    indices = coarse_slice_indices(9, 3)
    coarse = coarse_layout(fine, indices)
    extent = time_extent(scene.options)
    # Each coarse slice: its reference grown by g about its centroid, turned by angle, moved by shift.
    g = np.array([1.5, 2.0, 2.5])
    angle = np.radians([10.0, 30.0, 50.0])
    shift = np.array([[4.0, -2.0], [6.0, 0.0], [8.0, 2.0]])
    positions = []
    for q in coarse.placed:
        centre = q.positions.mean(axis=1, keepdims=True)
        moved = rotate(centre + g[:, None, None] * (q.positions - centre), angle[:, None], centre) + shift[:, None]
        t = np.broadcast_to(q.spacetime.slice_times[:, None, None] * extent, moved.shape[:2] + (1,))
        positions.append(np.concatenate([moved, t], axis=2).reshape(-1, 3))
    scales = np.tile(g, len(coarse.placed))
    lifted, lifted_scale = lift_positions(coarse, np.concatenate(positions), scales, fine, indices, extent)
    # Fine slice 2 sits half way between coarse slices 0 and 4: g 1.75, 20 degrees, shift (5, -1).
    for e, p in enumerate(fine.placed):
        nv = p.spacetime.vertices_per_slice
        block = lifted[int(fine.vertex_base[e]) : int(fine.vertex_base[e]) + 9 * nv].reshape(9, nv, 3)
        ref = p.positions[2]
        centre = ref.mean(axis=0)
        expected = rotate(centre + 1.75 * (ref - centre), np.radians(20.0), centre) + [5.0, -1.0]
        np.testing.assert_allclose(block[2, :, :2], expected, atol=1e-9)
        # Coarse slices come back exactly; every slice keeps its own time.
        moved = positions[e].reshape(3, nv, 3)
        np.testing.assert_allclose(block[[0, 4, 8]], moved, atol=1e-9)
        np.testing.assert_allclose(block[:, :, 2], np.broadcast_to(p.spacetime.slice_times[:, None] * extent, (9, nv)))
        np.testing.assert_allclose(
            lifted_scale[int(fine.slice_base[e]) :][:9], [1.5, 1.625, 1.75, 1.875, 2.0, 2.125, 2.25, 2.375, 2.5]
        )


def test_lifting_carries_the_deformation_along():
    scene = small_scene(count=2, slices=5, guided=False)
    fine = layout_scene(scene)
    indices = coarse_slice_indices(5, 2)
    coarse = coarse_layout(fine, indices)
    model, state, _ = build_model(scene, layout=coarse)
    positions = state.positions.numpy().astype(np.float64)
    # Push one boundary vertex of every coarse slice out by 3 units in x: a residual the fit cannot absorb.
    bump = np.zeros_like(positions)
    for e, q in enumerate(coarse.placed):
        nv = q.spacetime.vertices_per_slice
        for j in range(2):
            bump[int(coarse.vertex_base[e]) + j * nv, 0] = 3.0
    lifted, _ = lift_positions(coarse, positions + bump, np.ones(model.slice_count), fine, indices, model.time_extent)
    plain, _ = lift_positions(coarse, positions, np.ones(model.slice_count), fine, indices, model.time_extent)
    difference = lifted - plain
    for e, p in enumerate(fine.placed):
        nv = p.spacetime.vertices_per_slice
        block = difference[int(fine.vertex_base[e]) : int(fine.vertex_base[e]) + 5 * nv].reshape(5, nv, 3)
        # The bumped vertex stays about 3 units out on every slice (the fit soaks up or adds a little).
        np.testing.assert_allclose(block[:, 0, 0], 3.0, atol=0.05)


def test_stages_follow_the_options():
    scene = small_scene(count=3, slices=16, coarse_slices=4, refine_iterations=50, max_iterations=500)
    layout = layout_scene(scene)
    coarse, full = plan_stages(scene, layout)
    assert (coarse.name, coarse.max_iterations, coarse.settle_iterations) == ("coarse", 450, 0)
    assert (full.name, full.max_iterations, full.settle_iterations) == ("full", 500, 50)
    assert coarse.layout.placed[0].spacetime.slices == 4
    assert [s.name for s in plan_stages(replace(scene, options=replace(scene.options, coarse_slices=0)), layout)] == [
        "full"
    ]


def test_without_refine_until_stalled_the_full_stage_ends_after_its_settle_period():
    # Coarse to fine with the stop tests made unreachable (no stall test, a stop distance no gap
    # falls below): the full stage ends exactly refine_iterations after it began, "refined".
    scene = small_scene(
        count=3,
        slices=9,
        coarse_slices=3,
        refine_iterations=40,
        max_iterations=200,
        stall_window=0,
        stop_distance=0.0,
        refine_until_stalled=False,
    )
    stages = []
    packing = pack(scene, progress=lambda p: stages.append((p.stage, p.iteration)))
    coarse_end = max(i for s, i in stages if s == "coarse")
    assert coarse_end == 160  # the coarse stage's limit: max_iterations - refine_iterations
    assert (packing.stop_reason, packing.iterations) == ("refined", 200)
    # A coarse stage stopped by its own stall test (any growth under 1,000 % a window stalls: at
    # its second window boundary, 40) is followed by 40 full iterations and no more.
    refining = replace(scene, options=replace(scene.options, max_iterations=1000, stall_window=20, stall_growth=10.0))
    stages.clear()
    packing = pack(refining, progress=lambda p: stages.append((p.stage, p.iteration)))
    assert max(i for s, i in stages if s == "coarse") == 40
    assert (packing.stop_reason, packing.iterations) == ("refined", 80)
    coarse, full = plan_stages(refining, layout_scene(refining))
    assert full.ends_settled and not coarse.ends_settled
    on = replace(refining, options=replace(refining.options, refine_until_stalled=True))
    assert not plan_stages(on, layout_scene(on))[1].ends_settled


def test_the_full_stage_settles_on_while_a_pair_crosses(monkeypatch):
    # The same refining scene with the crossing bound set out of reach: the full stage tests at its
    # settle period's end and every CLEAN_TEST_EVERY iterations, then ends at CLEAN_SETTLE_FACTOR
    # times the settle period; in reach, it ends after the settle period as before.
    import solver.run.loop as loop

    scene = small_scene(
        count=3,
        slices=9,
        coarse_slices=3,
        refine_iterations=40,
        max_iterations=1000,
        stall_window=20,
        stall_growth=10.0,
        stop_distance=0.0,
    )
    tested = []
    measure = loop.worst_crossing
    monkeypatch.setattr(loop, "worst_crossing", lambda *a: tested.append(1) or measure(*a))
    monkeypatch.setattr(loop, "CLEAN_CROSSING", 1.0)
    assert pack(scene).iterations == 80 and len(tested) == 1
    monkeypatch.setattr(loop, "CLEAN_CROSSING", -1.0)
    tested.clear()
    packing = pack(scene)
    assert (packing.stop_reason, packing.iterations) == ("refined", 40 + loop.CLEAN_SETTLE_FACTOR * 40)
    # Tested at 80, then at 100, 150, ... short of the end, where the stage gives up untested.
    assert len(tested) == 1 + len(range(100, packing.iterations, loop.CLEAN_TEST_EVERY))


def test_the_coarse_stage_runs_without_outline_probes():
    """Outline probes act at full resolution only: a scene with them steps its coarse stage exactly
    as the same scene without them (the same progress figures, bit for bit), and its full stage's
    model has them (on the stars' thin points)."""
    assert coarse_options(replace(Options(), outline_probes=2)) == replace(Options(), outline_probes=0)

    def scene(outline_probes):
        scene = small_scene(
            count=3,
            slices=9,
            coarse_slices=3,
            refine_iterations=40,
            max_iterations=300,
            stall_window=0,
            refine_until_stalled=False,
            outline_probes=outline_probes,
        )
        return replace(scene, library=[e for e in scene.library if e.name == "star"])  # thin points: probed

    def coarse_figures(outline_probes):
        figures = []
        pack(
            scene(outline_probes),
            progress=lambda p: figures.append((p.stage, p.iteration, p.mean_scale, p.closest_gap)),
        )
        return [f for f in figures if f[0] == "coarse"]

    def full_probes(outline_probes):
        model, _, _ = build_model(scene(outline_probes), device="cpu")
        return model.probe_a.shape[0]

    coarse_with = coarse_figures(2)
    assert len(coarse_with) > 10 and coarse_with == coarse_figures(0)
    assert full_probes(2) > full_probes(0)


def test_an_automatic_coarse_stage_has_six_slices_from_twenty_slices_up():
    """coarseSlices -1 (the default): at least 6 coarse slices where there are at least 20, else none; a
    set value is kept where it fits and 0 is off."""

    def stage(slices, coarse=-1):
        return replace(small_scene(slices=slices).options, coarse_slices=coarse).coarse_stage_slices()

    assert small_scene(slices=16).options.coarse_slices == -1
    assert [stage(n) for n in (1, 16, 19, 20, 100)] == [0, 0, 0, 6, 6]
    assert (stage(16, 6), stage(100, 25), stage(100, 0)) == (6, 25, 0)
    scene = small_scene(count=2, slices=20)
    coarse, full = plan_stages(scene, layout_scene(scene))
    # Two guided discs swapping places across a disc of radius 10: more than 6 coarse slices follow them.
    assert (coarse.name, full.name) == ("coarse", "full") and coarse.layout.placed[0].spacetime.slices >= 6


def test_coarse_slices_out_of_range_is_a_clear_error():
    for value in (-2, 1, 16, 40):
        with pytest.raises(SceneError, match="apak:option:coarseSlices"):
            check_options(replace(small_scene(slices=16).options, coarse_slices=value))
    with pytest.raises(SceneError, match="apak:option:refineIterations"):
        check_options(replace(small_scene(slices=16).options, coarse_slices=4, refine_iterations=0))


def test_coarse_to_fine_pack_meets_the_bounds():
    # As in test_solver's small-scene pack: with the crowd making way for the guided discs, growth
    # stalls at about 3,400 iterations, past small_scene's 3,000.
    scene = small_scene(
        count=6, slices=16, k_boundary=40.0, coarse_slices=6, refine_iterations=200, max_iterations=5000
    )
    packing = pack(scene)
    assert packing.stop_reason in FINISHED
    assert packing.iterations >= 200
    assert all(len(e.slice_times) == 16 for e in packing.elements)
    assert_packing_bounds(scene, packing)


@pytest.mark.parametrize("where", ["coarse", "full"])
def test_interrupted_in_either_stage_resumes_bit_identical(tmp_path, where):
    # Ends at full resolution (its stop criteria or the iteration limit); the full stage settles for
    # 60 iterations first.
    scene = small_scene(count=4, slices=9, coarse_slices=3, refine_iterations=60, max_iterations=1500)
    stages = []
    whole = pack(scene, progress=lambda p: stages.append((p.stage, p.iteration)))
    assert whole.stop_reason in (*FINISHED, "max-iterations")
    full_start = min(i for s, i in stages if s == "full") - 10
    at = 40 if where == "coarse" else full_start + 30  # in the full stage: inside its settle period
    checkpoint = str(tmp_path / "run.npz")

    def interrupt(p):
        if p.stage == where and p.iteration == at:
            os.kill(os.getpid(), signal.SIGINT)

    interrupted = pack(scene, checkpoint=checkpoint, progress=interrupt)
    assert interrupted.stop_reason == "interrupted" and interrupted.iterations == at
    # Even the preview of an interrupted coarse stage has every slice.
    assert all(len(e.slice_times) == 9 for e in interrupted.elements)
    resumed = pack(scene, resume=checkpoint)
    assert resumed.iterations == whole.iterations and resumed.stop_reason == whole.stop_reason
    for a, b in zip(whole.elements, resumed.elements):
        assert np.array_equal(a.slice_vertices, b.slice_vertices)


def test_progress_line_names_the_coarse_stage():
    import io

    from apak.progress import ProgressLine
    from solver.run.loop import Progress

    out = io.StringIO()
    line = ProgressLine(out, interval=0.0)
    line(Progress(10, 100, 1.0, 1.2, 8.0, 30, 40, 50.0, 0.2, 0.05, "coarse"))
    line(Progress(20, 100, 1.0, 1.3, 7.0, 25, 400, 5.0, 0.4, 0.05, "full"))
    first, second = out.getvalue().splitlines()
    assert first.startswith("coarse stage, iteration 10/100") and "growing 30/40 slices" in first
    assert second.startswith("iteration 20/100") and "growing 25/400 slices" in second


def test_stalled_growth_stops_at_a_window_boundary(tmp_path):
    # Growth of at most 0.01 per iteration cannot raise mean g by half within 20 iterations:
    # the window at 20 records mean g, the one at 40 finds growth under 50 % and stops.
    scene = small_scene(count=3, slices=8, max_iterations=200, stall_window=20, stall_growth=0.5)
    stalled = pack(scene)
    assert (stalled.iterations, stalled.stop_reason) == (40, "growth-stalled")
    # With no threshold, growth never counts as stalled.
    growing = pack(replace(scene, options=replace(scene.options, stall_growth=0.0, max_iterations=60)))
    assert (growing.iterations, growing.stop_reason) == (60, "max-iterations")
    # The window's reference survives a checkpoint: interrupted at 30, the resumed run stops at 40 too.
    checkpoint = str(tmp_path / "run.npz")
    first = pack(scene, max_iterations=30, checkpoint=checkpoint)
    assert first.stop_reason == "max-iterations"
    resumed = pack(scene, resume=checkpoint)
    assert (resumed.iterations, resumed.stop_reason) == (40, "growth-stalled")
    for a, b in zip(stalled.elements, resumed.elements):
        assert np.array_equal(a.slice_vertices, b.slice_vertices)
