"""The collision grid of Sect. 5.1: envelope triangles bucketed by the cell of their centroid.

Triangles are sorted by (cell, element), so inside a cell each element's triangles form one
contiguous segment, and a row of cells along x is one run of segments. A query walks the 5x5x5
block of cells around a vertex row by row, one segment at a time: its own element's segments are
skipped whole; in the inner 3x3x3 block every triangle of a segment counts exactly; in the outer
shell a segment counts once, as the mean of its triangles' centroids weighted by how many
triangles it stands for (the weighted far-field points of the authors' implementation).
Building is a stable radix sort plus a few linear passes, all on the
device, so results are the same on every run.

Kernel parameters are grouped as in solver.kernels.forces: `# Model:` (with the grid's fixed geometry),
`# State in:` (this build's intermediate arrays), `# Out:`.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from solver.kernels.launch import Launcher, SplitFrom
from solver.types import NO_NEIGHBOUR

SHELL = 2  # cells around the query cell: the 5x5x5 block
MARGIN = 3  # cells of slack around the simulation box, where vertices may stray


@wp.func
def cell_coords(p: wp.vec3, origin: wp.vec3, inv_cell: wp.vec3, dims: wp.vec3i) -> wp.vec3i:
    q = wp.cw_mul(p - origin, inv_cell)
    return wp.vec3i(
        wp.clamp(int(wp.floor(q[0])), 0, dims[0] - 1),
        wp.clamp(int(wp.floor(q[1])), 0, dims[1] - 1),
        wp.clamp(int(wp.floor(q[2])), 0, dims[2] - 1),
    )


@wp.func
def cell_index(c: wp.vec3i, dims: wp.vec3i) -> int:
    return (c[2] * dims[1] + c[1]) * dims[0] + c[0]


@wp.func
def grid_cell(c: wp.vec3i, dims: wp.vec3i) -> int:
    """The index of cell coordinates c, or -1 where c lies off the grid (a block around a cell at
    the grid's edge)."""
    if c[0] < 0 or c[1] < 0 or c[2] < 0 or c[0] >= dims[0] or c[1] >= dims[1] or c[2] >= dims[2]:
        return -1
    return cell_index(c, dims)


@wp.kernel
def triangle_keys_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    envelope: wp.array(dtype=wp.vec3i),
    envelope_element: wp.array(dtype=wp.int32),
    origin: wp.vec3,
    inv_cell: wp.vec3,
    dims: wp.vec3i,
    element_count: int,
    # State in:
    positions: wp.array(dtype=wp.vec3),
    # Out:
    centroids: wp.array(dtype=wp.vec3),
    keys: wp.array(dtype=wp.int32),
    values: wp.array(dtype=wp.int32),
):
    f = wp.tid() + offset
    tri = envelope[f]
    c = (positions[tri[0]] + positions[tri[1]] + positions[tri[2]]) / 3.0
    centroids[f] = c
    keys[f] = cell_index(cell_coords(c, origin, inv_cell, dims), dims) * element_count + envelope_element[f]
    values[f] = f


@wp.kernel
def segment_heads_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # State in: this build's sorted keys
    keys: wp.array(dtype=wp.int32),
    # Out:
    heads: wp.array(dtype=wp.int32),
):
    i = wp.tid() + offset
    if i == 0 or keys[i] != keys[i - 1]:
        heads[i] = 1
    else:
        heads[i] = 0


