"""The whole animation as a Lottie (bodymovin) JSON file, for motion-design tools and players.

The picture is the PNG frames' (`raster.rasterize_frame`): the same view (`raster.make_view`,
the container's bounding box plus its margin, the longer side `size` pixels, y flipped to
Lottie's y-down), the container filled behind (an animated container's loops keyframed at
every frame like the elements' below), each element's paths filled even-odd on top in
paint order. Lottie draws its first layer on top and, inside a layer, its first shape on top,
so layers and groups are listed in reverse paint order: the container's layer comes last.

Every element is one shape layer, and every path of it one group: one `sh` shape per loop,
whose vertices are keyframed at every frame, then its fill (sRGB 0..1, `r: 2` even-odd: the
fill rule applies to the group's loops together, so holes stay open), then the group's
transform `tr`, which every group must end with. The keyframes hold (`h: 1`): frame k shows
from time k to k + 1 exactly as the PNG frame k does, the animation runs from `ip` = 0 to `op` =
the frame count at the scene's frame rate, and a player's loop goes on from the last frame to
the first, which is how a looping packing is meant to play (its frame times leave out t = 1,
frame 0 again). All loops are straight-edged polygons: their bezier tangents are zero.

A path ending in .lottie gets a dotLottie (version 2) archive instead: a zip of `manifest.json`,
which names the one animation, and the animation itself under `a/`, deflated: the container that
LottieFiles and the dotLottie players take.
"""

from __future__ import annotations

import io
import json
import zipfile
from collections.abc import Sequence

import numpy as np

from apak_scene.atomic import write_bytes_atomic, write_text_atomic
from exporters.container import is_animated, shape_at
from exporters.raster import DEFAULT_CONTAINER_COLOR, View, make_view
from exporters.svg_animated import check_same_structure
from exporters.svg_export import open_loop, srgb_color
from solver.result.frames import ContainerShape, Frame

LOTTIE_VERSION = "5.7.4"  # the bodymovin schema version whose fields this writer uses
PIXEL_DECIMALS = 3  # vertex coordinates in pixels: a thousandth of a pixel is far below what shows


def _static(value) -> dict:
    """A property that does not animate."""
    return {"a": 0, "k": value}


def _transform_item() -> dict:
    """The identity transform that ends every shape group."""
    return {
        "ty": "tr",
        "p": _static([0, 0]),
        "a": _static([0, 0]),
        "s": _static([100, 100]),
        "r": _static(0),
        "o": _static(100),
        "sk": _static(0),
        "sa": _static(0),
    }


def _layer_transform() -> dict:
    """The identity transform of a layer: the shapes are in pixels already."""
    return {
        "o": _static(100),
        "r": _static(0),
        "p": _static([0, 0, 0]),
        "a": _static([0, 0, 0]),
        "s": _static([100, 100, 100]),
    }


def _polygon(view: View, loop) -> dict:
    """A closed straight-edged bezier shape of a loop in scene units, in pixels; no points where
    the loop encloses nothing."""
    pts = open_loop(loop)
    vertices = [] if pts is None else np.round(view.to_pixels(pts), PIXEL_DECIMALS).tolist()
    zero = [[0, 0]] * len(vertices)
    return {"c": True, "v": vertices, "i": zero, "o": zero}


def _fill(linear_rgb) -> dict:
    color = [round(float(c), 4) for c in srgb_color(linear_rgb)]
    return {"ty": "fl", "c": _static([*color, 1]), "o": _static(100), "r": 2}


def _group(name: str, shapes: list[dict], linear_rgb) -> dict:
    return {"ty": "gr", "nm": name, "it": [*shapes, _fill(linear_rgb), _transform_item()]}


def _layer(index: int, name: str, groups: list[dict], frame_count: int) -> dict:
    return {
        "ddd": 0,
        "ind": index,
        "ty": 4,
        "nm": name,
        "sr": 1,
        "ks": _layer_transform(),
        "ao": 0,
        "shapes": groups,
        "ip": 0,
        "op": frame_count,
        "st": 0,
        "bm": 0,
    }


