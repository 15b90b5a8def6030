"""Per-frame geometry and the area figures of each frame: coverage, overlap, containment (the
outside share too), crossing and the evenness of the negative space, each against the frame's
own container."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon

from apak_scene.polygon import areal, even_odd_shape
from solver.result.frames import ContainerShape, ElementFrame, Frame

from .values import _summary

DEFAULT_EVENNESS_SPACING = 1.0 / 80.0  # grid spacing of the negative-space sample, relative to L
OVERLAP_AREA_FLOOR = 1.0e-12  # pairwise intersections below this fraction of the container are touching
CROSSING_THRESHOLD = 0.1  # a frame whose worst pair shares more than this of the smaller element is "over"


def container_polygon(container: ContainerShape) -> shapely.Geometry:
    outer = areal(shapely.make_valid(Polygon(np.asarray(container.outer, dtype=np.float64).reshape(-1, 2))))
    for hole in container.holes:
        pts = np.asarray(hole, dtype=np.float64).reshape(-1, 2)
        if len(pts) >= 3:
            outer = shapely.difference(outer, areal(shapely.make_valid(Polygon(pts))))
    return areal(outer)


def _shape_points(element: ElementFrame) -> np.ndarray:
    """The element's fill points at a frame, or its silhouette points when it has no fill."""
    fill = np.asarray(element.fill_points, dtype=np.float64).reshape(-1, 2)
    if len(fill):
        return fill
    loops = [np.asarray(lp, dtype=np.float64).reshape(-1, 2) for lp in element.silhouette]
    return np.concatenate(loops) if loops else np.zeros((0, 2))


class _FrameGeometry:
    """One frame's shapes, their union and the overlapping pairs."""

    def __init__(self, frame: Frame, min_area: float = 0.0):
        self.shapes = [even_odd_shape(e.silhouette) for e in frame.elements]
        self.union = areal(shapely.union_all(self.shapes)) if self.shapes else Polygon()
        self.tree = shapely.STRtree(self.shapes)
        left, right = self.tree.query(self.shapes, predicate="intersects") if self.shapes else ([], [])
        self.pairs: list[tuple[int, int, float]] = []
        for i, j in zip(left, right):
            if i < j:
                area = float(shapely.area(shapely.intersection(self.shapes[i], self.shapes[j])))
                if area > min_area:
                    self.pairs.append((int(i), int(j), area))


def _evenness_grid(container_shape: shapely.Geometry, spacing: float) -> np.ndarray:
    lo_x, lo_y, hi_x, hi_y = container_shape.bounds
    xs = np.arange(lo_x + 0.5 * spacing, hi_x, spacing)
    ys = np.arange(lo_y + 0.5 * spacing, hi_y, spacing)
    gx, gy = np.meshgrid(xs, ys)
    gx, gy = gx.ravel(), gy.ravel()
    shapely.prepare(container_shape)
    inside = shapely.contains_xy(container_shape, gx, gy)
    return np.column_stack([gx[inside], gy[inside]])


def _evenness(geo: _FrameGeometry, grid: np.ndarray) -> tuple[float | None, float | None, int]:
    if not len(grid) or geo.union.is_empty:
        return None, None, 0
    shapely.prepare(geo.union)
    free = grid[~shapely.contains_xy(geo.union, grid[:, 0], grid[:, 1])]
    if not len(free):
        return None, None, 0
    # Distance from a point outside every shape to the nearest shape: a nearest-neighbour query.
    _, dist = geo.tree.query_nearest(shapely.points(free), return_distance=True, all_matches=False)
    dist = np.asarray(dist, dtype=np.float64)
    mean = float(dist.mean())
    cv = float(dist.std() / mean) if mean > 0.0 else None
    return mean, cv, int(len(free))


def _frame_crossing(pairs: Sequence[tuple[int, int, float]], areas: Sequence[float]) -> tuple[float, tuple | None]:
    """The frame's largest pairwise intersection as a share of the smaller element, and its pair
    (i, j); (0, None) without overlapping pairs. Shared against the smaller element because a
    share of the container hides a small element lying entirely on a big one."""
    best, best_pair = 0.0, None
    for i, j, a in pairs:
        smaller = min(areas[i], areas[j])
        if smaller > 0.0 and (best_pair is None or a / smaller > best):
            best, best_pair = min(a / smaller, 1.0), (i, j)  # rounding may nudge a full cover past 1
    return best, best_pair


def _crossing_section(per_frame: Sequence[float], worst: dict | None) -> dict:
    over = [k for k, v in enumerate(per_frame) if v > CROSSING_THRESHOLD]
    return {
        **_summary(per_frame),
        "worst": worst,
        "threshold": CROSSING_THRESHOLD,
        "frames_over": len(over),
        "frames_over_list": over,
    }


