"""The key reduction: which frames a time-sampled output keeps, and the bound it guarantees."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exporters.key_reduction import (
    check_tolerance,
    default_tolerance,
    interpolate_keys,
    knot_keys,
    played_knots,
    reduce_keys,
    rounding_decimals,
    rounding_error,
)
from solver.result.frames import ContainerShape


def farthest(track: np.ndarray, keys: np.ndarray) -> float:
    played = interpolate_keys(keys, track[keys], len(track))
    return float(np.sqrt(((played - track) ** 2).sum(axis=-1)).max())


def test_a_piecewise_linear_track_keeps_exactly_its_corners():
    # Three points moving on straight lines that turn at frames 7, 8 and 30 of 41.
    corners = [0, 7, 8, 30, 40]
    values = np.random.default_rng(1).normal(size=(len(corners), 3, 2))
    track = interpolate_keys(corners, values, 41)
    assert reduce_keys(track, 1e-9).tolist() == corners


def test_a_turn_smaller_than_the_tolerance_is_dropped_and_a_larger_one_kept():
    # One point going right one unit a frame, turning up at frame 5 to climb 0.2 a frame, 1 by
    # frame 10: interpolating from frame 0 to frame 10 puts frame 5 at height 0.5 instead of 0.
    track = np.zeros((11, 1, 2))
    track[:, 0, 0] = np.arange(11)
    track[6:, 0, 1] = 0.2 * np.arange(1, 6)
    assert reduce_keys(track, 0.51).tolist() == [0, 10]
    # Under 0.5 frame 10 is out of reach; frame 9 (height 0.8) is not: frame 5 lands 5/9 * 0.8 = 0.44
    # off, and every other frame less.
    assert reduce_keys(track, 0.49).tolist() == [0, 9, 10]


def test_a_still_track_keeps_its_ends_and_tolerance_zero_keeps_every_frame():
    still = np.ones((9, 4, 2))
    assert reduce_keys(still, 1e-6).tolist() == [0, 8]
    assert reduce_keys(still, 0.0).tolist() == list(range(9))
    assert reduce_keys(still[:1], 1.0).tolist() == [0]
    assert reduce_keys(np.zeros((5, 0, 2)), 1.0).tolist() == [0, 4]


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    frames=st.integers(2, 80),
    points=st.integers(1, 6),
    tolerance=st.floats(0.01, 5.0),
)
def test_every_frame_stays_within_the_tolerance_point_by_point(seed, frames, points, tolerance):
    walk = np.cumsum(np.random.default_rng(seed).normal(size=(frames, points, 2)), axis=0)
    keys = reduce_keys(walk, tolerance)
    assert keys[0] == 0 and keys[-1] == frames - 1 and np.all(np.diff(keys) > 0)
    assert farthest(walk, keys) <= tolerance


def test_the_reduction_drops_frames_of_a_smooth_motion():
    t = np.linspace(0.0, 2.0 * np.pi, 200)
    circle = np.stack([np.cos(t), np.sin(t)], axis=-1)[:, None, :] * 100.0
    keys = reduce_keys(circle, 0.05)
    # A chord of a circle of radius r spanning angle a sits r (1 - cos(a/2)) from the arc: for
    # r = 100 and 0.05 that allows a = 0.063, about 2 frames of 0.0316; so about every other frame.
    assert 60 < len(keys) < 120
    assert farthest(circle, keys) <= 0.05


@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf"), "x", None])
def test_a_bad_tolerance_is_refused(bad):
    with pytest.raises(ValueError, match="tolerance"):
        check_tolerance(bad)
    with pytest.raises(ValueError, match="tolerance"):
        reduce_keys(np.zeros((3, 1, 2)), bad)


def test_a_track_that_is_not_finite_is_refused():
    track = np.zeros((4, 1, 2))
    track[2, 0, 0] = np.nan
    with pytest.raises(ValueError, match="not finite"):
        reduce_keys(track, 0.1)


def test_interpolation_holds_outside_the_keys():
    values = np.array([[1.0], [3.0]])
    np.testing.assert_allclose(interpolate_keys([2, 4], values, 6)[:, 0], [1.0, 1.0, 1.0, 2.0, 3.0, 3.0])
    np.testing.assert_allclose(interpolate_keys([1], values[:1], 3)[:, 0], [1.0, 1.0, 1.0])


def test_the_default_tolerance_is_a_ten_thousandth_of_the_diagonal():
    box = ContainerShape(outer=np.array([[0.0, 0.0], [300.0, 0.0], [300.0, 400.0], [0.0, 400.0]]), holes=[])
    assert default_tolerance(box) == pytest.approx(0.05)  # diagonal 500


@pytest.mark.parametrize(
    "tolerance, decimals",
    [(1.0, 1), (0.1, 2), (0.0707, 2), (0.0014, 3), (0.02, 2), (0.0, 3), (1e-6, 3), (50.0, 0)],
)
def test_rounding_takes_at_most_half_the_tolerance(tolerance, decimals):
    assert rounding_decimals(tolerance) == decimals
    if tolerance and decimals < 3:
        assert rounding_error(decimals) <= tolerance / 2
        # ... and one decimal fewer would take more (where there is one fewer).
        assert decimals == 0 or rounding_error(decimals - 1) > tolerance / 2
    assert rounding_error(2) == pytest.approx(0.005 * math.sqrt(2.0))


def kinked_track(knots, frames: int, seed: int = 0, points: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """(track, knot values): points moving on straight lines that turn at the fractional frame
    positions `knots`, as a packing's frames turn at slice times between frames."""
    positions = np.array([0.0, *knots, frames - 1.0])
    values = np.random.default_rng(seed).normal(size=(len(positions), points, 2)) * 10.0
    return interpolate_keys(positions, values, frames), values


