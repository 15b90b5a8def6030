"""The container in box units: its boundary segments at each key, the coarse clearance grids the
boundary force looks up first, and the mirror line of a mirrored packing."""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon

from apak_scene.scene import Container, Scene
from solver.model_build.layout import simulated_container, time_extent
from solver.model_build.placement import container_key_segments, container_polygon, container_segments
from solver.types import BOX, CLEARANCE_CELL, CLEARANCE_ORIGIN, REFLEX_MARGIN, BoxFrame


def _clearance_centres() -> np.ndarray:
    n = int(np.ceil((BOX - 2.0 * CLEARANCE_ORIGIN) / CLEARANCE_CELL))
    centres = CLEARANCE_ORIGIN + (np.arange(n) + 0.5) * CLEARANCE_CELL
    gx, gy = np.meshgrid(centres, centres, indexing="ij")
    return shapely.points(gx.ravel(), gy.ravel())


def container_clearance(region, boundary=None) -> np.ndarray:
    """Per cell of the clearance grid: distance from the cell to the container boundary when the
    whole cell is inside, else a value <= 0. `boundary` (default: the region's own) is what the
    distance is measured to: an animated container's swept edges (`swept_edges`)."""
    points = _clearance_centres()
    n = int(np.sqrt(len(points)))
    distance = shapely.distance(region.boundary if boundary is None else boundary, points)
    inside = shapely.contains(region, points)
    half_diagonal = CLEARANCE_CELL / np.sqrt(2.0)
    return np.where(inside, distance - half_diagonal, -1.0).reshape(n, n)


def swept_edges(start: np.ndarray, end: np.ndarray):
    """Everywhere an edge passes while its ends move linearly from `start` to `end` ((C, 2, 2)
    each): the union of the hulls conv(a0, b0, a1, b1), which hold the blended edge at every w."""
    corners = np.concatenate([start, end], axis=1)  # (C, 4, 2)
    return shapely.union_all(shapely.convex_hull(shapely.multipoints(corners)))


def key_intervals(count: int, periodic: bool) -> list[tuple[int, int]]:
    """Each key with the key its interval runs to: the next, the first after the last when the
    keys loop, the last itself (held) when they do not."""
    return [(k, (k + 1) % count if periodic else min(k + 1, count - 1)) for k in range(count)]


def animated_clearance(container: Container, frame: BoxFrame, segments: np.ndarray) -> np.ndarray:
    """The clearance grids of an animated container, one per key interval, stacked (K * n, n).

    Conservative over the whole interval: a cell counts as inside only where it is inside at the
    interval's first key and farther than its half diagonal from every edge's swept hull, so no
    boundary crosses it in between. A held end (before the first or after the last key of a
    container that does not loop) is its key's own interval, whose hulls are the edges themselves."""
    keys = container.keys
    grids = []
    for k, following in key_intervals(len(keys.times), keys.periodic):
        region = Polygon(frame.to_box(keys.outer[k]), [frame.to_box(h[k]) for h in keys.holes])
        grids.append(container_clearance(region, swept_edges(segments[k], segments[following])))
    return np.concatenate(grids)


def mirror_cut(scene: Scene, frame: BoxFrame) -> float:
    """The mirror line in box units: the simulated half's high side along the mirror axis."""
    if scene.options.mirror == "none":
        return 0.0
    column = 0 if scene.options.mirror == "x" else 1
    return float(frame.to_box(scene.container.outer)[:, column].max())


def container_arrays(scene: Scene, frame: BoxFrame) -> dict[str, np.ndarray | int | float]:
    """The container's Model arrays: a static one as one key at t = 0; an animated one's edges at
    every key, key times in box units (t * time_extent, the slices' own mapping) and one clearance
    grid per key interval."""
    container = simulated_container(scene)
    mirror = {
        "mirror_axis": {"none": -1, "x": 0, "y": 1}[scene.options.mirror],
        "mirror_cut": mirror_cut(scene, frame),
    }
    if not container.animated:
        segments = container_segments(container, frame)
        return {
            "container_a": segments[:, 0],
            "container_b": segments[:, 1],
            **corner_arrays([[container.outer, *container.holes]], frame),
            "container_key_t": np.zeros(1),
            "container_periodic": 1,
            "container_clearance": container_clearance(container_polygon(container, frame)),
            **mirror,
        }
    segments = container_key_segments(container, frame)  # (K, C, 2, 2)
    return {
        "container_a": segments[:, :, 0].reshape(-1, 2),
        "container_b": segments[:, :, 1].reshape(-1, 2),
        **corner_arrays(key_loops(container), frame),
        "container_key_t": container.keys.times * time_extent(scene.options),
        "container_periodic": int(container.keys.periodic),
        "container_clearance": animated_clearance(container, frame, segments),
        **mirror,
    }


def key_loops(container) -> list[list[np.ndarray]]:
    """An animated container's loops (outer, then holes) at each key."""
    keys = container.keys
    return [keys.loops(k) for k in range(len(keys.times))]


