"""Mirror symmetry (paper Fig. 14): pack one half of a symmetric container and reflect it.

The simulated half is the container cut along the mirror line, so the cut is a wall like any
other: the boundary force keeps every slice on its side, and the reflected copies meet the
originals along the seam without overlapping.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from shapely.geometry import Polygon, box
from shapely.geometry.polygon import orient

from apak_scene.scene import Container, Scene
from solver.model_build.placement import field_directions
from solver.result.packing import PackedElement, Packing

FIELD_SAMPLES = 48


class MirrorError(ValueError):
    """The scene cannot be packed as two mirrored halves."""


def refuse_animated(container: Container) -> None:
    """Mirroring cuts the container in half, and the halves of an animated container's keys need not
    have matching points from key to key: not supported."""
    if container.animated:
        raise MirrorError(
            f"{container.prim_path}: apak:option:mirror needs a static container; this one is "
            "animated (set apak:option:mirror to none)"
        )


def mirror_line(container: Container, axis: str) -> float:
    """The coordinate of the mirror line: x of the vertical line for "x", y of the horizontal one for "y"."""
    lo, hi = container.outer.min(axis=0), container.outer.max(axis=0)
    return float((lo[0] + hi[0]) / 2.0) if axis == "x" else float((lo[1] + hi[1]) / 2.0)


def half_container(container: Container, axis: str) -> Container:
    """The part of the container on the low side of the mirror line (left for "x", bottom for "y")."""
    full = Polygon(container.outer, container.holes)
    minx, miny, maxx, maxy = full.bounds
    cut = mirror_line(container, axis)
    keep = box(minx - 1, miny - 1, cut, maxy + 1) if axis == "x" else box(minx - 1, miny - 1, maxx + 1, cut)
    half = full.intersection(keep)
    if not isinstance(half, Polygon) or half.is_empty:
        raise MirrorError(
            f"{container.prim_path}: the half of the container on one side of the mirror line is not a single region"
        )
    half = orient(half, sign=1.0)
    outer = np.asarray(half.exterior.coords)[:-1]
    holes = [np.asarray(ring.coords)[:-1] for ring in half.interiors]
    field, grid = container.orientation_field, container.orientation_grid
    if field != "none":
        # The field keeps the full container's geometry: sample it on a grid over the half.
        lo, hi = outer.min(axis=0), outer.max(axis=0)
        xs, ys = np.linspace(lo[0], hi[0], FIELD_SAMPLES), np.linspace(lo[1], hi[1], FIELD_SAMPLES)
        gx, gy = np.meshgrid(xs, ys)  # rows along y, columns along x
        samples = np.stack([gx.ravel(), gy.ravel()], axis=1)
        grid = field_directions(container, samples).reshape(FIELD_SAMPLES, FIELD_SAMPLES, 2)
        field = "grid"
    return replace(container, outer=outer, holes=holes, orientation_field=field, orientation_grid=grid)


def half_scene(scene: Scene) -> Scene:
    """The scene to simulate: the half container; guides must lie on that half."""
    axis = scene.options.mirror
    refuse_animated(scene.container)
    cut = mirror_line(scene.container, axis)
    column = 0 if axis == "x" else 1
    for g in scene.guides:
        if np.any(g.targets[:, column] > cut):
            raise MirrorError(
                f"{g.element.prim_path}: with apak:option:mirror = {axis}, guide targets must lie "
                f"on the simulated half ({'x' if axis == 'x' else 'y'} <= {cut:g})"
            )
    return replace(scene, container=half_container(scene.container, axis))


def _reflect(points: np.ndarray, axis: str, cut: float) -> np.ndarray:
    out = np.array(points, dtype=np.float64, copy=True)
    column = 0 if axis == "x" else 1
    out[..., column] = 2.0 * cut - out[..., column]
    return out


def reflected(element: PackedElement, axis: str, cut: float) -> PackedElement:
    """The mirror image of a packed element; faces flip so the envelope still faces outward."""
    return replace(
        element,
        name=f"{element.name}_mirror",
        slice_vertices=_reflect(element.slice_vertices, axis, cut),
        envelope_faces=element.envelope_faces[:, ::-1].copy(),
    )


def mirror_packing(packing: Packing, full: Container, axis: str) -> Packing:
    refuse_animated(full)
    cut = mirror_line(full, axis)
    mirrored = [reflected(e, axis, cut) for e in packing.elements]
    sizes = dict(packing.sizes)
    sizes["mirrored_elements"] = len(mirrored)
    partners = dict(packing.loop_partners)
    partners.update({f"{a}_mirror": f"{b}_mirror" for a, b in packing.loop_partners.items()})
    return replace(
        packing,
        container_outer=full.outer,
        container_holes=list(full.holes),
        elements=packing.elements + mirrored,
        sizes=sizes,
        loop_partners=partners,
    )
