"""Lottie import: keyframes and easing, shapes, transforms and parenting, time, loops, containers,
vertex-count changes, the --flatten mode, the round trip against rlottie, and every refusal."""

from __future__ import annotations

import copy
import importlib.util
import json
import math
import os
import zipfile
from pathlib import Path

import numpy as np
import pytest
from PIL import Image, ImageDraw
from rlottie_python import LottieAnimation

from apak.cli import main as apak
from apak_scene import SceneBuilder, load
from apak_scene.author import rest_centroid
from apak_scene.errors import SceneError
from apak_scene.lottie import read_lottie, read_lottie_container
from apak_scene.lottie.geometry import ShapeProperty, ellipse_controls, flatten, polystar_controls, segment_counts
from apak_scene.lottie.properties import Property
from apak_scene.polygon import signed_area

ROOT = Path(__file__).resolve().parents[2]
ICONS_DIR = ROOT / "examples" / "lottie_icons"
_spec = importlib.util.spec_from_file_location("make_icons", ICONS_DIR / "make_icons.py")
icons = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(icons)

static, keyed, transform, group, fill, layer, animation = (
    icons.static,
    icons.keyed,
    icons.transform,
    icons.group,
    icons.fill,
    icons.layer,
    icons.animation,
)


def square(half=10.0, centre=(50, 50)):
    return {"ty": "rc", "nm": "box", "p": static(list(centre)), "s": static([2 * half, 2 * half]), "r": static(0)}


def one_layer(items, frames=10, ks=None, **layer_fields) -> dict:
    out = layer(1, "art", [group("g", *items, fill((1, 0, 0)))], ks or transform(), frames)
    out.update(layer_fields)
    return animation("test", frames, [out])


def write(tmp_path, doc, name="art.json") -> str:
    path = tmp_path / name
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return str(path)


def element_at(element, t: float) -> list[list[np.ndarray]]:
    """The element's loops at loop time t, interpolated as the scene's keys are (linear, about the rest centroid)."""
    c = rest_centroid(element)
    paths = []
    for vp in element.paths:
        times = np.array([k.t for k in vp.keys])
        if len(times) == 1:
            loops = vp.keys[0].loops
        else:
            j = min(int(np.searchsorted(times, t, side="right")) - 1, len(times) - 2)
            w = (t - times[j]) / (times[j + 1] - times[j])
            loops = [(1 - w) * a + w * b for a, b in zip(vp.keys[j].loops, vp.keys[j + 1].loops)]
        paths.append(loops)
    tk = element.transform
    if tk.is_static:
        return paths

    def value(rows, fallback):
        if len(rows) == 0:
            return np.asarray(fallback, dtype=float)
        return np.array([np.interp(t, rows[:, 0], rows[:, k]) for k in range(1, rows.shape[1])])

    angle = math.radians(value(tk.rotate, [0.0])[0])
    scale, move = value(tk.scale, [1.0, 1.0]), value(tk.translate, [0.0, 0.0])
    r = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    return [[((lp - c) * scale) @ r.T + c + move for lp in loops] for loops in paths]


# --------------------------------------------------------------------------- keyframes and easing


def test_linear_hold_and_old_style_keys():
    linear = Property({"a": 1, "k": [{"t": 0, "s": [0]}, {"t": 10, "s": [100]}]}, 1)
    np.testing.assert_allclose(linear.at(np.array([-5, 0, 2.5, 10, 20]))[:, 0], [0, 0, 25, 100, 100])
    held = Property({"a": 1, "k": [{"t": 0, "s": [0], "h": 1}, {"t": 10, "s": [100]}]}, 1)
    np.testing.assert_allclose(held.at(np.array([0, 9.99, 10]))[:, 0], [0, 0, 100])
    np.testing.assert_allclose(held.hold_times(), [10])
    # bodymovin before 5.5: a key's end value in "e", the last key only a time.
    old = Property({"a": 1, "k": [{"t": 0, "s": [2, 4], "e": [4, 8]}, {"t": 4}]}, 2)
    np.testing.assert_allclose(old.at(np.array([2.0]))[0], [3, 6])


