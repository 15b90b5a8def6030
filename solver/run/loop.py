"""The run of a pack (paper Sect. 5.3): stages, stopping, retries, signals and checkpoints.

`pack` plans the stages (a coarse one first with `coarseSlices`, see solver.run.coarse_to_fine),
builds each stage's model and steps it with `solver.run.step.Solver` to a stop criterion. The loop
reads back only a handful of progress figures every `check_every` iterations; everything else
stays on the device. Ctrl-C or SIGTERM writes a checkpoint and returns; a diverging step is rolled
back and retried at half the time step. The method (the paper's, or a baseline it compares with)
comes from the registry in solver.run.baselines.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, replace

import numpy as np
import warp as wp

from apak_scene.scene import Options, Scene
from solver.kernels.launch import Launcher
from solver.model_build import build_model, is_static, layout_scene
from solver.model_build.placement import container_polygon
from solver.result.crossing import worst_crossing
from solver.result.frames import frame_times
from solver.result.from_state import packing_from_state
from solver.result.packing import Packing
from solver.run.baselines import METHODS
from solver.run.checkpoint import CheckpointError, load_checkpoint, restore, save_checkpoint, scene_digest, snapshot
from solver.run.coarse_to_fine import (
    coarse_layout,
    coarse_options,
    coarse_slice_indices,
    coarse_stage_slices,
    lift_into,
)
from solver.run.mirror import MirrorError, half_scene, mirror_packing
from solver.run.secondary import place_secondaries
from solver.run.step import Solver
from solver.types import Layout, Model, State, StopReason

MAX_RETRIES = 3
# The secondary pass draws its elements and orientations from the scene's seed and this, apart from
# the main placement's draws.
SECONDARY_SEED = 18
# The full stage after a coarse one ends once no pair lies on another by more than this share of the
# smaller element at any output frame (solver.result.crossing): half of what `apak check` bounds,
# a margin for the stage's last iterations and the written stage's rounding. It is measured
# on settling, then every CLEAN_TEST_EVERY iterations, for at most CLEAN_SETTLE_FACTOR times the
# settle period: the stage then ends whatever the measure says.
CLEAN_CROSSING = 0.05
CLEAN_TEST_EVERY = 50
CLEAN_SETTLE_FACTOR = 4

# Stop reasons of a run that reached a stop criterion (resuming it returns it as it was).
FINISHED = (StopReason.STOP_DISTANCE, StopReason.MAX_SCALE, StopReason.GROWTH_STALLED, StopReason.REFINED)


class SolverError(Exception):
    """The run cannot go on (diverged past recovery, or a checkpoint that does not fit)."""


@dataclass
class Progress:
    iteration: int
    max_iterations: int
    min_scale: float
    mean_scale: float
    closest_gap: float  # largest closest gap among slices still growing, box units
    open_slices: int
    slice_count: int
    iterations_per_second: float
    elapsed_s: float
    timestep: float
    stage: str = "full"  # "coarse" while a coarse-to-fine pack runs its coarse stage
    # The run's coarse stage as planned (`plan_stages`): its slices over the full slices, 0 when the
    # run has none. The coarse count depends on the script (auto_coarse_slices), not the options alone.
    coarse_share: float = 0.0


class _StopRequest:
    """Set by SIGINT / SIGTERM; the loop checks it between steps and checkpoints."""

    def __init__(self):
        self.signal_number: int | None = None

    def __call__(self, signum, _frame):
        self.signal_number = signum


@contextmanager
def _stop_on_signals():
    request = _StopRequest()
    if threading.current_thread() is not threading.main_thread():
        yield request
        return
    previous = {s: signal.signal(s, request) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield request
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


@dataclass
class Stage:
    """One resolution of a pack: `coarse` (a subset of the slices, see solver.run.coarse_to_fine) or `full`."""

    name: str
    layout: Layout
    settle_iterations: int = 0  # the stop criterion is not tested before this many iterations of the stage
    max_iterations: int = 0  # the run's iteration count at which this stage ends at the latest
    slice_indices: np.ndarray | None = None  # coarse: which of the full slices each of its slices is
    # The limit the progress line shows: 0 for the run's maxIterations; the secondary pass, whose
    # budget comes after the main pack's, shows its own max_iterations.
    shown_limit: int = 0
    # True: the stage ends once settled, stop reason "refined" (a full stage after a coarse one with
    # refineUntilStalled off).
    ends_settled: bool = False
    options: Options | None = None  # what the stage simulates with, if not the scene's options


def container_path(container, layout: Layout) -> np.ndarray | None:
    """An animated container's loops on every slice, (n_s, N, 2) box units; None for a static one."""
    if not container.animated:
        return None
    times = layout.placed[0].spacetime.slice_times
    return np.stack(
        [
            layout.frame.to_box(np.concatenate([outer, *holes]))
            for outer, holes in (container.at(float(t)) for t in times)
        ]
    )


