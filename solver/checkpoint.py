"""Checkpoints: the State of a pack and where it stood, written atomically, read back to resume."""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass

import numpy as np

from apak_scene.atomic import atomic_path
from apak_scene.scene import Scene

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