def test_bezier_easing_matches_the_cubic():
    # o = (0.42, 0), i = (0.58, 1): CSS ease-in-out. Symmetric, so the middle is the middle;
    # at u = 0.25 of the curve's parameter, x and y follow from the Bernstein form.
    keys = [{"t": 0, "s": [0], "o": {"x": [0.42], "y": [0]}, "i": {"x": [0.58], "y": [1]}}, {"t": 1, "s": [1]}]
    p = Property({"a": 1, "k": keys}, 1)
    u = 0.25
    x = 3 * (1 - u) ** 2 * u * 0.42 + 3 * (1 - u) * u**2 * 0.58 + u**3
    y = 3 * (1 - u) * u**2 * 1.0 + u**3
    np.testing.assert_allclose(p.at(np.array([0.5, x]))[:, 0], [0.5, y], atol=1e-7)


def test_position_follows_its_spatial_tangents():
    # From (0, 0) to (10, 0) bulging through to = (0, 10), ti = (0, 10): halfway along the arc the
    # point is at the curve's apex x = 5, y = 7.5 (symmetric, so half the length is u = 0.5).
    keys = [{"t": 0, "s": [0, 0], "to": [0, 10], "ti": [0, 10]}, {"t": 10, "s": [10, 0]}]
    np.testing.assert_allclose(Property({"a": 1, "k": keys}, 2).at(np.array([5.0]))[0], [5, 7.5], atol=1e-9)


# --------------------------------------------------------------------------- shapes


def test_ellipse_flattens_to_its_area_and_star_starts_straight_up():
    controls = ellipse_controls(np.array([[0.0, 0.0]]), np.array([[40.0, 20.0]]))
    loop = flatten(controls, segment_counts(controls, 0.01))[0]
    assert abs(abs(signed_area(loop)) - math.pi * 20 * 10) < 0.002 * math.pi * 200
    star = polystar_controls(np.zeros((1, 2)), *(np.array([v]) for v in (40.0, 17.0, 0.0, 0.0, 0.0)), 5, True)[0]
    np.testing.assert_allclose(star[0, 0], [0, -40], atol=1e-9)  # y down: straight up
    np.testing.assert_allclose(star[1, 0], [17 * math.sin(math.pi / 5), -17 * math.cos(math.pi / 5)], atol=1e-9)
    assert len(flatten(star[None], segment_counts(star[None], 0.01))[0]) == 10  # straight edges stay one chord


def test_path_keys_of_different_vertex_counts_are_resampled_with_aligned_starts():
    square4 = {"c": True, "v": [[0, 0], [10, 0], [10, 10], [0, 10]], "i": [[0, 0]] * 4, "o": [[0, 0]] * 4}
    # The same square drawn with eight vertices (edge midpoints too), starting at (0, 0) the other way round.
    eight = [[0, 0], [0, 5], [0, 10], [5, 10], [10, 10], [10, 5], [10, 0], [5, 0]]
    square8 = {"c": True, "v": eight, "i": [[0, 0]] * 8, "o": [[0, 0]] * 8}
    prop = ShapeProperty({"a": 1, "k": [{"t": 0, "s": [square4]}, {"t": 10, "s": [square8]}]}, "path", 0.01)
    start, end = prop.at(np.array([0.0, 10.0]))[:, :, 0]
    assert start.shape == end.shape == (8, 2)
    np.testing.assert_allclose(start[0], [0, 0])
    np.testing.assert_allclose(end[0], [0, 0])
    # Turned the way the first key turns, so the keys match point for point: the same square.
    np.testing.assert_allclose(start, end, atol=1e-9)


# --------------------------------------------------------------------------- transforms, time, loops


def test_layer_rotation_becomes_rotate_keys_and_parenting_moves_the_child(tmp_path):
    turn = keyed((0, 0), (10, 360))
    doc = one_layer([square(10, (0, 0))], ks=transform(position=(50, 50), rotation=turn))
    e = read_lottie(write(tmp_path, doc))
    # Clockwise on screen is clockwise with y up too: a quarter of the way, -90 degrees CCW.
    np.testing.assert_allclose(np.interp(0.25, *e.transform.rotate.T), -90.0, atol=0.1)
    np.testing.assert_allclose(rest_centroid(e), [50, 50], atol=1e-9)  # y flipped: h - 50
    # A child layer moves with its parent: parent at (20, 30), child offset (5, 0), square at the child's origin.
    parent = layer(1, "parent", [], transform(position=(20, 30)), 10) | {"ty": 3}
    del parent["shapes"]
    child = layer(
        2, "child", [group("g", square(2, (0, 0)), fill((0, 0, 1)))], transform(position=(5, 0)), 10, parent=1
    )
    e = read_lottie(write(tmp_path, animation("rig", 10, [child, parent]), "rig.json"))
    np.testing.assert_allclose(rest_centroid(e), [25, 100 - 30], atol=1e-9)