def plan_stages(scene: Scene, layout: Layout) -> list[Stage]:
    """The full-resolution stage, preceded by a coarse one when `coarseSlices` asks for it."""
    o = scene.options
    if is_static(o):
        return [Stage("full", layout, 0, o.max_iterations)]
    coarse_slices = coarse_stage_slices(
        layout, o, container_polygon(scene.container, layout.frame).area, container_path(scene.container, layout)
    )
    if not coarse_slices:
        return [Stage("full", layout, 0, o.max_iterations)]
    indices = coarse_slice_indices(o.slices, coarse_slices)
    settle = min(o.refine_iterations, o.max_iterations - 1)
    return [
        Stage(
            "coarse", coarse_layout(layout, indices), 0, o.max_iterations - settle, indices, options=coarse_options(o)
        ),
        Stage("full", layout, settle, o.max_iterations, ends_settled=not o.refine_until_stalled),
    ]


def _lift(coarse: Stage, full: Stage, model: Model, coarse_state: State, state: State) -> None:
    """Set the full-resolution state to the coarse packing, carried onto every slice, at rest."""
    lift_into(
        state,
        coarse.layout,
        coarse_state.positions.numpy(),
        coarse_state.slice_scale.numpy(),
        full.layout,
        coarse.slice_indices,
        model.time_extent,
    )


@dataclass
class _Run:
    """Where a pack stands, carried from one stage to the next."""

    iteration: int
    dt: float
    retries: int
    elapsed_before: float
    stop_reason: StopReason | str = ""
    stall_reference: float = -1.0  # mean g at the stage's last stall-window boundary (-1: none yet)
    stage_start: int = 0  # the iteration the current stage began at (its settle period counts from there)
    coarse_share: float = 0.0  # Progress.coarse_share


