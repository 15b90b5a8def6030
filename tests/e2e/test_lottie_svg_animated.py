"""Motion-design exports of a packed stage: the Lottie JSON file and the SMIL-animated SVG, and the
key reduction of every time-sampled output (packed stage, Lottie, animated SVG).

The Lottie file is validated against the Lottie specification's JSON schema (PyPI lottie-specs,
through jsonschema) and played in a real player (rlottie, through rlottie-python), its frames
compared with the project's own PNG frames of the same index and size. Every frame of every
reduced output is checked point by point against the full animation."""

from __future__ import annotations

import json
import os

import jsonschema
import numpy as np
import pytest
from defusedxml import ElementTree
from lottie_specs import load_specs
from rlottie_python import LottieAnimation
from scenes import small_scene

from pxr import Usd  # isort: skip

from apak.cli import main
from apak.pipeline import run
from apak_scene.polygon import even_odd_shape
from exporters.images import read_image
from exporters.key_reduction import default_tolerance, element_track, interpolate_keys
from exporters.lottie import LOOP_MARKER, grid_step, lottie_animation, write_lottie
from exporters.raster import DEFAULT_CONTAINER_COLOR, image_size, make_view, rasterize_frame, to_uint8
from exporters.render import render_packed_stage
from exporters.svg_animated import write_animated_svg
from exporters.svg_export import hex_color, open_loop, srgb_color
from exporters.usd_stage import read_packed_stage, write_packed_stage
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


# A tolerance coarse enough that the reduction drops frames of this small packing: 2 % of the diagonal.
COARSE_FRACTION = 0.02
# Float64 arithmetic in the players below, and the animated SVG's key times written to 8 digits,
# which moves an interpolated point by at most 1e-8 of a span's travel (a few units here).
PLAYBACK_SLACK = 1e-7


@pytest.fixture(scope="module", autouse=True)
def uncached_rlottie():
    """rlottie caches the models it loads from data under their key, which rlottie-python leaves
    empty: with a cache, every animation loaded by `from_data` in one process would play as the
    first one. rlottie-python 1.3.8 turns the cache off as it loads; this does it for any version."""
    LottieAnimation.from_data(json.dumps(_empty_animation(1))).lottie_configure_model_cache_size(0)


def _empty_animation(frames: int) -> dict:
    return {"v": "5.7.4", "fr": 30, "ip": 0, "op": frames, "w": 8, "h": 8, "layers": []}


def test_rlottie_plays_each_animation_loaded_from_data_as_itself():
    first = LottieAnimation.from_data(json.dumps(_empty_animation(5)))
    second = LottieAnimation.from_data(json.dumps(_empty_animation(17)))
    assert (first.lottie_animation_get_totalframe(), second.lottie_animation_get_totalframe()) == (6, 18)


@pytest.fixture(scope="module")
def packed(tmp_path_factory):
    folder = tmp_path_factory.mktemp("motion")
    result = run(
        small_scene(count=3, slices=6, max_iterations=80, frames=FRAMES), str(folder / "packed.usda"), device="cpu"
    )
    full_stage = write_packed_stage(result.packing, folder / "full.usda", tolerance=0.0)
    container, frames, info = read_packed_stage(full_stage)
    render_packed_stage(
        result.stage,
        png=str(folder / "png"),
        lottie=str(folder / "anim.json"),
        svg_animated=str(folder / "anim.svg"),
        size=SIZE,
    )
    return dict(
        folder=folder,
        stage=result.stage,
        full_stage=full_stage,
        packing=result.packing,
        container=container,
        frames=frames,
        fps=float(info["fps"]),
        loop=bool(info["loop"]),
        tolerance=default_tolerance(container),
    )


def _farthest(a: np.ndarray, b: np.ndarray) -> float:
    """The largest distance between corresponding points of two (..., 2) arrays."""
    return float(np.sqrt(((np.asarray(a) - np.asarray(b)) ** 2).sum(axis=-1)).max(initial=0.0))


def _farthest_frames(frames, other) -> float:
    """The largest distance between any point of any element of two frame lists."""
    return max(
        _farthest(element_track([f.elements[k] for f in frames]), element_track([f.elements[k] for f in other]))
        for k in range(len(frames[0].elements))
    )


