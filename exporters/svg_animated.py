"""The whole animation as one self-contained SVG: the element paths animate by SMIL.

The document is the static SVG writer's (`svg_export`) frame 0, same viewBox, container path,
element groups and path conventions, with one `<animate attributeName="d" calcMode="linear">`
inside every element path that moves, and inside the container path too when the container is
animated. Its `values` are the path's data at the keys `exporters.key_reduction.knot_keys`
keeps, at the element's slice times (one key set per element, so its paths stay in step), and
its `keyTimes` their times, frame position p at p / frames of `dur` = frames / fps: between keys
the browser interpolates
the points linearly, so the picture at time k / fps is frame k within the tolerance (default
0.01 % of the container's diagonal), coordinates rounded to the fewest decimals that spend at
most half of it. The played sequence ends at `dur` with frame 0 again for a looping packing, so
that `repeatCount="indefinite"` plays the last frame into the first (its frame times leave out
t = 1, the first frame again), or with the last frame held for one frame period otherwise.

Browsers animate `d` by SMIL (Chromium, Firefox, Safari) where every value has the same
commands, which one loop structure for all frames gives; a viewer without SMIL shows the static
frame 0 that the `d` attributes hold.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from apak_scene.atomic import write_text_atomic
from exporters.container import is_animated, shape_at
from exporters.key_reduction import (
    element_frame_from_points,
    element_track,
    knot_keys,
    loops_track,
    played_knots,
    reduce_keys,
    resolve_tolerance,
    rounding_decimals,
    rounding_error,
)
from exporters.raster import DEFAULT_CONTAINER_COLOR
from exporters.svg_export import (
    element_group_start,
    hex_color,
    open_loop,
    svg_document_start,
    svg_number,
)
from solver.result.frames import ContainerShape, Frame

# Decimals of scene units the coordinates may take: enough for a tolerance of a billionth of a unit.
MAX_SCENE_DECIMALS = 9
# Significant digits of a key time: distinct times for any frame count below a million.
KEY_TIME_DIGITS = 8
# Decimals of a frame a slice time's key takes before it becomes a fraction of `dur`.
KNOT_DECIMALS = 4


def check_same_structure(frames: Sequence[Frame]) -> None:
    """Every frame must have the elements, paths and loops of the first: one animated path follows
    one path of the packing through time. Frames cut from one packing always do."""
    if not frames:
        raise ValueError("an animation needs at least one frame")

    def structure(frame: Frame) -> list[list[int]]:
        return [[len(p.loops) for p in e.paths] for e in frame.elements]

    first = structure(frames[0])
    for frame in frames[1:]:
        if structure(frame) != first:
            raise ValueError(f"frame {frame.index} has other elements, paths or loops than frame {frames[0].index}")


def animated_svg(
    frames: Sequence[Frame],
    container: ContainerShape,
    fps: float,
    size_px: int | None = None,
    container_color=DEFAULT_CONTAINER_COLOR,
    *,
    tolerance: float | None = None,
    loop: bool = False,
    key_times=None,
) -> str:
    """The frames as one SVG document whose element paths play through the frames at `fps`.
    `tolerance` (scene units; default `default_tolerance`, 0 keeps every frame, its numbers as
    the static writer's) bounds how far any frame played strays from the frames; `loop` plays
    the last frame into the first; `key_times` (one list per element, or None: its slice times)
    puts an element's keys where its motion turns between frames, as for the Lottie."""
    check_same_structure(frames)
    if not fps > 0:
        raise ValueError(f"the frame rate must be positive, got {fps}")
    scene_tolerance = resolve_tolerance(tolerance, container)
    if scene_tolerance:
        decimals = rounding_decimals(scene_tolerance, MAX_SCENE_DECIMALS)
        reduction = max(scene_tolerance - rounding_error(decimals), 0.0)

        def number(v: float) -> str:
            return _fixed(v, decimals)
    else:
        number, reduction = svg_number, 0.0
    count = len(frames)
    times = [frame.time for frame in frames]
    duration = svg_number(count / float(fps))

    def played(per_frame: list) -> list:
        # A loop ends on its first frame again, otherwise the last frame holds for its period.
        return [*per_frame, per_frame[0] if loop else per_frame[-1]]

    def animation(per_key_loops: list[list], keys: np.ndarray) -> str:
        values = [_path_data(per_key_loops[0], loops, number) for loops in per_key_loops]
        if len(set(values)) == 1:
            return ""  # a path that never moves needs no animation
        fractions = ";".join(f"{k / count:.{KEY_TIME_DIGITS}g}" for k in keys)
        return (
            f'<animate attributeName="d" values="{";".join(values)}" keyTimes="{fractions}" '
            f'dur="{duration}s" repeatCount="indefinite" calcMode="linear"/>'
        )

    moving = ""
    if is_animated(container):
        shapes = played([shape_at(container, frame.time) for frame in frames])
        per_frame = [[s.outer, *s.holes] for s in shapes]
        keys = reduce_keys(loops_track(per_frame), reduction)
        moving = animation([per_frame[int(k)] for k in keys], keys)
    lines = svg_document_start(
        container,
        f"{count} frames at {svg_number(fps)} fps",
        container_color,
        size_px,
        time=frames[0].time,
        container_animation=moving,
    )
    for i, element in enumerate(frames[0].elements):
        lines.append(element_group_start(i, element.name))
        per_frame = played([frame.elements[i] for frame in frames])
        knots = played_knots(None if key_times is None else key_times[i], times, len(per_frame), loop, KNOT_DECIMALS)
        keys, points = knot_keys(element_track(per_frame), reduction, knots)
        keyed = [element_frame_from_points(per_frame[0], p) for p in points]
        for j, path in enumerate(element.paths):
            per_key_loops = [e.paths[j].loops for e in keyed]
            first = _path_data(per_key_loops[0], per_key_loops[0], number)
            if not first:
                continue  # a path that encloses nothing draws nothing
            lines.append(
                f'<path d="{first}" fill="{hex_color(path.color)}" fill-rule="evenodd">'
                f"{animation(per_key_loops, keys)}</path>"
            )
        lines.append("</g>")
    lines.append("</svg>")
    return "\n".join(lines) + "\n"


def _fixed(v: float, decimals: int) -> str:
    """`v` rounded to `decimals` places, without trailing zeros or a negative zero."""
    text = f"{float(v):.{decimals}f}"
    if "." in text:
        text = text.rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def _path_data(first_loops: Sequence[np.ndarray], loops: Sequence[np.ndarray], number) -> str:
    """SVG path data of `loops` (y flipped) with the commands of `first_loops`: a loop the first
    frame leaves out (it encloses nothing there) is left out at every frame, and a closing point
    repeated there is dropped at every frame, so that every value of an animation has the same
    commands, which SMIL needs to interpolate them."""
    parts = []
    for first, loop in zip(first_loops, loops):
        kept = open_loop(first)
        if kept is None:
            continue
        pts = np.asarray(loop, dtype=np.float64).reshape(-1, 2)[: len(kept)]
        coords = [f"{number(x)} {number(-y)}" for x, y in pts]
        parts.append("M " + coords[0] + " L " + " ".join(coords[1:]) + " Z")
    return " ".join(parts)


def write_animated_svg(
    frames: Sequence[Frame],
    container: ContainerShape,
    path,
    fps: float,
    size: int | None = None,
    container_color=DEFAULT_CONTAINER_COLOR,
    *,
    tolerance: float | None = None,
    loop: bool = False,
    key_times=None,
):
    """Write `animated_svg` to `path` atomically; `size` is the longer side in pixels. Returns the path."""
    document = animated_svg(
        frames, container, fps, size, container_color, tolerance=tolerance, loop=loop, key_times=key_times
    )
    return write_text_atomic(path, document)