def _run_stage(
    stage: Stage,
    model: Model,
    state: State,
    solver: Solver,
    run: _Run,
    *,
    digest: str,
    seed: int,
    checkpoint: str | None,
    checkpoint_every: int,
    progress,
    check_every: int,
    final: bool,
) -> None:
    """Step one stage to its stop criterion, its iteration limit, a signal or divergence past recovery.

    Sets run.stop_reason; writes checkpoints of this stage's state (the final one only when
    `final`, or on an interruption)."""
    device = model.device
    window, stall_growth = model.options.stall_window, model.options.stall_growth

    def write_checkpoint(snapshot_state: State, at: int, elapsed: float, reason: str = "") -> None:
        if checkpoint:
            save_checkpoint(
                checkpoint,
                snapshot(
                    snapshot_state,
                    at,
                    run.dt,
                    digest,
                    device,
                    seed,
                    elapsed,
                    run.retries,
                    reason,
                    stage.name,
                    run.stall_reference,
                    run.stage_start,
                ),
            )

    last_good, last_good_iteration = state.copy(), run.iteration
    run.stop_reason = StopReason.MAX_ITERATIONS
    started = time.perf_counter()
    window_start, window_iteration = started, run.iteration
    with _stop_on_signals() as stop_request:
        while run.iteration < stage.max_iterations:
            solver.step(state, run.dt)
            run.iteration += 1
            iteration = run.iteration
            elapsed = run.elapsed_before + time.perf_counter() - started
            at_window = window > 0 and iteration % window == 0
            at_clean_test = stage.ends_settled and iteration % CLEAN_TEST_EVERY == 0
            if iteration % check_every == 0 or iteration == stage.max_iterations or at_window or at_clean_test:
                min_g, mean_g, gap, open_slices, diverged = solver.read_figures(state)
                if diverged:
                    run.retries += 1
                    if run.retries > MAX_RETRIES:
                        write_checkpoint(last_good, last_good_iteration, elapsed)
                        where = f"; the last good state is in {checkpoint}" if checkpoint else ""
                        raise SolverError(
                            f"the simulation diverged at iteration {iteration} even at time step {run.dt:g}{where}"
                        )
                    # Roll back to the last finite state and retry with half the step.
                    state.assign(last_good)
                    run.iteration, run.dt = last_good_iteration, run.dt * 0.5
                    continue
                wp.copy(last_good.positions, state.positions)
                wp.copy(last_good.velocities, state.velocities)
                wp.copy(last_good.slice_scale, state.slice_scale)
                last_good_iteration = iteration
                if progress is not None:
                    now = time.perf_counter()
                    rate = (iteration - window_iteration) / max(now - window_start, 1e-9)
                    window_start, window_iteration = now, iteration
                    progress(
                        Progress(
                            iteration,
                            stage.shown_limit or model.options.max_iterations,
                            float(min_g),
                            float(mean_g),
                            float(gap),
                            int(open_slices),
                            model.slice_count,
                            rate,
                            elapsed,
                            run.dt,
                            stage.name,
                            run.coarse_share,
                        )
                    )
                settled = iteration - run.stage_start >= stage.settle_iterations
                if settled and stage.ends_settled:
                    # Only a clean settled packing ends it: growth stalled or gaps closed, it settles on.
                    if _settled_clean(stage, model, state, run, iteration, check_every):
                        run.stop_reason = StopReason.REFINED
                        break
                elif settled and min_g >= model.options.max_scale:
                    run.stop_reason = StopReason.MAX_SCALE
                    break
                elif settled and open_slices == 0:
                    run.stop_reason = StopReason.STOP_DISTANCE
                    break
                if at_window:
                    # Windows sit at fixed iteration numbers, so a resumed run tests at the same ones.
                    stalled = 0.0 < run.stall_reference and mean_g < run.stall_reference * (1.0 + stall_growth)
                    if settled and not stage.ends_settled and stalled:
                        run.stop_reason = StopReason.GROWTH_STALLED
                        break
                    run.stall_reference = float(mean_g)
            if checkpoint and checkpoint_every and iteration % checkpoint_every == 0:
                write_checkpoint(state, iteration, elapsed)
            if stop_request.signal_number is not None:
                write_checkpoint(state, iteration, elapsed)
                run.stop_reason = StopReason.INTERRUPTED
                break
    run.elapsed_before += time.perf_counter() - started
    if final and run.stop_reason != StopReason.INTERRUPTED:
        # Kept until the caller has written the result: a failed write loses nothing.
        write_checkpoint(state, run.iteration, run.elapsed_before, run.stop_reason)


def _settled_clean(stage: Stage, model: Model, state: State, run: _Run, iteration: int, check_every: int) -> bool:
    """Whether a settled stage that ends settled may end at `iteration`: on its first check once
    settled and every CLEAN_TEST_EVERY iterations after, when no pair crosses by more than
    CLEAN_CROSSING at any output frame (or the stage has settled CLEAN_SETTLE_FACTOR times its
    settle period). The test iterations depend only on the stage's start, so a resumed run tests
    at the same ones."""
    into = iteration - run.stage_start - stage.settle_iterations
    if into >= (CLEAN_SETTLE_FACTOR - 1) * max(stage.settle_iterations, 1):
        return True
    if into >= check_every and iteration % CLEAN_TEST_EVERY:
        return False
    times = frame_times(model.options.frames, model.options.loop) * model.time_extent
    share, _, _ = worst_crossing(stage.layout, state.positions.numpy(), times)
    return share <= CLEAN_CROSSING


