"""The initial placement: no two elements overlap, and none leaves the container, at any time."""

import numpy as np
import pytest
import shapely

from apak_scene.load import load
from exporters.metrics import even_odd_shape
from solver.model_build import build_model
from solver.model_build.placement import swept_regions
from solver.result.frames import element_frame
from solver.result.from_state import packing_from_state
from tests.scenes import small_scene


def initial_packing(scene):
    model, state, layout = build_model(scene)
    return packing_from_state(scene, model, layout, state, iterations=0, stop_reason="max-iterations", wall_time_s=0.0)


def assert_clear_at(packing, times):
    container = shapely.Polygon(packing.container_outer, packing.container_holes)
    for t in times:
        shapes = [even_odd_shape(element_frame(e, float(t)).silhouette) for e in packing.elements]
        for k, shape in enumerate(shapes):
            assert shape.difference(container).area < 1e-9 * container.area, (t, packing.elements[k].name)
        tree = shapely.STRtree(shapes)
        left, right = tree.query(shapes, predicate="intersects")
        for i, j in zip(left, right):
            if i < j:
                area = shapes[i].intersection(shapes[j]).area
                assert area < 1e-9 * container.area, (t, packing.elements[i].name, packing.elements[j].name)


def test_small_scene_starts_clear_between_slices_too():
    packing = initial_packing(small_scene(count=12, slices=6))
    # Four times per slice interval, slice times included: the frames a viewer sees in between.
    assert_clear_at(packing, np.linspace(0.0, 1.0, 4 * 5 + 1))


def test_demo_scene_starts_clear_at_every_frame():
    scene = load("examples/demo.usda")
    packing = initial_packing(scene)
    assert_clear_at(packing, np.arange(scene.options.frames) / scene.options.frames)


def test_swept_region_holds_every_interpolated_outline():
    # A square turning a quarter turn between two slices: the outline halfway is inside the hull of both.
    square = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float)
    turned = square @ np.array([[0, 1], [-1, 0]], dtype=float)
    positions = np.stack([square, turned])
    (region,) = swept_regions(positions, 4)
    halfway = shapely.Polygon(0.5 * (square + turned))
    assert region.contains(halfway)
    # The hull of a square and its quarter turn is the square itself (the corners map onto corners).
    assert region.area == pytest.approx(4.0)
