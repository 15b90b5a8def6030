"""The initial configuration (paper Sect. 4): the container in the simulation box, guided
elements along their targets, unguided elements on blue-noise seeds, all shrunk to the
initial scale, with no overlaps.

The simulation box is the authors' (see `paper-facts.md`): the container's larger side spans
BOX units and t runs from 0 to BOX, so every force constant means what it meant in the paper.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon

from apak_scene.scene import Container, Element, Guide, Scene
from solver.elements.spacetime import SpacetimeElement
from solver.types import BoxFrame, PlacedElement


class PlacementError(Exception):
    """The scene cannot be placed: too many elements for the container, or an overlap at the start."""


def container_polygon(container: Container, frame: BoxFrame, t: float | None = None) -> Polygon:
    """The container in the box at loop time t; without t, as authored (an animated one's t = 0 shape)."""
    outer, holes = (container.outer, container.holes) if t is None else container.at(t)
    return Polygon(frame.to_box(outer), [frame.to_box(h) for h in holes])


def _loop_segments(loops: list[np.ndarray], frame: BoxFrame) -> np.ndarray:
    segments = []
    for loop in loops:
        pts = frame.to_box(loop)
        segments.append(np.stack([pts, np.roll(pts, -1, axis=0)], axis=1))
    return np.concatenate(segments)


def container_segments(container: Container, frame: BoxFrame) -> np.ndarray:
    """Every edge of the outer loop and the holes, (k, 2, 2) in box units."""
    return _loop_segments([container.outer, *container.holes], frame)


def container_key_segments(container: Container, frame: BoxFrame) -> np.ndarray:
    """An animated container's edges at each of its keys, (K, k, 2, 2) in box units: edge i of
    every key joins the same two points of the loop, so the edges blend key to key."""
    keys = container.keys
    return np.stack([_loop_segments(keys.loops(k), frame) for k in range(len(keys.times))])


def container_sample_times(container: Container, slice_times: np.ndarray) -> np.ndarray:
    """The loop times at which placement tests an animated container: every key, the midpoint of
    every key interval (the wrap-around one of a looping container too) and every slice time.

    Between two keys a point of the outline moves on a straight line, but a region inside the
    container at both keys need not be inside in between (an edge may sweep across it); the
    midpoints catch a shape that bulges in or swings across between keys, and the slice times
    make the initial slices inside by construction (check_initial_configuration tests them)."""
    keys = container.keys
    times = keys.times
    following = np.append(times[1:], times[0] + 1.0) if keys.periodic else times[1:]
    midpoints = ((times[: len(following)] + following) / 2.0) % 1.0
    return np.unique(np.concatenate([times, midpoints, np.asarray(slice_times, dtype=np.float64)]))


def container_region(container: Container, frame: BoxFrame, slice_times: np.ndarray):
    """Where an unguided element (a straight extrusion) may go: the container itself, or for an
    animated one the part inside it at every sampled time (`container_sample_times`). A Polygon,
    a MultiPolygon where the common part falls apart, or an empty Polygon where there is none."""
    if not container.animated:
        return container_polygon(container, frame)
    regions = [container_polygon(container, frame, t) for t in container_sample_times(container, slice_times)]
    parts = [g for g in shapely.get_parts(shapely.intersection_all(regions)) if isinstance(g, Polygon) and g.area > 0]
    if len(parts) == 1:
        return parts[0]
    return shapely.MultiPolygon(parts) if parts else Polygon()


def slice_container_polygons(container: Container, frame: BoxFrame, slice_times: np.ndarray) -> list[Polygon]:
    """The container in the box at each slice time (the same polygon for all of a static one)."""
    if not container.animated:
        return [container_polygon(container, frame)] * len(slice_times)
    return [container_polygon(container, frame, t) for t in slice_times]


def _rotation(degrees: float) -> np.ndarray:
    a = np.radians(degrees)
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s], [s, c]])


def _interpolate_targets(guide: Guide, times: np.ndarray):
    """Anchor xy, relative scale and orientation of a guided element at each slice time."""
    t = guide.targets[:, 2]
    xy = np.stack([np.interp(times, t, guide.targets[:, 0]), np.interp(times, t, guide.targets[:, 1])], axis=1)
    scale = np.ones_like(times) if guide.scales is None else np.interp(times, t, guide.scales)
    angle = np.zeros_like(times) if guide.orientations is None else np.interp(times, t, guide.orientations)
    return xy, scale, angle


