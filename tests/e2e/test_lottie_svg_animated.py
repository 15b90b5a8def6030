"""Motion-design exports of a packed stage: the Lottie JSON file and the SMIL-animated SVG.

The Lottie file is played in a real player (rlottie, through rlottie-python) and its frames are
compared with the project's own PNG frames of the same index and size."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from defusedxml import ElementTree
from rlottie_python import LottieAnimation
from scenes import small_scene

from apak.cli import main
from apak.pipeline import run
from exporters.images import read_image
from exporters.lottie import lottie_animation, write_lottie
from exporters.raster import DEFAULT_CONTAINER_COLOR, image_size, make_view, rasterize_frame, to_uint8
from exporters.render import render_packed_stage
from exporters.svg_animated import write_animated_svg
from exporters.svg_export import frame_to_svg, srgb_color
from exporters.usd_stage import read_packed_stage
from solver.result.frames import ContainerShape, ElementFrame, Frame, PathFrame

# Its tests share a module fixture: one xdist worker runs them all, and the fixture once.
pytestmark = pytest.mark.xdist_group("lottie_svg_animated")

SVG = "{http://www.w3.org/2000/svg}"
FRAMES = 12
SIZE = 128
# Player and rasteriser both antialias, so they differ on edge pixels only; inside flat areas both
# write the same 8-bit sRGB colour (off the edges they agree within 1/255). Measured at 128 px: a
# mean absolute RGB difference of 0.0012 and an element-mask IoU of 0.95 to 0.96 on the frames
# compared, where showing frame 0 in place of the middle or last frame gives a difference of 0.009
# or 0.007 and an IoU of 0.39 or 0.51. The bounds sit between.
MAX_MEAN_RGB_DIFFERENCE = 0.004
MIN_ELEMENT_IOU = 0.9
# A pixel belongs to an element where it is this far (max over sRGB channels) from the container's
# colour: the container's antialiased rim against white stays under it (at most 1 - 0.906).
ELEMENT_COLOR_DISTANCE = 0.25


@pytest.fixture(scope="module")
def packed(tmp_path_factory):
    folder = tmp_path_factory.mktemp("motion")
    result = run(
        small_scene(count=3, slices=6, max_iterations=80, frames=FRAMES), str(folder / "packed.usda"), device="cpu"
    )
    container, frames, info = read_packed_stage(result.stage)
    render_packed_stage(
        result.stage,
        png=str(folder / "png"),
        lottie=str(folder / "anim.json"),
        svg_animated=str(folder / "anim.svg"),
        size=SIZE,
    )
    return dict(folder=folder, stage=result.stage, container=container, frames=frames, fps=float(info["fps"]))


def test_lottie_document_structure(packed):
    frames, container = packed["frames"], packed["container"]
    doc = json.loads((packed["folder"] / "anim.json").read_text())
    assert len(frames) == FRAMES
    assert doc["fr"] == packed["fps"] and doc["ip"] == 0 and doc["op"] == FRAMES
    assert (doc["w"], doc["h"]) == image_size(container, SIZE)
    layers = doc["layers"]
    # Lottie draws its first layer on top: elements in reverse paint order, the container last.
    assert [layer["nm"] for layer in layers] == [e.name for e in frames[0].elements][::-1] + ["container"]
    assert sorted(layer["ind"] for layer in layers) == list(range(1, len(layers) + 1))
    view = make_view(container, SIZE)
    for layer, element in zip(layers, frames[0].elements[::-1]):
        assert layer["ty"] == 4 and (layer["ip"], layer["op"]) == (0, FRAMES)
        groups = layer["shapes"][::-1]  # first shape on top: back to paint order
        assert len(groups) == len(element.paths)  # one animated group per element path
        for j, (group, path) in enumerate(zip(groups, element.paths)):
            assert group["ty"] == "gr" and group["it"][-1]["ty"] == "tr"
            fill = group["it"][-2]
            assert fill["ty"] == "fl" and fill["r"] == 2
            np.testing.assert_allclose(fill["c"]["k"][:3], srgb_color(path.color), atol=1e-4)
            shapes = group["it"][:-2]
            assert len(shapes) == len(path.loops)
            for k, shape in enumerate(shapes):
                assert shape["ty"] == "sh" and shape["ks"]["a"] == 1
                keys = shape["ks"]["k"]
                assert len(keys) == FRAMES
                assert [key["t"] for key in keys] == list(range(FRAMES)) and all(key["h"] == 1 for key in keys)
                # The loops are polygons in the PNG frames' pixel coordinates (y down).
                last = frames[-1].elements[frames[0].elements.index(element)].paths[j].loops[k]
                vertices = np.asarray(keys[-1]["s"][0]["v"])
                np.testing.assert_allclose(vertices, view.to_pixels(last)[: len(vertices)], atol=1e-3)
    container_layer = layers[-1]
    assert all(shape["ks"]["a"] == 0 for shape in container_layer["shapes"][0]["it"][:-2])


def _flattened(rgba_uint8: np.ndarray) -> np.ndarray:
    """8-bit sRGB RGBA over white, as floats in [0, 1]: both pictures leave the outside transparent."""
    x = np.asarray(rgba_uint8, dtype=np.float64) / 255.0
    return x[..., :3] * x[..., 3:4] + (1.0 - x[..., 3:4])


def _element_mask(rgb: np.ndarray) -> np.ndarray:
    return np.abs(rgb - srgb_color(DEFAULT_CONTAINER_COLOR)).max(axis=2) > ELEMENT_COLOR_DISTANCE


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max(int((a | b).sum()), 1))


def _played(animation: LottieAnimation, index: int, width: int, height: int) -> np.ndarray:
    return _flattened(animation.render_pillow_frame(frame_num=index, width=width, height=height).convert("RGBA"))


def test_lottie_plays_in_rlottie_like_the_png_frames(packed):
    folder = packed["folder"]
    animation = LottieAnimation.from_file(str(folder / "anim.json"))
    width, height = image_size(packed["container"], SIZE)
    assert animation.lottie_animation_get_framerate() == packed["fps"]
    assert animation.lottie_animation_get_size() == (width, height)
    png = {}
    for index in (0, FRAMES // 2, FRAMES - 1):
        png[index] = _flattened(read_image(folder / "png" / f"frame_{index:04d}.png", "uint8"))
        played = _played(animation, index, width, height)
        difference = float(np.abs(played - png[index]).mean())
        iou = _iou(_element_mask(played), _element_mask(png[index]))
        assert difference < MAX_MEAN_RGB_DIFFERENCE, (index, difference)
        assert iou >= MIN_ELEMENT_IOU, (index, iou)
    # The comparison sees the motion: the middle frame played is not the first frame drawn.
    middle = _played(animation, FRAMES // 2, width, height)
    assert _iou(_element_mask(middle), _element_mask(png[0])) < MIN_ELEMENT_IOU


def _circle(center, radius, n=64) -> np.ndarray:
    th = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.column_stack([center[0] + radius * np.cos(th), center[1] + radius * np.sin(th)])


def test_lottie_fills_even_odd_with_holes_in_the_player():
    """A ring (outer and inner loop in one path) in a container with a hole: both holes stay open."""
    container = ContainerShape(outer=_circle((0.0, 0.0), 10.0, 128), holes=[_circle((6.0, 0.0), 1.5)])
    ring = PathFrame(np.array([0.9, 0.1, 0.05]), [_circle((-3.0, 0.0), 3.0), _circle((-3.0, 0.0), 1.5)])
    element = ElementFrame(
        name="ring",
        paths=[ring],
        silhouette=[ring.loops[0]],
        fill_points=np.zeros((0, 2)),
        fill_faces=np.zeros((0, 3), dtype=np.int64),
        fill_colors=np.zeros((0, 3)),
    )
    frames = [Frame(index=0, time=0.0, elements=[element])]
    # Large enough that edge pixels, where the two antialiasings differ, are as rare as in the packing's.
    size = 256
    animation = LottieAnimation.from_data(json.dumps(lottie_animation(frames, container, 24.0, size)))
    width, height = image_size(container, size)
    played = _played(animation, 0, width, height)
    drawn = _flattened(to_uint8(rasterize_frame(frames[0], container, size), alpha=True))
    view = make_view(container, size)
    inside = {
        "the ring's hole": ((-3.0, 0.0), srgb_color(DEFAULT_CONTAINER_COLOR)),
        "the ring": ((-5.25, 0.0), srgb_color(ring.color)),
        "the container's hole": ((6.0, 0.0), (1, 1, 1)),
    }
    for what, (point, expected) in inside.items():
        col, row = view.to_pixels(np.array(point))[0].astype(int)
        np.testing.assert_allclose(played[row, col], expected, atol=2 / 255, err_msg=what)
    assert float(np.abs(played - drawn).mean()) < MAX_MEAN_RGB_DIFFERENCE
    assert _iou(_element_mask(played), _element_mask(drawn)) >= MIN_ELEMENT_IOU


def _svg_paths(root) -> list:
    return [p for g in root.iter(f"{SVG}g") for p in g.iter(f"{SVG}path")]


def test_animated_svg_steps_through_every_frame(packed):
    frames, container, fps = packed["frames"], packed["container"], packed["fps"]
    root = ElementTree.parse(packed["folder"] / "anim.svg").getroot()
    assert root.tag == f"{SVG}svg"
    assert root.find(f"{SVG}path").get("id") == "container"  # drawn first, behind the elements
    assert max(float(root.get("width")), float(root.get("height"))) == SIZE
    paths = _svg_paths(root)
    animates = list(root.iter(f"{SVG}animate"))
    assert len(animates) == len(paths) == sum(len(e.paths) for e in frames[0].elements)
    # Every frame of the animation is the static SVG writer's frame of the same index.
    static = [_svg_paths(ElementTree.fromstring(frame_to_svg(f, container).encode())) for f in frames]
    for k, (path, animate) in enumerate(zip(paths, animates)):
        assert path.get("fill-rule") == "evenodd"
        assert animate.get("attributeName") == "d" and animate.get("calcMode") == "discrete"
        assert animate.get("repeatCount") == "indefinite"
        assert animate.get("dur").endswith("s") and float(animate.get("dur")[:-1]) == pytest.approx(FRAMES / fps)
        values = animate.get("values").split(";")
        assert len(values) == FRAMES
        assert path.get("d") == values[0] == static[0][k].get("d")
        assert values == [paths_of_frame[k].get("d") for paths_of_frame in static]
        assert path.get("fill") == static[0][k].get("fill")


def test_animated_svg_of_a_single_frame(tmp_path):
    container = ContainerShape(outer=_circle((0.0, 0.0), 5.0), holes=[])
    disc = PathFrame(np.array([0.1, 0.3, 0.9]), [_circle((0.0, 0.0), 1.0)])
    element = ElementFrame(
        name="a <disc> & more",
        paths=[disc],
        silhouette=[disc.loops[0]],
        fill_points=np.zeros((0, 2)),
        fill_faces=np.zeros((0, 3), dtype=np.int64),
        fill_colors=np.zeros((0, 3)),
    )
    target = write_animated_svg([Frame(0, 0.0, [element])], container, tmp_path / "one.svg", fps=10.0, size=64)
    root = ElementTree.parse(target).getroot()
    (animate,) = root.iter(f"{SVG}animate")
    assert animate.get("dur") == "0.1s" and len(animate.get("values").split(";")) == 1
    assert root.find(f"{SVG}g/{SVG}title").text == "a <disc> & more"
    with pytest.raises(ValueError, match="frame rate"):
        write_lottie([Frame(0, 0.0, [element])], container, tmp_path / "bad.json", fps=0.0, size=64)
    assert not (tmp_path / "bad.json").exists()


def test_cli_render_writes_lottie_and_animated_svg(packed, tmp_path, capsys):
    lottie, svg = tmp_path / "out" / "a.json", tmp_path / "out" / "a.svg"
    assert main(["render", packed["stage"], "--lottie", str(lottie), "--svg-animated", str(svg), "--size", "48"]) == 0
    out = capsys.readouterr().out
    assert f"lottie: {lottie} ({FRAMES} frames)" in out and f"svg_animated: {svg} ({FRAMES} frames)" in out
    assert json.loads(lottie.read_text())["op"] == FRAMES
    assert ElementTree.parse(svg).getroot().tag == f"{SVG}svg"
    assert not [name for name in os.listdir(lottie.parent) if name.startswith(".")]  # no temporary left


@pytest.mark.parametrize(
    "flag, name",
    [("--lottie", "anim.svg"), ("--lottie", "anim"), ("--svg-animated", "anim.json"), ("--svg-animated", "anim.svgz")],
)
def test_cli_refuses_a_wrong_extension_before_any_work(tmp_path, capsys, flag, name):
    # The stage does not exist: the extension is checked before it is read.
    code = main(["render", str(tmp_path / "missing.usda"), flag, str(tmp_path / name)])
    err = capsys.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and str(tmp_path / name) in lines[0] and flag in lines[0], err
    assert os.listdir(tmp_path) == []


def test_a_dotlottie_archive_holds_the_same_animation_and_plays(packed):
    import zipfile

    folder = packed["folder"]
    render_packed_stage(packed["stage"], lottie=str(folder / "anim.lottie"), size=SIZE)
    with zipfile.ZipFile(folder / "anim.lottie") as archive:
        assert archive.testzip() is None
        names = sorted(archive.namelist())
        manifest = json.loads(archive.read("manifest.json"))
        inner = archive.read("a/packing.json").decode()
        assert archive.getinfo("a/packing.json").compress_type == zipfile.ZIP_DEFLATED
    assert names == ["a/packing.json", "manifest.json"]
    assert manifest["version"] == "2" and manifest["animations"] == [{"id": "packing"}]
    # The archive's animation is the .json output, byte for byte, and rlottie plays it.
    assert inner == (folder / "anim.json").read_text()
    played = LottieAnimation.from_data(inner).lottie_animation_get_totalframe()
    assert played == LottieAnimation.from_file(str(folder / "anim.json")).lottie_animation_get_totalframe() > 1
    assert (folder / "anim.lottie").stat().st_size < len(inner)


def test_the_lottie_flag_takes_json_or_lottie_and_nothing_else(packed, tmp_path, capsys):
    assert main(["render", str(packed["stage"]), "--lottie", str(tmp_path / "anim.zip"), "--quiet"]) == 2
    assert ".lottie" in capsys.readouterr().err
    assert not (tmp_path / "anim.zip").exists()
