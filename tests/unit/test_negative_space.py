"""solver.run.negative_space: tubes of free space through every slice.

Scenes are a 100 x 100 square container filled with occupied polygons except for circular gaps.
Gap centres sit on cell centres (odd coordinates for cell = 2) unless a test says otherwise, so
the expected centre is the gap's centre and the expected radius the gap's radius, each within
the stated one-cell bound: |D - d| <= cell * (1/sqrt(2) + 1/4) at a cell centre.
"""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import LineString, Point, box
from shapely.ops import split, unary_union

from solver.run.negative_space import Tube, find_tubes, free_distance

SIZE = 100.0
CELL = 2.0
ERROR = CELL * (1 / np.sqrt(2) + 0.25)  # the documented bound on a distance at a cell centre
SQUARE = np.array([[0, 0], [SIZE, 0], [SIZE, SIZE], [0, SIZE]], dtype=float)


def filled_except(gaps, size=SIZE):
    """Hole-free occupied polygons covering the square except the discs (centre, radius) in
    `gaps`: the rest is cut by a vertical line through every gap, so each disc is two bites
    out of non-convex pieces."""
    free = unary_union([Point(c).buffer(r, quad_segs=64) for c, r in gaps])
    pieces = [box(0, 0, size, size).difference(free)]
    for x in sorted({float(c[0]) for c, _ in gaps}):
        line = LineString([(x, -1), (x, size + 1)])
        pieces = [g for p in pieces for g in split(p, line).geoms]
    assert all(not p.interiors for p in pieces)
    return [np.array(p.exterior.coords[:-1]) for p in pieces]


def square(x0, y0, x1, y1):
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)


def search(slices, min_radius=5.0, max_step=5.0, loop=False, **kw):
    return find_tubes(SQUARE, [], slices, min_radius=min_radius, max_step=max_step, loop=loop, cell=CELL, **kw)


def test_a_still_gap_is_the_one_tube():
    slices = [filled_except([((51, 51), 15)])] * 8
    tubes = search(slices, loop=True)
    assert len(tubes) == 1  # after it, its own disc fills the gap
    tube = tubes[0]
    assert isinstance(tube, Tube) and tube.centres.shape == (8, 2) and tube.radii.shape == (8,)
    assert np.hypot(*(tube.centres - (51, 51)).T).max() <= CELL
    assert abs(tube.radius - 15) <= ERROR
    assert tube.radius == tube.radii.min()


def test_a_gap_closed_at_one_slice_gives_no_tube():
    open_gap = filled_except([((51, 51), 15)])
    slices = [open_gap] * 7
    slices[3] = open_gap + [square(40, 40, 62, 62)]
    assert search(slices) == []
    assert search(slices, loop=True) == []


def test_a_gap_narrowed_at_one_slice_sets_the_radius():
    slices = [filled_except([((51, 51), 15)])] * 7
    slices[3] = filled_except([((51, 51), 6)])
    assert search(slices, min_radius=8) == []  # 6 < 8 at slice 3, wherever the centre goes
    tubes = search(slices, min_radius=3)
    assert len(tubes) == 1 and abs(tubes[0].radius - 6) <= ERROR
    assert int(np.argmin(tubes[0].radii)) == 3


def moving_gap(xs, radius=12.0, y=51.0):
    return [filled_except([((x, y), radius)]) for x in xs]


def test_a_moving_gap_is_followed_when_steps_allow():
    xs = 21 + 3.0 * np.arange(10)  # 3 units a slice, every other one between cell centres
    tubes = search(moving_gap(xs), min_radius=6, max_step=5)
    assert len(tubes) == 1
    centres = tubes[0].centres
    # Nearest cell centre is up to 1 unit off the gap's centre; the field error may move the
    # maximum by one more cell.
    assert np.abs(centres[:, 0] - xs).max() <= 1.5 * CELL
    assert np.abs(centres[:, 1] - 51).max() <= CELL
    assert np.hypot(*np.diff(centres, axis=0).T).max() <= 5
    assert abs(tubes[0].radius - 12) <= 1 + ERROR
    # max_step 1 < cell: only still tubes, and no cell is free at both the first and last slice.
    assert search(moving_gap(xs), min_radius=6, max_step=1) == []
    # max_step 2.5: one cell (2 units) a slice, so the centre falls 1 unit a slice behind the
    # gap; with min_radius 9 the feasible band around the gap's centre is only about 12 - 9 = 3
    # (plus the field's error) either side, so after 9 slices the tube has fallen out of it.
    assert len(search(moving_gap(xs), min_radius=9, max_step=5)) == 1
    assert search(moving_gap(xs), min_radius=9, max_step=2.5) == []


