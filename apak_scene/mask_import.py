"""Raster-mask import: a container outline traced from an image (PNG, TIFF, EXR, ...).

`read_mask_container(path, threshold=0.5)` reads the image with OpenImageIO and takes one
value per pixel: the alpha channel when the image has one that is not constant, else the
luminance (Rec. 709 weights of the first three channels, or the single channel of a grey
image). Values are the file's stored values scaled to [0, 1] (no colour-space conversion;
alpha is read unassociated). A pixel is inside where its value >= threshold.

The boundary is traced with contourpy's filled contours (marching squares) on the grid of
pixel centres (so a binary mask gives a boundary through pixel-edge midpoints, an
anti-aliased mask a sub-pixel one by linear interpolation; saddle cells are split by the mean
of their corners), which gives polygons with their holes. The single largest connected
component is kept (smaller ones are dropped without a warning: specks and stray marks are
common in painted masks), holes smaller than `MIN_HOLE_AREA` px^2 are dropped, and the
outline is simplified with shapely at 0.5 px.

Output frame: pixel units with y up, the image spanning [0, width] x [0, height]
(pixel (col i, row j) covers x in [i, i+1], y in [height-j-1, height-j]); outer loop
counter-clockwise, holes clockwise; `mask_asset` is the image path.

Refused with a `SceneError`: a file OpenImageIO cannot read, an empty mask (no pixel
inside), a full mask (every pixel inside: there is no boundary to trace, and a container
that is just the image frame is almost always a wrong threshold or a wrong channel), and a
largest component smaller than `MIN_AREA` px^2.
"""

from __future__ import annotations

import contextlib
import math
import os
import tempfile

import contourpy
import numpy as np
import shapely
from contourpy import FillType
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from .errors import SceneError
from .scene import Container

__all__ = ["read_mask_container", "trace_mask", "MIN_AREA", "MIN_HOLE_AREA", "SIMPLIFY_TOLERANCE"]

MIN_AREA = 16.0  # px^2: a smaller largest component is refused
MIN_HOLE_AREA = 2.0  # px^2: smaller holes are noise and dropped
SIMPLIFY_TOLERANCE = 0.5  # px
MAX_PIXELS = 64 * 2**20  # larger masks are refused before their pixels are read
_BYTES_PER_PIXEL_TRACED = 48  # float64 values, the padded grid, contourpy's x and y grids and its cache


@contextlib.contextmanager
def _quiet_native_stderr():
    """Swallow what libpng and friends print on the C side: the caller reports one line."""
    try:
        saved = os.dup(2)
        sink = tempfile.TemporaryFile()
        os.dup2(sink.fileno(), 2)
    except OSError:
        yield
        return
    try:
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        sink.close()


def read_mask_container(path: str | os.PathLike, threshold: float = 0.5) -> Container:
    """The container outlined by a raster mask; see the module docstring."""
    path = os.fspath(path)
    if not (isinstance(threshold, (int, float)) and math.isfinite(threshold)):
        raise SceneError(f"the mask threshold must be a number, not {threshold!r}", file=path)
    values = _read_mask_values(path)
    height, width = values.shape
    inside = values >= threshold
    if not inside.any():
        raise SceneError(f"the mask is empty: no pixel has a value >= {threshold:g}", file=path)
    if inside.all():
        raise SceneError(
            f"the mask is full: every pixel has a value >= {threshold:g}, so it has no outline "
            "(check the threshold, or give the mask an alpha channel)",
            file=path,
        )
    polys = trace_mask(values, threshold)
    if not polys:
        raise SceneError("the mask has no traceable outline", file=path)
    poly = polys[0]
    if not poly.is_valid:  # contour rings never cross; guard against round-off
        fixed = [g for g in shapely.get_parts(shapely.make_valid(poly)) if g.geom_type == "Polygon"]
        if not fixed:
            raise SceneError("the mask's outline could not be made a valid polygon", file=path)
        poly = max(fixed, key=lambda p: p.area)
    if poly.area < MIN_AREA:
        raise SceneError(
            f"the mask's largest region is too small ({poly.area:.3g} px^2, at least {MIN_AREA:g} needed)",
            file=path,
        )
    holes = [r for r in poly.interiors if Polygon(r).area >= MIN_HOLE_AREA]
    poly = Polygon(poly.exterior, holes)
    simple = poly.simplify(SIMPLIFY_TOLERANCE, preserve_topology=True)
    if not simple.is_empty and simple.geom_type == "Polygon" and simple.is_valid:
        poly = simple
    # Image rows run down; flip to y up with the image spanning [0, height].
    poly = shapely.transform(poly, lambda c: np.column_stack([c[:, 0], height - c[:, 1]]))
    poly = orient(poly, sign=1.0)
    outer = _ring(poly.exterior.coords)
    holes_out = [_ring(r.coords) for r in poly.interiors]
    return Container(
        prim_path="",
        outer=outer,
        holes=[h for h in holes_out if len(h) >= 3],
        mask_asset=path,
    )


