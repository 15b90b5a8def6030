"""The secondary pass: small elements in the tubes of negative space the main pack
leaves.

After the main pack, every slice's free space is searched for tubes that last the whole loop
and are wide enough for a secondary element at the initial scale (solver.run.negative_space). One
element goes into each tube found, widest first: its slices follow the tube's centre, so its
reference is a polygonal extrusion, as a guided element's is. The main pack's elements keep
their sizes (PlacedElement.grows False) but still move, and the secondaries grow by the same
forces and rules as every element. In an animated container each slice's free space is
inside the container at that slice's time.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from apak_scene.scene import Element, Scene
from solver.elements.spacetime import SpacetimeElement, slice_times
from solver.model_build.layout import build_spacetime_elements, instances, is_static, layout_from_placed
from solver.model_build.placement import assign_loops, container_polygon, orientation_angle, shape_in_box
from solver.run.negative_space import Tube, find_tubes
from solver.types import BOX, Layout, PlacedElement

# A tube's centre may move this share of the secondary's own radius from one slice to the next:
# its element follows it by spring forces, and a faster tube would have it lag into its walls.
STEP_SHARE = 0.5
# A secondary element starts at the initial scale where its tube has room, and down to this share
# of it in a narrower one: smaller still, it would have to grow for most of the pass to show.
SMALLEST_START = 0.35
# Free space searched on a grid of this spacing, box units (a tenth of a collision cell's side
# would cost four times as much for a radius that is only about one cell more exact).
SEARCH_CELL = 2.0


def secondary_library(scene: Scene) -> list[Element]:
    """The elements the secondary pass draws from: those marked secondary, or else the whole library."""
    marked = [e for e in scene.library if e.secondary]
    return marked or list(scene.library)


def occupied_outlines(layout: Layout, positions: np.ndarray) -> list[list[np.ndarray]]:
    """Per slice, the outer outline (box xy) of every instance at that slice."""
    per_slice: list[list[np.ndarray]] = []
    for p, vertex_base, _ in instances(layout):
        st = p.spacetime
        vertices = positions[vertex_base : vertex_base + st.vertex_count, :2].reshape(
            st.slices, st.vertices_per_slice, 2
        )
        for s in range(st.slices):
            if len(per_slice) <= s:
                per_slice.append([])
            per_slice[s].append(vertices[s, : st.boundary_count])
    return per_slice


def reach(st: SpacetimeElement) -> float:
    """The farthest any outline point of the element gets from its rest centroid, at size 1."""
    outline = st.rest_slices[:, : st.boundary_count] - st.mesh.rest_centroid
    return float(np.linalg.norm(outline, axis=2).max())


def find_secondary_tubes(
    scene: Scene, layout: Layout, positions: np.ndarray, smallest_reach: float, count: int | None
) -> list[Tube]:
    """The tubes of negative space wide enough for the smallest secondary element (`smallest_reach`
    at size 1) at its smallest start (SMALLEST_START of the initial scale), widest first."""
    smallest = smallest_reach * SMALLEST_START * scene.options.initial_scale * BOX
    # Room for the element and the growth threshold around it: it may grow from the first step.
    needed = smallest + scene.options.growth_threshold
    outer, holes = container_outlines(scene, layout)
    return find_tubes(
        outer,
        holes,
        occupied_outlines(layout, positions),
        min_radius=needed,
        max_step=STEP_SHARE * needed,
        loop=scene.options.loop,
        cell=SEARCH_CELL,
        max_tubes=count,
    )


def container_outlines(scene: Scene, layout: Layout) -> tuple[np.ndarray, list[np.ndarray]]:
    """The container's outer ring and holes in box units, as solver.run.negative_space.find_tubes takes
    them: once for a static container; for an animated one, at every slice's time ((n_s, k, 2)), so
    that each slice's free space is inside its own container."""
    container = scene.container
    if not container.animated:
        region = container_polygon(container, layout.frame)
        return np.asarray(region.exterior.coords)[:-1], [np.asarray(h.coords)[:-1] for h in region.interiors]
    at = [container.at(t) for t in slice_times(scene.options.slices)]
    outer = np.stack([layout.frame.to_box(o) for o, _ in at])
    holes = [np.stack([layout.frame.to_box(h[i]) for _, h in at]) for i in range(len(container.keys.holes))]
    return outer, holes


def place_secondaries(scene: Scene, layout: Layout, positions: np.ndarray, rng: np.random.Generator) -> Layout:
    """The layout of the secondary pass: the main pack's instances, which keep their sizes, then one
    secondary element in each tube found (apak:option:secondaryElements of them, or every tube for
    -1). An element is drawn by weight among those that fit the tube at SMALLEST_START of the
    initial scale or more; it starts at the initial scale, or smaller where the tube is narrower.
    A tube none fits is skipped."""
    count = scene.options.secondary_elements
    library = build_spacetime_elements(replace(scene, library=secondary_library(scene)))[0]
    reaches = np.array([reach(st) for st in library])
    tubes = find_secondary_tubes(scene, layout, positions, float(reaches.min()), None if count < 0 else count)
    initial = scene.options.initial_scale * BOX
    weights = np.array([st.element.weight for st in library], dtype=np.float64)
    placed = [replace(p, grows=False) for p in layout.placed]
    added = 0
    for tube in tubes:
        room = tube.radius - scene.options.growth_threshold
        fits = reaches * SMALLEST_START * initial <= room
        if not fits.any() or weights[fits].sum() <= 0.0:
            continue
        which = int(rng.choice(len(library), p=np.where(fits, weights, 0.0) / weights[fits].sum()))
        st = library[which]
        size = min(initial, room / reaches[which])
        angle = orientation_angle(scene, st.element, layout.frame, tube.centres[0], rng)
        name = f"{st.element.name}_secondary_{added:03d}"
        # Its rest centroid on the tube's centre at every slice.
        positions = shape_in_box(st, size, angle, tube.centres[:, None, :])
        placed.append(PlacedElement(name=name, spacetime=st, positions=positions, secondary=True))
        added += 1
    assign_loops(placed, scene.options.loop or is_static(scene.options))
    return layout_from_placed(layout.frame, placed)