def _played_keys(keys: list[dict], count: int) -> np.ndarray:
    """A Lottie shape's vertices and tangents (count, 3, N, 2: v, i, o) at frames 0 .. count-1,
    played as a player does with linear easing: linear between keyframes, held outside them."""
    times = [key["t"] for key in keys]
    assert times == sorted(set(times))
    for key in keys[:-1]:
        assert key["o"] == {"x": 0, "y": 0} and key["i"] == {"x": 1, "y": 1} and not key.get("h")
    values = np.array([[key["s"][0][name] for name in "vio"] for key in keys], dtype=np.float64)
    return interpolate_keys(times, values, count)


def _curve_points(v: np.ndarray, i: np.ndarray, o: np.ndarray, per_segment: int = 256) -> np.ndarray:
    """Dense points along a closed Lottie bezier (tangents relative to their vertex)."""
    p0, p3 = v, np.roll(v, -1, axis=0)
    p1, p2 = p0 + o, p3 + np.roll(i, -1, axis=0)
    t = np.linspace(0.0, 1.0, per_segment)[None, :, None]
    s = 1.0 - t
    curve = s**3 * p0[:, None] + 3 * s * s * t * p1[:, None] + 3 * s * t * t * p2[:, None] + t**3 * p3[:, None]
    return curve.reshape(-1, 2)


def _distance_to_polyline(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Each point's distance to the closed polyline `line`."""
    a, b = line, np.roll(line, -1, axis=0)
    ab = b - a
    w = np.clip(((points[:, None] - a[None]) * ab[None]).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-300), 0.0, 1.0)
    return np.sqrt(((points[:, None] - (a[None] + w[..., None] * ab[None])) ** 2).sum(-1)).min(axis=1)


def _lottie_paths(layer: dict) -> list[list[dict]]:
    """A layer's paths in paint order, each its list of `sh` shapes: the layer's own shapes for one
    path, else its groups, listed top first."""
    shapes = layer["shapes"]
    if shapes[0]["ty"] == "gr":
        return [[item for item in group["it"] if item["ty"] == "sh"] for group in shapes[::-1]]
    return [[item for item in shapes if item["ty"] == "sh"]]


def _through_layer_transform(layer: dict, played: np.ndarray) -> np.ndarray:
    """Shapes (..., 3, N, 2: v, i, o) in a layer's units as pixels: the layer's static transform,
    pixel = position + scale / 100 * (point - anchor), applied to the vertices, its scale to the
    tangents. Nothing else may move the layer (no rotation, full opacity, nothing animated)."""
    ks = layer["ks"]
    assert all(ks[name]["a"] == 0 for name in "oprsa") and ks["r"]["k"] == 0 and ks["o"]["k"] == 100
    position = np.array(ks["p"]["k"][:2], dtype=np.float64)
    anchor = np.array(ks["a"]["k"][:2], dtype=np.float64)
    scale = np.array(ks["s"]["k"][:2], dtype=np.float64) / 100.0
    out = played * scale
    out[..., 0, :, :] += position - anchor * scale
    return out


def _lottie_within(doc: dict, frames, container, size, tolerance: float) -> int:
    """Every vertex of every element at every frame played from `doc` lies within `tolerance`
    (scene units) of the frames; returns how many keyframes the document holds."""
    view = make_view(container, size)
    count = len(frames)
    keyframes = 0
    for layer, element_index in zip(doc["layers"], range(len(frames[0].elements) - 1, -1, -1)):
        for j, shapes in enumerate(_lottie_paths(layer)):
            for k, shape in enumerate(shapes):
                expected = np.stack(
                    [view.to_pixels(open_loop(f.elements[element_index].paths[j].loops[k])) for f in frames]
                )
                ks = shape["ks"]
                if ks["a"]:
                    played = _played_keys(ks["k"], count)
                    keyframes += len(ks["k"])
                else:
                    static = np.array([ks["k"][name] for name in "vio"], dtype=np.float64)
                    played = np.repeat(static[None], count, axis=0)
                    keyframes += 1
                played = _through_layer_transform(layer, played)
                # Every vertex of every frame within the tolerance of the curve played at that frame
                # (measured to dense points along it: their chords stray from it by under 1e-5 px).
                for f in range(count):
                    curve = _curve_points(*played[f])
                    far = float(_distance_to_polyline(expected[f], curve).max(initial=0.0))
                    assert far / view.scale <= tolerance + PLAYBACK_SLACK + 1e-5 / view.scale, (layer["nm"], j, k, f)
    return keyframes


