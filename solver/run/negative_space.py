"""Tubes of empty spacetime that last the whole animation.

After the main pack, a small secondary element can go where free space persists over the loop.
This module finds such places: per slice a distance field of the free space on a grid, then the
widest path of centres through the slices (the maximin path: the narrowest free radius along it
as large as possible), with consecutive centres at most `max_step` apart.

Every grid cell is a candidate centre (no sampling), and the search is a dynamic programme over
slices: a cell's best value is min(its radius, the best value within `max_step` of it in the
previous slice), a grey dilation over a disc of cell offsets. So the widest open path on the grid
is exact. A closed path (loop=True) is found from the best path's own start where it returns
within `max_step` of it, else by single-start searches over the starts that could still beat the
best closed path found, in order of their upper bound (see `_widest_loop`).

Accuracy: centres are cell centres, and a distance D at a free cell centre is within one cell of
the true distance d there: |D - d| <= cell * (1/sqrt(2) + 1/4) (see `free_distance`). Steps are
measured between cell centres, so a tube whose true steps are within about a cell of `max_step`
may be kept or missed, and with max_step < cell only still tubes are found.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.path import Path
from scipy.ndimage import distance_transform_edt

_EPS = 1e-9  # relative slack on "at most max_step", so an exact step of max_step counts
_LOOP_TRIES = 16  # widest end cells whose own path is tried as a loop before single-start DPs


@dataclass(frozen=True)
class Tube:
    centres: np.ndarray  # (n_slices, 2) the tube's centre at each slice, box units
    radii: np.ndarray  # (n_slices,) free radius at that centre (nearest occupied point or edge)

    @property
    def radius(self) -> float:
        """The narrowest free radius: the largest disc that fits at every slice."""
        return float(self.radii.min())


@dataclass(frozen=True)
class _Grid:
    lo: np.ndarray  # (2,) lower corner, box units
    cell: float
    shape: tuple[int, int]  # (rows along y, columns along x)

    def centres(self) -> tuple[np.ndarray, np.ndarray]:
        ys = self.lo[1] + self.cell * (np.arange(self.shape[0]) + 0.5)
        xs = self.lo[0] + self.cell * (np.arange(self.shape[1]) + 0.5)
        return xs, ys

    def point(self, flat: int) -> np.ndarray:
        row, col = divmod(int(flat), self.shape[1])
        return self.lo + self.cell * (np.array([col, row], dtype=np.float64) + 0.5)


def _ring(poly, what: str) -> np.ndarray:
    ring = np.asarray(poly, dtype=np.float64)
    if ring.ndim != 2 or ring.shape[1] != 2 or len(ring) < 3 or not np.isfinite(ring).all():
        raise ValueError(f"{what} must be a finite (k, 2) array, k >= 3, got shape {ring.shape}")
    return ring


def _positive(value, what: str) -> float:
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"{what} must be a positive finite number, got {value!r}")
    return float(value)


def _make_grid(lo, hi, cell: float) -> _Grid:
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    if lo.shape != (2,) or hi.shape != (2,) or not (hi > lo).all():
        raise ValueError(f"lo and hi must be (2,) with hi > lo, got {lo} and {hi}")
    cols, rows = np.ceil((hi - lo) / cell).astype(int)
    return _Grid(lo, cell, (int(rows), int(cols)))


def _inside(grid: _Grid, ring: np.ndarray) -> tuple[tuple[slice, slice], np.ndarray]:
    """Which cell centres inside the ring's bounding box lie inside it (only the box is tested,
    so many small polygons cost little)."""
    xs, ys = grid.centres()
    c0, c1 = np.searchsorted(xs, ring[:, 0].min()), np.searchsorted(xs, ring[:, 0].max(), "right")
    r0, r1 = np.searchsorted(ys, ring[:, 1].min()), np.searchsorted(ys, ring[:, 1].max(), "right")
    box = (slice(r0, r1), slice(c0, c1))
    gx, gy = np.meshgrid(xs[c0:c1], ys[r0:r1])
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    inside = Path(ring).contains_points(pts) if len(pts) else np.zeros(0, bool)
    return box, inside.reshape(gx.shape)


def _burn_outline(blocked: np.ndarray, grid: _Grid, ring: np.ndarray) -> None:
    """Block every cell the outline passes through (samples at most cell/2 apart), so thin or
    tiny polygons that hold no cell centre still count, and the error bound holds at edges."""
    a, b = ring, np.roll(ring, -1, axis=0)
    n = np.maximum(1, np.ceil(np.hypot(*(b - a).T) / (0.5 * grid.cell))).astype(int)
    edge = np.repeat(np.arange(len(a)), n)
    frac = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    pts = a[edge] + frac[:, None] * (b - a)[edge]
    cols = np.floor((pts[:, 0] - grid.lo[0]) / grid.cell).astype(int)
    rows = np.floor((pts[:, 1] - grid.lo[1]) / grid.cell).astype(int)
    ok = (rows >= 0) & (rows < grid.shape[0]) & (cols >= 0) & (cols < grid.shape[1])
    blocked[rows[ok], cols[ok]] = True


def _occupy(blocked: np.ndarray, grid: _Grid, polygons: list[np.ndarray]) -> np.ndarray:
    """A copy of `blocked` with the polygons' insides and outlines blocked too."""
    blocked = blocked.copy()
    for ring in polygons:
        box, inside = _inside(grid, ring)
        blocked[box] |= inside
        _burn_outline(blocked, grid, ring)
    return blocked


