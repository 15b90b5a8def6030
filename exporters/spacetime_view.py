"""The spacetime view: every element's envelope as a tube in (x, y, t), as meshes and as a picture.

The packing's real object is a set of spacetime volumes (paper Sect. 4, Fig. 5): each
element's slices stacked along time and wrapped in an envelope. Here those envelopes
become trimesh meshes with time scaled into a length (z = t * time_scale), for GLB/PLY
files a DCC app can open, and a still picture of the tubes inside the transparent
extruded container drawn with matplotlib's 3D axes (Agg, no display needed).

An animated container's walls follow its shape through time (`WALL_TIMES` steps).

Colours follow Fig. 5: guided elements in reds, unguided ones in blues, each element a
slightly different shade so that neighbours stay apart.
"""

from __future__ import annotations

import colorsys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import trimesh

from apak_scene.atomic import write_bytes_atomic
from exporters.container import is_animated, shape_at
from exporters.images import SRGB_COLORSPACE, ensure_parent, write_image
from solver.result.frames import ContainerShape
from solver.result.packing import PackedElement

WALL_TIMES = 16  # time steps of an animated container's swept walls


def element_color(index: int, guided: bool) -> np.ndarray:
    """An sRGB colour in [0, 1] for element `index`: reds for guided elements, blues otherwise,
    hue and lightness varied by a golden-ratio walk so that consecutive elements differ."""
    g = (index * 0.618033988749895) % 1.0
    if guided:
        hue = (0.98 + 0.06 * g) % 1.0
        light = 0.45 + 0.15 * ((index * 0.381966) % 1.0)
    else:
        hue = 0.55 + 0.08 * g
        light = 0.45 + 0.2 * ((index * 0.381966) % 1.0)
    return np.array(colorsys.hls_to_rgb(hue, light, 0.75))


def auto_time_scale(elements: Sequence[PackedElement], container: ContainerShape | None = None) -> float:
    """A time-axis length comparable to the packing's width: the larger side of the container's
    (or, without one, the elements') bounding box."""
    if container is not None:
        lo, hi = container.bounds
    else:
        pts = [e.slice_vertices.reshape(-1, 2) for e in elements if e.slice_vertices.size]
        if not pts:
            return 1.0
        allp = np.concatenate(pts)
        lo, hi = allp.min(axis=0), allp.max(axis=0)
    ext = float(np.max(np.asarray(hi) - np.asarray(lo)))
    return ext if ext > 0 else 1.0


def envelope_mesh(element: PackedElement, time_scale: float, color=None, index: int = 0) -> trimesh.Trimesh:
    """One element's envelope as a mesh in (x, y, t * time_scale), with only the vertices its
    faces use (the slices' interior vertices are left out), coloured per vertex."""
    n_s, nv, _ = element.slice_vertices.shape
    xy = element.slice_vertices.reshape(-1, 2)
    z = np.repeat(np.asarray(element.slice_times, dtype=np.float64), nv) * float(time_scale)
    faces = np.asarray(element.envelope_faces, dtype=np.int64).reshape(-1, 3)
    used, inverse = np.unique(faces, return_inverse=True)
    vertices = np.column_stack([xy[used], z[used]])
    faces = inverse.reshape(-1, 3)
    rgb = element_color(index, element.guided) if color is None else np.asarray(color, dtype=np.float64)[:3]
    rgba = np.append(np.round(rgb * 255.0), 255).astype(np.uint8)
    mesh = trimesh.Trimesh(
        vertices=vertices,
        faces=faces,
        vertex_colors=np.tile(rgba, (len(vertices), 1)),
        process=False,
    )
    mesh.metadata["name"] = element.name
    return mesh


def envelope_meshes(elements: Sequence[PackedElement], time_scale: float | None = None) -> trimesh.Scene:
    """Every element's envelope as one mesh of a trimesh Scene, named after the element.
    `time_scale` is the length of the time axis (t in [0, 1] maps to z in [0, time_scale]);
    by default the larger side of the elements' bounding box."""
    scale = auto_time_scale(elements) if time_scale is None else float(time_scale)
    scene = trimesh.Scene()
    seen: dict[str, int] = {}
    for i, element in enumerate(elements):
        name = element.name
        if name in seen:  # trimesh needs unique geometry names
            seen[name] += 1
            name = f"{name}_{seen[name]}"
        else:
            seen[name] = 0
        scene.add_geometry(envelope_mesh(element, scale, index=i), geom_name=name, node_name=name)
    return scene