def test_lottie_document_structure(packed):
    frames, container = packed["frames"], packed["container"]
    doc = json.loads((packed["folder"] / "anim.json").read_text())
    assert len(frames) == FRAMES
    assert doc["fr"] == packed["fps"] and doc["ip"] == 0 and doc["op"] == FRAMES
    assert (doc["w"], doc["h"]) == image_size(container, SIZE)
    assert doc["markers"] == [{"tm": 0, "cm": LOOP_MARKER, "dr": FRAMES}]
    layers = doc["layers"]
    # Lottie draws its first layer on top: elements in reverse paint order, the container last.
    assert [layer["nm"] for layer in layers] == [e.name for e in frames[0].elements][::-1] + ["container"]
    assert sorted(layer["ind"] for layer in layers) == list(range(1, len(layers) + 1))
    assert all(layer["ty"] == 4 for layer in layers)  # shape layers only
    # A looping packing keys frame 0 again at the out point, so its last frame plays into its first.
    last_key = FRAMES if packed["loop"] else FRAMES - 1
    animated = 0
    for layer, element in zip(layers, frames[0].elements[::-1]):
        assert (layer["ip"], layer["op"]) == (0, FRAMES)
        # One path per element here: its loops and fill sit in the layer, no group around them.
        assert len(element.paths) == 1 and all(item["ty"] != "gr" for item in layer["shapes"])
        fill = layer["shapes"][-1]
        assert fill["ty"] == "fl" and fill["r"] == 2
        np.testing.assert_allclose(fill["c"]["k"][:3], srgb_color(element.paths[0].color), atol=1e-4)
        shapes = layer["shapes"][:-1]
        assert len(shapes) == len(element.paths[0].loops)
        for shape in shapes:
            assert shape["ty"] == "sh"
            if shape["ks"]["a"] == 0:
                continue  # a loop that never moves: held to the frames by _lottie_within
            animated += 1
            times = [key["t"] for key in shape["ks"]["k"]]
            assert times[0] == 0 and times[-1] == last_key
    assert animated > 0
    container_layer = layers[-1]
    assert all(shape["ks"]["a"] == 0 for shape in container_layer["shapes"] if shape["ty"] == "sh")
    # Each layer's shapes are in integer units of the rounding grid from the layer's origin (its
    # position): its transform scales by the grid step, and every vertex is a small count >= 0.
    step = grid_step(packed["tolerance"] * make_view(container, SIZE).scale)
    for layer in layers:
        assert layer["ks"]["s"]["k"][:2] == [pytest.approx(100 * step)] * 2
        values = [
            value
            for shapes in _lottie_paths(layer)
            for shape in shapes
            for value in ([key["s"][0] for key in shape["ks"]["k"]] if shape["ks"]["a"] else [shape["ks"]["k"]])
        ]
        assert all(isinstance(c, int) for value in values for name in "vio" for point in value[name] for c in point)
        assert min(c for value in values for point in value["v"] for c in point) >= 0  # the origin is below them all
    assert _lottie_within(doc, frames, container, SIZE, packed["tolerance"]) > 0
    # The check sees the layers' transforms: a layer moved by twice the tolerance fails it.
    moved = json.loads(json.dumps(doc))
    moved["layers"][0]["ks"]["p"]["k"][0] += 2 * packed["tolerance"] * make_view(container, SIZE).scale
    with pytest.raises(AssertionError):
        _lottie_within(moved, frames, container, SIZE, packed["tolerance"])


def _lottie_schema_errors(doc: dict) -> list[str]:
    """The schema's complaints about `doc`, with those inside oneOf and anyOf branches."""

    def messages(error) -> list[str]:
        own = [f"{'/'.join(map(str, error.absolute_path))}: {error.message[:200]}"]
        return own + [m for sub in error.context for m in messages(sub)]

    validator = jsonschema.Draft202012Validator(load_specs())
    return [m for error in validator.iter_errors(doc) for m in messages(error)]


