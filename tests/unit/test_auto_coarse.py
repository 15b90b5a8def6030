"""The automatic coarse stage follows the guides: more coarse slices where a guided element's path
strays from the straight line between two of them by more than half a grid cell."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from apak_scene.scene import AUTO_COARSE_SLICES, Options
from solver.run.coarse_to_fine import auto_coarse_slices, chord_error, coarse_slice_indices, coarse_stage_slices


def test_chord_error_of_a_zigzag_and_of_a_quarter_circle():
    zigzag = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 1.0], [4.0, 0.0]])
    assert chord_error(zigzag, np.array([0, 4])) == pytest.approx(1.0)
    assert chord_error(zigzag, np.array([0, 1, 2, 3, 4])) == 0.0
    # Half a circle of radius 100 on 13 slices, coarse at 0, 6 and 12: each coarse interval spans a
    # quarter turn, and the slice half way along it lies r (1 - cos 45°) beyond the chord.
    angles = np.pi * np.arange(13) / 12
    arc = 100.0 * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    assert chord_error(arc, np.array([0, 6, 12])) == pytest.approx(100.0 * (1.0 - math.cos(math.pi / 4)))


def circling_guide(radius: float, turns: float, slices: int = 100) -> SimpleNamespace:
    """A layout of one guided triangle (anchor at vertex 0) going `turns` times round a circle."""
    angles = 2.0 * np.pi * turns * np.arange(slices) / (slices - 1)
    anchor = radius * np.stack([np.cos(angles), np.sin(angles)], axis=1) + 250.0
    triangle = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]])
    placed = SimpleNamespace(guide=object(), anchor=0, positions=anchor[:, None, :] + triangle[None])
    return SimpleNamespace(placed=[placed])


def test_a_guide_once_round_a_ring_gets_more_coarse_slices_than_one_half_way():
    options = Options(slices=100, cell_size=20.0)
    # Half a turn at r 150 (aquatic's penguins): 5 intervals of 36°, 150 (1 - cos 18°) = 7.3 <= 10.
    assert auto_coarse_slices(circling_guide(150.0, 0.5), options, 1e5) == AUTO_COARSE_SLICES == 6
    # A whole turn at r 170 (snake_bird's guides): 10 coarse slices leave 170 (1 - cos(π/9) / cos(π/99))
    # = 10.2 > 10 at the slices nearest an interval's middle; 11 leave 170 (1 - cos(10π/99)) = 8.5.
    assert auto_coarse_slices(circling_guide(170.0, 1.0), options, 1e5) == 11
    indices = coarse_slice_indices(100, 11)
    assert chord_error(circling_guide(170.0, 1.0).placed[0].positions[:, 0], indices) <= 10.0


def test_unguided_scenes_few_slices_and_set_counts_keep_the_options_count():
    still = SimpleNamespace(placed=[SimpleNamespace(guide=None, anchor=-1, positions=np.zeros((100, 3, 2)))])
    assert auto_coarse_slices(still, Options(slices=100), 1e5) == AUTO_COARSE_SLICES
    assert auto_coarse_slices(circling_guide(170.0, 1.0, slices=11), Options(slices=11), 1e5) == 0
    assert coarse_stage_slices(circling_guide(170.0, 1.0), Options(slices=100, coarse_slices=8), 1e5) == 8
    assert coarse_stage_slices(circling_guide(170.0, 1.0), Options(slices=100, coarse_slices=0), 1e5) == 0


def test_a_guide_too_fast_for_half_the_slices_packs_directly():
    # Ten turns on 100 slices: even 50 coarse slices leave each interval a fifth of a turn.
    assert auto_coarse_slices(circling_guide(170.0, 10.0), Options(slices=100), 1e5) == 0


def beating_container(beats: float, amplitude: float, slices: int = 100) -> np.ndarray:
    """A circle of radius 200 whose radius swings by `amplitude` `beats` times a loop, on every slice."""
    t = np.arange(slices) / (slices - 1)
    radius = 200.0 + amplitude * np.sin(2.0 * np.pi * beats * t)
    a = np.linspace(0.0, 2.0 * np.pi, 32, endpoint=False)
    return radius[:, None, None] * np.stack([np.cos(a), np.sin(a)], axis=1)[None] + 250.0


def test_a_beating_container_and_a_turning_element_get_the_fewest_coarse_slices_that_follow_them():
    from solver.run.coarse_to_fine import scripted_chord_error

    options = Options(slices=100, cell_size=20.0)
    still = SimpleNamespace(placed=[SimpleNamespace(guide=None, anchor=-1, positions=np.zeros((100, 3, 2)))])
    container = beating_container(beats=2.0, amplitude=30.0)
    count = auto_coarse_slices(still, options, 1e5, container)
    assert count > AUTO_COARSE_SLICES
    assert scripted_chord_error(still, coarse_slice_indices(100, count), 1.0, container) <= 10.0
    assert scripted_chord_error(still, coarse_slice_indices(100, count - 1), 1.0, container) > 10.0
    assert auto_coarse_slices(still, options, 1e5, beating_container(beats=2.0, amplitude=1.0)) == AUTO_COARSE_SLICES
    # An unguided bar 60 long turning once about its centre: its ends stray 30 (1 - cos(π / (c - 1)))
    # at growth 1; the growth estimate (0.5 of a 1e5 container over the bar's hull) scales that.
    angles = 2.0 * np.pi * np.arange(100) / 99
    ends = 30.0 * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    bar = np.stack([ends, -ends, 0.5 * ends + [[0.0, 1.0]]], axis=1)
    turning = SimpleNamespace(placed=[SimpleNamespace(guide=None, anchor=-1, positions=bar)])
    assert auto_coarse_slices(turning, options, 1e5) > AUTO_COARSE_SLICES