def test_frames_ip_to_op_map_onto_the_loop_and_a_layer_start_time_shifts_its_keys(tmp_path):
    # Moves right 40 units from frame 10 to 20, back by frame 30, in a file running 10..30; the layer
    # starts at st = 5, so its keys (in layer time) sit 5 frames later than they say.
    move = keyed((5, [30, 50]), (15, [70, 50]), (25, [30, 50]))
    doc = one_layer([square(5, (0, 0))], frames=40, ks=transform(position=move), st=5)
    doc["ip"], doc["op"] = 10, 30
    e = read_lottie(write(tmp_path, doc))
    translate = e.transform.translate
    np.testing.assert_allclose(np.interp(0.5, translate[:, 0], translate[:, 1]), 40.0, atol=0.05)
    np.testing.assert_allclose(np.interp(0.25, translate[:, 0], translate[:, 1]), 20.0, atol=0.05)


def test_a_file_that_does_not_loop_is_refused_or_closed(tmp_path):
    drift = keyed((0, [40, 50]), (10, [60, 50]))
    path = write(tmp_path, one_layer([square(5, (0, 0))], ks=transform(position=drift)))
    with pytest.raises(SceneError, match=r"art\.json: the last frame \(10\) differs from the first \(0\)"):
        read_lottie(path)
    e = read_lottie(path, loop_close=True)
    x = e.transform.translate
    np.testing.assert_allclose(np.interp(1.0, x[:, 0], x[:, 1]), 0.0, atol=0.02)  # back at the start
    np.testing.assert_allclose(np.interp(0.85, x[:, 0], x[:, 1]), 17.0, atol=0.05)  # before the last 10 %: as drawn


def test_eased_motion_is_keyed_within_a_thousandth_of_the_size():
    doc = json.loads((ICONS_DIR / "bouncing_drop.json").read_text())
    e = read_lottie(str(ICONS_DIR / "bouncing_drop.json"))
    rest = e.paths[0].keys[0].loops[0]
    size = max(np.ptp(rest, axis=0))
    ks = doc["layers"][0]["ks"]
    position, scale, anchor = Property(ks["p"], 2), Property(ks["s"], 2), np.array([0.0, 18.0])

    def layer_map(frame):
        """The layer's transform at a frame, in the file's y-down units: translate(p) scale(s) translate(-a)."""
        p, s = position.at(np.array([frame]))[0], scale.at(np.array([frame]))[0] / 100
        return lambda q: (q - anchor) * s + p

    def inverse_at_start(q):
        p, s = position.at(np.array([0.0]))[0], scale.at(np.array([0.0]))[0] / 100
        return (q - p) / s + anchor

    file_rest = np.column_stack([rest[:, 0], 100 - rest[:, 1]])
    for t in np.linspace(0.013, 0.987, 37):  # between the samples, fall, squash and rise
        want = layer_map(t * 40)(inverse_at_start(file_rest))
        got = element_at(e, t)[0][0]
        miss = np.linalg.norm(got - np.column_stack([want[:, 0], 100 - want[:, 1]]), axis=1).max()
        assert miss <= 0.001 * size, (t, miss / size)


def test_hold_keys_jump_at_their_frame(tmp_path):
    # Held at x = 40 until frame 5, then at 60 until frame 10, back to 40 (a loop): a step, not a ramp.
    hop = {"a": 1, "k": [{"t": 0, "s": [40, 50], "h": 1}, {"t": 5, "s": [60, 50], "h": 1}, {"t": 10, "s": [40, 50]}]}
    e = read_lottie(write(tmp_path, one_layer([square(5, (0, 0))], ks=transform(position=hop))))
    x = e.transform.translate
    np.testing.assert_allclose(
        [np.interp(t, x[:, 0], x[:, 1]) for t in (0.0, 0.4999, 0.5, 0.99)], [0, 0, 20, 20], atol=1e-6
    )


