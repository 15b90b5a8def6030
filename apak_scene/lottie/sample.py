"""A Lottie animation sampled densely in time, and the samples thinned to keyframes.

The file's frames ip..op map onto loop time t in [0, 1]. The animation is sampled at
`SAMPLES_PER_FRAME` times a frame (between `MIN_SAMPLES` and `MAX_SAMPLES` in all), and just
before and at every frame where a held key jumps, so that eased motion between frames is seen too.
Keys are then chosen from the samples as Douglas and Peucker chose points of a line: a segment of
samples is split at its worst sample while linear interpolation between its ends misses any
sample by more than the tolerance, so that what the scene interpolates between keys follows the
animation within it.
"""

from __future__ import annotations

import numpy as np

SAMPLES_PER_FRAME = 8
KEY_TOLERANCE = 0.001  # how far the keyed motion may miss the file's, of the element's larger side
LOOP_CLOSE_FRACTION = 0.1  # the share of the loop --loop-close blends the last frame into the first over
MIN_SAMPLES = 64
MAX_SAMPLES = 2048
_BEFORE_JUMP = 1e-3  # frames: the sample that still shows a held value


def sample_times(ip: float, op: float, jumps: np.ndarray) -> np.ndarray:
    """Loop times t in [0, 1], increasing, with 0 and 1; `jumps` are file frames where values jump."""
    span = op - ip
    count = int(np.clip(np.ceil(span * SAMPLES_PER_FRAME), MIN_SAMPLES, MAX_SAMPLES))
    t = [np.linspace(0.0, 1.0, count + 1)]
    jumps = np.asarray(jumps, dtype=np.float64)
    jumps = jumps[(jumps > ip) & (jumps <= op)]
    if len(jumps):
        t += [(jumps - ip) / span, (jumps - _BEFORE_JUMP - ip) / span]
    times = np.unique(np.clip(np.concatenate(t), 0.0, 1.0))
    return times


def key_indices(times: np.ndarray, error, tol: float) -> list[int]:
    """Indices of the samples kept as keys (the first and the last always): `error(i, j)` gives,
    for samples i+1..j-1, how far linear interpolation between samples i and j misses each."""
    keep = {0, len(times) - 1}
    pending = [(0, len(times) - 1)]
    while pending:
        i, j = pending.pop()
        if j - i < 2:
            continue
        miss = error(i, j)
        worst = int(np.argmax(miss))
        if miss[worst] > tol:
            m = i + 1 + worst
            keep.add(m)
            pending += [(i, m), (m, j)]
    return sorted(keep)


def interpolation_weights(times: np.ndarray, i: int, j: int) -> np.ndarray:
    """Where samples i+1..j-1 lie between samples i and j, in [0, 1]."""
    return (times[i + 1 : j] - times[i]) / (times[j] - times[i])


def point_keys(times: np.ndarray, points: np.ndarray, tol: float) -> list[int]:
    """Key indices for (S, P, 2) points that move: every point within `tol` of the interpolation."""

    def error(i: int, j: int) -> np.ndarray:
        w = interpolation_weights(times, i, j)[:, None, None]
        guess = (1.0 - w) * points[i] + w * points[j]
        return np.linalg.norm(guess - points[i + 1 : j], axis=2).max(axis=1)

    return key_indices(times, error, tol)


def is_static(points: np.ndarray, tol: float) -> bool:
    return float(np.linalg.norm(points - points[:1], axis=-1).max()) <= tol


def close_loop(times: np.ndarray, values: np.ndarray, fraction: float = 0.1, target=None) -> np.ndarray:
    """The last `fraction` of the samples blended (smoothstep) toward `target` (the first sample by
    default), so that t = 1 meets t = 0."""
    u = np.clip((times - (1.0 - fraction)) / fraction, 0.0, 1.0)
    w = (u * u * (3.0 - 2.0 * u)).reshape((-1,) + (1,) * (values.ndim - 1))
    return (1.0 - w) * values + w * (values[:1] if target is None else target)