def _distance(blocked: np.ndarray, cell: float) -> np.ndarray:
    # A ring of blocked cells around the grid: scipy measures only to blocked cells in the array.
    free = np.pad(~blocked, 1, constant_values=False)
    return distance_transform_edt(free)[1:-1, 1:-1] * cell


def _container_blocked(grid: _Grid, outer: np.ndarray, holes: list[np.ndarray]) -> np.ndarray:
    """Cells outside the container, on its outline, or in or on a hole (a hole is just an
    obstacle present at every slice)."""
    blocked = np.ones(grid.shape, dtype=bool)
    box, inside = _inside(grid, outer)
    blocked[box] = ~inside
    _burn_outline(blocked, grid, outer)
    return _occupy(blocked, grid, holes)


def free_distance(container_outer, container_holes, occupied, lo, hi, cell) -> np.ndarray:
    """Distance (box units) from every cell centre of a grid over [lo, hi] with spacing `cell` to
    the nearest occupied point or container boundary; 0 outside the container or inside an
    occupied polygon (and in cells an outline passes through).

    The grid has ceil((hi - lo) / cell) cells per axis, indexed [row (y), column (x)], centres at
    lo + cell * (index + 0.5); it should cover the container (its rim counts as boundary).
    Error: at a free cell centre |D - d| <= cell * (1/sqrt(2) + 1/4) < cell, d the exact distance:
    D is measured to the centre of a blocked cell, which lies inside an obstacle or within
    cell/sqrt(2) of an outline sample, and samples are at most cell/2 apart along every outline.
    """
    cell = _positive(cell, "cell")
    grid = _make_grid(lo, hi, cell)
    outer = _ring(container_outer, "container_outer")
    holes = [_ring(h, "container hole") for h in container_holes]
    polygons = [_ring(p, "occupied polygon") for p in occupied]
    return _distance(_occupy(_container_blocked(grid, outer, holes), grid, polygons), cell)


def _step_offsets(max_step: float, cell: float) -> np.ndarray:
    """Cell offsets (drow, dcol) no longer than max_step, shortest first: on equal values the DP
    keeps the first, so a tube prefers to stay still (and the result is deterministic)."""
    k = int(np.floor(max_step / cell * (1 + _EPS)))
    dr, dc = (a.ravel() for a in np.mgrid[-k : k + 1, -k : k + 1])
    length = np.hypot(dr, dc) * cell
    keep = length <= max_step * (1 + _EPS)
    order = np.lexsort((dc[keep], dr[keep], length[keep]))
    return np.column_stack([dr[keep], dc[keep]])[order]


def _dilate(values: np.ndarray, offsets: np.ndarray, box: tuple[slice, slice]) -> np.ndarray:
    """best[j] = max over offsets o of values[j - o], on the cells of `box` (outside the grid
    counts as -inf): the best value a centre can bring into j in one step."""
    k = int(np.abs(offsets).max())
    padded = np.pad(values, k, constant_values=-np.inf)
    (r0, r1, _), (c0, c1, _) = box[0].indices(values.shape[0]), box[1].indices(values.shape[1])
    best = np.full((r1 - r0, c1 - c0), -np.inf, dtype=values.dtype)
    for dr, dc in offsets:
        np.maximum(best, padded[r0 + k - dr : r1 + k - dr, c0 + k - dc : c1 + k - dc], out=best)
    return best


def _reach_box(values: np.ndarray, k: int) -> tuple[slice, slice] | None:
    """The finite cells' bounding box grown by k cells: where the next slice can be reached
    (single-start searches stay small while their start's free region is small)."""
    finite = np.isfinite(values)
    rows, cols = np.flatnonzero(finite.any(1)), np.flatnonzero(finite.any(0))
    if not len(rows):
        return None
    return (slice(max(rows[0] - k, 0), rows[-1] + k + 1), slice(max(cols[0] - k, 0), cols[-1] + k + 1))