def test_moving_overlapping_loops_under_nonzero_are_refused(tmp_path):
    slide = keyed((0, [50, 50]), (5, [56, 50]), (10, [50, 50]))
    moving = {"ty": "rc", "nm": "moving", "p": slide, "s": static([20, 20]), "r": static(0)}
    path = write(tmp_path, one_layer([square(10), moving]))
    with pytest.raises(SceneError, match="its shapes overlap under the nonzero fill rule and move"):
        read_lottie(path)


def test_a_precomposition_shows_its_layers_through_its_own_transform(tmp_path):
    inner = one_layer([square(5, (10, 10))])["layers"]
    shown = {"ty": 0, "nm": "shown", "ind": 1, "ip": 0, "op": 10, "refId": "inner", "w": 100, "h": 100}
    doc = animation("comp", 10, [shown | {"ks": transform(position=(30, 20), scale=(200, 200))}])
    doc["assets"] = [{"id": "inner", "layers": inner}]
    e = read_lottie(write(tmp_path, doc))
    # The square's centre (10, 10) scaled twice and moved by (30, 20): (50, 40), y flipped.
    np.testing.assert_allclose(rest_centroid(e), [50, 100 - 40], atol=1e-9)
    assert abs(signed_area(e.paths[0].keys[0].loops[0])) == pytest.approx(400)


def test_artwork_too_large_to_sample_is_refused_before_it_is_flattened(tmp_path):
    n = 30_000  # vertices of one path: times the loop's 801 samples, past the 20 million points read
    ring = np.column_stack([np.cos(np.arange(n) * 2 * np.pi / n), np.sin(np.arange(n) * 2 * np.pi / n)]) * 40 + 50
    big = {"c": True, "v": ring.round(4).tolist(), "i": [[0, 0]] * n, "o": [[0, 0]] * n}
    doc = one_layer([{"ty": "sh", "nm": "big", "ks": static(big)}], frames=100)
    with pytest.raises(SceneError, match=r"big\.json: 96,120,000 outline points over the 801 samples"):
        read_lottie(write(tmp_path, doc, "big.json"))


# --------------------------------------------------------------------------- containers


def test_containers_static_and_animated(tmp_path):
    ring = [square(40), {**square(10), "nm": "hole"}]
    doc = animation(
        "box", 1, [layer(1, "frame", [group("g", *ring, fill((0.5, 0.5, 0.5)) | {"r": 2})], transform(), 1)]
    )
    c = read_lottie_container(write(tmp_path, doc, "box.json"))
    assert c.keys is None and len(c.holes) == 1
    assert signed_area(c.outer) == pytest.approx(6400) and signed_area(c.holes[0]) == pytest.approx(-400)
    grow = {"a": 1, "k": [{"t": 0, "s": [60, 60]}, {"t": 10, "s": [80, 80]}, {"t": 20, "s": [60, 60]}]}
    breathing = {"ty": "el", "nm": "disc", "p": static([50, 50]), "s": grow}
    doc = animation("disc", 20, [layer(1, "disc", [group("g", breathing, fill((1, 1, 1)))], transform(), 20)])
    c = read_lottie_container(write(tmp_path, doc, "disc.json"))
    assert c.keys is not None and c.keys.periodic and c.keys.times[0] == 0 and c.keys.times[-1] < 1
    outer, _ = c.at(0.5)
    assert abs(signed_area(outer) - math.pi * 40 * 40) < 0.01 * math.pi * 1600
    with pytest.raises(SceneError, match="no layer, fill or shape named 'nope'"):
        read_lottie_container(write(tmp_path, doc, "disc.json"), layer="nope")
    assert read_lottie_container(write(tmp_path, doc, "disc.json"), layer="disc").keys is not None
    # ... and a scene keeps it animated.
    builder = SceneBuilder.from_container(c)
    builder.add_lottie(ICONS_DIR / "morphing_blob.json")
    builder.save(tmp_path / "s.usda")
    loaded = load(str(tmp_path / "s.usda")).container
    assert loaded.animated
    np.testing.assert_allclose(loaded.at(0.5)[0], c.at(0.5)[0], atol=1e-3)


# --------------------------------------------------------------------------- round trip against rlottie


def _raster(paths, width, height, scale, supersample=4) -> np.ndarray:
    """Even-odd filled paths (y up, composition units) as a boolean mask: supersampled, then at half coverage."""
    big = (width * supersample, height * supersample)
    k = scale * supersample
    covered = np.zeros(big[::-1], dtype=bool)
    for loops in paths:
        inside = np.zeros_like(covered)
        for lp in loops:
            img = Image.new("1", big, 0)
            ImageDraw.Draw(img).polygon([(x * k, (height / scale - y) * k) for x, y in lp], fill=1)
            inside ^= np.asarray(img)
        covered |= inside
    return covered.reshape(height, supersample, width, supersample).mean(axis=(1, 3)) >= 0.5


