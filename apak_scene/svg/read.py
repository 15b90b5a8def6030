"""The entry points: an element's artwork, or a container outline, from an SVG file.

Output frame: the root viewport's user units (CSS px after the viewBox mapping), with y
flipped to point up: y_out = viewport_height - y_svg (or -y_svg when the file gives no
viewport size), so the drawing sits in [0, width] x [0, height] the right way up.

Flattening tolerance: curves (Béziers, arcs) become polylines whose maximum deviation from
the true curve (the chord error) is at most `tolerance`, measured in the output units above.
The default, `tolerance=None`, is 0.002 times the larger side of the drawing's bounding box
(the box of all filled shapes' transformed control points).
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass

import numpy as np
import shapely

from ..errors import SceneError
from ..names import unique_name
from ..polygon import polygon_parts
from ..scene import Container, Element, PathKey, VectorPath
from .document import parse_svg_xml
from .fill import fill_region, oriented_rings, region_loops
from .flatten import clean_loop, control_points, flatten
from .walk import Shape, filled_shapes

DEFAULT_RELATIVE_TOLERANCE = 0.002  # of the drawing's larger bounding-box side
MAX_COORDINATE = 1e9  # coordinates beyond this, after transforms, are refused
_MAX_POINTS = 2_000_000  # flattened outline points in one drawing


def read_svg_element(path: str | os.PathLike, tolerance: float | None = None) -> Element:
    """The element drawn in an SVG file: one `VectorPath` per filled shape.

    The element's name is the file's stem made a valid USD identifier (`kiwi-bird.svg` ->
    `kiwi_bird`); `prim_path` is left empty for the writer. `tolerance` is the maximum
    chord deviation of flattened curves in output units (see the module docstring); None
    means 0.002 of the drawing's size.
    """
    path = os.fspath(path)
    drawing = _read_regions(path, tolerance)
    paths: list[VectorPath] = []
    used_names: set[str] = set()
    for shape, region in drawing.regions:
        loops = region_loops(region)
        if not loops:
            continue
        name = unique_name(_identifier(shape.elem_id or shape.tag, "path"), used_names)
        paths.append(
            VectorPath(
                name=name,
                prim_path="",
                color=np.asarray(shape.color, dtype=np.float64),
                keys=[PathKey(t=0.0, loops=loops)],
            )
        )
    if not paths:
        raise SceneError("the filled shapes have zero area", file=path, prim="svg")
    base = os.path.splitext(os.path.basename(path))[0]
    return Element(name=_identifier(base, "element"), prim_path="", paths=paths)


def read_svg_container(path: str | os.PathLike, tolerance: float | None = None) -> Container:
    """The container drawn in an SVG file: the union of its filled shapes.

    The union must be one connected region (an outer loop, counter-clockwise, with holes,
    clockwise); several disjoint regions are refused. Colours are ignored.
    """
    path = os.fspath(path)
    drawing = _read_regions(path, tolerance)
    union = shapely.union_all([region for _, region in drawing.regions])
    polys = [p for p in polygon_parts(union) if p.area > drawing.area_eps]
    if not polys:
        raise SceneError("the filled shapes have zero area", file=path, prim="svg")
    if len(polys) > 1:
        areas = sorted((p.area for p in polys), reverse=True)
        raise SceneError(
            f"the filled shapes form {len(polys)} disjoint regions (areas "
            + ", ".join(f"{a:.4g}" for a in areas[:5])
            + (", ..." if len(areas) > 5 else "")
            + "); a container must be one connected region",
            file=path,
            prim="svg",
        )
    outer, *holes = oriented_rings(polys[0])
    return Container(prim_path="", outer=outer, holes=holes)


@dataclass
class _Drawing:
    regions: list  # (shape, shapely geometry) in output coordinates, non-empty
    area_eps: float  # regions no larger than this are round-off


def _read_regions(path: str, tolerance: float | None) -> _Drawing:
    if tolerance is not None and not (math.isfinite(tolerance) and tolerance > 0):
        raise SceneError(f"the flattening tolerance must be a positive number, not {tolerance!r}", file=path)
    root = parse_svg_xml(path)
    # Overflow in transforms and coordinates shows as inf/nan, which _check_coordinates reports
    # as one SceneError; numpy's RuntimeWarnings would only add lines to stderr.
    with np.errstate(all="ignore"):
        return _filled_regions(path, root, tolerance)


def _filled_regions(path: str, root, tolerance: float | None) -> _Drawing:
    shapes, vp_h = filled_shapes(path, root)
    if not shapes:
        raise SceneError(
            "no filled shapes found (filled paths, rects, circles, ellipses, polygons and polylines "
            "are read; strokes, lines and text are not)",
            file=path,
            prim="svg",
        )

    # Bounding box of the transformed control geometry: the drawing's size.
    lo = np.full(2, np.inf)
    hi = np.full(2, -np.inf)
    for shape in shapes:
        pts = control_points(shape.subpaths, shape.ctm)
        _check_coordinates(pts, path, shape)
        if len(pts):
            lo = np.minimum(lo, pts.min(axis=0))
            hi = np.maximum(hi, pts.max(axis=0))
    size = float(np.max(hi - lo)) if np.all(np.isfinite(lo)) else 0.0
    if not size > 0:
        raise SceneError("the filled shapes have zero area", file=path, prim="svg")
    tol = tolerance if tolerance is not None else DEFAULT_RELATIVE_TOLERANCE * size
    area_eps = (size * 1e-9) ** 2 * 1e3

    flip = vp_h if vp_h is not None else 0.0
    regions = []
    total_points = 0
    for shape in shapes:
        loops = []
        for sp in shape.subpaths:
            pts = flatten(sp, shape.ctm, tol)
            _check_coordinates(pts, path, shape)
            total_points += len(pts)
            if total_points > _MAX_POINTS:
                raise SceneError(
                    f"more than {_MAX_POINTS} outline points after flattening curves (a larger tolerance, or "
                    "simpler artwork)",
                    file=path,
                    prim=shape.elem_id or shape.tag,
                    attribute=shape.attribute,
                )
            pts = np.column_stack([pts[:, 0], flip - pts[:, 1]])
            pts = clean_loop(pts)
            if pts is not None:
                loops.append(pts)
        if not loops:
            continue
        region = fill_region(loops, shape.fill_rule)
        if region.is_empty or region.area <= area_eps:
            continue
        regions.append((shape, region))
    if not regions:
        raise SceneError("the filled shapes have zero area", file=path, prim="svg")
    return _Drawing(regions=regions, area_eps=area_eps)


def _check_coordinates(pts: np.ndarray, path: str, shape: Shape) -> None:
    if not np.all(np.isfinite(pts)):
        raise SceneError(
            "non-finite coordinates", file=path, prim=shape.elem_id or shape.tag, attribute=shape.attribute
        )
    if len(pts) and float(np.max(np.abs(pts))) > MAX_COORDINATE:
        raise SceneError(
            f"coordinates beyond {MAX_COORDINATE:g} after transforms (largest {float(np.max(np.abs(pts))):.3g})",
            file=path,
            prim=shape.elem_id or shape.tag,
            attribute=shape.attribute,
        )


def _identifier(text: str, fallback: str) -> str:
    """A valid USD prim identifier: [A-Za-z_][A-Za-z0-9_]*."""
    name = re.sub(r"[^A-Za-z0-9_]", "_", text.strip())
    name = re.sub(r"_+", "_", name).strip("_") or fallback
    if name[0].isdigit():
        name = "_" + name
    return name
