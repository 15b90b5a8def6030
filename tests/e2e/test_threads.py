"""Threaded CPU launches (solver.kernels.launch): a pack is bit-identical for every thread count,
and every kernel the launcher splits gives, split, the bits of one launch."""

from __future__ import annotations

import os
import threading

import numpy as np
import pytest
import warp as wp
from scenes import small_scene  # noqa: E402

from solver.kernels import launch as launch_module  # noqa: E402
from solver.kernels.boundary import eval_boundary_forces
from solver.kernels.constraints import apply_slice_constraints, grow, integrate, mirror_kernel  # noqa: E402
from solver.kernels.forces import (
    eval_collision_forces,
    eval_overlap_forces,
    eval_slice_centroids,
    eval_spring_forces,
    eval_target_forces,
    eval_temporal_forces,
    eval_time_torsion_forces,
    eval_torsion_forces,
)
from solver.kernels.launch import Launcher, SplitFrom, part_bounds  # noqa: E402
from solver.kernels.workspace import Workspace
from solver.model_build import build_model  # noqa: E402
from solver.run.loop import SolverError, pack  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
THREAD_COUNTS = (1, 2, 3)


def threads_scene():
    return small_scene(count=4, slices=8, max_iterations=200)


def force_splits(monkeypatch) -> None:
    """Every launch through a launcher of several threads is split, however small: the small
    test scene would otherwise leave the light kernels whole."""
    for name in ("LIGHT", "MEDIUM", "HEAVY", "SEARCH"):
        monkeypatch.setattr(SplitFrom, name, 2)


@pytest.fixture
def split_everything(monkeypatch):
    force_splits(monkeypatch)


@pytest.fixture
def count_split_launches(monkeypatch):
    """How many launches of each kernel ran as parts from the pool."""
    counts: dict[str, int] = {}
    run_parts = launch_module._launch_parts

    def counted(kernel, launches):
        counts[kernel.key] = counts.get(kernel.key, 0) + 1
        return run_parts(kernel, launches)

    monkeypatch.setattr(launch_module, "_launch_parts", counted)
    return counts


def slice_vertices(packing) -> list[np.ndarray]:
    return [e.slice_vertices for e in packing.elements]


def assert_same_bits(a: list[np.ndarray], b: list[np.ndarray]) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x.dtype == y.dtype and x.shape == y.shape
        assert x.tobytes() == y.tobytes()


def test_part_bounds_cover_the_range_in_order():
    assert part_bounds(0, 10, 3) == [(0, 3), (3, 6), (6, 10)]
    assert part_bounds(5, 7, 4) == [(5, 6), (6, 7)]
    assert part_bounds(0, 1, 2) == [(0, 1)]


@pytest.mark.parametrize("forced", [False, True], ids=["default-split-sizes", "every-launch-split"])
def test_pack_is_bit_identical_for_every_thread_count(forced, monkeypatch, count_split_launches):
    if forced:
        force_splits(monkeypatch)
    packings = {t: pack(threads_scene(), threads=t) for t in THREAD_COUNTS}
    # The collision search and the springs are split even at the default sizes on this scene.
    assert {"vertex_collision_kernel", "probe_collision_kernel", "spring_kernel"} <= set(count_split_launches)
    if forced:
        assert {"integrate_kernel", "slice_time_kernel", "growth_kernel", "triangle_keys_kernel"} <= set(
            count_split_launches
        )
    for t in THREAD_COUNTS[1:]:
        assert packings[t].iterations == packings[1].iterations
        assert packings[t].stop_reason == packings[1].stop_reason
        assert_same_bits(slice_vertices(packings[t]), slice_vertices(packings[1]))


def test_the_pool_ends_with_the_pack():
    pack(small_scene(count=4, slices=8, max_iterations=20), threads=3)
    assert not [t for t in threading.enumerate() if t.name.startswith("apak-launch")]


def test_a_run_resumes_with_another_thread_count(tmp_path):
    """The thread count is no part of the checkpoint's scene digest: a run checkpointed with 3
    threads and resumed with 1 is the run made with 1 throughout."""
    checkpoint = str(tmp_path / "run.npz")
    straight = pack(threads_scene(), threads=1)
    pack(threads_scene(), threads=3, max_iterations=100, checkpoint=checkpoint)
    resumed = pack(threads_scene(), threads=1, resume=checkpoint)
    assert resumed.iterations == straight.iterations
    assert_same_bits(slice_vertices(resumed), slice_vertices(straight))


def test_thread_count_below_one_is_refused():
    with pytest.raises(ValueError):
        Launcher(0)
    with pytest.raises(SolverError, match="threads"):
        pack(threads_scene(), threads=0)


def perturbed_state(seed: int = 7):
    """The test scene's model with random positions, velocities and slice scales: no step of a
    real run, but every kernel gets inputs with no structure to hide a split's mistake."""
    model, state, _ = build_model(threads_scene(), device="cpu")
    rng = np.random.default_rng(seed)
    positions = state.positions.numpy()
    positions[:, :2] += rng.normal(0.0, 3.0, size=(len(positions), 2)).astype(np.float32)
    state.positions.assign(positions)
    state.velocities.assign(rng.normal(0.0, 1.0, size=positions.shape).astype(np.float32))
    state.slice_scale.assign(rng.uniform(1.0, 2.0, size=model.slice_count).astype(np.float32))
    return model, state


def _collision_then(stage):
    """A stage that reads the collision flags (overlap, growth) runs after the collision pass."""

    def run(model, state, work):
        eval_boundary_forces(model, state, work)
        eval_collision_forces(model, state, work)
        stage(model, state, work)

    return run