def _widest_paths(fields: np.ndarray, first: np.ndarray, offsets: np.ndarray) -> np.ndarray | None:
    """Maximin DP over slices. fields: (T, rows, cols), -inf where no centre may go; first caps
    slice 0 (+inf: any start; -inf but one cell: that start). Returns per slice and cell the
    widest narrowest radius of a path ending there, or None if no path lasts."""
    k = int(np.abs(offsets).max())
    values = np.full(fields.shape, -np.inf, dtype=fields.dtype)
    values[0] = np.minimum(fields[0], first)
    for t in range(1, len(fields)):
        box = _reach_box(values[t - 1], k)
        if box is None:
            return None
        values[t][box] = np.minimum(fields[t][box], _dilate(values[t - 1], offsets, box))
    return values if np.isfinite(values[-1]).any() else None


def _trace(values: np.ndarray, offsets: np.ndarray, end: int) -> np.ndarray:
    """Flat cell indices of the widest path ending at `end`, slice 0 first. Each step back goes
    to the best predecessor, the shortest step on ties (offsets are shortest first)."""
    rows, cols = values.shape[1:]
    path = [end]
    for t in range(len(values) - 1, 0, -1):
        r, c = divmod(path[-1], cols)
        pr, pc = r - offsets[:, 0], c - offsets[:, 1]
        ok = (pr >= 0) & (pr < rows) & (pc >= 0) & (pc < cols)
        before = np.where(ok, values[t - 1][pr.clip(0, rows - 1), pc.clip(0, cols - 1)], -np.inf)
        n = int(np.argmax(before))
        path.append(int(pr[n]) * cols + int(pc[n]))
    return np.array(path[::-1])


def _near(flat_a, flat_b, cols: int, cell: float, max_step: float):
    ra, ca = np.divmod(flat_a, cols)
    rb, cb = np.divmod(flat_b, cols)
    return np.hypot(ra - rb, ca - cb) * cell <= max_step * (1 + _EPS)


def _closing_path(values, offsets, cell, max_step, ends) -> tuple[float, np.ndarray | None]:
    """The widest of the given end cells whose widest path starts within max_step of it."""
    cols = values.shape[2]
    for end in ends:
        path = _trace(values, offsets, int(end))
        if _near(path[0], path[-1], cols, cell, max_step):
            return float(values[-1].flat[end]), path
    return -np.inf, None


def _widest_loop(fields, radii, offsets, cell: float, max_step: float):
    """Widest closed path: last centre within max_step of the first.

    The widest paths into the widest end cells are tried first; one that closes is a lower
    bound. A start's loop is at most min(widest path out of it, widest path ending within
    max_step of it), so only starts whose bound beats the best loop so far get a single-start
    DP, widest bound first, on fields cut to what could beat that loop."""
    shape = fields.shape[1:]
    values = _widest_paths(fields, np.float32(np.inf), offsets)
    if values is None:
        return None
    order = _widest_end_first(values, radii)[:_LOOP_TRIES]
    best_value, best = _closing_path(values, offsets, cell, max_step, order)
    whole = (slice(None), slice(None))
    out_of = _widest_paths(fields[::-1], np.float32(np.inf), offsets)[-1]
    bound = np.minimum(out_of, _dilate(values[-1], offsets, whole)).ravel()
    cut, cut_at = fields, -np.inf  # without what cannot beat the best loop so far
    for start in np.lexsort((np.arange(bound.size), -bound)):
        if not bound[start] > best_value:
            break
        if cut_at != best_value:
            cut, cut_at = np.where(fields > best_value, fields, -np.inf), best_value
        first = np.full(shape, -np.inf, dtype=np.float32)
        first.flat[start] = np.inf
        values = _widest_paths(cut, first, offsets)
        if values is None:
            continue
        near = np.flatnonzero(np.isfinite(values[-1].ravel()))
        near = near[_near(near, start, shape[1], cell, max_step)]
        if len(near) and values[-1].flat[near].max() > best_value:
            end = int(near[np.argmax(values[-1].flat[near])])
            best_value, best = float(values[-1].flat[end]), _trace(values, offsets, end)
    return best