def field_directions(container: Container, points: np.ndarray) -> np.ndarray:
    """The container's orientation field at points (scene units), as unnormalised (N, 2) vectors."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    lo, hi = container.outer.min(axis=0), container.outer.max(axis=0)
    if container.orientation_field in ("radial", "tangential"):
        radial = points - (lo + hi) / 2.0
        if container.orientation_field == "radial":
            return radial
        return np.stack([-radial[:, 1], radial[:, 0]], axis=1)
    if container.orientation_field == "grid":
        grid = np.asarray(container.orientation_grid, dtype=np.float64)
        rows, cols = grid.shape[:2]
        u = np.clip((points - lo) / np.maximum(hi - lo, 1e-12), 0.0, 1.0) * [cols - 1, rows - 1]
        c0 = np.minimum(np.floor(u[:, 0]).astype(int), max(cols - 2, 0))
        r0 = np.minimum(np.floor(u[:, 1]).astype(int), max(rows - 2, 0))
        c1, r1 = np.minimum(c0 + 1, cols - 1), np.minimum(r0 + 1, rows - 1)
        fx, fy = (u[:, 0] - c0)[:, None], (u[:, 1] - r0)[:, None]
        return (1 - fy) * ((1 - fx) * grid[r0, c0] + fx * grid[r0, c1]) + fy * (
            (1 - fx) * grid[r1, c0] + fx * grid[r1, c1]
        )
    raise ValueError(f"{container.prim_path}: no orientation field")


def shape_in_box(st: SpacetimeElement, size: float, angle: float, centre: np.ndarray) -> np.ndarray:
    """Every slice's rest shape scaled to `size` box units, rotated, with the element's rest centroid at
    `centre`: one (2,) point for all slices, or (n_s, 1, 2), one per slice."""
    local = (st.rest_slices - st.mesh.rest_centroid) * size
    return local @ _rotation(angle).T + centre


def place_guided(guide: Guide, st: SpacetimeElement, frame: BoxFrame, size: float) -> PlacedElement:
    rest = st.mesh.rest_vertices
    anchor = int(np.argmin(np.linalg.norm(rest - st.mesh.rest_centroid, axis=1)))
    anchor_xy, scale, angle = _interpolate_targets(guide, st.slice_times)
    anchor_box = frame.to_box(anchor_xy)
    positions = np.empty_like(st.rest_slices)
    for i in range(st.slices):
        local = (st.rest_slices[i] - st.rest_slices[i, anchor]) * (size * scale[i])
        positions[i] = local @ _rotation(angle[i]).T + anchor_box[i]
    return PlacedElement(
        name=guide.name, spacetime=st, positions=positions, guide=guide, anchor=anchor, targets=anchor_box
    )


def poisson_disk(polygon: Polygon, radius: float, rng: np.random.Generator, tries: int = 30) -> np.ndarray:
    """Bridson's Poisson-disk sampling inside a polygon: no two points closer than radius."""
    minx, miny, maxx, maxy = polygon.bounds
    cell = radius / np.sqrt(2.0)
    shape = (int(np.ceil((maxx - minx) / cell)) + 1, int(np.ceil((maxy - miny) / cell)) + 1)
    grid = -np.ones(shape, dtype=np.int64)
    points: list[np.ndarray] = []
    active: list[int] = []

    def cell_of(p):
        return int((p[0] - minx) / cell), int((p[1] - miny) / cell)

    def fits(p):
        if not (minx <= p[0] <= maxx and miny <= p[1] <= maxy):
            return False
        if not polygon.contains(shapely.Point(p[0], p[1])):
            return False
        cx, cy = cell_of(p)
        for gx in range(max(cx - 2, 0), min(cx + 3, shape[0])):
            for gy in range(max(cy - 2, 0), min(cy + 3, shape[1])):
                k = grid[gx, gy]
                if k >= 0 and np.sum((points[k] - p) ** 2) < radius * radius:
                    return False
        return True

    def add(p):
        points.append(p)
        active.append(len(points) - 1)
        grid[cell_of(p)] = len(points) - 1

    for _ in range(1000):
        start = np.array([rng.uniform(minx, maxx), rng.uniform(miny, maxy)])
        if polygon.contains(shapely.Point(*start)):
            add(start)
            break
    while active:
        pick = int(rng.integers(len(active)))
        base = points[active[pick]]
        for _ in range(tries):
            r = rng.uniform(radius, 2.0 * radius)
            a = rng.uniform(0.0, 2.0 * np.pi)
            candidate = base + r * np.array([np.cos(a), np.sin(a)])
            if fits(candidate):
                add(candidate)
                break
        else:
            active.pop(pick)
    return np.array(points).reshape(-1, 2)


def unguided_count(scene: Scene, area_scene_units: float) -> int:
    options = scene.options
    if options.element_count > 0:
        return options.element_count
    if options.density > 0:
        return max(1, int(round(options.density * area_scene_units)))
    return 0 if not scene.library else 30


def swept_regions(positions: np.ndarray, nb: int) -> list[Polygon]:
    """Per interval between two slices, the convex hull of both outlines: frames interpolate each
    vertex linearly between its two slices, so the outline at any time of the interval lies in it."""
    outlines = positions[:, :nb]
    if len(outlines) == 1:
        return [shapely.MultiPoint(outlines[0]).convex_hull]
    return [
        shapely.MultiPoint(np.concatenate([outlines[i], outlines[i + 1]])).convex_hull for i in range(len(outlines) - 1)
    ]


def _footprint(positions: np.ndarray, nb: int) -> Polygon:
    """Everything an unguided element covers over the animation, in-between times included."""
    return shapely.union_all(swept_regions(positions, nb))


