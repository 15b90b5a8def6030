"""`apak render --meshes`: the slice triangulation kept in the packed stage, and drawn over each frame."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from apak_scene.errors import SceneError  # isort: skip  (registers the schema before pxr is used)
from pxr import Sdf, Usd, Vt  # isort: skip
from packings import TRIANGLES, envelope_faces, make_packing, square

from apak import cli
from exporters.images import read_image
from exporters.raster import MESH_BOUNDARY_WIDTH, SliceMesh, make_view, mesh_edges, rasterize_frame
from exporters.render import frame_meshes, render_packed_stage
from exporters.usd_stage import read_packed_stage, read_spacetime, write_packed_stage
from solver.result.frames import container_shape, frames_from_packing, slice_vertices_at
from solver.result.packing import PackedElement

SIZE = 256


def two_slice_element(name, start, end, color) -> PackedElement:
    """A square moving from `start` (t = 0) to `end` (t = 1), with only those two slices."""
    base = make_packing(names=(name,)).elements[0]
    color = np.asarray(color, dtype=np.float64)
    return dataclasses.replace(
        base,
        slice_times=np.array([0.0, 1.0]),
        slice_vertices=np.stack([square(start), square(end)]),
        paths=[dataclasses.replace(base.paths[0], color=color)],
        fill=dataclasses.replace(base.fill, face_colors=np.tile(color, (4, 1))),
        envelope_faces=envelope_faces(2),
    )


def write_stage(tmp_path, packing, frames=None, name="packed.usda"):
    out = tmp_path / name
    write_packed_stage(packing, out, frames=frames_from_packing(packing, frames))
    return out


def render_png(stage, folder, meshes: bool) -> np.ndarray:
    """Frame 0 of --png (with the frames asked for), through the command line, as uint8 RGBA."""
    argv = ["render", str(stage), "--png", str(folder), "--size", str(SIZE)] + (["--meshes"] if meshes else [])
    assert cli.main(argv) == 0
    return np.stack([read_image(p, "uint8") for p in sorted(folder.glob("*.png"))])


def changed(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per pixel, whether any channel differs (uint8 or float images)."""
    return np.any(np.abs(a.astype(np.float64) - b.astype(np.float64)) > 1e-6, axis=-1)


def pixel(view, point) -> tuple[int, int]:
    """The (row, column) of the pixel holding a scene point."""
    x, y = view.to_pixels(np.asarray(point, dtype=np.float64).reshape(1, 2))[0]
    return int(y), int(x)


def distance_to_segments(view, starts, ends) -> np.ndarray:
    """Per pixel (H, W), the distance in pixels from its centre to the nearest segment (scene units in)."""
    a, b = view.to_pixels(starts), view.to_pixels(ends)
    rows, cols = np.mgrid[0 : view.height, 0 : view.width]
    c = np.stack([cols.ravel() + 0.5, rows.ravel() + 0.5], axis=1)
    best = np.full(len(c), np.inf)
    for p, q in zip(a, b):
        d = q - p
        s = np.clip(((c - p) @ d) / max(float(d @ d), 1e-12), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(c - (p + s[:, None] * d), axis=1))
    return best.reshape(view.height, view.width)


def mesh_segments(vertices, triangles):
    edges = mesh_edges(triangles)
    return vertices[edges[:, 0]], vertices[edges[:, 1]]


# --------------------------------------------------------------------------------------------
# the stored triangulation


def test_slice_triangles_round_trip(tmp_path):
    packing = make_packing()
    out = write_stage(tmp_path, packing)
    stage = Usd.Stage.Open(Sdf.Layer.OpenAsAnonymous(str(out)))
    for element in packing.elements:
        data = stage.GetPrimAtPath(f"/Packing/Spacetime/{element.name}").GetCustomData()
        assert list(data["sliceTriangles"]) == element.triangles.reshape(-1).tolist()
    _container, tubes = read_spacetime(out)
    assert [t.name for t in tubes] == [e.name for e in packing.elements]
    for tube, element in zip(tubes, packing.elements):
        np.testing.assert_array_equal(tube.triangles, element.triangles)
        assert tube.triangles.dtype == np.int64
        np.testing.assert_array_equal(tube.boundary, element.boundary)


def drop_slice_triangles(path) -> None:
    """Make `path` a stage as written before the triangulation was kept."""
    layer = Sdf.Layer.FindOrOpen(str(path))
    for prim in layer.GetPrimAtPath("/Packing/Spacetime").nameChildren:
        data = dict(prim.customData)
        del data["sliceTriangles"]
        prim.customData = data
    layer.Save()


def test_older_stage_without_triangles_still_reads(tmp_path):
    out = write_stage(tmp_path, make_packing())
    drop_slice_triangles(out)
    _container, tubes = read_spacetime(out)
    assert all(t.triangles.shape == (0, 3) for t in tubes)


def test_bad_slice_triangles_name_the_attribute(tmp_path):
    out = write_stage(tmp_path, make_packing())
    layer = Sdf.Layer.FindOrOpen(str(out))
    prim = layer.GetPrimAtPath("/Packing/Spacetime/alpha")
    data = dict(prim.customData)
    data["sliceTriangles"] = Vt.IntArray([0, 1, 99])
    prim.customData = data
    layer.Save()
    with pytest.raises(SceneError, match="sliceTriangles"):
        read_spacetime(out)


# --------------------------------------------------------------------------------------------
# drawing


