"""Neighbour lists (solver.kernels.neighbours): with them the collision kernel gives the bits of
the grid walk, at every step, after any motion short of the rebuild criterion, and for points
whose list would overflow."""

from __future__ import annotations

import numpy as np
import warp as wp
from scenes import small_scene  # noqa: E402

from solver.kernels import launch as launch_module  # noqa: E402
from solver.kernels.collision import NEIGHBOUR_SKIN  # noqa: E402
from solver.kernels.forces import eval_forces  # noqa: E402
from solver.kernels.launch import Launcher, SplitFrom  # noqa: E402
from solver.kernels.workspace import Workspace
from solver.model_build import build_model  # noqa: E402
from solver.run.step import Solver  # noqa: E402

wp.init()

# What the collision pass writes (the probes' outside flags and the forces include the other terms,
# which see the same positions, so any difference would still be the collision's).
OUTPUTS = (
    "forces",
    "vertex_gap",
    "vertex_clear",
    "vertex_overlap",
    "vertex_outside",
    "probe_force",
    "probe_overlap",
    "probe_outside",
)


def scene():
    return small_scene(count=4, slices=8)


def outputs(work: Workspace) -> dict[str, bytes]:
    return {name: getattr(work, name).numpy().tobytes() for name in OUTPUTS}


def listed_points(model, state, work: Workspace) -> int:
    return work.neighbours.listed_points(model, state.positions, work.grid)


def test_lists_give_the_grid_walks_bits_at_every_step():
    model, state, _ = build_model(scene(), device="cpu")
    walked = state.copy()
    start = state.positions.numpy().copy()
    listing = Solver(model)
    listing.work = Workspace(model, neighbour_skin=1.0)  # small: several rebuilds in a short run
    walking = Solver(model)
    walking.work = Workspace(model, neighbour_skin=0.0)
    dt = scene().options.timestep
    points = listing.work.neighbours.points
    listed = 0
    steps = 80
    for step in range(steps):
        listing.step(state, dt)
        walking.step(walked, dt)
        assert outputs(listing.work) == outputs(walking.work), f"step {step}"
        assert state.positions.numpy().tobytes() == walked.positions.numpy().tobytes(), f"step {step}"
        listed += listed_points(model, state, listing.work)
    moved = np.linalg.norm(state.positions.numpy() - start, axis=1).max()
    assert moved > 1.0  # the vertices moved past the skin: the lists were rebuilt, not just read
    assert listing.work.neighbours.rebuilds >= 3
    assert not walking.work.neighbours.enabled and listing.work.neighbours.enabled
    assert listed > 0.8 * points * steps  # most points read their lists


def test_motion_short_of_half_the_skin_keeps_the_lists_right():
    """Every vertex moved at random by up to just under skin / 2: triangles change cells, points
    leave theirs, and nothing is rebuilt, yet the lists find what the walk finds."""
    model, state, _ = build_model(scene(), device="cpu")
    skin = 16.0  # 0.4 of a 20-unit cell on each side: many cells gain and lose triangles
    listing = Workspace(model, neighbour_skin=skin)
    walking = Workspace(model, neighbour_skin=0.0)
    eval_forces(model, state, listing)
    rng = np.random.default_rng(5)
    x = state.positions.numpy().copy()  # numpy() is a view on the CPU device
    for trial in range(4):
        shift = rng.normal(size=x.shape)
        shift *= 0.499 * skin * rng.uniform(size=(len(x), 1)) / np.linalg.norm(shift, axis=1, keepdims=True)
        state.positions.assign((x + shift).astype(np.float32))
        eval_forces(model, state, listing)
        eval_forces(model, state, walking)
        assert listing.neighbours.rebuilds == 1, f"trial {trial}"
        assert outputs(listing) == outputs(walking), f"trial {trial}"
        assert listed_points(model, state, listing) > 0.5 * listing.neighbours.points