def corner_arrays(loops_per_key: list[list[np.ndarray]], frame: BoxFrame) -> dict[str, np.ndarray]:
    points, margins = container_corners(loops_per_key, frame)
    # A slice moves whole off the outer loop's reflex corners and the points of its notches' sides
    # (solver.kernels.boundary.slice_corner_kernel); every other point, and a hole's, is left zero.
    inward = np.stack(
        [
            np.concatenate([slice_move_inward(frame.to_box(loops[0]))] + [np.zeros((len(h), 2)) for h in loops[1:]])
            for loops in loops_per_key
        ]
    )
    return {
        "container_corners": points.reshape(-1, 2),
        "container_corner_margin": margins,
        "container_corner_inward": inward.reshape(-1, 2),
    }


def corner_inward(loop: np.ndarray) -> np.ndarray:
    """(n, 2): at each point of a loop (the outer counter-clockwise, a hole clockwise), the unit
    direction that bisects its angle on the container's side: away from both its edges, into the
    room the elements fill. Where the two edges run straight on, the edges' common normal."""
    into = loop - np.roll(loop, 1, axis=0)
    out = np.roll(loop, -1, axis=0) - loop
    into = into / np.maximum(np.linalg.norm(into, axis=1, keepdims=True), 1e-12)
    out = out / np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-12)
    # The inside lies left of the edges: each edge's left normal, summed, bisects the inside angle.
    left = np.column_stack([-into[:, 1], into[:, 0]]) + np.column_stack([-out[:, 1], out[:, 0]])
    length = np.linalg.norm(left, axis=1, keepdims=True)
    fallback = np.column_stack([-out[:, 1], out[:, 0]])  # an edge that doubles back on itself
    return np.where(length > 1e-9, left / np.maximum(length, 1e-12), fallback)


def slice_move_inward(outer: np.ndarray) -> np.ndarray:
    """(n, 2): `corner_inward` at the outer loop's points that a slice moves whole off, zero at the
    others. Those are its reflex corners and the convex points that face the container across the
    outside (`faces_across`): the sides of a notch, which an element's arm can span with every
    vertex inside, its tip on the far side (a star over the heart's notch). Any other convex point
    lies inside a slice only while a vertex is outside, which the wall pulls in itself; a whole-slice
    move on top of that presses the slice into its neighbours (a ring's slices against its rim)."""
    inward = corner_inward(outer)
    keep = _right_turns(outer) | faces_across(outer, inward)
    return np.where(keep[:, None], inward, 0.0)


def faces_across(loop: np.ndarray, inward: np.ndarray) -> np.ndarray:
    """(n,) bool: the ray out of the container from each point of `loop`, along -inward, meets the
    loop again (an edge other than the point's own two): across the outside there is container."""
    n = len(loop)
    a, b = loop, np.roll(loop, -1, axis=0)  # edge j runs from point j to point j + 1
    d = -inward  # (n, 2) each point's ray
    e = b - a  # (n, 2) each edge
    # Point i + s d_i = a_j + u e_j, solved for s and u by Cramer's rule over every (i, j).
    cross = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]
    w = a[None, :, :] - loop[:, None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (w[..., 0] * e[None, :, 1] - w[..., 1] * e[None, :, 0]) / cross
        u = (w[..., 0] * d[:, None, 1] - w[..., 1] * d[:, None, 0]) / cross
    hit = (np.abs(cross) > 1e-12) & (s > 1e-9) & (u >= 0.0) & (u <= 1.0)
    point, edge = np.arange(n)[:, None], np.arange(n)[None, :]
    own = (edge == point) | (edge == (point - 1) % n)  # the edges into and out of the point
    return np.any(hit & ~own, axis=1)


def container_corners(loops_per_key: list[list[np.ndarray]], frame: BoxFrame) -> tuple[np.ndarray, np.ndarray]:
    """Every outline point of the container at every key, (K, R, 2) box units, and each one's
    margin, (R,): `reflex_margin` where the outline turns away from the inside there at some key (a
    right turn, the outer loop running counter-clockwise and the holes clockwise), 0 elsewhere.

    Any container point strictly inside an element's outline is a place where the element crosses
    the wall, though all its vertices are inside: an edge spanning a notch (the heart's cusp, the
    lobes' sides beside it). Reflex corners jut into the room the elements fill, and frames between
    slices interpolate the two, so an edge keeps the margin clear of them."""
    turns = np.any(
        [np.concatenate([_right_turns(frame.to_box(loop)) for loop in loops]) for loops in loops_per_key], axis=0
    )
    points = np.stack([np.concatenate([frame.to_box(loop) for loop in loops]) for loops in loops_per_key])
    return points, np.where(turns, REFLEX_MARGIN, 0.0)


def _right_turns(loop: np.ndarray) -> np.ndarray:
    into, out = loop - np.roll(loop, 1, axis=0), np.roll(loop, -1, axis=0) - loop
    return into[:, 0] * out[:, 1] - into[:, 1] * out[:, 0] < 0.0