def _carry_main_pack(main: State, secondary: State, vertices: int, slices: int) -> None:
    """The secondary pass's State: the main pack's instances as they ended (they come first in its
    layout), at rest; the secondary elements as placed, at the initial scale."""
    wp.copy(secondary.positions, main.positions, count=vertices)
    wp.copy(secondary.slice_scale, main.slice_scale, count=slices)
    secondary.velocities.zero_()


def _secondary_pass(
    scene: Scene,
    layout: Layout,
    model: Model,
    state: State,
    projection,
    launcher: Launcher,
    run: _Run,
    *,
    digest: str,
    progress,
    check_every: int,
) -> tuple[Model, State, Layout]:
    """Secondary elements in the tubes of negative space the main pack left (solver.run.secondary),
    grown to the stop criteria while the main pack's elements keep their sizes.

    It writes no checkpoint of its own: the main pack's final one stays on disk, and a run resumed
    from it places the same secondaries again (the tube search and the draws depend only on that
    state and the seed). Returns the model, state and layout the packing is read from."""
    rng = np.random.default_rng([scene.options.seed, SECONDARY_SEED])
    placed = place_secondaries(scene, layout, state.positions.numpy(), rng)
    if len(placed.placed) == len(layout.placed):
        return model, state, layout  # no tube wide enough: the main pack is the packing
    model, secondary, _ = build_model(scene, device=model.device, layout=placed)
    _carry_main_pack(state, secondary, layout.vertex_count, layout.slice_count)
    settle = min(scene.options.refine_iterations, scene.options.max_iterations - 1)
    limit = run.iteration + scene.options.max_iterations
    stage = Stage("secondary", placed, settle_iterations=settle, max_iterations=limit, shown_limit=limit)
    run.stall_reference, run.stage_start = -1.0, run.iteration
    _run_stage(
        stage,
        model,
        secondary,
        Solver(model, projection=projection, launcher=launcher),
        run,
        digest=digest,
        seed=scene.options.seed,
        checkpoint=None,
        checkpoint_every=0,
        progress=progress,
        check_every=check_every,
        final=False,
    )
    return model, secondary, placed


