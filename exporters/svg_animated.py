"""The whole animation as one self-contained SVG: the element paths animate by SMIL.

The document is the static SVG writer's (`svg_export`) frame 0, same viewBox, container path,
element groups and path conventions, with one `<animate attributeName="d" calcMode="discrete">`
inside every element path whose `values` are that path's data at each frame, and inside the
container path too when the container is animated. A discrete
animation gives each of its n values an equal 1/n of `dur`, so with `dur` = frames / fps every
frame shows for one frame period, as in the GIF; `repeatCount="indefinite"` then starts over at
frame 0 right after the last frame, which is how a looping packing is meant to play (its frame
times leave out t = 1, the first frame again).

Browsers animate `d` by SMIL (Chromium, Firefox, Safari); a viewer without SMIL shows the static
frame 0 that the `d` attributes hold.
"""

from __future__ import annotations

from collections.abc import Sequence

from apak_scene.atomic import write_text_atomic
from exporters.container import is_animated
from exporters.raster import DEFAULT_CONTAINER_COLOR
from exporters.svg_export import (
    container_path_data,
    element_group_start,
    hex_color,
    path_data,
    svg_document_start,
    svg_number,
)
from solver.result.frames import ContainerShape, Frame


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
) -> str:
    """The frames as one SVG document whose element paths step through the frames at `fps`."""
    check_same_structure(frames)
    if not fps > 0:
        raise ValueError(f"the frame rate must be positive, got {fps}")
    duration = svg_number(len(frames) / float(fps))
    moving = ""
    if is_animated(container):
        values = [container_path_data(container, frame.time) for frame in frames]
        moving = _discrete_animation(values, duration)
    lines = svg_document_start(
        container,
        f"{len(frames)} frames at {svg_number(fps)} fps",
        container_color,
        size_px,
        time=frames[0].time,
        container_animation=moving,
    )
    first = frames[0]
    for i, element in enumerate(first.elements):
        lines.append(element_group_start(i, element.name))
        for j, path in enumerate(element.paths):
            values = [path_data(frame.elements[i].paths[j].loops) for frame in frames]
            if not any(values):
                continue  # a path that encloses nothing in any frame draws nothing
            lines.append(
                f'<path d="{values[0]}" fill="{hex_color(path.color)}" fill-rule="evenodd">'
                f"{_discrete_animation(values, duration)}</path>"
            )
        lines.append("</g>")
    lines.append("</svg>")
    return "\n".join(lines) + "\n"


def _discrete_animation(values: Sequence[str], duration: str) -> str:
    """The `<animate>` of a path's `d` stepping through `values`, one a frame, looping."""
    return (
        f'<animate attributeName="d" values="{";".join(values)}" dur="{duration}s" '
        f'repeatCount="indefinite" calcMode="discrete"/>'
    )


def write_animated_svg(
    frames: Sequence[Frame],
    container: ContainerShape,
    path,
    fps: float,
    size: int | None = None,
    container_color=DEFAULT_CONTAINER_COLOR,
):
    """Write `animated_svg` to `path` atomically; `size` is the longer side in pixels. Returns the path."""
    return write_text_atomic(path, animated_svg(frames, container, fps, size, container_color))
