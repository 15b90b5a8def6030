"""Hand-made packings for exporter tests, and the slice-time bounds solver tests check a pack against."""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon

from solver.elements.bound_art import BoundFill, BoundPath, BoundPoints
from solver.result.frames import element_frame
from solver.result.packing import PackedElement, Packing

FRAMES = 12

# A square slice: boundary 0..3 counter-clockwise, centre 4, a fan of 4 triangles.
TRIANGLES = np.array([[4, 0, 1], [4, 1, 2], [4, 2, 3], [4, 3, 0]], dtype=np.int64)
CORNERS = BoundPoints(triangle=np.arange(4), bary=np.tile([0.0, 1.0, 0.0], (4, 1)))


def square(center, half=0.5):
    cx, cy = center
    return np.array(
        [[cx - half, cy - half], [cx + half, cy - half], [cx + half, cy + half], [cx - half, cy + half], [cx, cy]]
    )


def envelope_faces(n_slices: int, nv: int = 5) -> np.ndarray:
    faces = []
    for s in range(n_slices - 1):
        a, b = s * nv, (s + 1) * nv
        for i in range(4):
            j = (i + 1) % 4
            faces += [[a + i, a + j, b + j], [a + i, b + j, b + i]]
    last = (n_slices - 1) * nv
    for i in range(4):
        j = (i + 1) % 4
        faces += [[4, j, i], [last + 4, last + i, last + j]]
    return np.array(faces, dtype=np.int64)


def make_element(name, start, end, color) -> PackedElement:
    times = np.array([0.0, 0.5, 1.0])
    centers = [np.asarray(start) + t * (np.asarray(end) - np.asarray(start)) for t in times]
    fill_points = BoundPoints(
        triangle=np.array([0, 0, 1, 2, 3]),
        bary=np.array([[0, 1, 0], [0, 0, 1], [0, 0, 1], [0, 0, 1], [1, 0, 0]], dtype=np.float64),
    )
    return PackedElement(
        name=name,
        source_prim=f"/Scene/Library/{name}",
        guided=name.startswith("b"),
        slice_times=times,
        slice_vertices=np.stack([square(c) for c in centers]),
        triangles=TRIANGLES,
        boundary=np.arange(4),
        paths=[BoundPath(name="body", color=np.asarray(color, dtype=np.float64), loops=[CORNERS])],
        silhouette=[CORNERS],
        fill=BoundFill(
            points=fill_points,
            faces=np.array([[4, 0, 1], [4, 1, 2], [4, 2, 3], [4, 3, 0]], dtype=np.int64),
            face_colors=np.array([color, color, [0.1, 0.2, 0.3], color], dtype=np.float64),
        ),
        envelope_faces=envelope_faces(3),
    )


def circle(center, radius, n):
    a = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.column_stack([center[0] + radius * np.cos(a), center[1] + radius * np.sin(a)])


def make_packing(names=("alpha", "beta"), loop=False) -> Packing:
    starts = [(-3.0, -1.0), (0.0, -3.0), (-2.0, 2.0)]
    ends = [(3.0, -1.0), (0.0, 3.0), (2.0, 2.5)]
    colors = [(0.9, 0.2, 0.1), (0.1, 0.4, 0.9), (0.2, 0.8, 0.2)]
    return Packing(
        scene_path="/scenes/test_scene.usda",
        container_outer=circle((0.0, 0.0), 5.0, 32),
        container_holes=[circle((2.0, 2.0), 0.8, 16)],
        elements=[make_element(n, starts[i % 3], ends[i % 3], colors[i % 3]) for i, n in enumerate(names)],
        loop=loop,
        frames=FRAMES,
        frames_per_second=24.0,
        iterations=np.int64(321),
        stop_reason="stop-distance",
        wall_time_s=np.float32(1.25),
        seed=7,
        device="cpu",
        options={
            "apak:option:slices": np.int32(3),
            "apak:option:timestep": np.float64(0.01),
            "apak:option:loop": np.bool_(loop),
        },
        sizes={"vertices": 30, "springs": {"edge": np.int64(48), "time": 10}, "envelopeTriangles": 64},
    )


def shapes_at(packing, t):
    polys = []
    for e in packing.elements:
        sil = element_frame(e, float(t)).silhouette
        polys.append(Polygon(sil[0], sil[1:]).buffer(0))
    return polys


def assert_packing_bounds(scene, packing):
    """At every slice time: overlap and containment within 0.5% of the container, coverage at least 35%."""
    container = Polygon(scene.container.outer, scene.container.holes)
    area = container.area
    coverage = []
    for t in packing.elements[0].slice_times:
        polys = shapes_at(packing, t)
        overlap = sum(polys[i].intersection(polys[j]).area for i in range(len(polys)) for j in range(i + 1, len(polys)))
        outside = sum(p.difference(container).area for p in polys)
        assert overlap <= 0.005 * area
        assert outside <= 0.005 * area
        coverage.append(shapely.union_all(polys).intersection(container).area / area)
    assert np.mean(coverage) >= 0.35