def test_raster_mesh_changes_only_pixels_near_its_edges():
    packing = make_packing(names=("alpha",))
    frame = frames_from_packing(packing, 1)[0]
    container = container_shape(packing)
    vertices = square((-2.0, 1.0))
    mesh = SliceMesh(vertices=vertices, triangles=TRIANGLES, boundary=np.arange(4), color=(0.0, 0.0, 0.0))
    plain = rasterize_frame(frame, container, SIZE)
    drawn = rasterize_frame(frame, container, SIZE, meshes=[mesh])
    view = make_view(container, SIZE)
    diff = changed(plain, drawn)
    # Midpoints of an interior edge (centre to corner 0) and of a boundary edge (corners 0 to 1).
    assert diff[pixel(view, 0.5 * (vertices[4] + vertices[0]))]
    assert diff[pixel(view, 0.5 * (vertices[0] + vertices[1]))]
    # Nothing away from the mesh's lines: not the middle of a triangle, not the far container.
    assert not diff[pixel(view, (vertices[4] + vertices[0] + vertices[1]) / 3.0)]
    near = distance_to_segments(view, *mesh_segments(vertices, TRIANGLES)) <= 0.5 * MESH_BOUNDARY_WIDTH + 1.0
    assert diff.any() and not (diff & ~near).any()


def test_cli_meshes_draw_each_frame_at_its_time(tmp_path):
    packing = make_packing()
    out = write_stage(tmp_path, packing, frames=5)
    plain = render_png(out, tmp_path / "plain", meshes=False)
    drawn = render_png(out, tmp_path / "meshes", meshes=True)
    assert plain.shape == drawn.shape and len(drawn) == 5
    container, frames, _info = read_packed_stage(out)
    view = make_view(container, SIZE)
    for i, frame in enumerate(frames):
        diff = changed(plain[i], drawn[i])
        starts, ends = [], []
        for element in packing.elements:
            v = slice_vertices_at(element, frame.time)
            a, b = mesh_segments(v, element.triangles)
            starts.append(a)
            ends.append(b)
            for p, q in zip(a, b):
                assert diff[pixel(view, 0.5 * (p + q))], (i, element.name, p, q)
        near = distance_to_segments(view, np.concatenate(starts), np.concatenate(ends))
        assert not (diff & (near > 0.5 * MESH_BOUNDARY_WIDTH + 1.0)).any(), f"frame {i} changed far from the meshes"


def test_two_slice_element_is_drawn_between_its_slices(tmp_path):
    packing = dataclasses.replace(
        make_packing(), elements=[two_slice_element("mover", (-3.0, 0.0), (3.0, 0.0), (0.9, 0.6, 0.1))], frames=3
    )
    out = write_stage(tmp_path, packing, frames=3)
    container, frames, _info = read_packed_stage(out)
    assert frames[1].time == pytest.approx(0.5)
    tube = read_spacetime(out)[1][0]
    np.testing.assert_allclose(frame_meshes(frames[1], [tube])[0].vertices, square((0.0, 0.0)), atol=1e-6)

    plain = render_png(out, tmp_path / "plain", meshes=False)[1]
    drawn = render_png(out, tmp_path / "meshes", meshes=True)[1]
    view = make_view(container, SIZE)
    diff = changed(plain, drawn)
    middle = square((0.0, 0.0))
    assert diff[pixel(view, 0.5 * (middle[0] + middle[1]))]  # bottom edge at the interpolated place
    assert diff[pixel(view, 0.5 * (middle[4] + middle[2]))]  # an interior edge there
    for end in ((-3.0, 0.0), (3.0, 0.0)):  # nothing where the slices themselves are
        corners = square(end)
        assert not diff[pixel(view, 0.5 * (corners[0] + corners[1]))]
        assert not diff[pixel(view, end)]


def test_older_stage_draws_boundary_loops_only(tmp_path):
    packing = make_packing(names=("alpha",))
    out = write_stage(tmp_path, packing, frames=1)
    drop_slice_triangles(out)
    plain = render_png(out, tmp_path / "plain", meshes=False)[0]
    drawn = render_png(out, tmp_path / "meshes", meshes=True)[0]
    container, frames, _info = read_packed_stage(out)
    view = make_view(container, SIZE)
    v = slice_vertices_at(packing.elements[0], frames[0].time)
    diff = changed(plain, drawn)
    assert diff[pixel(view, 0.5 * (v[0] + v[1]))]
    assert not diff[pixel(view, 0.5 * (v[4] + v[0]))]  # interior edges are not known, so not drawn


def test_cli_meshes_strip(tmp_path):
    out = write_stage(tmp_path, make_packing(), frames=6)
    for name, extra in (("plain.png", []), ("meshes.png", ["--meshes"])):
        assert cli.main(["render", str(out), "--strip", str(tmp_path / name), "--size", "128", *extra]) == 0
    plain = read_image(tmp_path / "plain.png", "uint8")
    drawn = read_image(tmp_path / "meshes.png", "uint8")
    assert plain.shape == drawn.shape
    assert changed(plain, drawn).sum() > 100


def test_render_meshes_reaches_gif(tmp_path):
    import imageio.v3 as iio

    out = write_stage(tmp_path, make_packing(), frames=2)
    render_packed_stage(out, gif=tmp_path / "plain.gif", size=64)
    written = render_packed_stage(out, gif=tmp_path / "meshes.gif", size=64, meshes=True)
    assert written["gif"] == str(tmp_path / "meshes.gif")
    plain, drawn = iio.imread(tmp_path / "plain.gif"), iio.imread(tmp_path / "meshes.gif")
    assert plain.shape == drawn.shape and changed(plain, drawn).any()