# Each stage and the split kernels it launches (solver.kernels.forces, solver.kernels.collision,
# solver.kernels.constraints, and the collision grid's build in solver.kernels.spatial).
STAGES = {
    "boundary_kernel": eval_boundary_forces,
    "vertex_collision_kernel+probe_collision_kernel+probe_boundary_kernel+gather_probes_kernel+triangle_keys_kernel+segment_heads_kernel"
    "+segments_kernel": _collision_then(lambda model, state, work: None),
    "overlap_kernel": _collision_then(eval_overlap_forces),
    "spring_kernel": eval_spring_forces,
    "target_kernel": eval_target_forces,
    "slice_centroid_kernel+torsion_kernel": lambda model, state, work: (
        eval_slice_centroids(model, state, work),
        eval_torsion_forces(model, state, work),
    ),
    "slice_turn_kernel+time_torsion_kernel": lambda model, state, work: (
        eval_slice_centroids(model, state, work),
        eval_time_torsion_forces(model, state, work),
    ),
    "temporal_kernel": eval_temporal_forces,
    "integrate_kernel": lambda model, state, work: (
        eval_spring_forces(model, state, work),
        integrate(model, state, work, 0.05),
    ),
    "slice_time_kernel": lambda model, state, work: apply_slice_constraints(model, state, work),
    "growth_kernel": _collision_then(lambda model, state, work: grow(model, state, work, state.slice_gap, 0.05)),
}

GRID_OUTPUTS = (
    "segment_start",
    "segment_end",
    "segment_key",
    "segment_count",
    "segment_point",
    "segment_weight",
    "segment_element",
    "segment_lo",
    "segment_hi",
    "cell_start",
)
OUTPUTS = (
    "forces",
    "vertex_gap",
    "vertex_clear",
    "vertex_overlap",
    "vertex_outside",
    "slice_centroid",
    "slice_turn",
    "probe_force",
    "probe_overlap",
    "probe_outside",
)


def run_stage(stage, threads: int) -> dict[str, bytes]:
    model, state = perturbed_state()
    with Launcher(threads) as launcher:
        work = Workspace(model, launcher)
        stage(model, state, work)  # records the stage's launches (their modules load on this thread)
        stage(model, state, work)  # replays them, on the first pass's outputs
    out = {name: getattr(work, name).numpy().tobytes() for name in OUTPUTS}
    out.update({name: getattr(work.grid, name).numpy().tobytes() for name in GRID_OUTPUTS})
    out.update(
        {
            name: getattr(state, name).numpy().tobytes()
            for name in ("positions", "velocities", "slice_scale", "slice_gap")
        }
    )
    return out


@pytest.mark.parametrize("kernels", list(STAGES), ids=[k.split("+")[0] for k in STAGES])
def test_split_kernel_gives_the_bits_of_one_launch(kernels, split_everything, count_split_launches):
    whole = run_stage(STAGES[kernels], 1)
    assert not count_split_launches
    for threads in (2, 3):
        split = run_stage(STAGES[kernels], threads)
        assert set(kernels.split("+")) <= set(count_split_launches)
        assert split == whole


def test_split_drift_limit_gives_the_bits_of_one_launch(split_everything, count_split_launches):
    # The perturbed slices lie about 4 box units apart: a limit of 1 moves most of them.
    def run(threads: int) -> list[bytes]:
        # Unguided: guides would raise the limit to twice their step (solver.model_build.slices).
        model, state, _ = build_model(
            small_scene(count=4, slices=8, max_iterations=200, max_slice_drift=1.0, guided=False), device="cpu"
        )
        rng = np.random.default_rng(7)
        positions = state.positions.numpy()
        positions[:, :2] += rng.normal(0.0, 3.0, size=(len(positions), 2)).astype(np.float32)
        state.positions.assign(positions)
        with Launcher(threads) as launcher:
            work = Workspace(model, launcher)
            for _ in range(2):  # records, then replays
                apply_slice_constraints(model, state, work)
        return [a.numpy().tobytes() for a in (state.positions, work.slice_drift, work.slice_shift)]

    whole = run(1)
    for threads in (2, 3):
        assert run(threads) == whole
    assert {"slice_drift_kernel", "slice_shift_kernel"} <= set(count_split_launches)
    assert np.abs(np.frombuffer(whole[2], np.float32)).max() > 0.1  # the limit moved slices


def test_split_mirror_kernel_gives_the_bits_of_one_launch(split_everything):
    rng = np.random.default_rng(3)
    points = rng.uniform(0.0, 100.0, size=(5000, 3)).astype(np.float32)
    results = []
    for threads in (1, 3):
        positions = wp.array(points, dtype=wp.vec3, device="cpu")
        with Launcher(threads) as launcher:
            for _ in range(2):  # the second launch replays the parts the first recorded
                launcher.launch(mirror_kernel, len(points), inputs=[0, 50.0], outputs=[positions], device="cpu")
        results.append(positions.numpy().tobytes())
    assert results[0] == results[1]


def test_cli_threads_zero_is_a_one_line_error(tmp_path, capsys):
    from apak.cli import main

    status = main(
        ["pack", os.path.join(ROOT, "examples", "demo.usda"), "-o", str(tmp_path / "out.usda"), "--threads", "0"]
    )
    err = capsys.readouterr().err
    assert status == 2
    assert err.strip().count("\n") == 0
    assert "--threads must be >= 1, got 0" in err
    assert not os.listdir(tmp_path)


def test_cli_help_names_threads(capsys):
    from apak.cli import main

    with pytest.raises(SystemExit):
        main(["pack", "--help"])
    assert "--threads" in capsys.readouterr().out