def write_envelope_mesh(elements: Sequence[PackedElement], path, time_scale: float | None = None) -> Path:
    """Write the envelopes to `.glb` (one mesh per element) or `.ply` (all concatenated, with
    vertex colours), atomically. Returns the path."""
    target = ensure_parent(path)
    suffix = target.suffix.lower()
    scene = envelope_meshes(elements, time_scale)
    if suffix == ".glb":
        data = scene.export(file_type="glb")
    elif suffix == ".ply":
        meshes = list(scene.geometry.values())
        if meshes:
            vertices = np.concatenate([m.vertices for m in meshes])
            offsets = np.cumsum([0] + [len(m.vertices) for m in meshes[:-1]])
            faces = np.concatenate([m.faces + o for m, o in zip(meshes, offsets)])
            colors = np.concatenate([m.visual.vertex_colors for m in meshes])
        else:
            vertices, faces, colors = np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), np.zeros((0, 4), np.uint8)
        merged = trimesh.Trimesh(vertices=vertices, faces=faces, vertex_colors=colors, process=False)
        data = merged.export(file_type="ply", encoding="binary")
    else:
        raise ValueError(f"envelope mesh format must be .glb or .ply, got {target.name!r}")
    return write_bytes_atomic(target, data)


def _spread(count: int, most: int) -> np.ndarray:
    """Up to `most` indices spread evenly over range(count), first and last included."""
    if count <= most:
        return np.arange(count)
    return np.unique(np.round(np.linspace(0, count - 1, most)).astype(np.int64))


def _tube_polygons(element: PackedElement, time_scale: float, max_slices: int, max_ring: int) -> list[np.ndarray]:
    """The element's envelope for drawing: side quads between a subset of slices along its
    outer boundary, and the two end caps; the envelope's own triangles where it has no boundary."""
    sv = element.slice_vertices
    times = np.asarray(element.slice_times, dtype=np.float64) * time_scale
    ring = np.asarray(element.boundary, dtype=np.int64)
    if len(ring) < 3:
        xyz = np.column_stack([sv.reshape(-1, 2), np.repeat(times, sv.shape[1])])
        faces = np.asarray(element.envelope_faces, dtype=np.int64).reshape(-1, 3)
        return list(xyz[faces])
    ring = ring[_spread(len(ring), max_ring)]
    ks = _spread(len(times), max_slices)
    pts = np.concatenate(
        [sv[ks][:, ring, :], np.broadcast_to(times[ks][:, None, None], (len(ks), len(ring), 1))], axis=2
    )
    a = pts[:-1]
    b = np.roll(pts[:-1], -1, axis=1)
    c = np.roll(pts[1:], -1, axis=1)
    d = pts[1:]
    quads = np.stack([a, b, c, d], axis=2).reshape(-1, 4, 3)
    return list(quads) + [pts[0], pts[-1]]


def _container_walls(container: ContainerShape, height: float, max_points: int = 160) -> list[np.ndarray]:
    """The container's walls in (x, y, t * height): each loop extruded straight up, or for an
    animated container swept through its shapes at WALL_TIMES + 1 even times, quads between
    consecutive times, so the walls lean and bulge as the container moves."""
    if not is_animated(container):
        return [
            wall for loop in [container.outer, *container.holes] for wall in _extruded_walls(loop, height, max_points)
        ]
    times = np.linspace(0.0, 1.0, WALL_TIMES + 1)
    shapes = [shape_at(container, t) for t in times]
    walls = []
    for k in range(1 + len(container.holes)):
        rings = np.stack([[s.outer, *s.holes][k] for s in shapes])  # (times, N, 2)
        rings = rings[:, _spread(rings.shape[1], max_points)]
        z = np.broadcast_to((times * height)[:, None, None], rings.shape[:2] + (1,))
        pts = np.concatenate([rings, z], axis=2)
        a, d = pts[:-1], pts[1:]
        b, c = np.roll(a, -1, axis=1), np.roll(d, -1, axis=1)
        walls.extend(np.stack([a, b, c, d], axis=2).reshape(-1, 4, 3))
    return walls


def _extruded_walls(loop: np.ndarray, height: float, max_points: int = 160) -> list[np.ndarray]:
    loop = np.asarray(loop, dtype=np.float64)
    loop = loop[_spread(len(loop), max_points)]
    nxt = np.roll(loop, -1, axis=0)
    z0 = np.zeros((len(loop), 1))
    z1 = np.full((len(loop), 1), height)
    return list(
        np.stack([np.hstack([loop, z0]), np.hstack([nxt, z0]), np.hstack([nxt, z1]), np.hstack([loop, z1])], axis=1)
    )