def _played(path, frame, width, height) -> np.ndarray:
    animation = LottieAnimation.from_file(path)
    animation.lottie_configure_model_cache_size(0)  # rlottie-python's cache key is empty: never share models
    animation = LottieAnimation.from_file(path)
    return (
        np.asarray(animation.render_pillow_frame(frame_num=frame, width=width, height=height).convert("RGBA"))[..., 3]
        > 127
    )


@pytest.mark.parametrize("name", icons.ICONS)
def test_examples_match_rlottie_at_ten_times(name):
    path = str(ICONS_DIR / f"{name}.json")
    doc = json.loads(Path(path).read_text())
    element = read_lottie(path)
    scale = 3
    width, height = doc["w"] * scale, doc["h"] * scale
    frames = int(doc["op"] - doc["ip"])
    for frame in np.linspace(0, frames - 1, 10).round().astype(int):
        played = _played(path, int(frame), width, height)
        drawn = _raster(element_at(element, frame / frames), width, height, scale)
        area = played.sum()
        assert (played ^ drawn).sum() / area <= 0.01, frame
        ys, xs = np.nonzero(played)
        yd, xd = np.nonzero(drawn)
        size = max(np.ptp(xs), np.ptp(ys))
        assert math.hypot(xs.mean() - xd.mean(), ys.mean() - yd.mean()) <= 0.005 * size, frame


def test_flatten_bakes_what_rlottie_renders_even_with_a_mask(tmp_path):
    doc = json.loads((ICONS_DIR / "bouncing_drop.json").read_text())
    masked = copy.deepcopy(doc)
    masked["layers"][0]["masksProperties"] = [
        {
            "mode": "a",
            "pt": static(
                {"c": True, "v": [[0, 0], [100, 0], [100, 100], [0, 100]], "i": [[0, 0]] * 4, "o": [[0, 0]] * 4}
            ),
            "o": static(100),
        }
    ]
    path = write(tmp_path, masked, "masked.json")
    with pytest.raises(SceneError, match="masked.json: layer 'drop': masks are not supported"):
        read_lottie(path)
    baked = read_lottie(path, flatten=True)
    mapped = read_lottie(str(ICONS_DIR / "bouncing_drop.json"))
    assert len(baked.paths) == 1
    for t in (0.0, 0.3, 0.6):
        a = _raster(element_at(baked, t), 300, 300, 3)
        b = _raster(element_at(mapped, t), 300, 300, 3)
        assert (a ^ b).sum() / b.sum() < 0.03, t


# --------------------------------------------------------------------------- the files and the API


def test_dotlottie_archive_and_the_builder(tmp_path):
    document = (ICONS_DIR / "morphing_blob.json").read_text()
    archive = tmp_path / "blob.lottie"
    with zipfile.ZipFile(archive, "w") as z:
        z.writestr("manifest.json", json.dumps({"version": "2", "animations": [{"id": "blob"}]}))
        z.writestr("a/blob.json", document)
    e = read_lottie(archive)
    assert e.name == "blob" and len(e.paths[0].keys) > 2
    b = SceneBuilder(np.array([[0, 0], [300, 0], [300, 300], [0, 300]], dtype=float))
    added = b.add_lottie(archive, weight=2.0)
    assert added.weight == 2.0 and b.library[0].paths[0].keys[1].t == e.paths[0].keys[1].t
    b.save(tmp_path / "s.usda")
    loaded = load(str(tmp_path / "s.usda")).library[0]
    assert len(loaded.paths[0].keys) == len(e.paths[0].keys)