def test_lottie_validates_against_the_specification_schema(packed):
    doc = json.loads((packed["folder"] / "anim.json").read_text())
    assert _lottie_schema_errors(doc) == []
    assert (
        _lottie_schema_errors(lottie_animation(packed["frames"], packed["container"], 24.0, SIZE, tolerance=0.0)) == []
    )
    # The validator sees the shapes: a loop without its vertices fails it.
    broken = json.loads(json.dumps(doc))
    del broken["layers"][0]["shapes"][0]["ks"]["k"][0]["s"][0]["v"]
    assert any("'v' is a required property" in e for e in _lottie_schema_errors(broken))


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


def _path_points(d: str) -> np.ndarray:
    """The points of SVG path data "M x y L x y ... Z ...", in scene coordinates (y back up)."""
    numbers = [float(t) for t in d.replace("M", " ").replace("L", " ").replace("Z", " ").split()]
    pts = np.array(numbers, dtype=np.float64).reshape(-1, 2)
    return pts * [1.0, -1.0]


def _svg_within(root, frames, tolerance: float) -> int:
    """Every point of every element path at every frame time (k / frames of `dur`), played as SMIL
    plays a linear animation, lies within `tolerance` of the frames; returns how many values the
    animations hold."""
    count = len(frames)
    values_held = 0
    groups = [g for g in root.iter(f"{SVG}g")]
    for i, group in enumerate(groups):
        for j, path in enumerate(group.iter(f"{SVG}path")):
            loops = [open_loop(loop) for loop in frames[0].elements[i].paths[j].loops]
            expected = np.stack(
                [
                    np.concatenate([lp for lp, first in zip(f.elements[i].paths[j].loops, loops) if first is not None])
                    for f in frames
                ]
            )
            expected = expected[:, : sum(len(lp) for lp in loops if lp is not None)]
            animate = path.find(f"{SVG}animate")
            if animate is None:
                played = np.repeat(_path_points(path.get("d"))[None], count, axis=0)
                values_held += 1
            else:
                assert animate.get("calcMode") == "linear" and animate.get("repeatCount") == "indefinite"
                key_times = [float(t) for t in animate.get("keyTimes").split(";")]
                values = animate.get("values").split(";")
                assert len(values) == len(key_times) and key_times[0] == 0.0 and key_times[-1] == 1.0
                assert values[0] == path.get("d")
                played = interpolate_keys(
                    np.array(key_times) * count, np.stack([_path_points(v) for v in values]), count
                )
                values_held += len(values)
            assert _farthest(played, expected) <= tolerance + PLAYBACK_SLACK, (i, j)
    return values_held


def test_animated_svg_plays_every_frame_within_the_tolerance(packed):
    frames, fps = packed["frames"], packed["fps"]
    root = ElementTree.parse(packed["folder"] / "anim.svg").getroot()
    assert root.tag == f"{SVG}svg"
    assert root.find(f"{SVG}path").get("id") == "container"  # drawn first, behind the elements
    assert max(float(root.get("width")), float(root.get("height"))) == SIZE
    paths = _svg_paths(root)
    assert len(paths) == sum(len(e.paths) for e in frames[0].elements)
    for animate in root.iter(f"{SVG}animate"):
        assert animate.get("attributeName") == "d"
        assert float(animate.get("dur")[:-1]) == pytest.approx(FRAMES / fps)
    for path, element in zip(paths, frames[0].elements):  # one path per element
        assert path.get("fill-rule") == "evenodd" and path.get("fill") == hex_color(element.paths[0].color)
    _svg_within(root, frames, packed["tolerance"])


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
    # One frame never moves: the path is drawn, with no animation.
    assert list(root.iter(f"{SVG}animate")) == []
    (path,) = _svg_paths(root)
    np.testing.assert_allclose(_path_points(path.get("d")), disc.loops[0], atol=default_tolerance(container))
    assert root.find(f"{SVG}g/{SVG}title").text == "a <disc> & more"
    with pytest.raises(ValueError, match="frame rate"):
        write_lottie([Frame(0, 0.0, [element])], container, tmp_path / "bad.json", fps=0.0, size=64)
    assert not (tmp_path / "bad.json").exists()


