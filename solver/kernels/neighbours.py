"""Neighbour lists for the collision kernel, kept across iterations.

The collision kernel's result is not a function of distances alone: which triangles count exactly,
which through a far-field point, and in what order they are summed all follow from the collision
grid's cells (solver.kernels.spatial). So a list here is not of triangles within a radius but of the grid
walk itself: the (cell, element) pairs of a 5x5x5 block of cells in the walk's order (cells in z,
y, x order, elements ascending within a cell). Every point in the block's centre cell walks those
pairs (less its own element's), so there is one list per cell that has points, shared by all
their vertices and probes.

Each step `resolve_kernel` looks every pair of every list up in this step's grid (a table from
pair to segment, filled for the step) and keeps the segments that exist, with their element and
inner-block bit, in order: for a cell's vertices all of them, for its probes those of the inner
3x3x3 block. The collision kernel handles those segments, less its point's own element's, as the
walk would, so the results are the walk's, bit for bit. What the lists save is the walk over empty
cells, point by point; a list serves the dozen points of its cell at once.

A list stays right while every pair that has triangles now is in it: it lists each pair whose
element had a triangle centroid within skin / 2 of the cell at the last rebuild, and the lists are
rebuilt as soon as any vertex has moved more than skin / 2 since (a centroid moves no more than its
vertices): the Verlet-list criterion, measured by `displacement_kernel`. A point's own motion
needs no skin: it reads the list of the cell it is in now, and walks the grid when that cell had
no points at the last rebuild.

Nothing is read back to the host (the pack loop reads only its progress figures): whether to
rebuild is a flag on the device that every rebuild kernel reads first, marks carry the number of
the rebuild that set them instead of being cleared, and the lists live in a pool sized once, from
the model. Lists are CSR (a counting pass, a scan, a filling pass). A list longer than `capacity`,
or past the end of the pool, is not kept: the points of its cell walk the grid. None is cut short.
"""

from __future__ import annotations

import warp as wp

from solver.kernels.collision import collision_point
from solver.kernels.launch import Launcher, SplitFrom
from solver.kernels.spatial import SHELL, CollisionGrid, cell_coords, cell_index, grid_cell
from solver.types import Model

# Entries in one list at most: several times the longest list of a grown packing at the default skin
# (benchmarks/results/HISTORY.md, "Neighbour lists"); a cell past this is a pile-up and its points
# walk the grid.
MAX_NEIGHBOURS = 2048
# List entries held, per collision point: the pool, above what a grown packing lists per point at
# the default skin; cells whose lists fall past the pool walk the grid.
POOL_PER_POINT = 40
# Box units added to skin / 2 when widening the cells: covers float32 rounding of the centroids
# and of the displacement, so that a triangle that moved exactly skin / 2 is still listed.
REACH_SLACK = 1.0e-3
# The lists need three arrays of cells x elements ints; past this many pairs they are left off.
MAX_PAIRS = 2**25


@wp.kernel
def displacement_kernel(
    # State in:
    positions: wp.array(dtype=wp.vec3),
    saved: wp.array(dtype=wp.vec3),  # the positions of the last rebuild
    # Out:
    largest: wp.array(dtype=wp.float32),  # (1) the largest squared displacement, 0 before the launch
):
    # A max does not depend on the order the atomics land in: the same bits on every run.
    v = wp.tid()
    wp.atomic_max(largest, 0, wp.length_sq(positions[v] - saved[v]))


@wp.kernel
def decide_kernel(
    # Model:
    half_skin_squared: float,
    # Out:
    largest: wp.array(dtype=wp.float32),  # read, then set back to 0 for the next step
    built: wp.array(dtype=wp.int32),  # (1) 0 until the first rebuild
    rebuilding: wp.array(dtype=wp.int32),  # (1) 1 in a step that rebuilds
    stamp: wp.array(dtype=wp.int32),  # (1) the number of the last rebuild: what its marks read
):
    if built[0] == 0 or largest[0] > half_skin_squared:
        rebuilding[0] = 1
        stamp[0] = stamp[0] + 1
        built[0] = 1
    else:
        rebuilding[0] = 0
    largest[0] = 0.0


