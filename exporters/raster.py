"""A small numpy rasteriser for packed frames: container, then every element's paths.

It turns a `Frame` (vector artwork in scene units, y up) into a linear-light RGBA image,
with no drawing library behind it, so that PNG, EXR, GIF and MP4 output all come from
one well-defined picture.

How it draws: each filled path (its loops under the even-odd rule) is scan-converted on a
supersampled grid. For every sub-sample row the crossings of all the path's edges are
computed at once with numpy, sorted along the row, and paired into covered spans; the
spans are accumulated as +1/-1 marks per pixel row and a cumulative sum along the row
turns them into the number of covered sub-samples per pixel. Work is confined to each
path's bounding box, so small elements cost little however large the image is.

The image is *straight* (un-premultiplied) linear RGBA, float32, rows from the top:
alpha is the coverage of the container and the elements (0 outside both, and in the
container's holes; 1 inside the container), and where alpha is 0 the RGB channels hold
the `background` colour, so that a viewer that ignores alpha shows the background there.
`flatten` composites onto a background, `premultiply` gives the premultiplied form that
EXR expects.

Lines (the `--outlines` silhouettes, the `--meshes` slice meshes) go through the same
scan conversion: each segment becomes a quad (`stroke_segments`), filled with the nonzero rule.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from exporters.container import shape_at
from solver.result.frames import ContainerShape, Frame

DEFAULT_CONTAINER_COLOR = (0.80, 0.80, 0.80)  # linear light grey
DEFAULT_OUTLINE_COLOR = (0.0, 0.0, 0.0)
MARGIN = 0.02  # fraction of the container's larger extent left free around it


@dataclass(frozen=True)
class View:
    """The map from scene units (y up) to pixel coordinates (x right, y down, pixel (i, j)
    covering [j, j+1) x [i, i+1))."""

    width: int
    height: int
    scale: float  # pixels per scene unit
    center: tuple[float, float]  # scene point shown at the image centre

    def to_pixels(self, points: np.ndarray) -> np.ndarray:
        p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        out = np.empty_like(p)
        out[:, 0] = (p[:, 0] - self.center[0]) * self.scale + 0.5 * self.width
        out[:, 1] = 0.5 * self.height - (p[:, 1] - self.center[1]) * self.scale
        return out


def image_size(container: ContainerShape, size_px) -> tuple[int, int]:
    """(width, height) in pixels. An int is the longer side, the other follows the
    container's aspect ratio (with its margin); a pair is taken as (width, height)."""
    if isinstance(size_px, (tuple, list, np.ndarray)):
        w, h = int(size_px[0]), int(size_px[1])
    else:
        lo, hi = container.bounds
        ext = np.maximum(hi - lo, 1e-12)
        pad = MARGIN * float(ext.max())
        ex, ey = float(ext[0]) + 2 * pad, float(ext[1]) + 2 * pad
        n = int(size_px)
        if ex >= ey:
            w, h = n, max(1, int(round(n * ey / ex)))
        else:
            w, h = max(1, int(round(n * ex / ey))), n
    if w < 1 or h < 1:
        raise ValueError(f"image size must be at least 1x1 pixels, got {w}x{h}")
    return w, h


def make_view(container: ContainerShape, size_px) -> View:
    """The view fitting the container's bounding box, plus a small margin, into the image
    with its aspect ratio preserved and centred."""
    w, h = image_size(container, size_px)
    lo, hi = container.bounds
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    ext = np.maximum(hi - lo, 1e-12)
    pad = MARGIN * float(ext.max())
    scale = min(w / (ext[0] + 2 * pad), h / (ext[1] + 2 * pad))
    center = 0.5 * (lo + hi)
    return View(width=w, height=h, scale=float(scale), center=(float(center[0]), float(center[1])))


def _edges(loops_px: list[np.ndarray]) -> np.ndarray:
    """All edges of the closed loops as rows (x0, y0, x1, y1); a repeated closing point is harmless."""
    parts = []
    for loop in loops_px:
        # A loop with a non-finite point is left out whole: dropping single edges would leave
        # rows with an odd number of crossings and pair spans across rows.
        if len(loop) < 2 or not np.all(np.isfinite(loop)):
            continue
        nxt = np.roll(loop, -1, axis=0)
        parts.append(np.hstack([loop, nxt]))
    if not parts:
        return np.zeros((0, 4))
    return np.vstack(parts)