def test_the_example_files_and_scene_are_what_make_icons_writes(tmp_path, capsys):
    """make_icons.py writes the icons and runs `apak import-lottie` on them: the shipped files are its output."""
    written = icons.main(str(tmp_path), str(tmp_path / "lottie_icons.usda"))
    for path in written:
        shipped = (
            ROOT / "examples" / os.path.basename(path) if path.endswith(".usda") else ICONS_DIR / os.path.basename(path)
        )
        assert Path(path).read_text() == shipped.read_text(), f"{shipped} is stale: run {ICONS_DIR / 'make_icons.py'}"
    scene = load(str(tmp_path / "lottie_icons.usda"))
    assert [e.name for e in scene.library] == list(icons.ICONS) and scene.options.element_count == 16
    assert all(e.is_animated for e in scene.library)
    bird = scene.library[2]
    assert [len(p.keys) > 1 for p in bird.paths] == [False, True, True]  # the body rides the transform, wings flap
    assert len(bird.transform.translate) > 2 and len(scene.library[0].transform.rotate) > 2


# --------------------------------------------------------------------------- refusals: one line, exit 2, no file


def _with_layer(**fields):
    doc = one_layer([square()])
    doc["layers"][0].update(fields)
    return doc


def _with_item(item):
    doc = one_layer([square()])
    doc["layers"][0]["shapes"][0]["it"].insert(1, item)
    return doc


def _text_layer():
    doc = one_layer([square()])
    doc["layers"].append({"ty": 5, "nm": "caption", "ind": 2, "ip": 0, "op": 10, "ks": transform(), "t": {}})
    return doc


def _precomp_with_time_remap():
    inner = one_layer([square()])["layers"]
    doc = animation(
        "comp",
        10,
        [
            {
                "ty": 0,
                "nm": "inner",
                "ind": 1,
                "ip": 0,
                "op": 10,
                "refId": "c1",
                "ks": transform(),
                "w": 100,
                "h": 100,
                "tm": keyed((0, 0), (10, 0.3)),
            }
        ],
    )
    doc["assets"] = [{"id": "c1", "layers": inner}]
    return doc


def _expression():
    doc = one_layer([square()])
    doc["layers"][0]["ks"]["r"] = {"a": 0, "k": 0, "x": "time * 36"}
    return doc


def _nan_keyframe():
    return json.dumps(one_layer([square()], ks=transform(position=keyed((0, [50, 50]), (10, [50, 50]))))).replace(
        '"s": [50, 50]}]', '"s": [NaN, 50]}]'
    )


def _huge_op():
    doc = one_layer([square()])
    doc["op"] = doc["layers"][0]["op"] = 1e9
    return doc


REFUSED = {
    "masks": (
        lambda: _with_layer(masksProperties=[{"mode": "a", "pt": static({"c": True, "v": [], "i": [], "o": []})}]),
        "layer 'art': masks are not supported",
    ),
    "mattes": (lambda: _with_layer(tt=1), "layer 'art': track mattes are not supported"),
    "trim paths": (
        lambda: _with_item({"ty": "tm", "nm": "trim", "s": static(0), "e": static(50), "o": static(0), "m": 1}),
        "layer 'art' > shape 'g' > shape 'trim': trim paths are not supported",
    ),
    "expressions": (_expression, "layer 'art': ks.r: expressions are not supported"),
    "text layers": (_text_layer, "layer 'caption': text layers are not supported"),
    "time remapping": (
        _precomp_with_time_remap,
        "layer 'inner': precompositions with time remapping are not supported",
    ),
    "broken JSON": (lambda: '{"v": "5.7", "layers": [', "not valid JSON: Expecting value at line 1, column 25"),
    "empty file": (lambda: "", "the file is empty"),
    "huge op": (_huge_op, "op - ip is 1e+09 frames; at most 100000 are read"),
    "NaN keyframes": (_nan_keyframe, "the number NaN is not finite"),
    "not the schema": (
        lambda: {"v": "5", "fr": 30, "ip": 0, "op": 10, "w": 100, "h": 100},
        "does not follow the Lottie schema at the top level: 'layers' is a required property",
    ),
}


@pytest.mark.parametrize("case", REFUSED, ids=list(REFUSED))
def test_refused_with_one_line_and_no_file(case, tmp_path, capsys):
    make, message = REFUSED[case]
    element = write(tmp_path, make(), "bad.json")
    out = tmp_path / "scene.usda"
    container = write(tmp_path, one_layer([square(40)]), "frame.json")
    assert apak(["import-lottie", element, "--container", container, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"apak: error: {element}: "), err
    assert message in err, err
    if case not in ("broken JSON", "empty file", "huge op", "NaN keyframes", "not the schema"):
        assert "--flatten" in err
    assert sorted(os.listdir(tmp_path)) == ["bad.json", "frame.json"]