def test_keys_at_knots_between_frames_reproduce_every_frame():
    knots = [3.4, 7.75, 12.2, 20.5]
    track, values = kinked_track(knots, 31)
    positions, keyed = knot_keys(track, 1e-9, knots)
    # One key per turn, at the turn itself, with the points the motion has there; reduce_keys needs
    # the frames on both sides of every turn between frames.
    np.testing.assert_allclose(positions, [0.0, *knots, 30.0])
    np.testing.assert_allclose(keyed, values, atol=1e-9)
    assert farthest_keyed(track, positions, keyed) <= 1e-9
    assert len(reduce_keys(track, 1e-9)) > len(positions) + 2


def farthest_keyed(track, positions, keyed) -> float:
    played = interpolate_keys(positions, keyed, len(track))
    return float(np.sqrt(((played - track) ** 2).sum(axis=-1)).max())


def test_a_knot_the_motion_barely_turns_at_is_dropped():
    track, values = kinked_track([4.5, 9.5], 16)
    # Put the middle turn's points on the line between its neighbours, then bend them by 0.01.
    weight = 4.5 / 9.5
    values[1] = (1.0 - weight) * values[0] + weight * values[2] + 0.01
    track = interpolate_keys([0.0, 4.5, 9.5, 15.0], values, 16)
    positions, _ = knot_keys(track, 0.1, [4.5, 9.5])
    assert positions.tolist() == [0.0, 9.5, 15.0]
    assert knot_keys(track, 0.001, [4.5, 9.5])[0].tolist() == [0.0, 4.5, 9.5, 15.0]


def test_frames_that_are_not_linear_between_knots_fall_back_to_frame_keys():
    t = np.linspace(0.0, 2.0 * np.pi, 60)
    circle = np.stack([np.cos(t), np.sin(t)], axis=-1)[:, None, :] * 100.0
    positions, keyed = knot_keys(circle, 0.05, [10.5, 30.5])
    assert farthest_keyed(circle, positions, keyed) <= 0.05
    assert set(np.round(positions[positions != np.round(positions)], 6)) <= {10.5, 30.5}
    assert len(positions) > 20  # a circle needs its frames: the two knots alone are far off it


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    frames=st.integers(3, 60),
    knots=st.lists(st.floats(-2.0, 70.0), max_size=12),
    tolerance=st.floats(0.0, 3.0),
    noise=st.sampled_from([0.0, 0.3]),
)
def test_knot_keys_keep_every_frame_within_the_tolerance(seed, frames, knots, tolerance, noise):
    track, _ = kinked_track([k for k in sorted(set(knots)) if 0 < k < frames - 1], frames, seed)
    track = track + noise * np.random.default_rng(seed + 1).normal(size=track.shape)
    positions, keyed = knot_keys(track, tolerance, knots)
    assert positions[0] == 0 and positions[-1] == frames - 1 and np.all(np.diff(positions) > 0)
    assert farthest_keyed(track, positions, keyed) <= tolerance + 1e-9


def test_played_knots_map_slice_times_to_positions():
    times = np.arange(10) / 10  # a loop of 10 frames: t = 1 is frame 0 again, one past the last
    np.testing.assert_allclose(played_knots([0.0, 0.25, 0.95, 1.0], times, 11, True, 3), [2.5, 9.5])
    # Not looping, held one frame past the last: the hold starts at the last frame.
    times = np.linspace(0.0, 1.0, 5)
    np.testing.assert_allclose(played_knots([0.3, 1.0], times, 6, False, 3), [1.2, 4.0])
    assert played_knots(None, times, 5, False, 3).size == 0
