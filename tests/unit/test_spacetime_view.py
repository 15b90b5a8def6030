"""Envelope meshes (GLB / PLY through trimesh) and the Fig. 5 style spacetime picture."""

from __future__ import annotations

import os

import numpy as np
import OpenImageIO as oiio
import pytest
import trimesh

from exporters.spacetime_view import element_color, envelope_meshes, render_spacetime_picture, write_envelope_mesh
from solver.elements.bound_art import BoundFill, BoundPoints
from solver.result.frames import ContainerShape
from solver.result.packing import PackedElement


def tube(name, center, radius, n_s=8, nb=20, guided=False):
    """A disc element (a fan of nb boundary vertices round a centre vertex) swaying along
    time, with its envelope: side quads between slices plus the two end caps."""
    th = np.linspace(0.0, 2.0 * np.pi, nb, endpoint=False)
    times = np.linspace(0.0, 1.0, n_s)
    ring = np.column_stack([np.cos(th), np.sin(th)]) * radius
    nv = nb + 1
    verts = np.zeros((n_s, nv, 2))
    for k, t in enumerate(times):
        c = np.asarray(center, dtype=float) + [0.8 * np.sin(2.0 * np.pi * t), 0.0]
        verts[k, :nb] = c + ring
        verts[k, nb] = c
    triangles = np.array([[nb, j, (j + 1) % nb] for j in range(nb)])
    faces = []
    for k in range(n_s - 1):
        for j in range(nb):
            a, b = k * nv + j, k * nv + (j + 1) % nb
            c, d = (k + 1) * nv + (j + 1) % nb, (k + 1) * nv + j
            faces += [[a, b, c], [a, c, d]]
    faces += [[nb, (j + 1) % nb, j] for j in range(nb)]
    last = (n_s - 1) * nv
    faces += [[last + nb, last + j, last + (j + 1) % nb] for j in range(nb)]
    none = BoundPoints(np.zeros(0, dtype=np.int64), np.zeros((0, 3)))
    return PackedElement(
        name=name,
        source_prim=f"/Scene/{name}",
        guided=guided,
        slice_times=times,
        slice_vertices=verts,
        triangles=triangles,
        boundary=np.arange(nb),
        paths=[],
        silhouette=[],
        fill=BoundFill(none, np.zeros((0, 3), dtype=np.int64), np.zeros((0, 3))),
        envelope_faces=np.array(faces, dtype=np.int64),
    )


def packing():
    elements = [
        tube("guided", (-3.0, 2.0), 1.5, guided=True),
        tube("a", (3.0, 2.0), 1.2),
        tube("b", (0.0, -3.0), 1.8, n_s=5, nb=16),
    ]
    th = np.linspace(0.0, 2.0 * np.pi, 96, endpoint=False)
    cont = ContainerShape(outer=np.column_stack([np.cos(th), np.sin(th)]) * 7.0, holes=[])
    return elements, cont


def used_counts(e):
    """(vertices, faces) of an element's envelope: only the vertices its faces use."""
    return len(np.unique(e.envelope_faces)), len(e.envelope_faces)


def test_envelope_meshes_scene():
    elements, _ = packing()
    scene = envelope_meshes(elements, time_scale=5.0)
    assert isinstance(scene, trimesh.Scene)
    assert list(scene.geometry) == ["guided", "a", "b"]
    for e, mesh in zip(elements, scene.geometry.values()):
        assert (len(mesh.vertices), len(mesh.faces)) == used_counts(e)
        assert mesh.vertices[:, 2].min() == 0.0 and mesh.vertices[:, 2].max() == pytest.approx(5.0)
        assert mesh.is_watertight  # the tube and its caps close
        assert mesh.volume > 0  # outward faces
        rgb = np.round(element_color(elements.index(e), e.guided) * 255)
        np.testing.assert_array_equal(mesh.visual.vertex_colors[:, :3], np.tile(rgb, (len(mesh.vertices), 1)))
    guided_rgb = element_color(0, True)
    assert guided_rgb[0] > guided_rgb[2] and element_color(1, False)[2] > element_color(1, False)[0]


def test_glb_round_trip(tmp_path):
    elements, _ = packing()
    path = write_envelope_mesh(elements, tmp_path / "env.glb", time_scale=4.0)
    assert os.listdir(tmp_path) == ["env.glb"]
    loaded = trimesh.load(path, process=False)
    assert isinstance(loaded, trimesh.Scene) and len(loaded.geometry) == 3
    got = sorted((len(m.vertices), len(m.faces)) for m in loaded.geometry.values())
    assert got == sorted(used_counts(e) for e in elements)


def test_ply_round_trip(tmp_path):
    elements, _ = packing()
    path = write_envelope_mesh(elements, tmp_path / "env.ply")
    mesh = trimesh.load(path, process=False)
    assert isinstance(mesh, trimesh.Trimesh)
    counts = [used_counts(e) for e in elements]
    assert len(mesh.vertices) == sum(v for v, _ in counts)
    assert len(mesh.faces) == sum(f for _, f in counts)
    colors = mesh.visual.vertex_colors[:, :3]
    np.testing.assert_array_equal(colors[0], np.round(element_color(0, True) * 255))
    assert len(np.unique(colors, axis=0)) == 3
    with pytest.raises(ValueError):
        write_envelope_mesh(elements, tmp_path / "env.stl")


def test_spacetime_picture(tmp_path):
    elements, cont = packing()
    path = render_spacetime_picture(elements, cont, tmp_path / "pics" / "spacetime.png", (320, 240))
    assert sorted(os.listdir(tmp_path / "pics")) == ["spacetime.png"]
    inp = oiio.ImageInput.open(str(path))
    spec = inp.spec()
    inp.close()
    assert (spec.width, spec.height) == (320, 240)
    pixels = oiio.ImageBuf(str(path)).get_pixels(oiio.UINT8)[..., :3].astype(int)
    assert pixels.std() > 10  # not blank
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 50  # shaded tubes, not a flat fill
    reds = (pixels[..., 0] > pixels[..., 2] + 60).sum()
    blues = (pixels[..., 2] > pixels[..., 0] + 60).sum()
    assert reds > 200 and blues > 200  # the guided tube and the unguided ones