def _animated_loop(view: View, frames: Sequence[Frame], element: int, path: int, loop: int) -> dict:
    """One loop of one element path through the frames: a hold keyframe at every frame."""
    keys = [
        {"t": k, "s": [_polygon(view, frame.elements[element].paths[path].loops[loop])], "h": 1}
        for k, frame in enumerate(frames)
    ]
    return {"ty": "sh", "nm": f"loop {loop}", "ks": {"a": 1, "k": keys}}


def _container_loops(view: View, container: ContainerShape, frames: Sequence[Frame]) -> list[dict]:
    """The container's loops as shapes: static, or for an animated container a hold keyframe at
    every frame of the loop's shape at that frame's time."""
    if not is_animated(container):
        return [
            {"ty": "sh", "nm": f"loop {k}", "ks": _static(_polygon(view, loop))}
            for k, loop in enumerate([container.outer, *container.holes])
        ]
    shapes = [shape_at(container, frame.time) for frame in frames]
    return [
        {
            "ty": "sh",
            "nm": f"loop {k}",
            "ks": {
                "a": 1,
                "k": [{"t": f, "s": [_polygon(view, [s.outer, *s.holes][k])], "h": 1} for f, s in enumerate(shapes)],
            },
        }
        for k in range(1 + len(container.holes))
    ]


def lottie_animation(
    frames: Sequence[Frame],
    container: ContainerShape,
    fps: float,
    size,
    container_color=DEFAULT_CONTAINER_COLOR,
) -> dict:
    """The frames as a Lottie document (a JSON-ready dict). `size` is the longer side in pixels
    (or a (width, height) pair), as for `rasterize_frame`."""
    check_same_structure(frames)
    if not fps > 0:
        raise ValueError(f"the frame rate must be positive, got {fps}")
    view = make_view(container, size)
    count = len(frames)
    layers = []
    for i, element in enumerate(frames[0].elements):
        groups = [
            _group(f"path {j}", [_animated_loop(view, frames, i, j, k) for k in range(len(path.loops))], path.color)
            for j, path in enumerate(element.paths)
        ]
        layers.append(_layer(0, element.name, groups[::-1], count))
    container_shapes = _container_loops(view, container, frames)
    layers = layers[::-1] + [_layer(0, "container", [_group("container", container_shapes, container_color)], count)]
    for index, layer in enumerate(layers, start=1):
        layer["ind"] = index
    return {
        "v": LOTTIE_VERSION,
        "fr": float(fps),
        "ip": 0,
        "op": count,
        "w": view.width,
        "h": view.height,
        "nm": "AnimationPak packing",
        "ddd": 0,
        "assets": [],
        "layers": layers,
    }


def write_lottie(
    frames: Sequence[Frame], container: ContainerShape, path, fps: float, size, container_color=DEFAULT_CONTAINER_COLOR
):
    """Write `lottie_animation` to `path` as compact JSON, or as a dotLottie archive where `path` ends
    in .lottie, atomically. Returns the path."""
    document = json.dumps(lottie_animation(frames, container, fps, size, container_color), separators=(",", ":"))
    if str(path).lower().endswith(".lottie"):
        return write_bytes_atomic(path, dotlottie_archive(document))
    return write_text_atomic(path, document)


# The animation's id in a dotLottie archive: its file is a/<id>.json.
DOTLOTTIE_ID = "packing"


def dotlottie_archive(document: str, animation_id: str = DOTLOTTIE_ID) -> bytes:
    """A dotLottie v2 archive holding one Lottie document: manifest.json and a/<id>.json."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        generator = f"AnimationPak {version('animationpak')}"
    except PackageNotFoundError:
        generator = "AnimationPak"
    manifest = {"version": "2", "generator": generator, "animations": [{"id": animation_id}]}
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("manifest.json", json.dumps(manifest, indent=2))
        archive.writestr(f"a/{animation_id}.json", document)
    return buffer.getvalue()
