"""The numpy rasteriser and the PNG / EXR sequence writers, on hand-built frames."""

from __future__ import annotations

import os

import numpy as np
import OpenImageIO as oiio
import pytest
from shapely.geometry import Polygon

from apak_scene.errors import SceneError
from exporters import images as images_mod
from exporters.images import write_exr_sequence, write_png_sequence
from exporters.raster import (
    coverage,
    linear_to_srgb,
    make_view,
    rasterize_frame,
    srgb_to_linear,
    to_uint8,
)
from solver.result.frames import ContainerShape, ElementFrame, Frame, PathFrame

RED = np.array([1.0, 0.0, 0.0])
GREEN = np.array([0.0, 1.0, 0.0])


def circle(center, radius, n=256):
    th = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.column_stack([center[0] + radius * np.cos(th), center[1] + radius * np.sin(th)])


def square(center, side):
    h = side / 2.0
    cx, cy = center
    return np.array([[cx - h, cy - h], [cx + h, cy - h], [cx + h, cy + h], [cx - h, cy + h]])


def element(name, paths, silhouette):
    return ElementFrame(
        name=name,
        paths=paths,
        silhouette=silhouette,
        fill_points=np.zeros((0, 2)),
        fill_faces=np.zeros((0, 3), dtype=np.int64),
        fill_colors=np.zeros((0, 3)),
    )


def scene(square_center=(-4.0, -3.0)):
    """A disc container (radius 10, a hole at (5, 5)), a square element and a ring element."""
    container = ContainerShape(outer=circle((0.0, 0.0), 10.0), holes=[circle((5.0, 5.0), 1.5, 128)])
    sq = square(square_center, 4.0)
    ring_outer = circle((3.0, -3.0), 2.5, 128)
    ring_inner = circle((3.0, -3.0), 1.0, 64)
    elements = [
        element("square", [PathFrame(RED, [sq])], [sq]),
        element("ring", [PathFrame(GREEN, [ring_outer, ring_inner])], [ring_outer, ring_inner]),
    ]
    return Frame(index=0, time=0.0, elements=elements), container


def pixel_polygon(view, shell, holes=()):
    """A scene polygon in the image's pixel coordinates, as shapely sees it."""
    return Polygon(view.to_pixels(shell), [view.to_pixels(h) for h in holes])


def test_container_alpha_matches_polygon_area():
    frame, container = scene()
    rgba = rasterize_frame(frame, container, 200)
    view = make_view(container, 200)
    assert rgba.shape == (200, 200, 4) and rgba.dtype == np.float32
    expected = pixel_polygon(view, container.outer, container.holes).area
    got = float(rgba[..., 3].sum())
    assert abs(got - expected) / expected < 0.02


def test_element_colour_coverage_matches_shapely():
    frame, container = scene()
    # A black container and background make the red and green channels the elements' coverage.
    rgba = rasterize_frame(frame, container, 256, background=(0, 0, 0), container_color=(0, 0, 0))
    view = make_view(container, 256)
    sq = frame.elements[0].paths[0].loops[0]
    ring = frame.elements[1].paths[0].loops
    sq_area = pixel_polygon(view, sq).area
    ring_area = pixel_polygon(view, ring[0], [ring[1]]).area
    assert abs(rgba[..., 0].sum() - sq_area) / sq_area < 0.02
    assert abs(rgba[..., 1].sum() - ring_area) / ring_area < 0.02


def test_holes_are_transparent_or_show_what_is_below():
    frame, container = scene()
    rgba = rasterize_frame(frame, container, 200, background=(0.2, 0.4, 0.6), container_color=(0.8, 0.8, 0.8))
    view = make_view(container, 200)
    # The container's hole: transparent, carrying the background colour.
    x, y = view.to_pixels(np.array([[5.0, 5.0]]))[0]
    px = rgba[int(y), int(x)]
    assert px[3] == 0.0
    np.testing.assert_allclose(px[:3], (0.2, 0.4, 0.6), atol=1e-6)
    # The ring's hole shows the container.
    x, y = view.to_pixels(np.array([[3.0, -3.0]]))[0]
    px = rgba[int(y), int(x)]
    assert px[3] == 1.0
    np.testing.assert_allclose(px[:3], (0.8, 0.8, 0.8), atol=1e-6)
    # Inside the square: its own colour; outside the container: transparent.
    x, y = view.to_pixels(np.array([[-4.0, -3.0]]))[0]
    np.testing.assert_allclose(rgba[int(y), int(x)], (1.0, 0.0, 0.0, 1.0), atol=1e-6)
    assert rgba[0, 0, 3] == 0.0 and rgba[-1, -1, 3] == 0.0


