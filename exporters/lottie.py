"""The whole animation as a Lottie (bodymovin) JSON file, for motion-design tools and players.

The picture is the PNG frames' (`raster.rasterize_frame`): the same view (`raster.make_view`,
the container's bounding box plus its margin, the longer side `size` pixels, y flipped to
Lottie's y-down), the container filled behind (an animated container's loops keyframed like the
elements' below), each element's paths filled even-odd on top in paint order. Lottie draws its
first layer on top and, inside a layer, its first shape on top, so layers and groups are listed
in reverse paint order: the container's layer comes last.

Shape layers only. Every element is one shape layer; an element of one path holds its loops
(one `sh` shape each) and their fill (sRGB 0..1, `r: 2` even-odd: the fill rule applies to the
loops together, so holes stay open) directly, and an element of several paths one group per
path, each ending with the transform `tr` every group must end with. Each loop, a polygon in the
frames, is written as cubic bezier segments (`exporters.bezier_fit`): breakpoints at the same
vertices at every key, so a player interpolating keys linearly in v, i and o keeps one topology,
every polygon vertex within the fit's share of the tolerance (FIT_SHARE of what the rounding
leaves) of the curve at every key and hence at every frame between; a polygon whose fit is not
shorter is written as it is, its tangents zero. Coordinates are integers: units of a grid
(`grid_step`: 1, 2 or 5 times a power of ten pixels, the coarsest whose rounding spends at most
ROUNDING_SHARE of the tolerance), counted from the layer's origin (the least of its rounded
vertices), which the layer's transform undoes: scale 100 * step percent, position the origin in
pixels. So a vertex takes a few digits and no decimal point. A curve's vertices and absolute
control points are rounded to the same grid, so rounding moves no point of it by more than it
moves a vertex.

The vertices are keyed at the element's slice times (fractional key times "t", to a thousandth
of a frame), where `exporters.key_reduction.knot_keys` keeps them, and eased linearly between
keys, so the player's frame k is the packing's frame k within the tolerance (default 0.01 % of
the container's diagonal): the grid's rounding spends at most half of it, the key reduction and
the curve fit share the rest. The animation runs from `ip` = 0 to `op` = the frame count at the
scene's frame rate, with a marker "loop" spanning it; a looping packing keys frame 0 again at
`op`, so that its last frame plays into its first (its frame times leave out t = 1, frame 0
again), and a player's loop goes on from there. A loop that never moves is not keyed.

A path ending in .lottie gets a dotLottie (version 2) archive instead: a zip of `manifest.json`,
which names the one animation, and the animation itself under `a/`, deflated: the container that
LottieFiles and the dotLottie players take.
"""

from __future__ import annotations

import io
import json
import math
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from apak_scene.atomic import write_bytes_atomic, write_text_atomic
from exporters.bezier_fit import fit_loop
from exporters.container import is_animated, shape_at
from exporters.key_reduction import (
    MAX_DECIMALS,
    element_frame_from_points,
    element_track,
    knot_keys,
    loops_track,
    played_knots,
    reduce_keys,
    resolve_tolerance,
)
from exporters.raster import DEFAULT_CONTAINER_COLOR, View, make_view
from exporters.svg_animated import check_same_structure
from exporters.svg_export import open_loop, srgb_color
from solver.result.frames import ContainerShape, Frame

LOTTIE_VERSION = "5.7.4"  # the bodymovin schema version whose fields this writer uses
LOOP_MARKER = "loop"  # the marker spanning the whole animation, which players can loop by name
# Decimals of a frame a key time takes: a slice time between frames, to a thousandth of a frame.
KEY_TIME_DECIMALS = 3
# The share of the tolerance (less the rounding's) that fitting curves to the polygons may spend;
# the key reduction gets the rest. On a packing's frames, linear between slice times, the keys are
# the slice times whatever their share, so the fit gets most.
FIT_SHARE = 0.9
# The most of the tolerance that rounding the coordinates to the grid may spend.
ROUNDING_SHARE = 0.5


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


def _layer_transform(origin, step: float) -> dict:
    """A layer's transform from its grid units to pixels: scaled by the grid step (in percent),
    moved to the layer's origin (grid units), so pixel = (origin + unit) * step."""
    scale = _short(100.0 * step)
    return {
        "o": _static(100),
        "r": _static(0),
        "p": _static([*(_short(int(c) * step) for c in origin), 0]),
        "a": _static([0, 0, 0]),
        "s": _static([scale, scale, 100]),
    }