def test_a_vertex_moved_past_half_the_skin_rebuilds_the_lists():
    model, state, _ = build_model(scene(), device="cpu")
    listing = Workspace(model, neighbour_skin=4.0)
    walking = Workspace(model, neighbour_skin=0.0)
    eval_forces(model, state, listing)
    eval_forces(model, state, listing)
    assert listing.neighbours.rebuilds == 1  # built once, then kept
    x = state.positions.numpy().copy()  # numpy() is a view on the CPU device
    v = int(model.envelope.numpy()[0, 0])
    for dx, rebuilds in ((1.9, 1), (2.1, 2)):
        moved = x.copy()
        moved[v, 0] += dx
        state.positions.assign(moved)
        eval_forces(model, state, listing)
        eval_forces(model, state, walking)
        assert listing.neighbours.rebuilds == rebuilds, f"moved {dx}"
        assert outputs(listing) == outputs(walking), f"moved {dx}"


def test_points_past_the_capacity_walk_the_grid():
    model, state, _ = build_model(scene(), device="cpu")
    sizing = Workspace(model, neighbour_skin=2.0)
    eval_forces(model, state, sizing)
    # A tiny capacity: the lower quartile of the lists' lengths, so that most lists overflow.
    homes, _ = sizing.neighbours.home_cells()
    capacity = int(np.percentile(sizing.neighbours.list_count.numpy()[homes], 25))
    listing = Solver(model)
    listing.work = Workspace(model, neighbour_skin=2.0, neighbour_capacity=capacity)
    walking = Solver(model)
    walking.work = Workspace(model, neighbour_skin=0.0)
    walked = state.copy()
    dt = scene().options.timestep
    for step in range(20):
        listing.step(state, dt)
        walking.step(walked, dt)
        assert outputs(listing.work) == outputs(walking.work), f"step {step}"
    lists = listing.work.neighbours
    homes, kept = lists.home_cells()
    lengths = lists.list_count.numpy()[homes]
    assert (~kept).sum() > 0.03 * len(homes)  # both kinds of cell took part
    assert (kept & (lengths > 0)).sum() > 0.03 * len(homes)
    assert lengths.max() <= capacity and (lengths[~kept] == 0).all()  # none cut short: an overflowing list is not kept
    assert 0 < listed_points(model, state, listing.work) < lists.points


def test_split_list_kernels_give_the_bits_of_one_launch(monkeypatch):
    """The lists' kernels split over threads as solver.kernels.launch splits them (every launch, here)."""
    for name in ("LIGHT", "MEDIUM", "HEAVY", "SEARCH"):
        monkeypatch.setattr(SplitFrom, name, 2)
    split = set()
    run_parts = launch_module._launch_parts

    def counted(kernel, *args):
        split.add(kernel.key)
        return run_parts(kernel, *args)

    monkeypatch.setattr(launch_module, "_launch_parts", counted)
    results = []
    for threads in (1, 3):
        model, state, _ = build_model(scene(), device="cpu")
        with Launcher(threads) as launcher:
            solver = Solver(model, launcher=launcher)
            solver.work = Workspace(model, launcher, neighbour_skin=1.0)
            for _ in range(12):  # the first launch of a kernel runs whole; rebuilds come every few steps
                solver.step(state, scene().options.timestep)
        assert solver.work.neighbours.rebuilds >= 2
        results.append((outputs(solver.work), state.positions.numpy().tobytes()))
    assert {
        "vertex_collision_kernel",
        "probe_collision_kernel",
        "compact_pairs_kernel",
        "list_kernel",
        "resolve_kernel",
        "save_positions_kernel",
    } <= split
    assert results[0] == results[1]


def test_small_models_walk_the_grid_by_default():
    model, _, _ = build_model(scene(), device="cpu")
    assert not Workspace(model).neighbours.enabled
    assert Workspace(model, neighbour_skin=NEIGHBOUR_SKIN).neighbours.enabled
