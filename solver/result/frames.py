"""Frames: the packing cut at frame times, as deformed vector artwork.

Every exporter consumes `Frame`s, whether they come from a `Packing` (slice interpolation
and barycentric replay, paper Sect. 6) or from a packed USD stage read back from disk.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from apak_scene.polygon import even_odd_shape
from solver.result.packing import PackedElement, Packing


@dataclass
class PathFrame:
    """One filled path (even-odd) at one frame."""

    color: np.ndarray  # (3,) linear RGB
    loops: list[np.ndarray]  # each (N, 2), scene units


@dataclass
class ElementFrame:
    name: str
    paths: list[PathFrame]  # in paint order
    silhouette: list[np.ndarray]  # outer silhouette first, then holes
    fill_points: np.ndarray  # (P, 2) points of the element's fill mesh at this frame
    fill_faces: np.ndarray  # (F, 3) fixed topology
    fill_colors: np.ndarray  # (F, 3)


@dataclass
class Frame:
    index: int
    time: float  # animation time in [0, 1]
    elements: list[ElementFrame]


@dataclass
class ContainerShape:
    outer: np.ndarray  # (N, 2)
    holes: list[np.ndarray]

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.outer.min(axis=0), self.outer.max(axis=0)


def frame_times(frames: int, loop: bool) -> np.ndarray:
    """Frame times over [0, 1]. A looping packing leaves out t = 1, which is frame 0 again,
    so that the last frame leads seamlessly into the first."""
    if frames < 1:
        raise ValueError("frames must be at least 1")
    if loop:
        return np.arange(frames, dtype=np.float64) / frames
    if frames == 1:
        return np.zeros(1)
    return np.linspace(0.0, 1.0, frames)


def slice_vertices_at(element: PackedElement, t: float) -> np.ndarray:
    """The element's slice triangulation at time t: the two bounding slices, linearly interpolated."""
    return interpolate_slices(element.slice_times, element.slice_vertices, [t])[0]


def interpolate_slices(times: np.ndarray, slices: np.ndarray, at) -> np.ndarray:
    """The slices (S, V, 2) interpolated at every time of `at`: (len(at), V, 2). Element by element
    the same arithmetic as one time at a time, so the same bits."""
    at = np.asarray(at, dtype=np.float64)
    upper = np.clip(np.searchsorted(times, at, side="right"), 1, len(times) - 1)
    lower = upper - 1
    span = times[upper] - times[lower]
    moving = span > 0.0
    w = np.zeros(len(at))
    w[moving] = np.clip((at[moving] - times[lower][moving]) / span[moving], 0.0, 1.0)
    w = w[:, None, None]
    return (1.0 - w) * slices[lower] + w * slices[upper]


def scripted_areas(element: PackedElement, times) -> list[float] | None:
    """The area of the element's scripted animation alone at each time: the even-odd fill of its
    silhouette replayed on its rest slices (`rest_slice_vertices`, growth 1), interpolated at t
    as `slice_vertices_at` does for the packed slices, so interpolation shrinks both sides alike.
    None when the element did not keep its rest slices."""
    if element.rest_slice_vertices is None:
        return None

    rest = np.asarray(element.rest_slice_vertices, dtype=np.float64)
    areas = []
    for vertices in interpolate_slices(element.slice_times, rest, times):
        loops = [loop.replay(vertices, element.triangles) for loop in element.silhouette]
        areas.append(float(even_odd_shape(loops).area))
    return areas


def element_frame(element: PackedElement, t: float) -> ElementFrame:
    return _element_frame(element, slice_vertices_at(element, t))


def _element_frame(element: PackedElement, vertices: np.ndarray) -> ElementFrame:
    """The element's artwork replayed on its slice triangulation `vertices` (V, 2)."""
    tris = element.triangles
    paths = [PathFrame(color=p.color, loops=[loop.replay(vertices, tris) for loop in p.loops]) for p in element.paths]
    return ElementFrame(
        name=element.name,
        paths=paths,
        silhouette=[loop.replay(vertices, tris) for loop in element.silhouette],
        fill_points=element.fill.points.replay(vertices, tris),
        fill_faces=element.fill.faces,
        fill_colors=element.fill.face_colors,
    )


def frames_from_packing(packing: Packing, frames: int | None = None) -> list[Frame]:
    count = packing.frames if frames is None else frames
    times = frame_times(count, packing.loop)
    per_element = [interpolate_slices(e.slice_times, e.slice_vertices, times) for e in packing.elements]
    return [
        Frame(
            index=i,
            time=float(t),
            elements=[_element_frame(e, vertices[i]) for e, vertices in zip(packing.elements, per_element)],
        )
        for i, t in enumerate(times)
    ]


def container_shape(packing: Packing) -> ContainerShape:
    """The container at t = 0 (all of a static one; exporters.container.packing_container keeps an
    animated one's keys)."""
    return ContainerShape(outer=packing.container_outer, holes=list(packing.container_holes))


def element_keys(names) -> list[str]:
    """The names by which reports and provenance key elements: a repeated name gets #2, #3, ..."""
    seen: dict[str, int] = {}
    out = []
    for name in names:
        n = seen.get(name, 0)
        seen[name] = n + 1
        out.append(name if n == 0 else f"{name}#{n + 1}")
    return out
