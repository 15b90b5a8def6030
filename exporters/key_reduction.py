"""Key reduction with an error bound: which keys of a point track a time-sampled output keeps.

Every time-sampled output (the packed stage, Lottie, the animated SVG) plays its keys back by
linear interpolation. Frames cut from a packing are exactly linear between two slice times (the
slices interpolate linearly and the artwork replays them with fixed barycentric weights), and
slice times fall between frames: so the keys sit at the slice times themselves (`knot_keys`),
fractional frame positions whose values are fitted to the frames by least squares (exact, up to
float rounding, for a packing's frames), with the first and last frame. A slice key is then
dropped wherever interpolating linearly between its kept neighbours moves no frame's point by
more than the tolerance, so every frame played back, kept or not, lies within the tolerance of
the full animation, point by point (Euclidean distance). The reduction is greedy: from each key
it reaches the farthest key whose span it has checked frame by frame, so the bound holds by
construction, not by estimate; where the frames are not linear between the knots (frames not
cut from slices), the frames there become candidate keys too, as `reduce_keys` keeps them.

Written numbers are rounded too (`rounding_decimals`): rounding and reduction share the
tolerance, the rounding taking at most half of it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from solver.result.frames import ContainerShape, ElementFrame, PathFrame

# The default tolerance, as a fraction of the container's diagonal: 0.01 %, a tenth of a pixel
# on a frame a thousand pixels across, far below what shows.
DEFAULT_TOLERANCE_FRACTION = 1.0e-4
# The most decimals a rounded output writes: past a thousandth of a pixel or scene unit nothing shows.
MAX_DECIMALS = 3


def check_tolerance(value) -> float:
    """`value` as a finite distance >= 0, else ValueError (a negative, NaN or infinite tolerance
    would bound nothing)."""
    try:
        tolerance = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"the tolerance must be a number, not {value!r}") from None
    if not (math.isfinite(tolerance) and tolerance >= 0.0):
        raise ValueError(f"the tolerance must be a finite distance >= 0, not {tolerance}")
    return tolerance


def default_tolerance(container: ContainerShape) -> float:
    """DEFAULT_TOLERANCE_FRACTION of the container's diagonal (over every time, for an animated one)."""
    lo, hi = (np.asarray(b, dtype=np.float64) for b in container.bounds)
    diagonal = float(np.hypot(*(hi - lo)))
    return DEFAULT_TOLERANCE_FRACTION * diagonal if math.isfinite(diagonal) else 0.0


def resolve_tolerance(tolerance, container: ContainerShape) -> float:
    """The tolerance asked for (checked), or the container's default where it is None."""
    return default_tolerance(container) if tolerance is None else check_tolerance(tolerance)


def rounding_decimals(tolerance: float, max_decimals: int = MAX_DECIMALS) -> int:
    """The fewest decimals whose rounding moves a 2D point by at most half of `tolerance`:
    rounding each coordinate to a step 10^-d moves a point by at most 10^-d / sqrt(2). At most
    `max_decimals` (a tolerance of 0 gets them all), at least 0."""
    tolerance = check_tolerance(tolerance)
    if tolerance == 0.0:
        return max_decimals
    decimals = math.ceil(-math.log10(tolerance / math.sqrt(2.0)))
    return int(min(max(decimals, 0), max_decimals))


def rounding_error(decimals: int) -> float:
    """The most that rounding both coordinates to `decimals` places moves a 2D point."""
    return 0.5 * 10.0 ** (-decimals) * math.sqrt(2.0)


def float32_margin(track: np.ndarray) -> float:
    """What storing a track's points as float32 (as USD's point3f does) may add to a point's
    distance from its frame: half a float32 step at the largest coordinate, for the key and for the
    frame it is compared with, in both coordinates. The stage's reduction leaves this much of its
    tolerance unspent."""
    values = np.asarray(track, dtype=np.float64)
    largest = float(np.abs(values).max()) if values.size else 0.0
    return 2.0 * math.sqrt(2.0) * largest * 2.0**-24