@wp.kernel
def segments_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    envelope: wp.array(dtype=wp.vec3i),
    element_count: int,
    count: int,
    # State in: this build's sorted keys and triangles, their segment numbers and centroids
    positions: wp.array(dtype=wp.vec3),
    keys: wp.array(dtype=wp.int32),
    values: wp.array(dtype=wp.int32),
    segment_number: wp.array(dtype=wp.int32),
    centroids: wp.array(dtype=wp.vec3),
    # Out:
    segment_start: wp.array(dtype=wp.int32),
    segment_end: wp.array(dtype=wp.int32),
    segment_key: wp.array(dtype=wp.int32),
    segment_count: wp.array(dtype=wp.int32),
    segment_point: wp.array(dtype=wp.vec3),
    segment_weight: wp.array(dtype=wp.float32),
    segment_element: wp.array(dtype=wp.int32),
    segment_lo: wp.array(dtype=wp.vec3),
    segment_hi: wp.array(dtype=wp.vec3),
    cell_start: wp.array(dtype=wp.int32),
    sorted_frames: wp.array(dtype=wp.vec3),
    sorted_normals: wp.array(dtype=wp.vec3),
):
    """One index per sorted triangle; the first of each segment (a run of one key) writes that
    segment's slots (and its triangles' frames and unit normals, in sorted order: the collision
    search reads a segment's triangles as one run of memory, not through the envelope's scattered
    vertex indices), and the starts of the cells up to its own (see below). Every slot has one
    writer, and nothing the launch writes is read, so the launch may be split; split by sorted
    position, each part gets about its share of the triangles to sum.

    A triangle's frame is its first corner a, its edges ab = b - a and ac = c - a, and their dot
    products (ab.ab, ab.ac, ac.ac): what every closest-point test of the step would otherwise
    compute again from the corners (solver.kernels.collision.closest_point_in_frame)."""
    i = wp.tid() + offset
    key = keys[i]
    if i > 0 and keys[i - 1] == key:
        return
    s = segment_number[i] - 1
    total = wp.vec3(0.0)
    lo = wp.vec3(NO_NEIGHBOUR)
    hi = wp.vec3(-NO_NEIGHBOUR)
    end = i
    while end < count and keys[end] == key:
        f = values[end]
        total += centroids[f]
        tri = envelope[f]
        a = positions[tri[0]]
        b = positions[tri[1]]
        c = positions[tri[2]]
        lo = wp.min(lo, wp.min(wp.min(a, b), c))
        hi = wp.max(hi, wp.max(wp.max(a, b), c))
        ab = b - a
        ac = c - a
        sorted_frames[4 * end] = a
        sorted_frames[4 * end + 1] = ab
        sorted_frames[4 * end + 2] = ac
        sorted_frames[4 * end + 3] = wp.vec3(wp.dot(ab, ab), wp.dot(ab, ac), wp.dot(ac, ac))
        # The outward normal the collision search's tie rule reads (counter-clockwise order).
        sorted_normals[end] = wp.normalize(wp.cross(ab, ac))
        end += 1
    segment_start[s] = i
    segment_end[s] = end
    segment_key[s] = key
    segment_lo[s] = lo
    segment_hi[s] = hi
    segment_point[s] = total / float(end - i)
    segment_weight[s] = float(end - i)
    segment_element[s] = key % element_count
    # cell_start[c] is the first segment of a cell c or later: the head of a cell's first segment
    # writes the cells from the previous segment's cell (excluded) to its own, the last segment
    # the cells after its own, and the slot past the last cell.
    cell = key // element_count
    previous = int(-1)
    if i > 0:
        previous = keys[i - 1] // element_count
    for c in range(previous + 1, cell + 1):
        cell_start[c] = s
    if end == count:
        segment_count[0] = s + 1
        for c in range(cell + 1, cell_start.shape[0]):
            cell_start[c] = s + 1