@wp.func
def reach_span(q: float, reach: float, cells: int):
    """The first and last cell along one axis whose extent, widened by `reach` (cells) on each
    side, holds the grid coordinate q (clamped to the grid, as `cell_coords` clamps)."""
    x = wp.clamp(q, 0.0, float(cells))
    return wp.max(int(wp.ceil(x - 1.0 - reach)), 0), wp.min(int(wp.floor(x + reach)), cells - 1)


@wp.kernel
def mark_pairs_kernel(
    # Model:
    envelope_element: wp.array(dtype=wp.int32),
    origin: wp.vec3,
    inv_cell: wp.vec3,
    dims: wp.vec3i,
    element_count: int,
    reach: wp.vec3,  # skin / 2 (and the slack) in cells, per axis
    # State in: this step's collision grid, and the rebuild flag
    centroids: wp.array(dtype=wp.vec3),
    rebuilding: wp.array(dtype=wp.int32),
    stamp: wp.array(dtype=wp.int32),
    # Out:
    pair_stamp: wp.array(dtype=wp.int32),  # (cells x elements) the last rebuild that found the pair may have triangles
):
    """Every cell that the triangle's centroid may be in before the next rebuild gets its element."""
    f = wp.tid()
    if rebuilding[0] == 0:
        return
    q = wp.cw_mul(centroids[f] - origin, inv_cell)
    x0, x1 = reach_span(q[0], reach[0], dims[0])
    y0, y1 = reach_span(q[1], reach[1], dims[1])
    z0, z1 = reach_span(q[2], reach[2], dims[2])
    for z in range(z0, z1 + 1):
        for y in range(y0, y1 + 1):
            for x in range(x0, x1 + 1):
                pair_stamp[cell_index(wp.vec3i(x, y, z), dims) * element_count + envelope_element[f]] = stamp[0]


@wp.kernel
def compact_pairs_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    element_count: int,
    # State in:
    rebuilding: wp.array(dtype=wp.int32),
    stamp: wp.array(dtype=wp.int32),
    pair_stamp: wp.array(dtype=wp.int32),
    # Out:
    cell_elements: wp.array(dtype=wp.int32),  # (cells x elements) each cell's marked elements, ascending
    cell_pair_count: wp.array(dtype=wp.int32),
):
    c = wp.tid() + offset
    if rebuilding[0] == 0:
        return
    row = c * element_count
    n = int(0)
    for e in range(element_count):
        if pair_stamp[row + e] == stamp[0]:
            cell_elements[row + n] = e
            n += 1
    cell_pair_count[c] = n


@wp.struct
class CollisionPoints:
    """Where the collision points are (collision.collision_point): slice-boundary vertices, then probes."""

    positions: wp.array(dtype=wp.vec3)
    vertex_element: wp.array(dtype=wp.int32)
    boundary_vertices: wp.array(dtype=wp.int32)
    probe_a: wp.array(dtype=wp.int32)
    probe_b: wp.array(dtype=wp.int32)
    probe_w: wp.array(dtype=wp.float32)


@wp.func
def point_cell(i: int, points: CollisionPoints, origin: wp.vec3, inv_cell: wp.vec3, dims: wp.vec3i) -> int:
    """The cell of collision point i, as the collision search (collision.collision_search) finds it."""
    p, _element = collision_point(
        i,
        points.positions,
        points.vertex_element,
        points.boundary_vertices,
        points.probe_a,
        points.probe_b,
        points.probe_w,
    )
    return cell_index(cell_coords(p, origin, inv_cell, dims), dims)


@wp.kernel
def mark_homes_kernel(
    # Model: the grid's fixed geometry
    origin: wp.vec3,
    inv_cell: wp.vec3,
    dims: wp.vec3i,
    # State in: the collision points (this step's positions with the model's point arrays), the rebuild flag
    points: CollisionPoints,
    rebuilding: wp.array(dtype=wp.int32),
    stamp: wp.array(dtype=wp.int32),
    # Out:
    home_stamp: wp.array(dtype=wp.int32),  # (cells) the last rebuild that found points in the cell
):
    i = wp.tid()
    if rebuilding[0] == 0:
        return
    home_stamp[point_cell(i, points, origin, inv_cell, dims)] = stamp[0]