def _points(track) -> np.ndarray:
    """`track` as (F, P, D) float64."""
    values = np.asarray(track, dtype=np.float64)
    count = len(values)
    return values.reshape(count, -1, values.shape[-1]) if values.ndim > 1 else values.reshape(count, 1, 1)


def reduce_keys(track: np.ndarray, tolerance: float) -> np.ndarray:
    """The frames of `track` (F, P, D: P points of D coordinates at each of F frames) to keep as
    keys, increasing indices, the first and last frame always among them. Interpolating linearly
    between the kept frames gives every frame within `tolerance` of the track at every point.
    A tolerance of 0 keeps every frame."""
    tolerance = check_tolerance(tolerance)
    values = np.asarray(track, dtype=np.float64)
    count = len(values)
    if count <= 2 or tolerance == 0.0:
        return np.arange(count)
    values = _points(values)
    if not np.isfinite(values).all():
        raise ValueError("the track has points that are not finite")
    if values.shape[1] == 0:
        return np.array([0, count - 1])  # no points: nothing moves
    positions = np.arange(count, dtype=np.float64)
    return _greedy(positions, values, values, tolerance)


# A knot this close to a frame (in frames) is that frame: its key takes the frame's own points.
KNOT_SNAP = 1.0e-6


def knot_keys(track: np.ndarray, tolerance: float, knots) -> tuple[np.ndarray, np.ndarray]:
    """Keys of `track` (F, P, D) at the frame positions `knots` (fractional: slice times in
    frames) where the motion may turn, and at the first and last frame: (positions (K,),
    values (K, P, D)), positions increasing. A knot's values are fitted to the frames by least
    squares over the hat functions of all knots, which reproduces frames that are linear between
    knots exactly; a key is kept only where interpolating linearly between its kept neighbours
    would move some frame's point by more than `tolerance`, so every frame 0 .. F-1 played back
    lies within it. Knots outside (0, F-1) play no frame and are left out. A tolerance of 0, or
    no knot, gives `reduce_keys`' frames."""
    tolerance = check_tolerance(tolerance)
    values = np.asarray(track, dtype=np.float64)
    count = len(values)
    knots = np.asarray([] if knots is None else knots, dtype=np.float64).reshape(-1)
    knots = knots[np.isfinite(knots) & (knots > 0.0) & (knots < count - 1)]
    if count <= 2 or tolerance == 0.0 or not len(knots) or _points(values).shape[1] == 0:
        keys = reduce_keys(values, tolerance)
        return keys.astype(np.float64), values[keys]
    values = _points(values)
    if not np.isfinite(values).all():
        raise ValueError("the track has points that are not finite")
    rounded = np.round(knots)
    knots = np.where(np.abs(knots - rounded) <= KNOT_SNAP, rounded, knots)
    basis = np.unique(np.concatenate([[0.0, count - 1.0], knots]))
    frames = np.arange(count, dtype=np.float64)
    flat = values.reshape(count, -1)
    fitted = np.linalg.lstsq(_hat_matrix(basis, frames), flat, rcond=None)[0]
    on_frame = basis == np.round(basis)
    fitted[on_frame] = flat[basis[on_frame].astype(np.int64)]  # a key on a frame is that frame, exactly
    fitted = fitted.reshape(len(basis), *values.shape[1:])
    positions, candidates = _fill_unfitted(basis, fitted, values, tolerance)
    keys = _greedy(positions, candidates, values, tolerance)
    return positions[keys], candidates[keys]


