"""Frames as SVG files: the packed artwork as vectors, one file per frame.

Each element becomes a `<g>` of its paths, in paint order, every path one
`<path d="M ... Z ..." fill="#rrggbb" fill-rule="evenodd"/>` whose subpaths are its loops;
the container (at the frame's time, when it is animated) is the first path, drawn as the
background with its holes. Scene y is up and SVG's is down, so y is negated and the viewBox is
the container's bounds (over every time) in that flipped frame. Colours are linear RGB in the frames and sRGB
in the file.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from xml.sax.saxutils import escape

import numpy as np

from apak_scene.atomic import write_bytes_atomic
from exporters.container import shape_at
from exporters.images import ensure_folder, frame_name
from exporters.raster import DEFAULT_CONTAINER_COLOR, linear_to_srgb
from solver.result.frames import ContainerShape, Frame

DIGITS = 6


def svg_number(v: float) -> str:
    """A number as written in SVG: six significant digits, no negative zero."""
    s = f"{float(v):.{DIGITS}g}"
    return "0" if s == "-0" else s


def srgb_color(linear_rgb) -> np.ndarray:
    """Linear RGB in [0, 1] as sRGB in [0, 1], quantised to 8 bits as every written colour is, so
    that the SVG, Lottie and PNG outputs of one colour agree exactly."""
    return np.round(linear_to_srgb(np.asarray(linear_rgb, dtype=np.float64)[:3]) * 255.0) / 255.0


def hex_color(linear_rgb) -> str:
    """Linear RGB in [0, 1] as an sRGB '#rrggbb'."""
    c = np.round(srgb_color(linear_rgb) * 255.0).astype(int)
    return "#{:02x}{:02x}{:02x}".format(*c)


def open_loop(loop) -> np.ndarray | None:
    """A closed loop's distinct points, (N, 2) without a repeated closing point; None when fewer
    than three are left, which enclose nothing."""
    pts = np.asarray(loop, dtype=np.float64).reshape(-1, 2)
    if len(pts) >= 2 and np.array_equal(pts[0], pts[-1]):
        pts = pts[:-1]
    return pts if len(pts) >= 3 else None


def path_data(loops: Sequence[np.ndarray]) -> str:
    """SVG path data of closed loops in scene coordinates (y flipped): 'M x y L x y ... Z' per loop."""
    parts = []
    for loop in loops:
        pts = open_loop(loop)
        if pts is None:
            continue
        coords = [f"{svg_number(x)} {svg_number(-y)}" for x, y in pts]
        parts.append("M " + coords[0] + " L " + " ".join(coords[1:]) + " Z")
    return " ".join(parts)


def svg_document_start(
    container: ContainerShape,
    title: str,
    container_color=DEFAULT_CONTAINER_COLOR,
    size_px: int | None = None,
    margin: float = 0.0,
    time: float = 0.0,
    container_animation: str = "",
) -> list[str]:
    """The opening lines of an SVG document of the container: the root element, its title and
    the container path at loop time `time`, which is painted first as the background. The viewBox
    is the container's bounding box (plus `margin`, a fraction of its larger extent; an animated
    container's box over every time); `size_px` sets the width and height attributes of the
    longer side, aspect preserved (no size attributes by default). `container_animation`, an
    SVG animation element, goes inside the container path."""
    lo, hi = (np.asarray(b, dtype=np.float64) for b in container.bounds)
    ext = hi - lo
    pad = margin * float(ext.max())
    vx, vy = lo[0] - pad, -hi[1] - pad
    vw, vh = ext[0] + 2 * pad, ext[1] + 2 * pad
    size_attr = ""
    if size_px is not None:
        k = float(size_px) / max(vw, vh)
        size_attr = f' width="{svg_number(vw * k)}" height="{svg_number(vh * k)}"'
    return [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" version="1.1" '
        f'viewBox="{svg_number(vx)} {svg_number(vy)} {svg_number(vw)} {svg_number(vh)}"{size_attr}>',
        f"<title>{escape(title)}</title>",
        f'<path id="container" d="{container_path_data(container, time)}" '
        f'fill="{hex_color(container_color)}" fill-rule="evenodd"'
        + (f">{container_animation}</path>" if container_animation else "/>"),
    ]


def container_path_data(container: ContainerShape, time: float) -> str:
    """SVG path data of the container at loop time `time`, its outer loop and holes."""
    shape = shape_at(container, time)
    return path_data([shape.outer, *shape.holes])


def element_group_start(index: int, name: str) -> str:
    """The opening `<g>` of the element at `index`. Element names need not be valid or unique XML
    ids, so the id is the index and the name goes in a <title>."""
    return f'<g id="element{index}"><title>{escape(name)}</title>'


def frame_to_svg(
    frame: Frame,
    container: ContainerShape,
    container_color=DEFAULT_CONTAINER_COLOR,
    size_px: int | None = None,
    margin: float = 0.0,
) -> str:
    """One frame as an SVG document (see `svg_document_start` for the view and size)."""
    lines = svg_document_start(
        container,
        f"frame {frame.index} (t = {svg_number(frame.time)})",
        container_color,
        size_px,
        margin,
        time=frame.time,
    )
    for i, element in enumerate(frame.elements):
        lines.append(element_group_start(i, element.name))
        for path in element.paths:
            d = path_data(path.loops)
            if d:
                lines.append(f'<path d="{d}" fill="{hex_color(path.color)}" fill-rule="evenodd"/>')
        lines.append("</g>")
    lines.append("</svg>")
    return "\n".join(lines) + "\n"


def write_svg_sequence(
    frames: Sequence[Frame],
    container: ContainerShape,
    folder,
    container_color=DEFAULT_CONTAINER_COLOR,
    size_px: int | None = None,
    prefix: str = "frame_",
) -> list[Path]:
    """Write `folder/frame_0000.svg`, ... one per frame, atomically. Returns the paths."""
    out_dir = ensure_folder(folder)
    paths = []
    for i, frame in enumerate(frames):
        text = frame_to_svg(frame, container, container_color=container_color, size_px=size_px)
        paths.append(write_bytes_atomic(out_dir / frame_name(i, "svg", prefix), text.encode("utf-8")))
    return paths
