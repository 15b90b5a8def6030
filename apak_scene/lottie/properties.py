"""Lottie's animatable properties, evaluated at many frames at once.

A property is `{"a": 0, "k": value}` or `{"a": 1, "k": [keyframe, ...]}`; a keyframe has its
frame `t`, its value `s` (older exports give the segment's end value as `e` instead of the next
key's `s`), `h: 1` to hold the value until the next key, and otherwise the easing of the segment
to the next key: a cubic Bézier from (0, 0) to (1, 1) whose handles are `o` (leaving this key)
and `i` (reaching the next), each `{x, y}` with one number for every dimension or one for all.
The eased progress is the Bézier's y where its x is the linear progress in time. A position's
keyframe may also carry spatial tangents `to` and `ti`: the value then runs along the cubic from
this key's value through value + to and next value + ti, at the eased fraction of its length.
Before the first key the first value holds, after the last key the last.
"""

from __future__ import annotations

import numpy as np

_EASE_BISECTIONS = 30  # the eased progress to 1e-9 of a segment
_ARC_SAMPLES = 64  # a spatial curve's length table


class PropertyError(Exception):
    """A property that cannot be read; the walker adds the file and the layer."""


def _keyframes(prop: dict) -> list | None:
    k = prop.get("k")
    if prop.get("a") == 1 or (isinstance(k, list) and k and isinstance(k[0], dict) and "t" in k[0]):
        if not isinstance(k, list) or not k:
            raise PropertyError("an animated property with no keyframes")
        return k
    return None


def _vector(value, what: str) -> np.ndarray:
    try:
        v = np.atleast_1d(np.asarray(value, dtype=np.float64)).reshape(-1)
    except (TypeError, ValueError):
        raise PropertyError(f"{what} is not a number or a list of numbers") from None
    if not np.all(np.isfinite(v)):
        raise PropertyError(f"{what} is not finite")
    return v


def _handle(handle, dims: int) -> tuple[np.ndarray, np.ndarray]:
    x = np.resize(_vector(handle.get("x", 0.0), "an easing handle"), dims)
    y = np.resize(_vector(handle.get("y", 0.0), "an easing handle"), dims)
    return np.clip(x, 0.0, 1.0), y


def _ease(progress: np.ndarray, ox, oy, ix, iy) -> np.ndarray:
    """y of the easing Bézier (0,0), (ox,oy), (ix,iy), (1,1) where its x is `progress`; all arrays broadcast."""
    lo = np.zeros_like(progress)
    hi = np.ones_like(progress)
    for _ in range(_EASE_BISECTIONS):
        u = 0.5 * (lo + hi)
        v = 1.0 - u
        x = 3 * v * v * u * ox + 3 * v * u * u * ix + u**3
        below = x < progress
        lo = np.where(below, u, lo)
        hi = np.where(below, hi, u)
    u = 0.5 * (lo + hi)
    v = 1.0 - u
    return 3 * v * v * u * oy + 3 * v * u * u * iy + u**3


class Property:
    """One property's keyframes, evaluated with `at(frames)` as a (len(frames), dims) array."""

    def __init__(self, prop: dict, dims: int, default=None, what: str = "property"):
        self.what = what
        if prop is None:
            if default is None:
                raise PropertyError(f"{what} is missing")
            prop = {"a": 0, "k": default}
        keys = _keyframes(prop)
        if keys is None:
            value = prop.get("k", default)
            self.times = np.zeros(1)
            self.values = np.resize(_vector(value, what), dims)[None, :]
            self.hold = np.zeros(1, dtype=bool)
            return
        self._read_keys(keys, dims)

    def _read_keys(self, keys: list, dims: int) -> None:
        times, values, hold, handles, tangents = [], [], [], [], []
        previous_end = None
        for n, key in enumerate(keys):
            if not isinstance(key, dict) or "t" not in key:
                raise PropertyError(f"{self.what}: keyframe {n} has no time")
            value = key.get("s", previous_end)
            if value is None:
                raise PropertyError(f"{self.what}: keyframe {n} has no value")
            times.append(float(key["t"]))
            values.append(np.resize(_vector(value, f"{self.what}: keyframe {n}"), dims))
            previous_end = key.get("e")
            hold.append(bool(key.get("h", 0)))
            o, i = key.get("o"), key.get("i")
            handles.append((_handle(o, dims), _handle(i, dims)) if o is not None and i is not None else None)
            to, ti = key.get("to"), key.get("ti")
            tangents.append(
                (np.resize(_vector(to, "a spatial tangent"), dims), np.resize(_vector(ti, "a spatial tangent"), dims))
                if to is not None and ti is not None
                else None
            )
        self.times = np.asarray(times)
        if np.any(np.diff(self.times) < 0):
            raise PropertyError(f"{self.what}: keyframe times go backwards")
        self.values = np.asarray(values)
        self.hold = np.asarray(hold)
        self.handles = handles
        self.tangents = tangents

    @property
    def animated(self) -> bool:
        return len(self.times) > 1

    def hold_times(self) -> np.ndarray:
        """Frames where the value jumps: the ends of held segments."""
        ends = [self.times[k + 1] for k in range(len(self.times) - 1) if self.hold[k]]
        return np.asarray(ends)

    def at(self, frames: np.ndarray) -> np.ndarray:
        frames = np.asarray(frames, dtype=np.float64)
        out = np.empty((len(frames), self.values.shape[1]))
        out[:] = self.values[0]
        if not self.animated:
            return out
        out[frames >= self.times[-1]] = self.values[-1]
        segment = np.searchsorted(self.times, frames, side="right") - 1
        for k in range(len(self.times) - 1):
            span = self.times[k + 1] - self.times[k]
            on = (segment == k) & (frames < self.times[k + 1])
            if not on.any() or span <= 0:
                continue
            if self.hold[k]:
                out[on] = self.values[k]
                continue
            progress = ((frames[on] - self.times[k]) / span)[:, None]
            eased = progress if self.handles[k] is None else _ease(progress, *self.handles[k][0], *self.handles[k][1])
            a, b = self.values[k], self.values[k + 1]
            spatial = self.tangents[k]
            if spatial is not None and (np.any(spatial[0] != 0) or np.any(spatial[1] != 0)):
                out[on] = _along_curve(a, a + spatial[0], b + spatial[1], b, eased[:, 0])
            else:
                out[on] = a + eased * (b - a)
        return out


def _along_curve(p0, p1, p2, p3, fraction: np.ndarray) -> np.ndarray:
    """Points on the cubic p0..p3 at `fraction` of its arc length (as players move along a motion path)."""
    u = np.linspace(0.0, 1.0, _ARC_SAMPLES + 1)[:, None]
    v = 1.0 - u
    pts = v**3 * p0 + 3 * v * v * u * p1 + 3 * v * u * u * p2 + u**3 * p3
    length = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    if length[-1] <= 0:
        return np.repeat(p0[None, :], len(fraction), axis=0)
    s = np.interp(np.clip(fraction, 0.0, 1.0) * length[-1], length, u[:, 0])[:, None]
    w = 1.0 - s
    return w**3 * p0 + 3 * w * w * s * p1 + 3 * w * s * s * p2 + s**3 * p3