def _hat_matrix(basis: np.ndarray, at: np.ndarray) -> np.ndarray:
    """(len(at), len(basis)): the weights with which linear interpolation between values at
    `basis` (increasing) gives the value at each of `at` (within basis[0] .. basis[-1])."""
    upper = np.clip(np.searchsorted(basis, at, side="right"), 1, len(basis) - 1)
    lower = upper - 1
    weight = np.clip((at - basis[lower]) / (basis[upper] - basis[lower]), 0.0, 1.0)
    matrix = np.zeros((len(at), len(basis)))
    rows = np.arange(len(at))
    matrix[rows, lower] = 1.0 - weight
    matrix[rows, upper] += weight
    return matrix


def _fill_unfitted(basis: np.ndarray, fitted: np.ndarray, frames: np.ndarray, tolerance: float):
    """The candidate keys: the knots with their fitted values, and, between two knots whose line
    leaves some frame between them more than `tolerance` away, every frame there with its own
    points, so that neighbouring candidates always hold the bound between them."""
    positions, values = [basis[:1]], [fitted[:1]]
    for i in range(len(basis) - 1):
        inner = np.arange(math.floor(basis[i]) + 1, math.ceil(basis[i + 1]), dtype=np.int64)
        inner = inner[(inner > basis[i]) & (inner < basis[i + 1])]
        if len(inner) and not _line_holds(basis[i], fitted[i], basis[i + 1], fitted[i + 1], frames, inner, tolerance):
            positions.append(inner.astype(np.float64))
            values.append(frames[inner])
        positions.append(basis[i + 1 : i + 2])
        values.append(fitted[i + 1 : i + 2])
    return np.concatenate(positions), np.concatenate(values)


def _line_holds(start, start_value, end, end_value, frames, inner, tolerance) -> bool:
    """Every frame of `inner` lies within `tolerance` of the line from (start, start_value) to (end, end_value)."""
    weight = ((inner - start) / (end - start))[:, None, None]
    line = (1.0 - weight) * start_value + weight * end_value
    return float(np.sqrt(((frames[inner] - line) ** 2).sum(axis=-1)).max()) <= tolerance


def _greedy(positions: np.ndarray, candidates: np.ndarray, frames: np.ndarray, tolerance: float) -> np.ndarray:
    """Indices into the candidate keys (`positions`, increasing, the first and last frame among
    them, with their `candidates` values) to keep: from each kept key the farthest candidate whose
    span leaves every frame between within `tolerance`. Neighbouring candidates must hold."""
    keys = [0]
    start = 0
    while start < len(positions) - 1:
        start = _farthest_end(positions, candidates, frames, start, tolerance)
        keys.append(start)
    return np.asarray(keys, dtype=np.int64)


def _span_holds(positions, candidates, frames, start: int, end: int, tolerance: float) -> bool:
    """Every frame strictly between candidates `start` and `end` lies within `tolerance` of the line between them."""
    a, b = positions[start], positions[end]
    inner = np.arange(math.floor(a) + 1, math.ceil(b), dtype=np.int64)
    inner = inner[(inner > a) & (inner < b)]
    if not len(inner):
        return True
    return _line_holds(a, candidates[start], b, candidates[end], frames, inner, tolerance)


def _farthest_end(positions, candidates, frames, start: int, tolerance: float) -> int:
    """A key after `start` whose span holds: doubling steps until a span breaks, then halving the
    gap between the last span that held and the first that broke. Only spans checked to hold are
    returned, so the bound never rests on the spans in between."""
    last = len(positions) - 1
    held, step = start + 1, 2
    broke = None
    while held < last:
        end = min(start + step, last)
        if _span_holds(positions, candidates, frames, start, end, tolerance):
            held = end
            step *= 2
        else:
            broke = end
            break
    if broke is None:
        return held
    while broke - held > 1:
        middle = (held + broke) // 2
        if _span_holds(positions, candidates, frames, start, middle, tolerance):
            held = middle
        else:
            broke = middle
    return held