def _short(value: float):
    """A grid multiple as JSON writes it shortest: an int where whole, else the float of its
    decimals (the grid steps are 1, 2 or 5 times a power of ten, so twelve places hold them)."""
    rounded = round(float(value), 12)
    return int(rounded) if rounded == int(rounded) else rounded


def grid_step(tolerance_px: float) -> float:
    """The coarsest grid of 1, 2 or 5 times a power of ten pixels whose rounding moves a 2D point
    (by step / sqrt 2 at most) by at most ROUNDING_SHARE of `tolerance_px`; never finer than
    10^-MAX_DECIMALS px (a tolerance of 0 gets that), as the SVG's decimals."""
    if not tolerance_px > 0.0:
        return 10.0**-MAX_DECIMALS
    limit = ROUNDING_SHARE * tolerance_px * math.sqrt(2.0)
    power = 10.0 ** math.floor(math.log10(limit))
    step = max(m * power for m in (1.0, 2.0, 5.0) if m * power <= limit * (1.0 + 1e-12))
    return max(step, 10.0**-MAX_DECIMALS)


def _on_grid(points_px: np.ndarray, step: float) -> np.ndarray:
    """Pixel coordinates as integer grid units of `step` px, rounded."""
    return np.rint(np.asarray(points_px, dtype=np.float64) / step).astype(np.int64)


def _polygon(points_px: np.ndarray, step: float, origin: np.ndarray) -> dict:
    """A closed straight-edged bezier shape through pixel points, in grid units from the layer's
    origin (an empty one where the loop encloses nothing)."""
    grid = _on_grid(points_px, step).reshape(-1, 2) - origin
    zero = [[0, 0]] * len(grid)
    return {"c": True, "v": grid.tolist(), "i": zero, "o": zero}


def _bezier(vertices, in_tangents, out_tangents, step: float, origin: np.ndarray) -> dict:
    """A closed bezier shape, its vertices and its absolute control points rounded to the grid
    (so that rounding moves no point of a curve by more than it moves a control point), the
    vertices from the layer's origin, the tangents relative to their vertex, as Lottie has them."""
    grid = _on_grid(vertices, step)
    ins = _on_grid(vertices + in_tangents, step) - grid
    outs = _on_grid(vertices + out_tangents, step) - grid
    return {"c": True, "v": (grid - origin).tolist(), "i": ins.tolist(), "o": outs.tolist()}


def _json_chars(values: np.ndarray) -> int:
    """How many characters compact JSON takes for an int array of points (N, 2), brackets and all."""
    values = np.asarray(values, dtype=np.int64).reshape(-1)
    digits = np.floor(np.log10(np.maximum(np.abs(values), 1))).astype(np.int64) + 1
    points = len(values) // 2
    return int(digits.sum() + (values < 0).sum()) + 4 * points + max(points - 1, 0) + 2


def _fill(linear_rgb) -> dict:
    color = [round(float(c), 4) for c in srgb_color(linear_rgb)]
    return {"ty": "fl", "c": _static([*color, 1]), "o": _static(100), "r": 2}


def _group(name: str, shapes: list[dict], linear_rgb) -> dict:
    return {"ty": "gr", "nm": name, "it": [*shapes, _fill(linear_rgb), _transform_item()]}


def _filled_shapes(paths: list[tuple[str, list[dict], object]]) -> list[dict]:
    """A layer's shapes from its filled paths (name, loop shapes, colour), in paint order. One path
    needs no group: its loops and fill sit in the layer itself, as a group's would. Several get a
    group each, listed in reverse paint order, since Lottie draws its first shape on top."""
    if len(paths) == 1:
        _name, shapes, color = paths[0]
        return [*shapes, _fill(color)]
    return [_group(name, shapes, color) for name, shapes, color in paths][::-1]


def _layer(index: int, name: str, shapes: list[dict], frame_count: int, origin, step: float) -> dict:
    return {
        "ddd": 0,
        "ind": index,
        "ty": 4,
        "nm": name,
        "sr": 1,
        "ks": _layer_transform(origin, step),
        "ao": 0,
        "shapes": shapes,
        "ip": 0,
        "op": frame_count,
        "st": 0,
        "bm": 0,
    }


# Linear easing between two keyframes: the out handle at (0, 0), the in handle at (1, 1).
LINEAR_OUT = {"x": 0, "y": 0}
LINEAR_IN = {"x": 1, "y": 1}