def test_a_loop_must_close():
    drifting = moving_gap(21 + 3.0 * np.arange(10))  # ends 27 units from where it starts
    assert search(drifting, min_radius=6, max_step=5, loop=True) == []
    assert len(search(drifting, min_radius=6, max_step=5, loop=False)) == 1
    there_and_back = moving_gap(21 + 3.0 * np.array([0, 1, 2, 3, 4, 4, 3, 2, 1, 0]))
    tubes = search(there_and_back, min_radius=6, max_step=5, loop=True)
    assert len(tubes) == 1
    assert np.hypot(*(tubes[0].centres[-1] - tubes[0].centres[0])) <= 5


def test_a_loop_is_found_when_the_widest_open_path_does_not_close():
    # A wide gap drifts across the bottom (no loop); a narrow one stays still at the top.
    slices = [filled_except([((x, 25), 14), ((71, 79), 8)]) for x in 21 + 3.0 * np.arange(10)]
    opened = search(slices, min_radius=5, max_step=5, loop=False)
    assert abs(opened[0].radius - 14) <= 1 + ERROR and opened[0].centres[0, 1] < 40
    looped = search(slices, min_radius=5, max_step=5, loop=True)
    assert len(looped) == 1
    assert np.hypot(*(looped[0].centres - (71, 79)).T).max() <= CELL
    assert abs(looped[0].radius - 8) <= ERROR


def test_gaps_swapping_places_make_no_loop():
    # Each gap ends where the other starts: every open path ends far from its own start.
    xs = 21 + 6.0 * np.arange(10)
    slices = [filled_except([((x, 25), 10), ((SIZE - x, 75), 10)]) for x in xs]
    assert search(slices, min_radius=5, max_step=7, loop=True) == []
    assert len(search(slices, min_radius=5, max_step=7, loop=False)) == 2


def test_two_gaps_give_two_tubes_widest_first_without_overlap():
    slices = [filled_except([((25, 31), 14), ((71, 69), 9)])] * 6
    tubes = search(slices, loop=True)
    assert len(tubes) == 2
    first, second = tubes
    assert np.hypot(*(first.centres - (25, 31)).T).max() <= CELL
    assert np.hypot(*(second.centres - (71, 69)).T).max() <= CELL
    assert abs(first.radius - 14) <= ERROR and abs(second.radius - 9) <= ERROR
    assert first.radius > second.radius
    assert len(search(slices, loop=True, max_tubes=1)) == 1


def test_two_tubes_side_by_side_in_one_long_gap():
    # Free: the rectangle [19, 81] x [39, 63], so radius 12 anywhere on y = 51 for x in 31..69:
    # room for two discs of radius 12 side by side (24 apart) but not three.
    walls = [square(0, 0, 100, 39), square(0, 63, 100, 100), square(0, 39, 19, 63), square(81, 39, 100, 63)]
    tubes = search([walls] * 4, min_radius=5, loop=True)
    assert len(tubes) >= 2
    for tube in tubes[:2]:
        assert abs(tube.radius - 12) <= ERROR and np.abs(tube.centres[:, 1] - 51).max() <= CELL
    assert all(t.radius < 12 - ERROR for t in tubes[2:])
    for i, a in enumerate(tubes):
        for b in tubes[i + 1 :]:
            assert (np.hypot(*(a.centres - b.centres).T) >= a.radius + b.radius - 1e-3).all()


