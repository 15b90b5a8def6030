"""Checkpoints: the State of a pack and where it stood, written atomically, read back to resume."""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass

import numpy as np
import warp as wp

from apak_scene.atomic import atomic_path
from apak_scene.scene import Scene
from solver.types import Model, State

FORMAT = 1


class CheckpointError(Exception):
    pass


@dataclass
class Checkpoint:
    iteration: int
    timestep: float
    positions: np.ndarray
    velocities: np.ndarray
    slice_scale: np.ndarray
    slice_gap: np.ndarray
    scene_digest: str
    device: str
    seed: int
    elapsed_s: float
    retries: int = 0
    stop_reason: str = ""  # set when the run had finished: resuming it returns the packing as it was
    stage: str = "full"  # the stage of a coarse-to-fine pack the state belongs to ("coarse" or "full")
    stall_reference: float = -1.0  # mean g at the last stall-window boundary (-1: none)
    stage_start: int = 0  # the iteration the stage began at


def scene_digest(scene: Scene, seed: int) -> str:
    """Fingerprint of what determines the packing, so a checkpoint is not resumed on another scene."""
    h = hashlib.sha256()
    # The iteration limit may change between runs: a resumed run can go on for longer.
    options = {k: v for k, v in asdict(scene.options).items() if k != "max_iterations"}
    h.update(json.dumps(options, sort_keys=True, default=str).encode())
    h.update(str(seed).encode())
    h.update(np.ascontiguousarray(scene.container.outer).tobytes())
    keys = scene.container.keys
    if keys is not None:  # a static container's digest stays what it was
        h.update(f"keys periodic={keys.periodic}".encode())
        for values in (keys.times, keys.outer, *keys.holes):
            h.update(np.ascontiguousarray(values).tobytes())
    for e in [*scene.library, *(g.element for g in scene.guides)]:
        h.update(e.name.encode())
        for p in e.paths:
            for k in p.keys:
                for loop in k.loops:
                    h.update(np.ascontiguousarray(loop).tobytes())
    for g in scene.guides:
        h.update(np.ascontiguousarray(g.targets).tobytes())
    return h.hexdigest()


def save_checkpoint(path: str, cp: Checkpoint) -> None:
    try:
        _write_checkpoint(path, cp)
    except OSError as exc:
        raise CheckpointError(f"{path}: could not write the checkpoint ({exc.strerror or exc})") from None


def _write_checkpoint(path: str, cp: Checkpoint) -> None:
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez(
                f,
                format=FORMAT,
                iteration=cp.iteration,
                timestep=cp.timestep,
                positions=cp.positions,
                velocities=cp.velocities,
                slice_scale=cp.slice_scale,
                slice_gap=cp.slice_gap,
                scene_digest=cp.scene_digest,
                device=cp.device,
                seed=cp.seed,
                elapsed_s=cp.elapsed_s,
                retries=cp.retries,
                stop_reason=cp.stop_reason,
                stage=cp.stage,
                stall_reference=cp.stall_reference,
                stage_start=cp.stage_start,
            )


def load_checkpoint(path: str) -> Checkpoint:
    try:
        with np.load(path, allow_pickle=False) as data:
            if int(data["format"]) != FORMAT:
                raise CheckpointError(f"{path}: checkpoint format {int(data['format'])} is not {FORMAT}")
            return Checkpoint(
                iteration=int(data["iteration"]),
                timestep=float(data["timestep"]),
                positions=data["positions"],
                velocities=data["velocities"],
                slice_scale=data["slice_scale"],
                slice_gap=data["slice_gap"],
                scene_digest=str(data["scene_digest"]),
                device=str(data["device"]),
                seed=int(data["seed"]),
                elapsed_s=float(data["elapsed_s"]),
                retries=int(data["retries"]),
                stop_reason=str(data["stop_reason"]) if "stop_reason" in data else "",
                stage=str(data["stage"]) if "stage" in data else "full",
                stall_reference=float(data["stall_reference"]) if "stall_reference" in data else -1.0,
                stage_start=int(data["stage_start"]) if "stage_start" in data else 0,
            )
    except CheckpointError:
        raise
    except (OSError, ValueError, KeyError) as exc:
        raise CheckpointError(f"{path}: not a readable AnimationPak checkpoint ({exc})") from None


def snapshot(
    state: State,
    iteration: int,
    dt: float,
    digest: str,
    device: str,
    seed: int,
    elapsed: float,
    retries: int,
    stop_reason: str = "",
    stage: str = "full",
    stall_reference: float = -1.0,
    stage_start: int = 0,
) -> Checkpoint:
    """A checkpoint of `state` (copied to the host) and of where the run stood."""
    return Checkpoint(
        iteration=iteration,
        timestep=dt,
        positions=state.positions.numpy(),
        velocities=state.velocities.numpy(),
        slice_scale=state.slice_scale.numpy(),
        slice_gap=state.slice_gap.numpy(),
        scene_digest=digest,
        device=device,
        seed=seed,
        elapsed_s=elapsed,
        retries=retries,
        stop_reason=stop_reason,
        stage=stage,
        stall_reference=stall_reference,
        stage_start=stage_start,
    )


def restore(state: State, cp: Checkpoint, model: Model) -> None:
    """Set `state` to the checkpoint's arrays (CheckpointError when they do not fit this model)."""
    if cp.positions.shape != (model.vertex_count, 3) or cp.slice_scale.shape != (model.slice_count,):
        raise CheckpointError("the checkpoint does not match this scene's model sizes")
    device = model.device
    wp.copy(state.positions, wp.array(cp.positions, dtype=wp.vec3, device=device))
    wp.copy(state.velocities, wp.array(cp.velocities, dtype=wp.vec3, device=device))
    wp.copy(state.slice_scale, wp.array(cp.slice_scale, dtype=wp.float32, device=device))
    wp.copy(state.slice_gap, wp.array(cp.slice_gap, dtype=wp.float32, device=device))