@dataclass(frozen=True)
class _Keying:
    """How the shapes are keyed: pixel rounding, the tolerance the reduction may spend, and the
    played sequence (the frames, then for a loop frame 0 again at the out point)."""

    view: View
    step: float  # pixels: the grid the coordinates are rounded to, one unit of the layers' shapes
    reduction: float  # scene units
    loop: bool
    fit: float = 0.0  # pixels: how far a fitted curve may stray from a vertex of its key's polyline


def _loop_pixels(keying: _Keying, loop) -> np.ndarray:
    """A loop's distinct points in pixels, unrounded ((0, 2) where it encloses nothing)."""
    pts = open_loop(loop)
    if pts is None:
        return np.zeros((0, 2))
    return keying.view.to_pixels(pts)


def _origin(keying: _Keying, points_px: np.ndarray) -> np.ndarray:
    """A layer's origin in grid units: the lowest of its points' rounded coordinates, so that every
    vertex of the layer is written as a small, non-negative number of units."""
    pts = np.asarray(points_px, dtype=np.float64).reshape(-1, 2)
    if not len(pts):
        return np.zeros(2, dtype=np.int64)
    return _on_grid(pts, keying.step).min(axis=0)


def _loop_shapes(keying: _Keying, per_key: list[np.ndarray], origin: np.ndarray) -> list[dict]:
    """One loop's shape at each key: cubic bezier segments fitted with the same breakpoints at
    every key (`exporters.bezier_fit`), or the polygon itself where that is not shorter."""
    polygons = [_polygon(points, keying.step, origin) for points in per_key]
    sizes = {len(points) for points in per_key}
    if keying.fit <= 0.0 or len(sizes) != 1 or sizes.pop() < 4:
        return polygons
    fitted = fit_loop(np.stack(per_key), keying.fit)
    if len(fitted.breakpoints) == len(per_key[0]):
        return polygons
    curves = [
        _bezier(fitted.vertices[k], fitted.in_tangents[k], fitted.out_tangents[k], keying.step, origin)
        for k in range(len(per_key))
    ]
    # Fall back to the polygon where fitting does not pay.
    polygon_chars = sum(3 * _json_chars(p["v"]) for p in polygons)  # its tangents, zeros, are no shorter
    if sum(_json_chars(c["v"]) + _json_chars(c["i"]) + _json_chars(c["o"]) for c in curves) >= polygon_chars:
        return polygons
    return curves


def _played(keying: _Keying, per_frame: list) -> list:
    """The sequence a player interpolates: the frames' values, and for a loop the first frame's
    again at the out point, so that the last frame plays into the first."""
    return [*per_frame, per_frame[0]] if keying.loop and len(per_frame) > 0 else list(per_frame)


def _key_time(position: float):
    """A key's frame position as JSON writes it: an int on a frame, else its KEY_TIME_DECIMALS."""
    rounded = round(float(position), KEY_TIME_DECIMALS)
    return int(rounded) if rounded == int(rounded) else rounded


def _animated_loops(keying: _Keying, per_key_loops: list[list], keys, origin: np.ndarray) -> list[dict]:
    """One `sh` per loop of a path, its pixel points per_key_loops[i] at frame position keys[i]
    (linear between them), in grid units from `origin`; static where one key is left."""
    shapes = []
    for k in range(len(per_key_loops[0])):
        polygons = _loop_shapes(keying, [loops[k] for loops in per_key_loops], origin)
        if all(p == polygons[0] for p in polygons[1:]):  # a loop that never moves needs no keys
            shapes.append({"ty": "sh", "nm": f"loop {k}", "ks": _static(polygons[0])})
            continue
        frames = [{"t": _key_time(f), "s": [p], "o": LINEAR_OUT, "i": LINEAR_IN} for f, p in zip(keys, polygons)]
        del frames[-1]["o"], frames[-1]["i"]  # the last keyframe leads nowhere
        shapes.append({"ty": "sh", "nm": f"loop {k}", "ks": {"a": 1, "k": frames}})
    return shapes


def _element_layer_shapes(keying: _Keying, frames: Sequence[Frame], element: int, key_times):
    """An element's layer shapes and its origin (grid units)."""
    per_frame = _played(keying, [frame.elements[element] for frame in frames])
    knots = played_knots(key_times, [f.time for f in frames], len(per_frame), keying.loop, KEY_TIME_DECIMALS)
    positions, points = knot_keys(element_track(per_frame), keying.reduction, knots)
    keyed = [element_frame_from_points(per_frame[0], p) for p in points]
    loops = [
        [[_loop_pixels(keying, loop) for loop in e.paths[j].loops] for e in keyed]
        for j in range(len(per_frame[0].paths))
    ]
    origin = _origin(
        keying, np.concatenate([pts for path in loops for key in path for pts in key] or [np.zeros((0, 2))])
    )
    paths = [
        (f"path {j}", _animated_loops(keying, loops[j], positions, origin), path.color)
        for j, path in enumerate(per_frame[0].paths)
    ]
    return _filled_shapes(paths), origin