@wp.kernel
def count_listed_kernel(
    # Model: the grid's fixed geometry
    origin: wp.vec3,
    inv_cell: wp.vec3,
    dims: wp.vec3i,
    # State in: the collision points (this step's positions with the model's point arrays), the lists
    points: CollisionPoints,
    list_begin: wp.array(dtype=wp.int32),
    # Out:
    listed: wp.array(dtype=wp.int32),  # (1) points whose cell has a list
):
    i = wp.tid()
    if list_begin[2 * point_cell(i, points, origin, inv_cell, dims)] >= 0:
        wp.atomic_add(listed, 0, 1)


@wp.func
def block_cell(home: wp.vec3i, b: int, dims: wp.vec3i):
    """Cell b of the 5x5x5 block around `home` in the order the collision search walks it (dz, then dy,
    then dx ascending), and 1 if it is in the inner 3x3x3 block; -1 off the grid."""
    width = 2 * SHELL + 1
    dx = b % width - SHELL
    dy = (b // width) % width - SHELL
    dz = b // (width * width) - SHELL
    cell = grid_cell(wp.vec3i(home[0] + dx, home[1] + dy, home[2] + dz), dims)
    if cell < 0:
        return -1, 0
    near = int(0)
    if wp.max(wp.max(wp.abs(dx), wp.abs(dy)), wp.abs(dz)) <= 1:
        near = 1
    return cell, near


@wp.kernel
def list_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # Model:
    dims: wp.vec3i,
    element_count: int,
    capacity: int,
    pool: int,  # entries the pool holds; the probes' parts of the resolved lists hold pool / 2
    fill: int,  # 0: count each cell's entries; 1: write them
    # State in: this rebuild's marks and pairs per cell, and (when filling) the scanned counts
    rebuilding: wp.array(dtype=wp.int32),
    stamp: wp.array(dtype=wp.int32),
    home_stamp: wp.array(dtype=wp.int32),
    cell_elements: wp.array(dtype=wp.int32),
    cell_pair_count: wp.array(dtype=wp.int32),
    list_offsets: wp.array(dtype=wp.int32),
    near_offsets: wp.array(dtype=wp.int32),
    # Out:
    list_count: wp.array(dtype=wp.int32),
    near_count: wp.array(dtype=wp.int32),
    list_begin: wp.array(dtype=wp.int32),  # (2 cells) where the cell's resolved parts start; -1: no list
    list_entries: wp.array(dtype=wp.int32),
):
    """Cell h's list, if points were in it: for each cell of its block in walk order, that cell's
    pairs, as (cell * elements + element) * 2 + (1 in the inner block). Counting counts all and
    the inner ones (0 past `capacity`); filling writes them if they fit in the pool, and where
    the cell's resolved lists will start (-1: no list, its points walk the grid)."""
    h = wp.tid() + offset
    if rebuilding[0] == 0:
        return
    if fill == 1:
        end = list_offsets[h] + list_count[h]
        kept = home_stamp[h] == stamp[0] and list_count[h] > 0
        kept = kept and end <= pool and near_offsets[h] + near_count[h] <= pool // 2
        list_begin[2 * h] = -1
        list_begin[2 * h + 1] = -1
        if not kept:
            return
        list_begin[2 * h] = list_offsets[h]
        list_begin[2 * h + 1] = pool + near_offsets[h]
    elif home_stamp[h] != stamp[0]:
        list_count[h] = 0
        near_count[h] = 0
        return
    home = wp.vec3i(h % dims[0], (h // dims[0]) % dims[1], h // (dims[0] * dims[1]))
    n = int(0)
    n_near = int(0)
    for b in range((2 * SHELL + 1) * (2 * SHELL + 1) * (2 * SHELL + 1)):
        cell, near = block_cell(home, b, dims)
        if cell < 0:
            continue
        pairs = cell_pair_count[cell]
        if fill == 1:
            row = cell * element_count
            first = list_offsets[h] + n
            for j in range(pairs):
                list_entries[first + j] = (row + cell_elements[row + j]) * 2 + near
        n += pairs
        n_near += near * pairs
    if fill == 1:
        return
    if n > capacity:
        n = 0
        n_near = 0
    list_count[h] = n
    near_count[h] = n_near


@wp.kernel
def save_positions_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # State in:
    positions: wp.array(dtype=wp.vec3),
    rebuilding: wp.array(dtype=wp.int32),
    # Out:
    saved: wp.array(dtype=wp.vec3),
):
    v = wp.tid() + offset
    if rebuilding[0] == 1:
        saved[v] = positions[v]


@wp.kernel
def pair_segments_kernel(
    # Model:
    element_bits: int,
    clear: int,  # 0: write each segment at its pair; 1: put the -1 back
    # State in: this step's collision grid
    segment_key: wp.array(dtype=wp.int32),
    segment_element: wp.array(dtype=wp.int32),
    segment_count: wp.array(dtype=wp.int32),
    # Out:
    segment_table: wp.array(dtype=wp.int32),  # (cells x elements) pair key -> (segment << element_bits) | element
):
    """The table `resolve_kernel` reads, filled for one step and cleared after it, so that a pair
    with no segment reads -1."""
    s = wp.tid()
    if s < segment_count[0]:
        if clear == 1:
            segment_table[segment_key[s]] = -1
        else:
            segment_table[segment_key[s]] = (s << element_bits) | segment_element[s]


@wp.kernel
def resolve_kernel(
    offset: int,  # first index of this part of a split launch (solver.kernels.launch)
    # State in: this step's segment of each pair, and the lists
    segment_table: wp.array(dtype=wp.int32),
    list_offsets: wp.array(dtype=wp.int32),
    list_count: wp.array(dtype=wp.int32),
    list_entries: wp.array(dtype=wp.int32),
    list_begin: wp.array(dtype=wp.int32),
    # Out:
    resolved: wp.array(dtype=wp.int32),
    resolved_count: wp.array(dtype=wp.int32),  # (2 cells) the lengths of both parts
):
    """Cell h's pairs that have a segment this step, in list order, as ((segment << element_bits) |
    element) * 2 + inner-block bit: all of them for its vertices, the inner ones for its probes."""
    h = wp.tid() + offset
    vertex_out = list_begin[2 * h]
    if vertex_out < 0:
        return
    probe_out = list_begin[2 * h + 1]
    n = int(0)
    n_near = int(0)
    first = list_offsets[h]
    for k in range(first, first + list_count[h]):
        entry = list_entries[k]
        found = segment_table[entry >> 1]
        if found < 0:
            continue  # no triangle of that element in that cell this step
        near = entry & 1
        resolved[vertex_out + n] = found * 2 + near
        n += 1
        if near == 1:
            resolved[probe_out + n_near] = found * 2 + 1
            n_near += 1
    resolved_count[2 * h] = n
    resolved_count[2 * h + 1] = n_near


class NeighbourLists:
    """The lists of one run, rebuilt in a step where some vertex is more than skin / 2 from where it
    was at the last rebuild. `skin` 0 (or a grid of more than MAX_PAIRS cells x elements) leaves
    them off: the collision kernel then gets empty arrays and walks the grid for every point."""

    def __init__(
        self,
        model: Model,
        grid: CollisionGrid,
        skin: float,
        capacity: int = MAX_NEIGHBOURS,
        launcher: Launcher | None = None,
    ):
        self.device = model.device
        self.launcher = launcher or Launcher(1)
        self.skin = float(skin)
        self.capacity = int(capacity)
        self.element_count = grid.element_count
        self.element_bits = max(1, (self.element_count - 1).bit_length())
        self.boundary = model.boundary_vertices.shape[0]
        self.points = self.boundary + model.probe_a.shape[0]
        self.cells = grid.dims[0] * grid.dims[1] * grid.dims[2]
        pairs = self.cells * self.element_count
        self.pool = POOL_PER_POINT * self.points
        # A resolved entry packs a segment, an element and a bit into an int32; an entry, a pair key and a bit.
        packed_bits = max(grid.triangle_count - 1, 1).bit_length() + self.element_bits + 1
        self.enabled = (
            self.skin > 0.0
            and self.points > 0
            and grid.triangle_count > 0
            and pairs <= MAX_PAIRS
            and packed_bits < 31
            and 2 * pairs < 2**31
        )
        d = self.device
        if not self.enabled:
            self.cells = pairs = self.pool = 0
        cells = self.cells
        self.pair_stamp = wp.zeros(pairs, dtype=wp.int32, device=d)
        self.cell_elements = wp.zeros(pairs, dtype=wp.int32, device=d)
        self.segment_table = wp.full(pairs, -1, dtype=wp.int32, device=d)
        self.cell_pair_count = wp.zeros(cells, dtype=wp.int32, device=d)
        self.home_stamp = wp.zeros(cells, dtype=wp.int32, device=d)
        # Counts have one slot past the cells that stays 0, so that the scan's last offset is the total.
        self.list_count = wp.zeros(cells + 1, dtype=wp.int32, device=d)
        self.near_count = wp.zeros(cells + 1, dtype=wp.int32, device=d)
        self.list_offsets = wp.zeros(cells + 1, dtype=wp.int32, device=d)
        self.near_offsets = wp.zeros(cells + 1, dtype=wp.int32, device=d)
        self.list_begin = wp.full(2 * cells, -1, dtype=wp.int32, device=d)
        self.list_entries = wp.zeros(self.pool, dtype=wp.int32, device=d)
        self.resolved = wp.zeros(self.pool + self.pool // 2, dtype=wp.int32, device=d)
        self.resolved_count = wp.zeros(2 * cells, dtype=wp.int32, device=d)
        self.saved_positions = wp.zeros(model.vertex_count if self.enabled else 0, dtype=wp.vec3, device=d)
        self.largest = wp.zeros(1, dtype=wp.float32, device=d)
        self.built = wp.zeros(1, dtype=wp.int32, device=d)
        self.rebuilding = wp.zeros(1, dtype=wp.int32, device=d)
        self.stamp = wp.zeros(1, dtype=wp.int32, device=d)  # also the number of rebuilds so far

    @property
    def nbytes(self) -> int:
        """Memory held for the lists."""
        arrays = (
            self.pair_stamp,
            self.cell_elements,
            self.segment_table,
            self.cell_pair_count,
            self.home_stamp,
            self.list_count,
            self.near_count,
            self.list_offsets,
            self.near_offsets,
            self.list_begin,
            self.list_entries,
            self.resolved,
            self.resolved_count,
            self.saved_positions,
        )
        return sum(a.capacity for a in arrays)

    # Figures for tests and benchmarks, read back from the device; the step reads none of them.
    @property
    def rebuilds(self) -> int:
        """How many times the lists were made, the first time included."""
        return int(self.stamp.numpy()[0])

    def home_cells(self):
        """The cells that had points at the last rebuild (numpy), and whether each kept its list."""
        homes = (self.home_stamp.numpy() == self.rebuilds).nonzero()[0] if self.enabled else []
        return homes, self.list_begin.numpy()[0::2][homes] >= 0

    @property
    def entries(self) -> int:
        """Entries counted in all lists at the last rebuild (those past the pool included)."""
        return int(self.list_offsets.numpy()[self.cells]) if self.enabled else 0

    def point_inputs(self, model: Model, positions: wp.array, grid: CollisionGrid) -> list:
        """What `point_cell` needs, for the kernels that find each point's cell."""
        points = CollisionPoints()
        points.positions = positions
        points.vertex_element = model.vertex_element
        points.boundary_vertices = model.boundary_vertices
        points.probe_a, points.probe_b, points.probe_w = model.probe_a, model.probe_b, model.probe_w
        return [grid.origin, grid.inv_cell, grid.dims, points]

    def listed_points(self, model: Model, positions: wp.array, grid: CollisionGrid) -> int:
        """How many collision points would read a list at these positions (the rest walk the grid)."""
        if not self.enabled:
            return 0
        listed = wp.zeros(1, dtype=wp.int32, device=self.device)
        wp.launch(
            count_listed_kernel,
            dim=self.points,
            inputs=[*self.point_inputs(model, positions, grid), self.list_begin],
            outputs=[listed],
            device=self.device,
        )
        return int(listed.numpy()[0])

    def update(self, model: Model, positions: wp.array, grid: CollisionGrid) -> None:
        """Before a step's collision kernel, after its grid is built: rebuild the lists if they may
        miss a pair (the rebuild's kernels find out on the device, and do nothing if not), then
        resolve them against this step's segments."""
        if not self.enabled:
            return
        d, whole = self.device, self.launcher.launch_whole
        # The displacement is an atomic max and the marks are scatters (several points or triangles
        # may set one slot): single launches, as solver.kernels.launch asks.
        whole(
            displacement_kernel,
            positions.shape[0],
            inputs=[positions, self.saved_positions],
            outputs=[self.largest],
            device=d,
        )
        whole(
            decide_kernel,
            1,
            inputs=[(0.5 * self.skin) ** 2],
            outputs=[self.largest, self.built, self.rebuilding, self.stamp],
            device=d,
        )
        self.rebuild(model, positions, grid)
        table = [grid.segment_key, grid.segment_element, grid.segment_count]
        whole(
            pair_segments_kernel,
            grid.triangle_count,
            inputs=[self.element_bits, 0, *table],
            outputs=[self.segment_table],
            device=d,
        )
        self.launcher.launch(
            resolve_kernel,
            self.cells,
            inputs=[self.segment_table, self.list_offsets, self.list_count, self.list_entries, self.list_begin],
            outputs=[self.resolved, self.resolved_count],
            device=d,
            min_split_dim=SplitFrom.MEDIUM,
        )
        whole(
            pair_segments_kernel,
            grid.triangle_count,
            inputs=[self.element_bits, 1, *table],
            outputs=[self.segment_table],
            device=d,
        )

    def rebuild(self, model: Model, positions: wp.array, grid: CollisionGrid) -> None:
        """The rebuild's launches; each does nothing unless this step's flag says to rebuild."""
        d, launcher, elements, flag = self.device, self.launcher, self.element_count, [self.rebuilding, self.stamp]
        launcher.launch_whole(
            mark_homes_kernel,
            self.points,
            inputs=[*self.point_inputs(model, positions, grid), *flag],
            outputs=[self.home_stamp],
            device=d,
        )
        reach = wp.vec3(*((0.5 * self.skin + REACH_SLACK) * grid.inv_cell[k] for k in range(3)))
        launcher.launch_whole(
            mark_pairs_kernel,
            grid.triangle_count,
            inputs=[
                model.envelope_element,
                grid.origin,
                grid.inv_cell,
                grid.dims,
                elements,
                reach,
                grid.centroids,
                *flag,
            ],
            outputs=[self.pair_stamp],
            device=d,
        )
        launcher.launch(
            compact_pairs_kernel,
            self.cells,
            inputs=[elements, *flag, self.pair_stamp],
            outputs=[self.cell_elements, self.cell_pair_count],
            device=d,
            min_split_dim=SplitFrom.MEDIUM,
        )
        for fill in (0, 1):
            if fill == 1:  # unchanged counts in a step that does not rebuild: the same offsets
                wp.utils.array_scan(self.list_count, self.list_offsets, inclusive=False)
                wp.utils.array_scan(self.near_count, self.near_offsets, inclusive=False)
            launcher.launch(
                list_kernel,
                self.cells,
                inputs=[
                    grid.dims,
                    elements,
                    self.capacity,
                    self.pool,
                    fill,
                    *flag,
                    self.home_stamp,
                    self.cell_elements,
                    self.cell_pair_count,
                    self.list_offsets,
                    self.near_offsets,
                ],
                outputs=[self.list_count, self.near_count, self.list_begin, self.list_entries],
                device=d,
                min_split_dim=SplitFrom.HEAVY,
            )
        launcher.launch(
            save_positions_kernel,
            positions.shape[0],
            inputs=[positions, self.rebuilding],
            outputs=[self.saved_positions],
            device=d,
        )