@pytest.mark.parametrize("fraction", [None, COARSE_FRACTION])
def test_every_reduced_output_stays_within_the_tolerance_of_the_full_one(packed, tmp_path, fraction):
    """Point by point at every frame: the packed stage against the one with every frame sampled,
    and the Lottie and animated SVG rendered from the reduced stage against its frames. The
    coarse tolerance shows the reduction at work: it keeps fewer keys than frames."""
    container, full = packed["container"], packed["frames"]
    lo, hi = container.bounds
    tolerance = packed["tolerance"] if fraction is None else fraction * float(np.hypot(*(hi - lo)))
    reduced_stage = write_packed_stage(packed["packing"], tmp_path / "reduced.usda", tolerance=tolerance)
    _c, reduced, info = read_packed_stage(reduced_stage)
    assert info["provenance"]["keyTolerance"] == pytest.approx(tolerance)
    assert read_packed_stage(packed["full_stage"])[2]["provenance"]["keyTolerance"] == 0.0
    assert _farthest_frames(reduced, full) <= tolerance  # float32 storage included: the writer leaves room
    stage = Usd.Stage.Open(str(reduced_stage))
    samples = [
        stage.GetPrimAtPath(f"{prim.GetPath()}/Fill").GetAttribute("points").GetTimeSamples()
        for prim in stage.GetPrimAtPath("/Packing/Elements").GetChildren()
    ]
    # Keys sit at the element's slice times (between frames), with the first and the last frame.
    times = [f.time for f in full]
    for codes, element in zip(samples, packed["packing"].elements):
        slices = np.interp(element.slice_times, times, np.arange(FRAMES))
        assert codes[0] == 0.0 and codes[-1] == FRAMES - 1
        assert all(np.isclose(code, slices, atol=1e-9).any() for code in codes[1:-1]), codes
        assert len(codes) <= len(element.slice_times) + 2
    if fraction is not None:
        assert sum(map(len, samples)) < FRAMES * len(samples)
    # What a DCC app sampling per frame sees: USD's own interpolation at every frame's time code.
    outline = stage.GetPrimAtPath("/Packing/Elements").GetChildren()[0].GetChild("Outline").GetAttribute("points")
    for k, frame in enumerate(full):
        sampled = np.asarray(outline.Get(k), dtype=np.float64)[:, :2]
        assert _farthest(sampled, np.concatenate(frame.elements[0].silhouette)) <= tolerance

    # Lottie and animated SVG from the reduced stage, against the reduced stage's frames.
    lottie, svg = tmp_path / "a.json", tmp_path / "a.svg"
    render_packed_stage(reduced_stage, lottie=str(lottie), svg_animated=str(svg), size=SIZE, tolerance=tolerance)
    doc = json.loads(lottie.read_text())
    kept = _lottie_within(doc, reduced, container, SIZE, tolerance)
    every = _lottie_within(
        lottie_animation(reduced, container, packed["fps"], SIZE, tolerance=0.0, loop=packed["loop"]),
        reduced,
        container,
        SIZE,
        1e-3 / make_view(container, SIZE).scale,
    )
    assert kept <= every
    values = _svg_within(ElementTree.parse(svg).getroot(), reduced, tolerance)
    if fraction is not None:
        assert kept < every and values < every


def _numbers(report, prefix=""):
    """Every number of a report, by its path of keys (wall times left out: they are not the packing's)."""
    if isinstance(report, dict):
        for key, value in report.items():
            if "time" not in key.lower() and key != "file":
                yield from _numbers(value, f"{prefix}/{key}")
    elif isinstance(report, (list, tuple)):
        for i, value in enumerate(report):
            yield from _numbers(value, f"{prefix}/{i}")
    elif isinstance(report, (int, float)) and not isinstance(report, bool):
        yield prefix, float(report)


def _centroids(frames) -> np.ndarray:
    """(frames, elements, 2): the area centroid of each element's silhouette, as `apak check` takes it."""
    return np.array([[even_odd_shape(e.silhouette).centroid.coords[0] for e in f.elements] for f in frames])


