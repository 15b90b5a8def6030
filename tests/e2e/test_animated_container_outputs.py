"""An animated container in the outputs: the packed stage's time samples read back, containment and
coverage against each frame's container, the rendered, SVG and Lottie frames, and the CAVD baseline."""

from __future__ import annotations

import dataclasses
import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from apak_scene.scene import ContainerKeys  # isort: skip  (registers the schema before pxr is used)
from pxr import Usd  # isort: skip
from packings import circle, make_packing
from scenes import small_scene

from exporters.container import animated_container, shape_at
from exporters.lottie import lottie_animation
from exporters.metrics import broken_bounds, check_frames, check_packed_stage, parse_bounds
from exporters.raster import make_view, rasterize_frame
from exporters.spacetime_view import _container_walls
from exporters.svg_animated import animated_svg
from exporters.usd_stage import read_packed_stage, write_packed_stage
from solver.result.frames import ContainerShape, ElementFrame, Frame, element_frame, frames_from_packing
from solver.run.loop import pack

GREY = np.array([0.5, 0.5, 0.5])
SVG = "{http://www.w3.org/2000/svg}"


def rect(x0, y0, x1, y1) -> np.ndarray:
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=np.float64)


def square_element(name, x0, y0, side) -> ElementFrame:
    loop = rect(x0, y0, x0 + side, y0 + side)
    fill = np.vstack([loop, loop.mean(axis=0)])
    faces = np.array([[4, i, (i + 1) % 4] for i in range(4)], dtype=np.int64)
    return ElementFrame(
        name=name, paths=[], silhouette=[loop], fill_points=fill, fill_faces=faces, fill_colors=np.tile(GREY, (4, 1))
    )


def two_keys(first: np.ndarray, second: np.ndarray, periodic=True) -> ContainerKeys:
    """A container at `first` at t = 0 and `second` at t = 0.5 (and back at t = 1 when periodic)."""
    return ContainerKeys(times=np.array([0.0, 0.5]), outer=np.stack([first, second]), periodic=periodic)


def still_frames(element: ElementFrame, times) -> list[Frame]:
    return [Frame(index=k, time=float(t), elements=[element]) for k, t in enumerate(times)]


TIMES = [0.0, 0.25, 0.5, 0.75]


# --------------------------------------------------------------------------------------------
# the packed stage


@pytest.mark.parametrize("loop", [True, False])
def test_stage_keys_round_trip(tmp_path, loop):
    base, hole = circle((0.0, 0.0), 5.0, 32), circle((2.0, 2.0), 0.8, 16)
    keys = ContainerKeys(
        times=np.array([0.0, 0.25, 0.5]),
        outer=np.stack([base, 1.2 * base, base + [1.0, 0.0]]),
        holes=[np.stack([hole, hole + [0.1, 0.0], hole + [1.0, 0.0]])],
        periodic=loop,
    )
    packing = dataclasses.replace(make_packing(loop=loop), container_keys=keys)
    out = write_packed_stage(packing, tmp_path / "packed.usda")

    container, frames, _ = read_packed_stage(out)
    assert container.keys.periodic == loop
    np.testing.assert_allclose(container.keys.times, keys.times, atol=1e-12)
    np.testing.assert_allclose(container.keys.outer, keys.outer, atol=1e-5)  # points are float32 in USD
    np.testing.assert_allclose(container.keys.holes[0], keys.holes[0], atol=1e-5)

    # Key k at time code t_k * codes-per-loop; a loop of 12 frames has t = 1 at code 12, one past
    # its last frame, where the closing sample (the first key again) sits.
    stage = Usd.Stage.Open(str(out))
    points = stage.GetPrimAtPath("/Packing/Container").GetAttribute("points")
    per_loop = 12 if loop else 11
    expected = [0.0, 0.25 * per_loop, 0.5 * per_loop] + ([12.0] if loop else [])
    assert points.GetTimeSamples() == pytest.approx(expected)
    # What a DCC app shows at each frame is the container at that frame's time.
    for frame in (frames[1], frames[7], frames[-1]):
        shown = np.asarray(points.Get(Usd.TimeCode(frame.index)), dtype=np.float64)[:32, :2]
        np.testing.assert_allclose(shown, keys.at(frame.time)[0], atol=1e-5)
    mesh = stage.GetPrimAtPath("/Packing/ContainerMesh").GetAttribute("points")
    assert mesh.GetTimeSamples() == points.GetTimeSamples()


def test_an_animated_container_needs_frames_at_the_frame_times(tmp_path):
    from apak_scene.errors import SceneError

    base = circle((0.0, 0.0), 5.0, 32)
    packing = dataclasses.replace(make_packing(), container_keys=two_keys(base, 1.2 * base))
    frames = frames_from_packing(packing)
    shifted = [dataclasses.replace(f, time=f.time + 0.01) for f in frames]
    with pytest.raises(SceneError, match="evenly spaced frame times"):
        write_packed_stage(packing, tmp_path / "packed.usda", frames=shifted)
    assert not (tmp_path / "packed.usda").exists()
    write_packed_stage(packing, tmp_path / "packed.usda", frames=frames)


