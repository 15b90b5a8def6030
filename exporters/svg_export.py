"""Frames as SVG files: the packed artwork as vectors, one file per frame.

Each element becomes a `<g>` of its paths, in paint order, every path one
`<path d="M ... Z ..." fill="#rrggbb" fill-rule="evenodd"/>` whose subpaths are its loops;
the container is the first path, drawn as the background with its holes. Scene y is up and
SVG's is down, so y is negated and the viewBox is the container's bounds in that flipped
frame. Colours are linear RGB in the frames and sRGB in the file.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence
from xml.sax.saxutils import escape

import numpy as np

from solver.frames import ContainerShape, Frame
from apak_scene.atomic import write_bytes_atomic
from exporters.images import ensure_folder, frame_name
from exporters.raster import DEFAULT_CONTAINER_COLOR, linear_to_srgb

DIGITS = 6


def _num(v: float) -> str:
    s = f"{float(v):.{DIGITS}g}"
    return "0" if s == "-0" else s


def hex_color(linear_rgb) -> str:
    """Linear RGB in [0, 1] as an sRGB '#rrggbb'."""
    c = np.round(linear_to_srgb(np.asarray(linear_rgb, dtype=np.float64)[:3]) * 255.0).astype(int)
    return "#{:02x}{:02x}{:02x}".format(*c)


def path_data(loops: Sequence[np.ndarray]) -> str:
    """SVG path data of closed loops in scene coordinates (y flipped): 'M x y L x y ... Z' per loop."""
    parts = []
    for loop in loops:
        pts = np.asarray(loop, dtype=np.float64).reshape(-1, 2)
        if len(pts) >= 2 and np.array_equal(pts[0], pts[-1]):
            pts = pts[:-1]
        if len(pts) < 3:
            continue
        coords = [f"{_num(x)} {_num(-y)}" for x, y in pts]
        parts.append("M " + coords[0] + " L " + " ".join(coords[1:]) + " Z")
    return " ".join(parts)


def frame_to_svg(
    frame: Frame,
    container: ContainerShape,
    container_color=DEFAULT_CONTAINER_COLOR,
    size_px: int | None = None,
    margin: float = 0.0,
) -> str:
    """One frame as an SVG document. The viewBox is the container's bounding box (plus
    `margin`, a fraction of its larger extent); `size_px` sets the width and height
    attributes of the longer side, aspect preserved (no size attributes by default)."""
    lo, hi = (np.asarray(b, dtype=np.float64) for b in container.bounds)
    ext = hi - lo
    pad = margin * float(ext.max())
    vx, vy = lo[0] - pad, -hi[1] - pad
    vw, vh = ext[0] + 2 * pad, ext[1] + 2 * pad
    size_attr = ""
    if size_px is not None:
        k = float(size_px) / max(vw, vh)
        size_attr = f' width="{_num(vw * k)}" height="{_num(vh * k)}"'
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" version="1.1" '
        f'viewBox="{_num(vx)} {_num(vy)} {_num(vw)} {_num(vh)}"{size_attr}>',
        f"<title>frame {frame.index} (t = {_num(frame.time)})</title>",
        f'<path id="container" d="{path_data([container.outer, *container.holes])}" '
        f'fill="{hex_color(container_color)}" fill-rule="evenodd"/>',
    ]
    for i, element in enumerate(frame.elements):
        # Element names need not be valid or unique XML ids; the name goes in a <title>.
        lines.append(f'<g id="element{i}"><title>{escape(element.name)}</title>')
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