def test_edges_are_antialiased():
    frame, container = scene()
    rgba = rasterize_frame(frame, container, 128, supersample=4)
    a = rgba[..., 3]
    partial = a[(a > 0.0) & (a < 1.0)]
    assert len(partial) > 100  # the disc's rim
    assert len(np.unique(partial)) >= 8  # many levels of coverage, not a hard 0/1 edge
    hard = rasterize_frame(frame, container, 128, supersample=1)[..., 3]
    assert set(np.unique(hard)) <= {0.0, 1.0}


def test_view_keeps_aspect_and_puts_y_up():
    container = ContainerShape(outer=square((0.0, 0.0), 1.0) * [20.0, 10.0], holes=[])
    top = square((0.0, 3.0), 2.0)
    frame = Frame(0, 0.0, [element("top", [PathFrame(RED, [top])], [top])])
    rgba = rasterize_frame(frame, container, 300, background=(0, 0, 0), container_color=(0, 0, 0))
    h, w = rgba.shape[:2]
    assert w == 300 and abs(h - 300 * (10.0 + 0.8) / (20.0 + 0.8)) <= 1
    rows = np.flatnonzero(rgba[..., 0].sum(axis=1) > 0)
    assert rows.max() < h / 2  # scene y up is the image's upper half
    rgba = rasterize_frame(frame, container, (120, 80))
    assert rgba.shape == (80, 120, 4)


def test_outlines_darken_the_silhouette():
    frame, container = scene()
    plain = rasterize_frame(frame, container, 200)
    lined = rasterize_frame(frame, container, 200, outlines=True)
    view = make_view(container, 200)
    # Midpoint of the square's bottom edge.
    x, y = view.to_pixels(np.array([[-4.0, -5.0]]))[0]
    r, c = int(y), int(x)
    assert lined[r - 1 : r + 1, c, :3].sum() < plain[r - 1 : r + 1, c, :3].sum() - 0.5
    # Away from any edge nothing changes.
    x, y = view.to_pixels(np.array([[-4.0, -3.0]]))[0]
    np.testing.assert_allclose(lined[int(y), int(x)], plain[int(y), int(x)])


def test_nonzero_rule_unions_overlaps():
    a = np.array([[10.0, 10.0], [30.0, 10.0], [30.0, 30.0], [10.0, 30.0]])
    b = a + 10.0
    _, even = coverage([a, b], 64, 64, 2, "evenodd")
    _, nonzero = coverage([a, b], 64, 64, 2, "nonzero")
    assert abs(even.sum() - (400 + 400 - 2 * 100)) < 1e-3
    assert abs(nonzero.sum() - (400 + 400 - 100)) < 1e-3


def test_srgb_round_trip_and_uint8():
    x = np.linspace(0.0, 1.0, 101, dtype=np.float32)
    np.testing.assert_allclose(srgb_to_linear(linear_to_srgb(x)), x, atol=1e-5)
    rgba = np.zeros((1, 2, 4), dtype=np.float32)
    rgba[0, 0] = (0.5, 0.5, 0.5, 1.0)
    rgba[0, 1] = (1.0, 1.0, 1.0, 0.0)
    out = to_uint8(rgba)
    assert out.dtype == np.uint8 and out[0, 0, 0] == 188 and out[0, 0, 3] == 255 and out[0, 1, 3] == 0
    flat = to_uint8(rgba, alpha=False, background=(0.0, 0.0, 0.0))
    assert flat.shape == (1, 2, 3) and flat[0, 1, 0] == 0


def _spec(path):
    inp = oiio.ImageInput.open(str(path))
    assert inp is not None, oiio.geterror()
    try:
        return inp.spec()
    finally:
        inp.close()