def _widest_end_first(values: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """End cells, widest path first; on ties the roomier last-slice cell, then the lower index
    (a path traced back from the middle of a free region wanders less)."""
    ends = values[-1].ravel()
    return np.lexsort((np.arange(ends.size), -radii[-1].ravel(), -ends))


def _widest_tube(radii, min_radius, offsets, cell, max_step, loop):
    fields = np.where(radii >= min_radius, radii, np.float32(-np.inf))
    if loop:
        return _widest_loop(fields, radii, offsets, cell, max_step)
    values = _widest_paths(fields, np.float32(np.inf), offsets)
    if values is None:
        return None
    return _trace(values, offsets, int(_widest_end_first(values, radii)[0]))


def _slice_containers(container_outer, container_holes, count: int) -> tuple[list, list]:
    """The container's outer ring and holes: one of each for a static container ((k, 2) arrays), or
    per slice for one that changes with time ((count, k, 2) arrays)."""
    outer = np.asarray(container_outer, dtype=np.float64)
    if outer.ndim != 3:
        return [_ring(outer, "container_outer")], [[_ring(h, "container hole") for h in container_holes]]
    if len(outer) != count or any(np.shape(h)[:1] != (count,) for h in container_holes):
        raise ValueError(f"a container per slice needs {count} outlines (one per slice of occupied), got {len(outer)}")
    return (
        [_ring(o, f"container_outer of slice {t}") for t, o in enumerate(outer)],
        [[_ring(h[t], f"container hole of slice {t}") for h in container_holes] for t in range(count)],
    )


def find_tubes(
    container_outer: np.ndarray,
    container_holes: list[np.ndarray],
    occupied: list[list[np.ndarray]],
    min_radius: float,
    max_step: float,
    loop: bool,
    cell: float = 2.0,
    max_tubes: int | None = None,
) -> list[Tube]:
    """Tubes of free space through every slice, widest first, each at least min_radius wide.

    occupied[t] holds slice t's occupied polygons (simple rings, non-convex allowed). A tube has
    one centre per slice, consecutive centres at most max_step apart; with loop=True the last
    centre must also be within max_step of the first (the wrap-around is held to the same bound
    as every other step, as the animation continues from the last slice into slice 0). After
    each tube, a disc of its radius around each centre counts as occupied (exactly: the field is
    lowered to the distance to that disc), so later tubes do not overlap it. Radii and centres
    are within about one cell of the exact values (see the module docstring).

    A container that changes with time gives its outline at every slice: container_outer
    (n_slices, k, 2) and each hole (n_slices, m, 2); the grid then covers it at every slice, and each
    slice's free space is inside that slice's container."""
    cell, min_radius = _positive(cell, "cell"), _positive(min_radius, "min_radius")
    max_step = _positive(max_step, "max_step")
    if max_tubes is not None and (int(max_tubes) != max_tubes or max_tubes < 1):
        raise ValueError(f"max_tubes must be None or a positive integer, got {max_tubes!r}")
    if not isinstance(occupied, (list, tuple)) or not len(occupied):
        raise ValueError("occupied must be a non-empty list of slices (one list of polygons each)")
    slices = [[_ring(p, f"occupied polygon of slice {t}") for p in polys] for t, polys in enumerate(occupied)]
    outers, holes = _slice_containers(container_outer, container_holes, len(slices))
    everywhere = np.concatenate(outers)
    grid = _make_grid(everywhere.min(0), everywhere.max(0), cell)
    if len(outers) == 1:
        blocked = [_container_blocked(grid, outers[0], holes[0])] * len(slices)
    else:
        blocked = [_container_blocked(grid, o, h) for o, h in zip(outers, holes)]
    radii = np.stack([_distance(_occupy(b, grid, polys), cell) for b, polys in zip(blocked, slices)])
    radii = radii.astype(np.float32)  # halves the DP's memory traffic; ample for box units
    xs, ys = grid.centres()
    gx, gy = (a.astype(np.float32) for a in np.meshgrid(xs, ys))
    offsets = _step_offsets(max_step, cell)
    tubes: list[Tube] = []
    while max_tubes is None or len(tubes) < max_tubes:
        path = _widest_tube(radii, min_radius, offsets, cell, max_step, loop)
        if path is None:
            break
        centres = np.array([grid.point(j) for j in path])
        at = radii.reshape(len(radii), -1)[np.arange(len(path)), path]
        tube = Tube(centres, at.astype(np.float64))
        tubes.append(tube)
        for t, (cx, cy) in enumerate(centres.astype(np.float32)):
            disc = np.maximum(np.hypot(gx - cx, gy - cy) - np.float32(tube.radius), np.float32(0))
            np.minimum(radii[t], disc, out=radii[t])
    return tubes
