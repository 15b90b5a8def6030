"""Packing quality at slice times, from the element silhouettes (shapely), for the benchmark reports.

Self-contained on purpose: it reads a `Packing` through `solver.result.frames.element_frame` only, so the
benchmarks do not depend on a metrics module.

* coverage: area of the union of the silhouettes inside the container / container area;
* overlap: area covered more than once (sum of silhouette areas - area of their union) / container area;
* containment: share of the union of the silhouettes that lies inside the container (1 = nothing pokes out).
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon

from solver.result.frames import element_frame


def _silhouette(loops: list[np.ndarray]):
    # buffer(0) repairs a silhouette that a deformation folded over itself.
    return Polygon(loops[0], [h for h in loops[1:] if len(h) >= 3]).buffer(0)


def quality_times(packing, count: int | None = None) -> np.ndarray:
    """The slice times of the packing (t = 1 left out when it loops: it is t = 0 again), or `count` of them."""
    slices = len(packing.elements[0].slice_times) if packing.elements else 2
    times = np.linspace(0.0, 1.0, slices)
    if packing.loop:
        times = times[:-1]
    if count is not None and 0 < count < len(times):
        times = times[np.unique(np.linspace(0, len(times) - 1, count).round().astype(int))]
    return times


def packing_quality(packing, count: int | None = None) -> dict:
    """Coverage, overlap and containment at slice times: mean, and the worst over time."""
    times = quality_times(packing, count)
    coverage, overlap, containment = [], [], []
    for t in times:
        container = Polygon(*packing.container_at(float(t))).buffer(0)  # an animated one's at t
        area = container.area
        polys = [_silhouette(element_frame(e, float(t)).silhouette) for e in packing.elements]
        union = shapely.union_all(polys)
        covered = union.intersection(container).area
        coverage.append(covered / area)
        overlap.append(max(sum(p.area for p in polys) - union.area, 0.0) / area)
        containment.append(covered / union.area if union.area > 0 else 1.0)
    coverage, overlap, containment = map(np.asarray, (coverage, overlap, containment))
    return {
        "times": int(len(times)),
        "coverage_mean": float(coverage.mean()),
        "coverage_min": float(coverage.min()),
        "overlap_mean": float(overlap.mean()),
        "overlap_max": float(overlap.max()),
        "containment_mean": float(containment.mean()),
        "containment_min": float(containment.min()),
    }