def test_tubes_in_one_wide_space_do_not_overlap():
    # An empty container: each later tube must keep clear of every earlier one at every slice.
    slices = [[square(40, 40, 60, 60)]] * 5
    tubes = search(slices, min_radius=10, max_step=4, loop=True, max_tubes=4)
    assert len(tubes) == 4
    assert [t.radius for t in tubes] == sorted((t.radius for t in tubes), reverse=True)
    for i, a in enumerate(tubes):
        for b in tubes[i + 1 :]:
            gaps = np.hypot(*(a.centres - b.centres).T)
            assert (gaps >= a.radius + b.radius - 1e-3).all()
    # Hand-derived widest: on a corner's diagonal (x, x) the walls are x away and the block's
    # corner sqrt(2) (40 - x), equal at x = 40 sqrt(2) / (1 + sqrt(2)). The nearest cell centre
    # is up to cell / sqrt(2) from there (distance is 1-Lipschitz), then the field's own error.
    widest = 40 * np.sqrt(2) / (1 + np.sqrt(2))
    assert -CELL / np.sqrt(2) - ERROR <= tubes[0].radius - widest <= ERROR
    corners = np.array(
        [[widest, widest], [SIZE - widest, widest], [widest, SIZE - widest], [SIZE - widest, SIZE - widest]]
    )
    assert np.hypot(*(corners - tubes[0].centres[0]).T).min() <= CELL + ERROR


def test_free_distance_is_within_a_cell_of_the_exact_distance():
    speck = square(49.6, 49.6, 50.4, 50.4)  # holds no cell centre: only its outline counts
    as_occupied = free_distance(SQUARE, [], [speck], (0, 0), (SIZE, SIZE), CELL)
    as_hole = free_distance(SQUARE, [speck], [], (0, 0), (SIZE, SIZE), CELL)
    assert as_occupied.shape == (50, 50)
    np.testing.assert_array_equal(as_occupied, as_hole)
    centre = CELL * (np.arange(50) + 0.5)
    x, y = np.meshgrid(centre, centre)  # [row = y, column = x]
    to_walls = np.minimum.reduce([x, SIZE - x, y, SIZE - y])
    to_speck = np.hypot(np.maximum(np.abs(x - 50) - 0.4, 0), np.maximum(np.abs(y - 50) - 0.4, 0))
    exact = np.minimum(to_walls, to_speck)
    assert np.abs(as_occupied - exact).max() <= ERROR
    assert as_occupied[24, 24] < 2 * CELL  # the speck is seen next to it
    assert abs(as_occupied[14, 24] - exact[14, 24]) <= ERROR and exact[14, 24] > 20
    # Cells outside the container (a grid wider than it) are 0.
    wide = free_distance(SQUARE, [], [], (-10, -10), (SIZE + 10, SIZE + 10), CELL)
    assert wide.shape == (60, 60) and (wide[:5] == 0).all() and (wide[:, -5:] == 0).all()
    assert abs(wide.max() - 50) <= ERROR


def test_results_are_deterministic():
    slices = [[square(40, 40, 60, 60), square(10, 70, 30, 90)]] * 4
    a = search(slices, min_radius=8, loop=True, max_tubes=3)
    b = search(slices, min_radius=8, loop=True, max_tubes=3)
    assert len(a) == len(b) == 3
    for p, q in zip(a, b):
        np.testing.assert_array_equal(p.centres, q.centres)
        np.testing.assert_array_equal(p.radii, q.radii)


@pytest.mark.parametrize(
    "change, message",
    [
        (dict(occupied=[]), "occupied must be a non-empty list"),
        (dict(occupied=[[np.zeros((4, 3))]]), r"occupied polygon of slice 0 must be .* \(4, 3\)"),
        (dict(container_outer=np.zeros((2, 2))), "container_outer must be"),
        (dict(container_holes=[np.full((3, 2), np.nan)]), "container hole must be"),
        (dict(cell=0.0), "cell must be a positive"),
        (dict(min_radius=-1.0), "min_radius must be a positive"),
        (dict(max_step=0.0), "max_step must be a positive"),
        (dict(max_tubes=0), "max_tubes must be None or a positive integer"),
    ],
)
def test_bad_input_is_refused_in_one_line(change, message):
    args = (
        dict(
            container_outer=SQUARE,
            container_holes=[],
            occupied=[[square(1, 1, 2, 2)]],
            min_radius=1.0,
            max_step=1.0,
            loop=False,
            cell=CELL,
        )
        | change
    )
    with pytest.raises(ValueError, match=message) as raised:
        find_tubes(**args)
    assert "\n" not in str(raised.value)


def test_bad_grid_bounds_are_refused():
    with pytest.raises(ValueError, match="hi > lo"):
        free_distance(SQUARE, [], [], (0, 0), (0, 10), CELL)
    with pytest.raises(ValueError, match="cell must be a positive"):
        free_distance(SQUARE, [], [], (0, 0), (10, 10), -1)