def played_knots(key_times, frame_times, played: int, loop: bool, decimals: int) -> np.ndarray:
    """Animation times `key_times` (where a motion may turn: its slice times) as positions in a
    played sequence of `played` values: the frames at `frame_times` (value k at position k), and
    past them, where `played` says so, the first frame again at t = 1 for a loop, or else the last
    frame held (whose start is then a knot too). Rounded to `decimals` places of a frame, as the
    output writes its key times; times outside the played sequence are left out."""
    times = np.asarray(frame_times, dtype=np.float64).reshape(-1)
    wanted = np.asarray([] if key_times is None else key_times, dtype=np.float64).reshape(-1)
    if len(times) < 2 or not len(wanted):
        return np.zeros(0)
    extra = []
    if played > len(times):
        if loop and times[-1] < 1.0:
            times = np.append(times, 1.0)
        else:
            extra = [len(times) - 1.0]
    inside = wanted[(wanted > times[0]) & (wanted < times[-1])]
    positions = np.interp(inside, times, np.arange(len(times), dtype=np.float64))
    return np.round(np.concatenate([positions, extra]), decimals)


def interpolate_keys(keys: Sequence[int], key_values: np.ndarray, count: int) -> np.ndarray:
    """The track played back from its keys: `key_values` (K, ...) at frames `keys`, linear between
    them and held before the first and after the last, at frames 0 .. count-1."""
    keys = np.asarray(keys, dtype=np.float64)
    key_values = np.asarray(key_values, dtype=np.float64)
    frames = np.arange(count, dtype=np.float64)
    upper = np.clip(np.searchsorted(keys, frames, side="right"), 1, max(len(keys) - 1, 1))
    lower = upper - 1
    if len(keys) == 1:
        return np.repeat(key_values[:1], count, axis=0)
    span = keys[upper] - keys[lower]
    weight = np.clip((frames - keys[lower]) / span, 0.0, 1.0).reshape((-1,) + (1,) * (key_values.ndim - 1))
    return (1.0 - weight) * key_values[lower] + weight * key_values[upper]


def element_track(per_frame: Sequence[ElementFrame]) -> np.ndarray:
    """Every point an element's outputs write, at each frame: (F, P, 2), its silhouette loops, fill
    points and path loops end to end. One key set for all of them keeps an element's prims in step."""
    return np.stack([_element_points(frame) for frame in per_frame])


def _element_points(frame: ElementFrame) -> np.ndarray:
    parts = [*frame.silhouette, frame.fill_points, *(loop for path in frame.paths for loop in path.loops)]
    arrays = [np.asarray(part, dtype=np.float64).reshape(-1, 2) for part in parts]
    return np.concatenate(arrays) if arrays else np.zeros((0, 2))


def element_frame_from_points(template: ElementFrame, points: np.ndarray) -> ElementFrame:
    """`template` with its points replaced by `points` (P, 2), laid out as `element_track` lays
    them: its silhouette loops, fill points and path loops end to end."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    taken = 0

    def take(part) -> np.ndarray:
        nonlocal taken
        size = len(np.asarray(part).reshape(-1, 2))
        taken += size
        return points[taken - size : taken]

    silhouette = [take(loop) for loop in template.silhouette]
    fill_points = take(template.fill_points)
    paths = [PathFrame(color=path.color, loops=[take(loop) for loop in path.loops]) for path in template.paths]
    if taken != len(points):
        raise ValueError(f"{len(points)} points for an element of {taken}")
    return ElementFrame(
        name=template.name,
        paths=paths,
        silhouette=silhouette,
        fill_points=fill_points,
        fill_faces=template.fill_faces,
        fill_colors=template.fill_colors,
    )


def loops_track(per_frame: Sequence[Sequence[np.ndarray]]) -> np.ndarray:
    """(F, P, 2): each frame's loops end to end (a container's, one path's)."""
    return np.stack(
        [
            np.concatenate([np.asarray(loop, dtype=np.float64).reshape(-1, 2) for loop in loops])
            if len(loops)
            else np.zeros((0, 2))
            for loops in per_frame
        ]
    )
