"""Placement: the instances of a scene, decided on the host before the Model is built, and their
global vertex and slice numbering."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace

import numpy as np

from apak_scene.scene import Container, Options, Scene
from solver.elements.budget import check_budget
from solver.elements.spacetime import SpacetimeElement, element_sizes, extrude, slice_times, total_sizes
from solver.model_build.placement import (
    PlacementError,
    assign_loops,
    check_initial_configuration,
    container_region,
    place_guided,
    place_unguided,
    slice_container_polygons,
    unguided_count,
)
from solver.types import BOX, BoxFrame, Layout, PlacedElement

# A static packing (slices = 1) simulates a thin slab of two identical slices this far apart in t,
# closed by the loop constraint, so that the spacetime forces act as RepulsionPak's 2D ones.
STATIC_THICKNESS = 10.0


def is_static(options: Options) -> bool:
    return options.slices == 1


def time_extent(options: Options) -> float:
    return STATIC_THICKNESS if is_static(options) else BOX


def simulated_container(scene: Scene) -> Container:
    """The container the solver packs into: the scene's, but a static packing (slices = 1) sees an
    animated one at t = 0 only."""
    if scene.container.animated and is_static(scene.options):
        return replace(scene.container, keys=None)
    return scene.container


def _extrude(element, o: Options) -> SpacetimeElement:
    if not is_static(o):
        return extrude(
            element, o.slices, o.boundary_samples, o.interior_spacing, o.auto_boundary_samples, o.boundary_sampling
        )
    # A static packing: two copies of the t = 0 shape.
    st = extrude(element, 2, o.boundary_samples, o.interior_spacing, o.auto_boundary_samples, o.boundary_sampling)
    st.rest_slices[1] = st.rest_slices[0]
    return st


def build_spacetime_elements(scene: Scene) -> tuple[list[SpacetimeElement], list[SpacetimeElement]]:
    """Extrude every library element and every guided element once."""
    o = scene.options
    library = [_extrude(e, o) for e in scene.library]
    guided = [_extrude(g.element, o) for g in scene.guides]
    return library, guided


def layout_scene(scene: Scene, seed: int | None = None) -> Layout:
    """Placement: everything about the instances that is decided on the host, before simulating."""
    options = scene.options
    rng = np.random.default_rng(options.seed if seed is None else seed)
    container = simulated_container(scene)
    frame = BoxFrame.for_container(container)
    times = slice_times(max(options.slices, 2))
    region = container_region(container, frame, times)
    per_slice = slice_container_polygons(container, frame, times)
    size = options.initial_scale * BOX
    # An animated container's element count (from apak:option:density) follows its mean area over the slices.
    area = region.area if not container.animated else float(np.mean([r.area for r in per_slice]))
    count = unguided_count(scene, area / frame.scale**2)
    check_budget(scene, count + len(scene.guides))
    library, guided_st = build_spacetime_elements(scene)
    # Secondary elements wait for the secondary pass (solver.run.secondary).
    library = [st for st in library if not st.element.secondary]
    if count and not library:
        raise PlacementError(
            "every library element is apak:element:secondary: the main pack has none to seed; "
            "unmark one, or set apak:option:elementCount to 0"
        )
    guided = [place_guided(g, st, frame, size) for g, st in zip(scene.guides, guided_st)]
    unguided = place_unguided(scene, frame, library, region, size, guided, count, rng)
    placed = guided + unguided
    assign_loops(placed, options.loop or is_static(options))
    check_initial_configuration(placed, per_slice)
    return layout_from_placed(frame, placed)


def layout_from_placed(frame: BoxFrame, placed: list[PlacedElement]) -> Layout:
    """Global vertex and slice numbering, and the `apak stats` sizes, of placed instances."""
    counts = np.array([p.spacetime.vertex_count for p in placed], dtype=np.int64)
    slices = np.array([p.spacetime.slices for p in placed], dtype=np.int64)
    per_element = [dict(name=p.name, **element_sizes(p.spacetime, p.guide is not None)) for p in placed]
    return Layout(
        frame=frame,
        placed=placed,
        vertex_base=np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64),
        slice_base=np.concatenate([[0], np.cumsum(slices)[:-1]]).astype(np.int64),
        sizes={"elements": per_element, "total": total_sizes(per_element)},
    )


def instances(layout: Layout) -> Iterator[tuple[PlacedElement, int, int]]:
    """Every placed instance with its first global vertex and its first global slice."""
    for p, vertex_base, slice_base in zip(layout.placed, layout.vertex_base, layout.slice_base):
        yield p, int(vertex_base), int(slice_base)


def slice_first_vertices(p: PlacedElement, vertex_base: int) -> np.ndarray:
    """The global index of vertex 0 of each of the instance's slices."""
    return vertex_base + np.arange(p.spacetime.slices) * p.spacetime.vertices_per_slice


def slice_rest_times(p: PlacedElement, options: Options) -> np.ndarray:
    """Each of the instance's slices' own time, box units."""
    return p.spacetime.slice_times * time_extent(options)
