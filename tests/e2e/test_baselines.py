"""The baselines the paper compares with: static, rigid and CAVD packings of the same scene."""

import numpy as np
import pytest
import shapely
from scenes import small_scene
from shapely.geometry import Polygon

from solver.result.frames import element_frame
from solver.run.loop import SolverError, pack


def shapes(packing, t):
    return [Polygon(*(lambda s: (s[0], s[1:]))(element_frame(e, t).silhouette)).buffer(0) for e in packing.elements]


def test_rigid_slices_are_rigid_copies_of_their_reference():
    packing = pack(small_scene(count=3, slices=6, max_iterations=120), method="rigid")
    for e in packing.elements:
        first = e.slice_vertices[0] - e.slice_vertices[0].mean(axis=0)
        for s in e.slice_vertices[1:]:
            moved = s - s.mean(axis=0)
            # Same shape up to rotation and scale: the pairwise distance ratios are constant.
            d0 = np.linalg.norm(first[:, None] - first[None], axis=2)
            d1 = np.linalg.norm(moved[:, None] - moved[None], axis=2)
            ratio = d1[d0 > 1e-9] / d0[d0 > 1e-9]
            assert np.ptp(ratio) < 1e-3 * ratio.mean()


def test_cavd_places_elements_without_overlap_inside_the_container():
    scene = small_scene(count=6, slices=6, guided=False)
    packing = pack(scene, method="cavd")
    assert packing.stop_reason == "cavd"
    container = Polygon(scene.container.outer)
    for t in (0.0, 0.5):
        polys = shapes(packing, t)
        assert all(container.contains(p) for p in polys)
        assert shapely.union_all(polys).area == pytest.approx(sum(p.area for p in polys), rel=1e-6)


def test_static_baseline_drops_time_springs():
    packing = pack(small_scene(count=3, slices=6, max_iterations=20), method="static")
    assert packing.options["kTime"] == 0.0


def test_unknown_method():
    with pytest.raises(SolverError, match="unknown method"):
        pack(small_scene(count=3, slices=6), method="spectral")