def test_the_reduced_stage_checks_as_the_full_one(packed):
    """Every figure of `apak check` within 1e-4 of the full stage's, but the shapes' areas (within
    their perimeter times the tolerance, as far as their outlines may move) and the centroid accelerations:
    a second difference of centroids c_{k+1} - 2 c_k + c_{k-1}, which moves by up to 4 d when the
    centroids move by d, times fps^2 / L (L the container's larger side), far more than 1e-4 for a
    d within the tolerance. Those are held to that bound, d measured on the two stages' frames."""
    from apak.pipeline import measure

    reduced_report, full_report = measure(packed["stage"]), measure(packed["full_stage"])
    reduced, full = dict(_numbers(reduced_report)), dict(_numbers(full_report))
    assert reduced.keys() == full.keys() and len(full) > 10
    accelerations = {k for k in full if k.startswith("/temporal_coherence/") and "acceleration" in k}
    assert accelerations
    # A shape's area moves by at most its perimeter times the distance its outline moves.
    areas = {k for k in full if k.startswith("/size_steadiness/per_frame_area/")}
    assert areas
    far = {
        k: (reduced[k], full[k]) for k in full.keys() - accelerations - areas if not abs(reduced[k] - full[k]) <= 1e-4
    }
    assert far == {}
    frames = packed["frames"]
    for key in areas:
        name, f = key.split("/")[-2], int(key.split("/")[-1])
        (element,) = [e for e in frames[f].elements if e.name == name]
        bound = even_odd_shape(element.silhouette).length * packed["tolerance"]
        assert abs(reduced[key] - full[key]) <= max(bound, 1e-4), (key, reduced[key], full[key], bound)
    moved = _centroids(read_packed_stage(packed["stage"])[1]) - _centroids(packed["frames"])
    lo, hi = packed["container"].bounds
    bound = 4.0 * float(np.linalg.norm(moved, axis=-1).max()) * packed["fps"] ** 2 / float(np.max(hi - lo))
    for key in accelerations:
        assert abs(reduced[key] - full[key]) <= bound + 1e-9, (key, reduced[key], full[key], bound)


def test_with_every_slice_key_kept_the_stage_checks_as_the_full_one(packed, tmp_path):
    """Keys at every slice time give every frame back (float32 rounding aside): every figure of
    `apak check`, the centroid accelerations too, within 1e-4 of the full stage's. A tolerance
    this small drops a slice key only where an element moves on a straight line within 1e-5."""
    from apak.pipeline import measure

    stage = write_packed_stage(packed["packing"], tmp_path / "slices.usda", tolerance=1e-5)
    opened = Usd.Stage.Open(str(stage))
    kept, slices = 0, 0
    for prim, element in zip(opened.GetPrimAtPath("/Packing/Elements").GetChildren(), packed["packing"].elements):
        codes = prim.GetChild("Fill").GetAttribute("points").GetTimeSamples()
        inside = [t for t in element.slice_times if 0.0 < t < packed["frames"][-1].time]
        kept, slices = kept + len(codes) - 2, slices + len(inside)
        assert len(codes) < FRAMES
    assert kept > slices / 2  # most slice keys stay: the figures below are those of keys at slice times
    reduced, full = dict(_numbers(measure(stage))), dict(_numbers(measure(packed["full_stage"])))
    assert reduced.keys() == full.keys()
    far = {k: (reduced[k], full[k]) for k in full if not abs(reduced[k] - full[k]) <= 1e-4}
    assert far == {}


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