def coverage(
    loops_px: list[np.ndarray],
    width: int,
    height: int,
    supersample: int = 4,
    rule: str = "evenodd",
) -> tuple[tuple[int, int, int, int], np.ndarray] | None:
    """Coverage of closed loops given in pixel coordinates, as a window of the image.

    Returns ((r0, r1, c0, c1), cov) with cov of shape (r1 - r0, c1 - c0) in [0, 1], or None
    where nothing is covered. `rule` is "evenodd" or "nonzero" (used for strokes, whose
    pieces overlap).
    """
    s = int(supersample)
    if s < 1:
        raise ValueError("supersample must be at least 1")
    e = _edges(loops_px) * s  # sub-sample units: sub-sample (r, c) has its centre at (c + .5, r + .5)
    if len(e) == 0:
        return None
    x0, y0, x1, y1 = e[:, 0], e[:, 1], e[:, 2], e[:, 3]
    ya = np.minimum(y0, y1)
    yb = np.maximum(y0, y1)
    rows_total = height * s
    # Half-open rule: an edge crosses sub-row r when ya <= r + .5 < yb; horizontal edges never do.
    # Clipping to the image rows drops whole rows, so every kept row keeps an even crossing count.
    r_start = np.clip(np.ceil(ya - 0.5), 0, rows_total).astype(np.int64)
    r_end = np.clip(np.ceil(yb - 0.5), 0, rows_total).astype(np.int64)
    n = np.maximum(r_end - r_start, 0)
    total = int(n.sum())
    if total == 0:
        return None
    edge = np.repeat(np.arange(len(e)), n)
    offsets = np.arange(total) - np.repeat(np.cumsum(n) - n, n)
    row = r_start[edge] + offsets
    yc = row + 0.5
    dy = y1 - y0
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = np.where(dy != 0, (x1 - x0) / dy, 0.0)
    x = x0[edge] + (yc - y0[edge]) * slope[edge]
    cols_total = width * s
    x = np.clip(x, 0.0, float(cols_total))

    order = np.lexsort((x, row))
    row = row[order]
    x = x[order]
    if rule == "evenodd":
        inside = np.zeros(total, dtype=bool)
        inside[0::2] = True
    elif rule == "nonzero":
        direction = np.where(y1 > y0, 1, -1)[edge][order]
        # Each row's windings sum to zero (closed loops), so the running sum restarts by itself.
        inside = np.cumsum(direction) != 0
    else:
        raise ValueError(f"unknown fill rule {rule!r}")
    inside[-1] = False
    left = np.flatnonzero(inside)
    span_row = row[left]
    xa = x[left]
    xb = x[left + 1]
    # Sub-sample columns c with centre c + .5 in [xa, xb).
    ca = np.ceil(xa - 0.5).astype(np.int64)
    cb = np.ceil(xb - 0.5).astype(np.int64)
    keep = cb > ca
    if not keep.any():
        return None
    span_row, ca, cb = span_row[keep], ca[keep], cb[keep]

    # Window aligned to whole pixels.
    r0 = int(span_row.min()) // s
    r1 = int(span_row.max()) // s + 1
    c0 = int(ca.min()) // s
    c1 = -(-int(cb.max()) // s)
    h = r1 - r0
    wsub = (c1 - c0) * s
    stride = wsub + 1
    prow = span_row // s - r0
    marks = np.bincount(prow * stride + (ca - c0 * s), minlength=h * stride)
    marks = marks - np.bincount(prow * stride + (cb - c0 * s), minlength=h * stride)
    counts = np.cumsum(marks.reshape(h, stride)[:, :wsub], axis=1)
    cov = counts.reshape(h, c1 - c0, s).sum(axis=2).astype(np.float32) * (1.0 / (s * s))
    return (r0, r1, c0, c1), cov


def _over(image: np.ndarray, window, cov: np.ndarray, color) -> None:
    """Paint a premultiplied solid colour with coverage `cov` over `image` (premultiplied)."""
    r0, r1, c0, c1 = window
    region = image[r0:r1, c0:c1]
    a = cov[..., None]
    src = np.empty(4, dtype=np.float32)
    src[:3] = np.asarray(color, dtype=np.float32)[:3]
    src[3] = 1.0
    region *= 1.0 - a
    region += a * src


def stroke_segments(starts: np.ndarray, ends: np.ndarray, width_px: float = 1.0) -> list[np.ndarray]:
    """Line segments (pixel coordinates, rows start -> end) turned into one quad each, lengthened
    by half the width at both ends so that joined segments close their corners; to be filled
    with the nonzero rule."""
    hw = 0.5 * float(width_px)
    p = np.asarray(starts, dtype=np.float64).reshape(-1, 2)
    q = np.asarray(ends, dtype=np.float64).reshape(-1, 2)
    d = q - p
    length = np.linalg.norm(d, axis=1)
    ok = length > 1e-12
    p, q, d, length = p[ok], q[ok], d[ok], length[ok]
    if not len(p):
        return []
    u = d / length[:, None] * hw
    nrm = np.stack([-u[:, 1], u[:, 0]], axis=1)
    a = p - u
    b = q + u
    # Every quad is built the same way round, so their windings add instead of cancelling.
    return list(np.stack([a + nrm, b + nrm, b - nrm, a - nrm], axis=1))


def stroke_loops(loops_px: list[np.ndarray], width_px: float = 1.0) -> list[np.ndarray]:
    """Closed loops (pixel coordinates) turned into one quad per edge (see `stroke_segments`)."""
    loops = [np.asarray(loop, dtype=np.float64) for loop in loops_px if len(loop) >= 2]
    if not loops:
        return []
    starts = np.concatenate(loops)
    ends = np.concatenate([np.roll(loop, -1, axis=0) for loop in loops])
    return stroke_segments(starts, ends, width_px)


@dataclass
class SliceMesh:
    """An element's slice triangulation at one frame, to draw over the artwork (`--meshes`)."""

    vertices: np.ndarray  # (nv, 2) scene units
    triangles: np.ndarray  # (m, 3) into vertices; may be empty (a stage that did not keep them)
    boundary: np.ndarray  # (nb,) outer boundary vertex loop
    color: tuple  # linear RGB


MESH_EDGE_WIDTH = 1.0  # pixels
MESH_EDGE_ALPHA = 0.6  # the triangle edges let the artwork show through; the boundary does not
MESH_BOUNDARY_WIDTH = 2.5  # pixels


def mesh_edges(triangles: np.ndarray) -> np.ndarray:
    """The triangulation's edges, each once, as (E, 2) vertex pairs: shared edges are not stroked twice."""
    tris = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    pairs = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    return np.unique(np.sort(pairs, axis=1), axis=0)


def _paint_strokes(image: np.ndarray, quads: list[np.ndarray], color, alpha: float, supersample: int) -> None:
    h, w = image.shape[:2]
    got = coverage(quads, w, h, supersample, "nonzero")
    if got is not None:
        _over(image, got[0], alpha * got[1], color)


def draw_slice_mesh(image: np.ndarray, view: View, mesh: SliceMesh, supersample: int = 4) -> None:
    """Stroke the mesh's triangle edges thin and half transparent, then its boundary loop thick,
    over `image` (premultiplied)."""
    px = view.to_pixels(mesh.vertices)
    edges = mesh_edges(mesh.triangles)
    if len(edges):
        quads = stroke_segments(px[edges[:, 0]], px[edges[:, 1]], MESH_EDGE_WIDTH)
        _paint_strokes(image, quads, mesh.color, MESH_EDGE_ALPHA, supersample)
    boundary = np.asarray(mesh.boundary, dtype=np.int64)
    if len(boundary) >= 2:
        _paint_strokes(image, stroke_loops([px[boundary]], MESH_BOUNDARY_WIDTH), mesh.color, 1.0, supersample)


def rasterize_frame(
    frame: Frame,
    container: ContainerShape,
    size_px,
    background=(1.0, 1.0, 1.0),
    container_color=DEFAULT_CONTAINER_COLOR,
    outlines: bool = False,
    supersample: int = 4,
    outline_color=DEFAULT_OUTLINE_COLOR,
    outline_width: float = 1.0,
    meshes: list[SliceMesh] | None = None,
) -> np.ndarray:
    """Render one frame: (H, W, 4) float32, straight (un-premultiplied) linear RGBA.

    `size_px` is an int (the longer side; the other follows the container's aspect) or
    (width, height). The container's bounding box plus a 2% margin fills the image, aspect
    preserved (an animated container's box over every time, so the view holds still while it
    moves); scene y up becomes rows downwards. Paint order: the container at the frame's time filled with
    `container_color` (its holes left transparent), then each element's paths in order,
    then, with `outlines`, each element's silhouette loops stroked `outline_width` pixels
    wide, then each of `meshes` (`draw_slice_mesh`) on top. Colours are linear RGB. Alpha
    is 0 outside the container and the elements (and the meshes' lines) and 1 inside the
    container; fully transparent pixels carry `background` in RGB.
    """
    view = make_view(container, size_px)
    w, h = view.width, view.height
    image = np.zeros((h, w, 4), dtype=np.float32)  # premultiplied while painting

    def paint(loops, color, rule="evenodd"):
        px = [view.to_pixels(loop) for loop in loops if len(loop) >= 2]
        got = coverage(px, w, h, supersample, rule)
        if got is not None:
            _over(image, got[0], got[1], color)

    shape = shape_at(container, frame.time)
    paint([shape.outer, *shape.holes], container_color)
    for element in frame.elements:
        for path in element.paths:
            paint(path.loops, path.color)
    if outlines:
        for element in frame.elements:
            px = [view.to_pixels(loop) for loop in element.silhouette if len(loop) >= 2]
            quads = stroke_loops(px, outline_width)
            got = coverage(quads, w, h, supersample, "nonzero")
            if got is not None:
                _over(image, got[0], got[1], outline_color)
    for mesh in meshes or ():
        draw_slice_mesh(image, view, mesh, supersample)
    return unpremultiply(image, background)


def unpremultiply(premultiplied: np.ndarray, background=(1.0, 1.0, 1.0)) -> np.ndarray:
    """Premultiplied RGBA to straight RGBA; fully transparent pixels get `background`."""
    premultiplied = np.asarray(premultiplied, dtype=np.float32)
    a = premultiplied[..., 3:4]
    bg = np.asarray(background, dtype=np.float32)[:3]
    out = np.empty_like(premultiplied)
    out[..., :3] = np.where(a > 0, premultiplied[..., :3] / np.maximum(a, 1e-30), bg)
    out[..., 3:4] = a
    return out


def premultiply(rgba: np.ndarray) -> np.ndarray:
    """Straight RGBA to premultiplied RGBA (the EXR convention)."""
    out = np.array(rgba, dtype=np.float32, copy=True)
    out[..., :3] *= out[..., 3:4]
    return out


def flatten(rgba: np.ndarray, background=(1.0, 1.0, 1.0)) -> np.ndarray:
    """Straight linear RGBA composited over an opaque linear background: (H, W, 3)."""
    a = rgba[..., 3:4]
    bg = np.asarray(background, dtype=np.float32)[:3]
    return (rgba[..., :3] * a + bg * (1.0 - a)).astype(np.float32)


def linear_to_srgb(linear: np.ndarray) -> np.ndarray:
    """The sRGB transfer function (IEC 61966-2-1), on values clipped to [0, 1]."""
    c = np.clip(np.asarray(linear, dtype=np.float32), 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1.0 / 2.4) - 0.055).astype(np.float32)


def srgb_to_linear(encoded: np.ndarray) -> np.ndarray:
    """The inverse of `linear_to_srgb`."""
    c = np.clip(np.asarray(encoded, dtype=np.float32), 0.0, 1.0)
    return np.where(c <= 0.04045, c / 12.92, np.power((c + 0.055) / 1.055, 2.4)).astype(np.float32)


def to_uint8(rgba: np.ndarray, alpha: bool = True, background=(1.0, 1.0, 1.0)) -> np.ndarray:
    """A straight linear RGBA image as 8-bit sRGB: RGBA (straight alpha, colour sRGB encoded,
    alpha linear) or, without alpha, RGB flattened over `background` in linear light."""
    if alpha:
        out = np.empty(rgba.shape[:2] + (4,), dtype=np.float32)
        out[..., :3] = linear_to_srgb(rgba[..., :3])
        out[..., 3] = np.clip(rgba[..., 3], 0.0, 1.0)
    else:
        out = linear_to_srgb(flatten(rgba, background))
    return np.round(out * 255.0).astype(np.uint8)