class CollisionGrid:
    """Arrays of the grid, rebuilt from the current positions every iteration.

    Cells are `cell` wide in x and y, and `time_cell` (default `cell`) long in t: at least the
    slice spacing, so that an envelope triangle between two slices has its centroid within
    one cell of both, however coarsely time is sliced."""

    def __init__(
        self,
        triangle_count: int,
        element_count: int,
        cell: float,
        extent: float,
        time_extent: float,
        device: str,
        time_cell: float | None = None,
        launcher: Launcher | None = None,
    ):
        self.device = device
        self.launcher = launcher or Launcher(1)
        self.cell = float(cell)
        self.time_cell = float(time_cell or cell)
        self.inv_cell = wp.vec3(1.0 / self.cell, 1.0 / self.cell, 1.0 / self.time_cell)
        self.element_count = int(element_count)
        cells_x = int(np.ceil(extent / cell)) + 2 * MARGIN
        cells_t = int(np.ceil(time_extent / self.time_cell)) + 2
        self.dims = wp.vec3i(cells_x, cells_x, cells_t)
        self.origin = wp.vec3(-MARGIN * cell, -MARGIN * cell, -self.time_cell)
        if cells_x * cells_x * cells_t * max(element_count, 1) >= 2**31:
            raise ValueError("too many cells and elements for 32-bit grid keys: raise apak:option:cellSize")
        n = max(triangle_count, 1)
        self.triangle_count = triangle_count
        self.centroids = wp.zeros(n, dtype=wp.vec3, device=device)
        self.keys = wp.zeros(2 * n, dtype=wp.int32, device=device)  # radix sort needs 2x scratch
        self.values = wp.zeros(2 * n, dtype=wp.int32, device=device)
        self.heads = wp.zeros(n, dtype=wp.int32, device=device)
        self.segment_number = wp.zeros(n, dtype=wp.int32, device=device)
        self.segment_start = wp.zeros(n, dtype=wp.int32, device=device)
        self.segment_end = wp.zeros(n, dtype=wp.int32, device=device)
        self.segment_key = wp.zeros(n, dtype=wp.int32, device=device)
        self.segment_count = wp.zeros(1, dtype=wp.int32, device=device)
        self.segment_point = wp.zeros(n, dtype=wp.vec3, device=device)
        self.segment_weight = wp.zeros(n, dtype=wp.float32, device=device)
        self.segment_element = wp.zeros(n, dtype=wp.int32, device=device)
        self.segment_lo = wp.zeros(n, dtype=wp.vec3, device=device)
        self.segment_hi = wp.zeros(n, dtype=wp.vec3, device=device)
        # Cell c's segments are cell_start[c] to cell_start[c + 1]; cells follow x, then y, then t, so
        # a row of cells along x is one run of segments too (the collision search reads rows).
        self.cell_start = wp.zeros(cells_x * cells_x * cells_t + 1, dtype=wp.int32, device=device)
        # Sorted triangle k: its frame at 4k to 4k + 3 (a, ab, ac, the dot products), its unit normal at k.
        self.sorted_frames = wp.zeros(4 * n, dtype=wp.vec3, device=device)
        self.sorted_normals = wp.zeros(n, dtype=wp.vec3, device=device)

    def build(self, positions: wp.array, envelope: wp.array, envelope_element: wp.array) -> None:
        n = self.triangle_count
        if n == 0:
            self.cell_start.zero_()
            return
        d = self.device
        # Every pass but the sort and the scan is split over the launcher's threads on CPU.
        self.launcher.launch(
            triangle_keys_kernel,
            n,
            inputs=[envelope, envelope_element, self.origin, self.inv_cell, self.dims, self.element_count, positions],
            outputs=[self.centroids, self.keys, self.values],
            device=d,
        )
        wp.utils.radix_sort_pairs(self.keys, self.values, n)
        self.launcher.launch(segment_heads_kernel, n, inputs=[self.keys], outputs=[self.heads], device=d)
        wp.utils.array_scan(self.heads, self.segment_number, inclusive=True)
        self.launcher.launch(
            segments_kernel,
            n,
            inputs=[
                envelope,
                self.element_count,
                n,
                positions,
                self.keys,
                self.values,
                self.segment_number,
                self.centroids,
            ],
            outputs=[
                self.segment_start,
                self.segment_end,
                self.segment_key,
                self.segment_count,
                self.segment_point,
                self.segment_weight,
                self.segment_element,
                self.segment_lo,
                self.segment_hi,
                self.cell_start,
                self.sorted_frames,
                self.sorted_normals,
            ],
            device=d,
            min_split_dim=SplitFrom.MEDIUM,
        )
