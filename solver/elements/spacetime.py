"""Spacetime elements: a slice extruded over time (paper Sect. 3.1).

One element is n_s copies of its slice triangulation at times t_i = (i-1)/(n_s-1). Vertex k of
slice i has the element-local index i * nv + k. Boundary vertices are the first nb of every
slice, counter-clockwise, so the envelope and the time edges are plain index arithmetic.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from apak_scene.scene import Element
from solver.elements.animation import animate_slices
from solver.elements.slice_mesh import DEFAULT_OUTSIDE_THRESHOLD, SliceMesh, build_slice


class SpringClass(IntEnum):
    """The class of a spring, which picks its stiffness; `Model.spring_class` holds these values.
    Keep the values and their order: checkpoints and `apak stats` depend on them."""

    EDGE = 0
    SHEAR = 1
    NEGATIVE_SPACE = 2
    TIME = 3

    @property
    def label(self) -> str:
        """The class's key in `SpacetimeElement.springs` and its name in `apak stats`."""
        return self.name.lower()


@dataclass
class SpacetimeElement:
    """An element's spacetime proxy in its own unit-square frame, before placement."""

    element: Element
    mesh: SliceMesh
    slice_times: np.ndarray  # (n_s,) in [0, 1]
    rest_slices: np.ndarray  # (n_s, nv, 2) animated rest shape of every slice, unit-square coordinates
    springs: dict[str, np.ndarray]  # SpringClass label -> (k, 2) element-local vertex indices
    envelope_faces: np.ndarray  # (F, 3) element-local vertex indices, outward

    @property
    def slices(self) -> int:
        return len(self.slice_times)

    @property
    def vertices_per_slice(self) -> int:
        return len(self.mesh.rest_vertices)

    @property
    def boundary_count(self) -> int:
        return self.mesh.boundary_count

    @property
    def vertex_count(self) -> int:
        return self.slices * self.vertices_per_slice


def slice_times(n_s: int) -> np.ndarray:
    if n_s < 2:
        raise ValueError("an element needs at least 2 slices")
    return np.arange(n_s, dtype=np.float64) / (n_s - 1)


def _per_slice(edges: np.ndarray, n_s: int, nv: int) -> np.ndarray:
    """Copies of slice-local edges on every slice, as element-local indices."""
    offsets = (np.arange(n_s, dtype=np.int64) * nv)[:, None, None]
    return (edges[None, :, :].astype(np.int64) + offsets).reshape(-1, 2)


def _boundary_quads(nb: int, n_s: int, nv: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Corners A, B (boundary edge on slice j) and C, D (its copy on slice j+1) of every boundary quad,
    (n_s - 1, nb) each."""
    i = np.arange(nb, dtype=np.int64)
    j = np.arange(n_s - 1, dtype=np.int64)[:, None]
    a = j * nv + i
    b = j * nv + (i + 1) % nb
    return a, b, a + nv, b + nv


def time_edges(nb: int, n_s: int, nv: int) -> np.ndarray:
    """For boundary edge AB on slice j and its copy CD on slice j+1: edges AC, AD and BC."""
    a, b, c, d = _boundary_quads(nb, n_s, nv)
    pairs = np.stack([np.stack([a, c], -1), np.stack([a, d], -1), np.stack([b, c], -1)], axis=1)
    return pairs.reshape(-1, 2)


def envelope_faces(nb: int, n_s: int, nv: int) -> np.ndarray:
    """Triangles ABC and BDC of each boundary quad: two time edges and one boundary edge each.

    With the boundary counter-clockwise and t pointing up, both face outward.
    """
    a, b, c, d = _boundary_quads(nb, n_s, nv)
    faces = np.stack([np.stack([a, b, c], -1), np.stack([b, d, c], -1)], axis=1)
    return faces.reshape(-1, 3)


def end_caps(mesh: SliceMesh, n_s: int) -> np.ndarray:
    """The first slice's triangles facing -t and the last slice's facing +t: closes the envelope."""
    nv = len(mesh.rest_vertices)
    bottom = mesh.triangles[:, ::-1].astype(np.int64)
    top = mesh.triangles.astype(np.int64) + (n_s - 1) * nv
    return np.concatenate([bottom, top])


def spring_pairs(mesh: SliceMesh, n_s: int) -> dict[str, np.ndarray]:
    """Every spring of an element of n_s slices, by class label, as element-local vertex pairs."""
    nv, nb = len(mesh.rest_vertices), mesh.boundary_count
    return {
        SpringClass.EDGE.label: _per_slice(mesh.edges, n_s, nv),
        SpringClass.SHEAR.label: _per_slice(mesh.shear_edges, n_s, nv),
        SpringClass.NEGATIVE_SPACE.label: _per_slice(mesh.negative_space_edges, n_s, nv),
        SpringClass.TIME.label: time_edges(nb, n_s, nv),
    }


def extrude(
    element: Element,
    n_s: int,
    boundary_samples: int,
    interior_spacing: float,
    auto_boundary_samples: bool = True,
    boundary_sampling: str = "even",
) -> SpacetimeElement:
    """The element's tube of `n_s` slices; `auto_boundary_samples` lets spiky art get more boundary
    samples than asked for (solver.elements.slice_mesh, "Boundary sample count"), `boundary_sampling` says
    where they go ("even" or "fitted")."""
    threshold = DEFAULT_OUTSIDE_THRESHOLD if auto_boundary_samples else None
    mesh = build_slice(
        element,
        boundary_samples=boundary_samples,
        interior_spacing=interior_spacing,
        boundary_sampling=boundary_sampling,
        outside_threshold=threshold,
    )
    times = slice_times(n_s)
    return SpacetimeElement(
        element=element,
        mesh=mesh,
        slice_times=times,
        rest_slices=animate_slices(element, mesh, times),
        springs=spring_pairs(mesh, n_s),
        envelope_faces=envelope_faces(mesh.boundary_count, n_s, len(mesh.rest_vertices)),
    )


def subsample(st: SpacetimeElement, indices: np.ndarray) -> SpacetimeElement:
    """The same element with only the slices at `indices` (increasing, first and last included):
    its springs and envelope rebuilt for that many slices, its animation sampled where it was."""
    n_s = len(indices)
    return SpacetimeElement(
        element=st.element,
        mesh=st.mesh,
        slice_times=st.slice_times[indices],
        rest_slices=st.rest_slices[indices],
        springs=spring_pairs(st.mesh, n_s),
        envelope_faces=envelope_faces(st.boundary_count, n_s, st.vertices_per_slice),
    )


def element_sizes(st: SpacetimeElement, guided: bool) -> dict:
    """The `apak stats` figures of one element instance."""
    springs = {c.label: int(len(st.springs[c.label])) for c in SpringClass}
    springs["target_point"] = st.slices if guided else 0
    return {
        "vertices": st.vertex_count,
        "boundary_vertices": st.slices * st.boundary_count,
        "springs": springs,
        "envelope_triangles": int(len(st.envelope_faces)),
        "slices": st.slices,
        "boundary_samples": st.boundary_count,  # may exceed apak:option:boundarySamples (autoBoundarySamples)
    }


def total_sizes(per_element: list[dict]) -> dict:
    total = {"vertices": 0, "boundary_vertices": 0, "envelope_triangles": 0, "slices": 0}
    springs = {**{c.label: 0 for c in SpringClass}, "target_point": 0}
    for sizes in per_element:
        for key in total:
            total[key] += sizes[key]
        for key in springs:
            springs[key] += sizes["springs"][key]
    total["springs"] = springs
    total["springs_total"] = sum(springs.values())
    return total