def orientation_angle(
    scene: Scene, element: Element, frame: BoxFrame, centre: np.ndarray, rng: np.random.Generator
) -> float:
    """An unguided element's angle (degrees) at `centre` (box units) by its apak:element:orientation:
    its preferred angle, along the container's field there, or drawn from `rng`."""
    if element.orientation == "preferred":
        return element.preferred_angle
    if element.orientation == "field" and scene.container.orientation_field != "none":
        v = field_directions(scene.container, frame.to_scene(centre))[0]
        return float(np.degrees(np.arctan2(v[1], v[0]))) + element.preferred_angle
    return float(rng.uniform(0.0, 360.0))


def place_unguided(
    scene: Scene,
    frame: BoxFrame,
    library: list[SpacetimeElement],
    region: Polygon,
    size: float,
    guided: list[PlacedElement],
    count: int,
    rng: np.random.Generator,
) -> list[PlacedElement]:
    """Blue-noise seeds, each given a library element by weight and an orientation; a seed is kept
    only if its element's whole extrusion stays inside `region` (container_region: for an animated
    container, the part inside it at every time) and clear of every element placed so far (guided
    ones slice by slice). When seeds run out, the spacing shrinks and a new round of Poisson-disk
    seeds fills the gaps."""
    if count == 0 or not library:
        return []
    if region.is_empty:
        raise PlacementError(
            f"{scene.container.prim_path}: no part of the animated container stays inside it "
            "at every time, so no unguided element can: set apak:option:elementCount to 0"
        )
    weights = np.array([e.element.weight for e in library], dtype=np.float64)
    weights = weights / weights.sum()
    smallest = min(
        float(np.linalg.norm((st.rest_slices[:, : st.boundary_count] - st.mesh.rest_centroid) * size, axis=2).min())
        for st in library
    )
    guided_swept = [swept_regions(g.positions, g.spacetime.boundary_count) for g in guided]
    placed: list[PlacedElement] = []
    footprints: list[Polygon] = []
    radius = float(np.sqrt(region.area / count))
    # Two seeds closer than twice the smallest centre-to-outline distance always collide.
    while len(placed) < count:
        if radius < 2.0 * smallest:
            raise PlacementError(
                f"cannot seed {count} elements in the container at initial scale {scene.options.initial_scale} "
                f"(placed {len(placed)}): lower apak:option:elementCount or apak:option:initialScale"
            )
        for seed in poisson_disk(region, radius, rng):
            if len(placed) == count:
                break
            which = int(rng.choice(len(library), p=weights))
            st = library[which]
            element = st.element
            angle = orientation_angle(scene, element, frame, seed, rng)
            positions = shape_in_box(st, size, angle, seed)
            footprint = _footprint(positions, st.boundary_count)
            if not region.contains(footprint) or any(footprint.intersects(f) for f in footprints):
                continue
            swept = swept_regions(positions, st.boundary_count)
            if any(a.intersects(b) for g in guided_swept for a, b in zip(swept, g)):
                continue
            placed.append(PlacedElement(name=f"{element.name}_{len(placed):03d}", spacetime=st, positions=positions))
            footprints.append(footprint)
        radius *= 0.8
    return placed


def assign_loops(placed: list[PlacedElement], loop: bool) -> None:
    """Every element loops onto itself, unless a guide names a loopTo partner."""
    if not loop:
        return
    index = {p.name: i for i, p in enumerate(placed)}
    for i, p in enumerate(placed):
        partner = i
        if p.guide is not None and p.guide.loop_to:
            partner = index[p.guide.loop_to]
            ours, theirs = p.spacetime.mesh, placed[partner].spacetime.mesh
            if ours.rest_vertices.shape != theirs.rest_vertices.shape:
                raise PlacementError(
                    f"{p.name} loops to {p.guide.loop_to}, but their slices differ in vertex count: "
                    "loop partners must share the same element artwork"
                )
        p.loop_partner = partner


def slice_polygons(p: PlacedElement) -> list[Polygon]:
    nb = p.spacetime.boundary_count
    return [Polygon(p.positions[i, :nb]) for i in range(p.spacetime.slices)]


def check_initial_configuration(placed: list[PlacedElement], region: Polygon | list[Polygon]) -> None:
    """No two elements overlap and none leaves the container, at any slice. `region`: the container,
    or one per slice (an animated container at each slice's time)."""
    if not placed:
        return
    n_s = placed[0].spacetime.slices
    regions = [region] * n_s if isinstance(region, Polygon) else list(region)
    per_element = [slice_polygons(p) for p in placed]
    for s in range(n_s):
        polys = [per_element[e][s] for e in range(len(placed))]
        for e, poly in enumerate(polys):
            if not regions[s].contains(poly):
                raise PlacementError(f"{placed[e].name} leaves the container at slice {s} of the initial configuration")
        tree = shapely.STRtree(polys)
        pairs = tree.query(polys, predicate="intersects")
        for a, b in pairs.T:
            if a < b:
                raise PlacementError(
                    f"{placed[a].name} and {placed[b].name} overlap at slice {s} of the initial configuration"
                )
