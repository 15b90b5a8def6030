"""Mirror symmetry and orientation fields on the solver side (paper Fig. 14)."""

from dataclasses import replace

import numpy as np
import shapely
from scenes import element, small_scene
from shapely.geometry import Polygon

from solver.model_build import layout_scene
from solver.model_build.placement import field_directions
from solver.result.frames import element_frame
from solver.run.loop import pack
from solver.run.mirror import half_container, mirror_line


def shape(e, t):
    sil = element_frame(e, float(t)).silhouette
    return Polygon(sil[0], sil[1:]).buffer(0)


def test_half_container_of_a_disc():
    scene = small_scene()
    half = half_container(scene.container, "x")
    assert abs(Polygon(half.outer).area - Polygon(scene.container.outer).area / 2) < 1e-6
    assert half.outer[:, 0].max() <= mirror_line(scene.container, "x") + 1e-12


def test_mirrored_halves_are_exact_reflections_with_a_clean_seam():
    scene = small_scene(count=4, slices=8, guided=False, mirror="x", k_boundary=40.0, max_iterations=1500)
    packing = pack(scene)
    half = len(packing.elements) // 2
    assert len(packing.elements) == 8
    cut = mirror_line(scene.container, "x")
    for original, image in zip(packing.elements[:half], packing.elements[half:]):
        assert image.name == original.name + "_mirror"
        np.testing.assert_array_equal(image.slice_vertices[..., 0], 2 * cut - original.slice_vertices[..., 0])
        np.testing.assert_array_equal(image.slice_vertices[..., 1], original.slice_vertices[..., 1])
    area = Polygon(scene.container.outer).area
    for t in packing.elements[0].slice_times:
        left = [shape(e, t) for e in packing.elements[:half]]
        right = shapely.union_all([shape(e, t) for e in packing.elements[half:]])
        assert sum(p.intersection(right).area for p in left) <= 1e-4 * area


def slice_angle(reference, current):
    a = reference - reference.mean(axis=0)
    b = current - current.mean(axis=0)
    return np.degrees(np.arctan2(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]), np.sum(a * b)))


def test_elements_start_along_a_radial_field_and_every_slice_keeps_it():
    """Placement orients every element along the field; under torsion every slice ends within
    10 degrees of the field direction where it ends up."""
    arrow = element(
        "arrow",
        np.array([[-1.0, -0.25], [0.6, -0.25], [0.6, -0.6], [1.2, 0.0], [0.6, 0.6], [0.6, 0.25], [-1.0, 0.25]]),
        orientation="field",
        torsion=True,
    )
    scene = small_scene(count=8, slices=8, guided=False, k_boundary=40.0, k_torsion=2.0, max_iterations=1500)
    scene = replace(scene, library=[arrow], container=replace(scene.container, orientation_field="radial"))
    layout = layout_scene(scene)
    packing = pack(scene)
    for placed, packed in zip(layout.placed, packing.elements):
        rest = placed.spacetime.rest_slices[0]
        start = layout.frame.to_scene(placed.positions[0])
        # placement turns the slice about its area centroid, and reads the field there
        centre = np.asarray(Polygon(start[: placed.spacetime.boundary_count]).centroid.coords[0])
        direction = field_directions(scene.container, centre[None])[0]
        assert abs(slice_angle(rest, start) - np.degrees(np.arctan2(direction[1], direction[0]))) < 0.05
        for s, final in enumerate(packed.slice_vertices):
            # The arrow is not animated: every slice's rest shape is slice 0's.
            direction = field_directions(scene.container, final.mean(axis=0)[None])[0]
            error = slice_angle(placed.spacetime.rest_slices[s], final) - np.degrees(
                np.arctan2(direction[1], direction[0])
            )
            assert abs((error + 180) % 360 - 180) <= 10.0, (placed.name, s)
