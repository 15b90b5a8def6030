"""The secondary pass: small elements in the tubes of negative space the main pack leaves."""

from dataclasses import replace

import numpy as np
import pytest
from scenes import circle, element, small_scene
from shapely.geometry import Polygon

from apak_scene.errors import SceneError
from apak_scene.load import check_options
from solver.model_build import layout_scene
from solver.model_build.placement import PlacementError
from solver.run.loop import FINISHED, pack
from solver.run.secondary import occupied_outlines, place_secondaries, secondary_library


def scene_with_dots(**options):
    """Three discs in a disc container of radius 10, and a small secondary dot; the discs cannot
    fill the container, so tubes of free space are left between them. They grow three times as fast
    as by default: the test is about the passes, not about the growth law."""
    s = small_scene(count=3, slices=8, guided=False, growth_rate=0.3, **options)
    dot = element("dot", circle(1.0, 16), color=(0.2, 0.7, 0.3), secondary=True)
    return replace(s, library=[s.library[0], dot])


def placed_positions(layout):
    """Every instance's vertices as placed, (V, 3) with t = 0: the state before any step."""
    xy = np.concatenate([p.positions.reshape(-1, 2) for p in layout.placed])
    return np.column_stack([xy, np.zeros(len(xy))])


def test_the_main_pack_seeds_no_secondary_element():
    layout = layout_scene(scene_with_dots())
    assert [p.name.split("_")[0] for p in layout.placed] == ["disc"] * 3
    assert [e.name for e in secondary_library(scene_with_dots())] == ["dot"]
    everything = replace(scene_with_dots(), library=[scene_with_dots().library[1]])
    with pytest.raises(PlacementError, match="every library element is apak:element:secondary"):
        layout_scene(everything)


def test_secondary_elements_go_into_free_tubes_clear_of_every_element():
    scene = scene_with_dots(secondary_elements=3)
    layout = layout_scene(scene)
    positions = placed_positions(layout)
    placed = place_secondaries(scene, layout, positions, np.random.default_rng(0))
    main, added = placed.placed[: len(layout.placed)], placed.placed[len(layout.placed) :]
    assert len(added) == 3 and all(p.secondary and p.grows for p in added) and not any(p.grows for p in main)
    assert all(p.name.startswith("dot_secondary_") for p in added)
    outlines = occupied_outlines(placed, placed_positions(placed))
    # At every slice each secondary lies inside the container and clear of every other element.
    region = Polygon(layout.frame.to_box(scene.container.outer))
    for s, polygons in enumerate(outlines):
        shapes = [Polygon(p) for p in polygons]
        for k in range(len(layout.placed), len(shapes)):
            assert region.contains(shapes[k]), (s, k)
            assert all(not shapes[k].intersects(shapes[j]) for j in range(len(shapes)) if j != k), (s, k)


def test_a_count_limits_the_secondary_elements():
    scene = scene_with_dots(secondary_elements=1)
    layout = layout_scene(scene)
    positions = placed_positions(layout)
    placed = place_secondaries(scene, layout, positions, np.random.default_rng(0))
    assert len(placed.placed) == len(layout.placed) + 1


def test_the_secondary_pass_grows_the_secondaries_and_keeps_the_main_pack_sizes():
    main = pack(scene_with_dots(secondary_elements=0))
    both = pack(scene_with_dots(secondary_elements=-1))
    assert main.stop_reason in FINISHED and both.stop_reason in FINISHED
    primaries = [e for e in both.elements if not e.secondary]
    secondaries = [e for e in both.elements if e.secondary]
    assert [e.name for e in primaries] == [e.name for e in main.elements]
    # The main pack is the same run; in the secondary pass its elements keep their g exactly.
    for a, b in zip(main.elements, primaries):
        np.testing.assert_array_equal(a.slice_scales, b.slice_scales)
    assert secondaries and all(e.slice_scales.min() > 1.0 for e in secondaries)
    assert both.iterations > main.iterations


def test_secondary_elements_must_be_a_count_or_minus_one():
    check_options(replace(scene_with_dots().options, secondary_elements=-1))
    with pytest.raises(SceneError, match="apak:option:secondaryElements"):
        check_options(replace(scene_with_dots().options, secondary_elements=-2))


def test_progress_line_names_the_secondary_pass_and_counts_its_budget_from_its_start():
    import io

    from apak.progress import ProgressLine, StopCriteria, TimeLeft
    from solver.run.loop import Progress

    out = io.StringIO()
    line = ProgressLine(out, interval=0.0)
    line(Progress(500, 600, 1.2, 1.4, 8.0, 30, 40, 50.0, 10.0, 0.05, "secondary"))
    assert out.getvalue().startswith("secondary pass, iteration 500/600")
    # A secondary pass that began at iteration 400 cannot stop before its settle period (refine 50).
    left = TimeLeft(StopCriteria(refine_iterations=50))
    left.update(Progress(400, 100, 1.0, 1.0, 8.0, 30, 40, 50.0, 10.0, 0.05, "full"))
    left.update(Progress(410, 500, 1.0, 1.0, 8.0, 30, 40, 50.0, 10.0, 0.05, "secondary"))
    assert left.stage_bounds(Progress(420, 500, 1.0, 1.0, 8.0, 30, 40, 50.0, 10.0, 0.05, "secondary")) == (450, 500)


def test_a_static_packing_gets_secondary_elements_too():
    # One slice (RepulsionPak's setting, where secondary elements come from): the dots go into the
    # gaps the three discs leave, and the packing covers more of the container.
    def still(scene):
        return replace(scene, options=replace(scene.options, slices=1, frames=1, max_iterations=300))

    without = pack(still(scene_with_dots()))
    with_dots = pack(still(scene_with_dots(secondary_elements=2)))
    added = [e for e in with_dots.elements if e.secondary]
    assert len(added) == 2 and not any(e.secondary for e in without.elements)
    region = Polygon(with_dots.container_outer)

    def covered(packing):
        return sum(Polygon(e.slice_vertices[0][e.boundary]).intersection(region).area for e in packing.elements)

    assert covered(with_dots) > covered(without)