def test_png_sequence_reads_back(tmp_path):
    frame, container = scene()
    frames = [frame, Frame(1, 0.5, scene((-3.0, -3.0))[0].elements)]
    folder = tmp_path / "new" / "png"
    paths = write_png_sequence(frames, container, folder, 96)
    assert [p.name for p in paths] == ["frame_0000.png", "frame_0001.png"]
    assert sorted(os.listdir(folder)) == ["frame_0000.png", "frame_0001.png"]  # no temporary left
    spec = _spec(paths[0])
    assert (spec.width, spec.height, spec.nchannels) == (96, 96, 4)
    assert spec.format == oiio.TypeDesc("uint8")
    assert oiio.ColorConfig().equivalent(spec.getattribute("oiio:ColorSpace"), "sRGB")
    pixels = oiio.ImageBuf(str(paths[0])).get_pixels(oiio.UINT8)
    view = make_view(container, 96)
    x, y = view.to_pixels(np.array([[0.0, 5.0]]))[0]
    # The default container grey (0.8 linear) is 231 in sRGB; alpha 255 inside, 0 outside.
    np.testing.assert_array_equal(pixels[int(y), int(x)], (231, 231, 231, 255))
    assert pixels[0, 0, 3] == 0
    alpha = pixels[..., 3].astype(np.float64) / 255.0
    expected = pixel_polygon(view, container.outer, container.holes).area
    assert abs(alpha.sum() - expected) / expected < 0.02

    rgb = write_png_sequence([frame], container, tmp_path / "rgb", (80, 60), alpha=False)
    spec = _spec(rgb[0])
    assert (spec.width, spec.height, spec.nchannels) == (80, 60, 3)
    pixels = oiio.ImageBuf(str(rgb[0])).get_pixels(oiio.UINT8)
    np.testing.assert_array_equal(pixels[0, 0], (255, 255, 255))  # white background


def test_exr_sequence_reads_back(tmp_path):
    frame, container = scene()
    paths = write_exr_sequence([frame], container, tmp_path / "exr", 64)
    assert [p.name for p in paths] == ["frame_0000.exr"]
    spec = _spec(paths[0])
    assert (spec.width, spec.height, spec.nchannels) == (64, 64, 4)
    assert spec.format == oiio.TypeDesc("half")
    assert spec.alpha_channel == 3 and tuple(spec.channelnames) == ("R", "G", "B", "A")
    pixels = oiio.ImageBuf(str(paths[0])).get_pixels(oiio.FLOAT)
    view = make_view(container, 64)
    x, y = view.to_pixels(np.array([[0.0, 5.0]]))[0]
    np.testing.assert_allclose(pixels[int(y), int(x)], (0.8, 0.8, 0.8, 1.0), atol=1e-3)  # linear
    assert np.all(pixels[0, 0] == 0.0)  # premultiplied: transparent is all zero
    edge = (pixels[..., 3] > 0.0) & (pixels[..., 3] < 1.0)
    assert edge.any() and np.all(pixels[..., :3][edge] <= pixels[..., 3:4][edge] + 1e-3)


def test_unwritable_folder_raises_before_rendering(tmp_path, monkeypatch):
    frame, container = scene()
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    rendered = []
    monkeypatch.setattr(images_mod, "rasterize_frame", lambda *a, **k: rendered.append(1))
    for writer in (write_png_sequence, write_exr_sequence):
        with pytest.raises(SceneError) as info:
            writer([frame], container, blocker / "frames", 32)
        assert str(blocker / "frames") in str(info.value)
    assert rendered == []


def test_failed_write_leaves_no_partial_file(tmp_path, monkeypatch):
    frame, container = scene()
    folder = tmp_path / "out"

    class BrokenOutput:
        @staticmethod
        def create(name):
            with open(name, "wb") as f:  # half a file, then the writer dies
                f.write(b"\x89PNG")
            raise RuntimeError("interrupted")

    fake = type("FakeOIIO", (), {"ImageSpec": oiio.ImageSpec, "ImageOutput": BrokenOutput})
    monkeypatch.setattr(images_mod, "oiio", fake)
    with pytest.raises(RuntimeError):
        write_png_sequence([frame], container, folder, 32)
    assert os.listdir(folder) == []