def _shade(polys: list[np.ndarray], base: np.ndarray, light=(-0.4, -0.5, 0.75)) -> np.ndarray:
    """Per-polygon RGBA: the base colour darkened by the angle to a fixed light (two-sided)."""
    ldir = np.asarray(light, dtype=np.float64)
    ldir /= np.linalg.norm(ldir)
    normals = np.array([np.cross(p[1] - p[0], p[-1] - p[0]) if len(p) == 3 else _newell(p) for p in polys])
    length = np.linalg.norm(normals, axis=1)
    normals = normals / np.where(length > 0, length, 1.0)[:, None]
    k = 0.45 + 0.55 * np.abs(normals @ ldir)
    out = base.copy()
    out[:, :3] *= k[:, None]
    return out


def _newell(poly: np.ndarray) -> np.ndarray:
    """The normal of a (possibly non-planar) polygon, Newell's method."""
    nxt = np.roll(poly, -1, axis=0)
    return np.array(
        [
            np.sum((poly[:, 1] - nxt[:, 1]) * (poly[:, 2] + nxt[:, 2])),
            np.sum((poly[:, 2] - nxt[:, 2]) * (poly[:, 0] + nxt[:, 0])),
            np.sum((poly[:, 0] - nxt[:, 0]) * (poly[:, 1] + nxt[:, 1])),
        ]
    )


def render_spacetime_picture(
    elements: Sequence[PackedElement],
    container: ContainerShape,
    path,
    size_px=800,
    time_scale: float | None = None,
    elev: float = 22.0,
    azim: float = -58.0,
    max_slices: int = 16,
    max_ring: int = 48,
    background=(1.0, 1.0, 1.0),
) -> Path:
    """A PNG picture of the elements' spacetime tubes inside the transparent extruded container
    (the paper's Fig. 5), time going up. `size_px` is an int (square) or (width, height).
    Tubes are drawn from at most `max_slices` slices and `max_ring` boundary points each, to
    keep matplotlib's polygon sorting quick. Returns the path."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    target = ensure_parent(path)
    if isinstance(size_px, (tuple, list)):
        width, height = int(size_px[0]), int(size_px[1])
    else:
        width = height = int(size_px)
    if width < 16 or height < 16:
        raise ValueError("the spacetime picture needs at least 16x16 pixels")
    scale = auto_time_scale(elements, container) if time_scale is None else float(time_scale)

    polys: list[np.ndarray] = []
    colors: list[np.ndarray] = []
    for i, element in enumerate(elements):
        tube = _tube_polygons(element, scale, max_slices, max_ring)
        rgba = np.append(element_color(i, element.guided), 1.0)
        polys.extend(tube)
        colors.append(_shade(tube, np.tile(rgba, (len(tube), 1))))
    wall_rgba = np.array([0.55, 0.62, 0.75, 0.10])
    walls = _container_walls(container, scale)
    polys.extend(walls)
    colors.append(np.tile(wall_rgba, (len(walls), 1)))

    dpi = 100.0
    fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi, facecolor=tuple(background))
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0), projection="3d")
    ax.set_facecolor(tuple(background))
    if polys:
        face = np.concatenate(colors)
        # Tube polygons get an edge of their own colour, which hides the hairline seams that
        # anti-aliasing leaves between neighbours; the transparent walls get none.
        edge = face.copy()
        edge[face[:, 3] < 1.0, 3] = 0.0
        collection = Poly3DCollection(polys, facecolors=face, edgecolors=edge, linewidths=0.3)
        # The limits are the container's and are set below: autoscaling to the tubes only costs time,
        # and matplotlib's 3D autoscale can overflow to NaN limits on some collections.
        ax.add_collection3d(collection, autolim=False)
    for z in (0.0, scale):
        shape = shape_at(container, z / scale)
        for loop in [shape.outer, *shape.holes]:
            closed = np.vstack([loop, loop[:1]])
            ax.plot(closed[:, 0], closed[:, 1], np.full(len(closed), z), color=(0.35, 0.4, 0.5), linewidth=0.8)
    lo, hi = (np.asarray(b, dtype=np.float64) for b in container.bounds)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(0.0, scale)
    ax.set_box_aspect((hi[0] - lo[0], hi[1] - lo[1], scale), zoom=0.95)
    ax.view_init(elev=elev, azim=azim)
    ax.set_axis_off()
    canvas.draw()
    pixels = np.asarray(canvas.buffer_rgba())[..., :3]
    # Agg rounds the figure size to whole pixels; make the picture exactly the size asked for.
    pixels = pixels[:height, :width]
    if pixels.shape[0] < height or pixels.shape[1] < width:
        pixels = np.pad(pixels, ((0, height - pixels.shape[0]), (0, width - pixels.shape[1]), (0, 0)), mode="edge")
    return write_image(target, np.ascontiguousarray(pixels), "uint8", SRGB_COLORSPACE)