def test_static_stage_container_has_no_time_samples(tmp_path):
    out = write_packed_stage(make_packing(), tmp_path / "packed.usda")
    stage = Usd.Stage.Open(str(out))
    assert stage.GetPrimAtPath("/Packing/Container").GetAttribute("points").GetNumTimeSamples() == 0
    container, _, _ = read_packed_stage(out)
    assert type(container) is ContainerShape


def test_check_of_a_stage_measures_each_frames_container(tmp_path):
    """A container that shrinks round elements that do not move puts them outside: the stage's
    report finds them outside at the frames where the container is small, not at t = 0."""
    packing = make_packing(loop=True)
    base = circle((0.0, 0.0), 5.0, 32)
    keys = two_keys(base, 0.2 * base)
    packing = dataclasses.replace(
        packing,
        container_keys=ContainerKeys(
            times=keys.times, outer=keys.outer, holes=[np.stack([circle((2.0, 2.0), 0.8, 16)] * 2)]
        ),
    )
    out = write_packed_stage(packing, tmp_path / "packed.usda")
    report = check_packed_stage(out)
    still = check_frames(
        ContainerShape(outer=base, holes=[circle((2.0, 2.0), 0.8, 16)]), frames_from_packing(packing), {"loop": True}
    )
    shares = report["outside"]["per_frame"]
    assert shares[0] == pytest.approx(still["outside"]["per_frame"][0])
    assert shares[6] > shares[0] + 0.3  # t = 0.5: the container at a fifth of its size
    assert report["container_areas"]["min"] < 0.05 * report["container_areas"]["max"]


# --------------------------------------------------------------------------------------------
# metrics


def test_outside_share_of_an_element_the_container_moves_away_from():
    """A 2 x 2 square at x 8..10 in a 10 x 10 container that slides 1 to the left by t = 0.5:
    outside by 0, 0.5, 1 and 0.5 units of its width at t = 0, 0.25, 0.5, 0.75."""
    container = animated_container(two_keys(rect(0, 0, 10, 10), rect(-1, 0, 9, 10)))
    report = check_frames(container, still_frames(square_element("sq", 8.0, 4.0, 2.0), TIMES), {"loop": True})
    assert report["outside"]["per_frame"] == pytest.approx([0.0, 0.25, 0.5, 0.25])
    assert report["outside"]["worst"] == {
        "frame": 2,
        "time": 0.5,
        "name": "sq",
        "area": pytest.approx(2.0),
        "share": pytest.approx(0.5),
    }
    assert report["containment"]["per_frame"] == pytest.approx([0.0, 0.01, 0.02, 0.01])  # of the 100 area
    broken = broken_bounds(report, parse_bounds("outside=0.005"))
    assert [(b["name"], b["value"]) for b in broken] == [("outside", pytest.approx(0.5))]
    assert "frame 2" in broken[0]["where"] and "sq" in broken[0]["where"]
    assert not broken_bounds(report, parse_bounds("outside=0.6"))


def test_coverage_against_a_container_whose_area_doubles():
    """A 5 x 5 square in a 10 x 10 container that widens to 20 x 10 at t = 0.5."""
    container = animated_container(two_keys(rect(0, 0, 10, 10), rect(0, 0, 20, 10)))
    report = check_frames(container, still_frames(square_element("sq", 1.0, 1.0, 5.0), TIMES), {"loop": True})
    assert report["container_areas"]["per_frame"] == pytest.approx([100.0, 150.0, 200.0, 150.0])
    assert report["coverage"]["per_frame"] == pytest.approx([25 / 100, 25 / 150, 25 / 200, 25 / 150])
    assert report["container_area"] == pytest.approx(100.0)
    assert report["container_size"] == pytest.approx(20.0)  # the larger side over every frame
    assert report["outside"]["max"] == 0.0 and report["outside"]["worst"] is None


# --------------------------------------------------------------------------------------------
# pictures and vector outputs


def sliding_square() -> ContainerShape:
    """A 10 x 10 container that slides 5 to the right by t = 0.5 and back."""
    return animated_container(two_keys(rect(0, 0, 10, 10), rect(5, 0, 15, 10)))


def test_rendered_frames_show_the_container_where_it_is():
    container = sliding_square()
    frames = still_frames(square_element("sq", 6.0, 4.0, 2.0), [0.0, 0.5])
    view = make_view(container, 300)
    images = [rasterize_frame(f, container, 300) for f in frames]
    # The view holds the container over every time: both frames are one size, 15 x 10 plus margin.
    assert images[0].shape == images[1].shape == (view.height, view.width, 4)
    assert view.width == 300 and view.height == round(300 * 10.6 / 15.6)  # a margin of 2 % of 15 all round

    def alpha(image, x, y):
        col, row = view.to_pixels([[x, y]])[0].astype(int)
        return image[row, col, 3]

    assert alpha(images[0], 2.0, 8.0) == 1.0 and alpha(images[0], 13.0, 8.0) == 0.0
    assert alpha(images[1], 2.0, 8.0) == 0.0 and alpha(images[1], 13.0, 8.0) == 1.0
    # The container's left edge at t = 0.5 is x = 5: the pixels either side of it.
    assert alpha(images[1], 4.9, 2.0) == 0.0 and alpha(images[1], 5.1, 2.0) == 1.0