@pytest.mark.parametrize("command", ["pack", "render"])
@pytest.mark.parametrize("value", ["-0.5", "nan", "inf"])
def test_a_bad_tolerance_is_one_line_before_any_work(tmp_path, capsys, command, value):
    # Neither file exists: the flag is checked before the scene or stage is read.
    out = tmp_path / ("packed.usda" if command == "pack" else "anim.json")
    flags = ["-o", str(out)] if command == "pack" else ["--lottie", str(out)]
    code = main([command, str(tmp_path / "missing.usda"), *flags, "--tolerance", value, "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "--tolerance" in lines[0] and "Traceback" not in err, err
    assert os.listdir(tmp_path) == []


def test_an_element_of_two_paths_gets_a_group_per_path_and_plays():
    """Two paths need a fill each: one group per path, top first, each ending with its transform."""
    container = ContainerShape(outer=_circle((0.0, 0.0), 10.0, 64), holes=[])
    frames = []
    for k in range(6):
        body = PathFrame(np.array([0.9, 0.6, 0.1]), [_circle((k - 3.0, 0.0), 3.0)])
        eye = PathFrame(np.array([0.05, 0.05, 0.05]), [_circle((k - 2.0, 1.0), 0.8)])
        element = ElementFrame(
            name="fish",
            paths=[body, eye],
            silhouette=body.loops,
            fill_points=np.zeros((0, 2)),
            fill_faces=np.zeros((0, 3), dtype=np.int64),
            fill_colors=np.zeros((0, 3)),
        )
        frames.append(Frame(index=k, time=k / 6, elements=[element]))
    doc = lottie_animation(frames, container, 24.0, 128, loop=True)
    assert _lottie_schema_errors(doc) == []
    groups = doc["layers"][0]["shapes"]
    assert [g["ty"] for g in groups] == ["gr", "gr"] and all(g["it"][-1]["ty"] == "tr" for g in groups)
    eye_fill, body_fill = (g["it"][-2] for g in groups)  # the eye, painted last, is listed first
    np.testing.assert_allclose(eye_fill["c"]["k"][:3], srgb_color(frames[0].elements[0].paths[1].color), atol=1e-4)
    np.testing.assert_allclose(body_fill["c"]["k"][:3], srgb_color(frames[0].elements[0].paths[0].color), atol=1e-4)
    # A straight motion at constant speed, looping back: keyed at frame 0, the last frame and the out point.
    assert [key["t"] for key in groups[0]["it"][0]["ks"]["k"]] == [0, 5, 6]
    # Each 64-gon plays as a few bezier segments with the same vertex count at every key.
    for group in groups:
        shapes = [key["s"][0] for key in group["it"][0]["ks"]["k"]]
        assert len({len(shape["v"]) for shape in shapes}) == 1 and len(shapes[0]["v"]) < 64 / 3
        assert any(t != [0, 0] for t in shapes[0]["o"])
    polygons = lottie_animation(frames, container, 24.0, 128, loop=True, tolerance=0.0)["layers"][0]["shapes"]
    assert len(polygons[0]["it"][0]["ks"]["k"][0]["s"][0]["v"]) == 64
    assert _lottie_within(doc, frames, container, 128, default_tolerance(container)) > 0
    played = LottieAnimation.from_data(json.dumps(doc))
    assert played.lottie_animation_get_framerate() == 24.0
    # Frame 3 lies between keys: played at 256 px, where edge pixels are as rare as in the packing's.
    picture = _played(played, 3, *image_size(container, 256))
    drawn = _flattened(to_uint8(rasterize_frame(frames[3], container, 256), alpha=True))
    assert float(np.abs(picture - drawn).mean()) < MAX_MEAN_RGB_DIFFERENCE


def test_the_lottie_grid_is_the_coarsest_that_rounds_within_half_the_tolerance():
    """1, 2 or 5 times a power of ten pixels: its rounding (step / sqrt 2 at most) within half the
    tolerance, the next coarser one of those beyond it."""
    coarser = {1: 2, 2: 5, 5: 10}
    for tolerance_px in (0.0707, 0.03, 0.5, 1.0, 7.0, 0.003):
        step = grid_step(tolerance_px)
        mantissa = round(step / 10 ** np.floor(np.log10(step) + 1e-9))
        assert mantissa in coarser, (tolerance_px, step)
        assert step / np.sqrt(2.0) <= 0.5 * tolerance_px * (1 + 1e-9), tolerance_px
        assert coarser[mantissa] * step / mantissa / np.sqrt(2.0) > 0.5 * tolerance_px, tolerance_px
    assert grid_step(0.0) == grid_step(1e-9) == 0.001  # the finest: key_reduction.MAX_DECIMALS, as the SVG's