def _container_layer_shapes(keying: _Keying, container: ContainerShape, frames: Sequence[Frame], color):
    """The container's loops, static, or for an animated container keyed over the frames like an
    element; and the layer's origin (grid units)."""
    if not is_animated(container):
        loops = [_loop_pixels(keying, loop) for loop in [container.outer, *container.holes]]
        origin = _origin(keying, np.concatenate(loops))
        shapes = [
            {"ty": "sh", "nm": f"loop {k}", "ks": _static(_loop_shapes(keying, [pts], origin)[0])}
            for k, pts in enumerate(loops)
        ]
    else:
        per_frame = _played(keying, [[s.outer, *s.holes] for s in (shape_at(container, f.time) for f in frames)])
        keys = reduce_keys(loops_track(per_frame), keying.reduction)
        loops = [[_loop_pixels(keying, loop) for loop in per_frame[int(f)]] for f in keys]
        origin = _origin(keying, np.concatenate([pts for key in loops for pts in key]))
        shapes = _animated_loops(keying, loops, keys, origin)
    return _filled_shapes([("container", shapes, color)]), origin


def lottie_animation(
    frames: Sequence[Frame],
    container: ContainerShape,
    fps: float,
    size,
    container_color=DEFAULT_CONTAINER_COLOR,
    *,
    tolerance: float | None = None,
    loop: bool = False,
    key_times=None,
) -> dict:
    """The frames as a Lottie document (a JSON-ready dict). `size` is the longer side in pixels
    (or a (width, height) pair), as for `rasterize_frame`. `tolerance` (scene units; default
    `default_tolerance`, 0 keeps every frame) bounds how far any played frame strays from the
    frames; `loop` plays the last frame into the first. `key_times` (one list per element, or
    None) are the animation times where each element's motion may turn between frames (its slice
    times, `read_packed_stage`'s info["key_times"]): its keys sit there, fitted to the frames, so
    that a few keys reproduce frames that are linear between them."""
    check_same_structure(frames)
    if not fps > 0:
        raise ValueError(f"the frame rate must be positive, got {fps}")
    view = make_view(container, size)
    scene_tolerance = resolve_tolerance(tolerance, container)
    step = grid_step(scene_tolerance * view.scale)
    # Rounding spends at most ROUNDING_SHARE of the tolerance; the key reduction and the curve fit
    # share the rest, FIT_SHARE of it the fit's: the three errors add up to the tolerance at most.
    rest = max(scene_tolerance - step / math.sqrt(2.0) / view.scale, 0.0) if scene_tolerance else 0.0
    keying = _Keying(
        view=view,
        step=step,
        reduction=rest * (1.0 - FIT_SHARE),
        loop=bool(loop),
        fit=rest * FIT_SHARE * view.scale,
    )
    count = len(frames)
    layers = []
    for i, element in enumerate(frames[0].elements):
        shapes, origin = _element_layer_shapes(keying, frames, i, None if key_times is None else key_times[i])
        layers.append(_layer(0, element.name, shapes, count, origin, step))
    container_shapes, container_origin = _container_layer_shapes(keying, container, frames, container_color)
    layers = layers[::-1] + [_layer(0, "container", container_shapes, count, container_origin, step)]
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
        "markers": [{"tm": 0, "cm": LOOP_MARKER, "dr": count}],
        "layers": layers,
    }


def write_lottie(
    frames: Sequence[Frame],
    container: ContainerShape,
    path,
    fps: float,
    size,
    container_color=DEFAULT_CONTAINER_COLOR,
    *,
    tolerance: float | None = None,
    loop: bool = False,
    key_times=None,
):
    """Write `lottie_animation` to `path` as compact JSON, or as a dotLottie archive where `path` ends
    in .lottie, atomically. Returns the path."""
    animation = lottie_animation(
        frames, container, fps, size, container_color, tolerance=tolerance, loop=loop, key_times=key_times
    )
    document = json.dumps(animation, separators=(",", ":"))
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