@dataclass
class _AreaFigures:
    """The per-frame figures of `_measure_areas`, one entry a frame unless told otherwise."""

    coverage: list
    overlap: list
    containment: list
    outside: list  # the largest share of an element's own area outside the frame's container
    worst_outside: dict | None  # over all frames and elements
    container_areas: list  # the frame's container area
    crossing: list
    even_mean: list
    even_cv: list
    even_points: list
    pairs_per_frame: list
    worst_pair: dict | None  # over all frames
    worst_out: dict | None  # over all frames
    worst_crossing: dict | None  # over all frames
    shape_areas: np.ndarray  # (frames, elements)
    centroids: np.ndarray  # (frames, elements, 2)


def _measure_areas(
    frames: Sequence[Frame], names: Sequence[str], boxes: Sequence[shapely.Geometry], grids: Sequence[np.ndarray]
) -> _AreaFigures:
    """Coverage, overlap, containment, outside share, crossing and evenness of every frame in
    its container (`boxes`, one a frame: a static container is one polygon repeated), with each
    shape's area and area centroid; `grids` from `_evenness_grid`, one a frame likewise."""
    coverage, overlap, containment = [], [], []
    outside_share, worst_share = [], None
    even_mean, even_cv, even_points = [], [], []
    pairs_per_frame = []
    worst_pair = worst_out = None
    crossing, worst_crossing = [], None
    shape_areas = np.zeros((len(frames), len(names)))
    centroids = np.zeros((len(frames), len(names), 2))
    for f, (frame, box, grid) in enumerate(zip(frames, boxes, grids)):
        shapely.prepare(box)  # the frame's coverage and containment overlay it
        area = float(box.area)
        # Shapes that only touch can leave rounding-sized slivers: those are no overlap.
        geo = _FrameGeometry(frame, min_area=OVERLAP_AREA_FLOOR * area)
        coverage.append(float(shapely.area(shapely.intersection(geo.union, box))) / area)
        total = sum(a for _, _, a in geo.pairs)
        overlap.append(total / area)
        pairs_per_frame.append([{"a": names[i], "b": names[j], "ia": i, "ib": j, "area": a} for i, j, a in geo.pairs])
        for i, j, a in geo.pairs:
            if worst_pair is None or a > worst_pair["area"]:
                worst_pair = {
                    "frame": f,
                    "time": float(frame.time),
                    "a": names[i],
                    "b": names[j],
                    "area": a,
                    "fraction": a / area,
                }
        shape_areas[f] = [float(shape.area) for shape in geo.shapes]
        value, pair = _frame_crossing(geo.pairs, shape_areas[f])
        crossing.append(value)
        if pair is not None and (worst_crossing is None or value > worst_crossing["fraction"]):
            worst_crossing = {
                "frame": f,
                "time": float(frame.time),
                "a": names[pair[0]],
                "b": names[pair[1]],
                "fraction": value,
            }
        outside, frame_share = 0.0, 0.0
        for k, shape in enumerate(geo.shapes):
            out_area = float(shapely.area(shapely.difference(shape, box))) if not shape.is_empty else 0.0
            outside += out_area
            if out_area > 0.0 and (worst_out is None or out_area > worst_out["area"]):
                worst_out = {
                    "frame": f,
                    "time": float(frame.time),
                    "name": names[k],
                    "area": out_area,
                    "fraction": out_area / area,
                }
            share = out_area / shape_areas[f, k] if shape_areas[f, k] > 0.0 else 0.0
            frame_share = max(frame_share, share)
            if share > 0.0 and (worst_share is None or share > worst_share["share"]):
                worst_share = {
                    "frame": f,
                    "time": float(frame.time),
                    "name": names[k],
                    "area": out_area,
                    "share": share,
                }
            if shape.is_empty:
                pts = _shape_points(frame.elements[k])
                centroids[f, k] = pts.mean(axis=0) if len(pts) else 0.0
            else:
                c = shape.centroid
                centroids[f, k] = (c.x, c.y)
        containment.append(outside / area)
        outside_share.append(frame_share)
        m, cv, count = _evenness(geo, grid)
        even_mean.append(m)
        even_cv.append(cv)
        even_points.append(count)
    return _AreaFigures(
        coverage=coverage,
        overlap=overlap,
        containment=containment,
        outside=outside_share,
        worst_outside=worst_share,
        container_areas=[float(b.area) for b in boxes],
        crossing=crossing,
        even_mean=even_mean,
        even_cv=even_cv,
        even_points=even_points,
        pairs_per_frame=pairs_per_frame,
        worst_pair=worst_pair,
        worst_out=worst_out,
        worst_crossing=worst_crossing,
        shape_areas=shape_areas,
        centroids=centroids,
    )