def pack(
    scene: Scene,
    device: str | None = None,
    seed: int | None = None,
    max_iterations: int | None = None,
    checkpoint: str | None = None,
    checkpoint_every: int = 0,
    resume: str | None = None,
    progress: Callable[[Progress], None] | None = None,
    check_every: int = 10,
    method: str = "animationpak",
    layout: Layout | None = None,
    threads: int | None = None,
) -> Packing:
    """Pack a scene to its stop criterion and return the Packing.

    `method` picks the paper's method or one of the baselines it compares with (solver.run.baselines).
    With `coarseSlices` set, the pack runs a coarse stage first (solver.run.coarse_to_fine); a
    checkpoint records its stage, so a resumed run goes on where it stood. `layout` replaces the
    placement `layout_scene` would make (for the scene as simulated: its half, with mirror on).
    `threads` (default: the CPUs this process may run on) splits the step's kernels on the CPU
    device (solver.kernels.launch); the result is bit-identical for every count, so it is no part of the
    checkpoint's digest and a run may resume with another."""
    if method not in METHODS:
        raise SolverError(f"unknown method {method!r}: choose one of {', '.join(METHODS)}")
    threads = len(os.sched_getaffinity(0)) if threads is None else int(threads)
    if threads < 1:
        raise SolverError(f"threads must be at least 1, not {threads}")
    chosen = METHODS[method]
    if chosen.direct is not None:
        started = time.perf_counter()
        packing = chosen.direct(scene)
        return replace(packing, wall_time_s=time.perf_counter() - started)
    scene = chosen.prepare(scene)
    options = scene.options
    if seed is not None:
        options = replace(options, seed=seed)
    if max_iterations is not None:
        options = replace(options, max_iterations=max_iterations)
    scene = replace(scene, options=options)
    full_container = scene.container
    if options.mirror != "none":
        try:
            scene = half_scene(scene)
        except MirrorError as exc:
            raise SolverError(str(exc)) from None
    device = device or options.device
    wp.init()
    layout = layout or layout_scene(scene)
    stages = plan_stages(scene, layout)
    coarse_share = len(stages[0].slice_indices) / options.slices if stages[0].name == "coarse" else 0.0
    digest = scene_digest(scene, options.seed) + method
    run = _Run(iteration=0, dt=options.timestep, retries=0, elapsed_before=0.0, coarse_share=coarse_share)
    cp = None
    if resume:
        try:
            cp = load_checkpoint(resume)
        except CheckpointError as exc:
            raise SolverError(str(exc)) from None
        if cp.scene_digest != digest:
            raise SolverError(f"{resume}: the checkpoint was written for another scene, seed or options")
        names = [s.name for s in stages]
        if cp.stage not in names:
            raise SolverError(f"{resume}: the checkpoint is of a {cp.stage} stage, which this run does not have")
        stages = stages[names.index(cp.stage) :]
        run = _Run(
            iteration=cp.iteration,
            dt=cp.timestep,
            retries=cp.retries,
            elapsed_before=cp.elapsed_s,
            stall_reference=cp.stall_reference,
            stage_start=cp.stage_start,
            coarse_share=coarse_share,
        )
    with Launcher(threads) as launcher:  # one pool of threads for all stages, ended with the run
        previous = None  # (stage, its final state), to carry onto the next stage
        for k, stage in enumerate(stages):
            setup_started = time.perf_counter()
            stage_scene = scene if stage.options is None else replace(scene, options=stage.options)
            model, state, _ = build_model(stage_scene, device=device, layout=stage.layout)
            solver = Solver(model, projection=chosen.projection, launcher=launcher)
            final = k == len(stages) - 1
            if cp is not None and k == 0:
                try:
                    restore(state, cp, model)
                except CheckpointError as exc:
                    raise SolverError(str(exc)) from None
            elif previous is not None:
                _lift(previous[0], stage, model, previous[1], state)
                run.stall_reference = -1.0  # growth windows start afresh at full resolution
                run.stage_start = run.iteration
            run.elapsed_before += time.perf_counter() - setup_started  # a stage's model and lift count as run time
            if cp is not None and k == 0 and final and cp.stop_reason in FINISHED:
                run.stop_reason = cp.stop_reason  # a finished run is returned as it was, without stepping
            else:
                _run_stage(
                    stage,
                    model,
                    state,
                    solver,
                    run,
                    digest=digest,
                    seed=options.seed,
                    checkpoint=checkpoint,
                    checkpoint_every=checkpoint_every,
                    progress=progress,
                    check_every=check_every,
                    final=final,
                )
            if run.stop_reason == StopReason.INTERRUPTED and not final:
                # The result of an interrupted run is only a preview: the coarse state carried onto every slice.
                model, lifted, _ = build_model(scene, device=device, layout=stages[-1].layout)
                _lift(stage, stages[-1], model, state, lifted)
                state, layout = lifted, stages[-1].layout
                break
            previous = (stage, state)
        if options.secondary_elements != 0 and run.stop_reason != StopReason.INTERRUPTED:
            model, state, layout = _secondary_pass(
                scene,
                layout,
                model,
                state,
                chosen.projection,
                launcher,
                run,
                digest=digest,
                progress=progress,
                check_every=check_every,
            )
    packing = packing_from_state(
        scene,
        model,
        layout,
        state,
        iterations=run.iteration,
        stop_reason=run.stop_reason,
        wall_time_s=run.elapsed_before,
    )
    if options.mirror != "none":
        packing = mirror_packing(packing, full_container, options.mirror)
    return packing