def test_animated_svg_animates_the_container_path():
    container = sliding_square()
    frames = still_frames(square_element("sq", 6.0, 4.0, 2.0), TIMES)
    root = ET.fromstring(animated_svg(frames, container, fps=4.0, loop=True))
    path = root.find(f"{SVG}path[@id='container']")
    animate = path.find(f"{SVG}animate")
    values = animate.get("values").split(";")
    # It slides on a straight line to t = 0.5 and back to t = 1 (frame 0 again): keys there alone.
    assert animate.get("keyTimes") == "0;0.5;1" and animate.get("calcMode") == "linear"
    assert len(values) == 3 and values[0] == values[2] and values[0] == "M 0 0 L 10 0 10 -10 0 -10 Z"
    assert values[1] == "M 5 0 L 15 0 15 -10 5 -10 Z"  # the container at t = 0.5, y flipped
    assert root.get("viewBox") == "0 -10 15 10"
    # A static container's path does not animate.
    still = ET.fromstring(animated_svg(frames, ContainerShape(outer=rect(0, 0, 10, 10), holes=[]), fps=4.0))
    assert still.find(f"{SVG}path[@id='container']").find(f"{SVG}animate") is None


def test_lottie_keyframes_the_container_loops():
    container = sliding_square()
    frames = still_frames(square_element("sq", 6.0, 4.0, 2.0), TIMES)
    document = json.loads(json.dumps(lottie_animation(frames, container, 4.0, 300, loop=True)))
    layer = document["layers"][-1]
    assert layer["nm"] == "container"
    loop = layer["shapes"][0]["ks"]  # one path: its loop and fill in the layer, no group
    # Linear to t = 0.5 and back to frame 0 at the out point: keyed there alone.
    assert loop["a"] == 1 and [k["t"] for k in loop["k"]] == [0, 2, 4]
    assert loop["k"][0]["s"] == loop["k"][2]["s"]
    first, half = (np.asarray(loop["k"][k]["s"][0]["v"]) for k in (0, 1))
    view = make_view(container, 300)
    # The vertices are grid units, the layer's scale the grid step: the coarsest that half the
    # default tolerance allows here (0.035 px: 1e-4 of the 18-unit diagonal at 19 px a unit), each
    # vertex rounded to it, so a difference of two within one step.
    step = layer["ks"]["s"]["k"][0] / 100.0
    assert step == 0.02
    np.testing.assert_allclose((half - first) * step, np.tile([5.0 * view.scale, 0.0], (4, 1)), atol=step + 1e-9)


def test_spacetime_walls_follow_the_container():
    keys = two_keys(rect(0, 0, 10, 10), rect(5, 0, 15, 10), periodic=False)
    walls = np.stack(_container_walls(animated_container(keys), height=2.0))
    bottom = walls[walls[:, 0, 2] == 0.0][:, 0, :2]
    middle = walls[np.isclose(walls[:, 0, 2], 1.0)][:, 0, :2]  # t = 0.5
    np.testing.assert_allclose(np.unique(bottom, axis=0), np.unique(rect(0, 0, 10, 10), axis=0))
    np.testing.assert_allclose(np.unique(middle, axis=0), np.unique(rect(5, 0, 15, 10), axis=0))


# --------------------------------------------------------------------------------------------
# the CAVD baseline


def test_cavd_follows_a_moving_container():
    scene = small_scene(count=5, slices=5, guided=False)
    outer = scene.container.outer
    keys = two_keys(outer, outer + [4.0, 0.0])
    scene = dataclasses.replace(scene, container=dataclasses.replace(scene.container, keys=keys))
    packing = pack(scene, method="cavd")
    assert packing.container_keys is keys
    for t in packing.elements[0].slice_times:
        container = Polygon(shape_at(animated_container(keys), t).outer)
        shapes = [
            Polygon(*(lambda s: (s[0], s[1:]))(element_frame(e, t).silhouette)).buffer(0) for e in packing.elements
        ]
        assert all(container.contains(s) for s in shapes), t
        assert shapely.union_all(shapes).area == pytest.approx(sum(s.area for s in shapes), rel=1e-6)
    # The elements went with the container: their mean moved right by about its 4 units at t = 0.5.
    shift = np.mean(
        [e.slice_vertices[2].mean(axis=0) - e.slice_vertices[0].mean(axis=0) for e in packing.elements], axis=0
    )
    assert shift[0] == pytest.approx(4.0, abs=1.0) and abs(shift[1]) < 1.0
    # The loop closes: the sites' drift over the loop is spread back along t, so at t = 1 a disc (whose
    # own animation ends where it starts; a turning star's vertex mean does not) is where it was at t = 0.
    discs = [e for e in packing.elements if e.name.startswith("disc")]
    assert discs
    for e in discs:
        np.testing.assert_allclose(e.slice_vertices[-1].mean(axis=0), e.slice_vertices[0].mean(axis=0), atol=1e-6)