def _ring(coords) -> np.ndarray:
    a = np.asarray(coords, dtype=np.float64)[:, :2]
    if len(a) > 1 and np.all(a[0] == a[-1]):
        a = a[:-1]
    return a


def _one_line(text: str) -> str:
    """The first line of an OpenImageIO error (it can hold several, one per library layer)."""
    lines = [" ".join(line.split()) for line in str(text or "").splitlines()]
    return next((line for line in lines if line), "")[:300]


def _read_mask_values(path: str) -> np.ndarray:
    import OpenImageIO as oiio

    if not os.path.isfile(path):
        raise SceneError("the mask image does not exist", file=path)
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)
    with _quiet_native_stderr():
        inp = oiio.ImageInput.open(path, config)
        if inp is None:
            raise SceneError(f"not a readable image: {_one_line(oiio.geterror()) or 'unknown format'}", file=path)
        try:
            spec = inp.spec()
            if spec.width <= 0 or spec.height <= 0 or spec.nchannels <= 0:
                raise SceneError("the mask image has no pixels", file=path)
            pixels_count = spec.width * spec.height * max(spec.depth, 1)
            if pixels_count > MAX_PIXELS:
                need = pixels_count * (spec.nchannels * 4 + _BYTES_PER_PIXEL_TRACED)
                raise SceneError(
                    f"the mask image is {spec.width} x {spec.height} pixels; tracing it would need about "
                    f"{need / 2**30:.1f} GiB; the limit is {MAX_PIXELS // 2**20} Mpx (scale it down)",
                    file=path,
                )
            pixels = inp.read_image(0, 0, 0, spec.nchannels, "float")
            if pixels is None:
                raise SceneError(f"cannot read the mask image's pixels: {_one_line(inp.geterror())}", file=path)
            alpha_index = spec.alpha_channel
            names = [n.upper() for n in spec.channelnames]
        finally:
            inp.close()
    pixels = np.asarray(pixels, dtype=np.float64).reshape(spec.height, spec.width, spec.nchannels)
    if spec.depth > 1:
        raise SceneError("volume images are not masks", file=path)
    if alpha_index < 0 and "A" in names:
        alpha_index = names.index("A")
    values = None
    if 0 <= alpha_index < spec.nchannels:
        alpha = pixels[:, :, alpha_index]
        if np.ptp(alpha) > 0:  # a constant alpha (an opaque PNG) carries no mask
            values = alpha
    if values is None:
        colour = [c for c in range(spec.nchannels) if c != alpha_index]
        if len(colour) >= 3:
            values = (
                pixels[:, :, colour[0]] * 0.2126 + pixels[:, :, colour[1]] * 0.7152 + pixels[:, :, colour[2]] * 0.0722
            )
        elif colour:
            values = pixels[:, :, colour[0]]
        else:
            values = pixels[:, :, 0]
    values = np.where(np.isfinite(values), values, 0.0)
    return values


# ---------------------------------------------------------------------------------------------
# Tracing


def trace_mask(values: np.ndarray, threshold: float) -> list[Polygon]:
    """Polygons (with holes) bounding `values >= threshold`, in image pixel coordinates (y down),
    largest area first.

    Pixel (row r, col c) has its centre at (c + 0.5, r + 0.5); the grid is padded with an
    outside border so every boundary closes.
    """
    f = np.asarray(values, dtype=np.float64)
    h, w = f.shape
    finite = f[np.isfinite(f)]
    # Pad with a value surely below the threshold.
    low = float(finite.min(initial=threshold)) - 1.0
    g = np.full((h + 2, w + 2), low)
    # contourpy masks non-finite values out, leaving boundaries open there: make them plainly
    # inside or outside, as `>= threshold` reads them (nan is outside).
    g[1:-1, 1:-1] = np.nan_to_num(f, nan=low, neginf=low, posinf=float(finite.max(initial=threshold)) + 1.0)
    # contourpy fills lower < z <= upper; for floats, z > nextafter(t, -inf) is exactly z >= t.
    # Saddle cells are joined when the mean of their corners is inside, split otherwise.
    generator = contourpy.contour_generator(
        x=np.arange(w + 2) - 0.5,  # padded column c is pixel column c - 1
        y=np.arange(h + 2) - 0.5,
        z=g,
        fill_type=FillType.OuterOffset,
    )
    points, offsets = generator.filled(np.nextafter(float(threshold), -np.inf), np.inf)
    polys = []
    for pts, offs in zip(points, offsets):
        outer, *holes = (pts[a:b] for a, b in zip(offs[:-1], offs[1:]))
        poly = Polygon(outer, holes)
        if poly.area > 0.0:
            polys.append(poly)
    polys.sort(key=lambda p: -p.area)
    return polys
