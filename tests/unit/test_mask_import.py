"""Raster-mask import: tracing, channels, threshold, frame, and refusals."""

from __future__ import annotations

import math

import numpy as np
import OpenImageIO as oiio
import pytest
from shapely.geometry import LinearRing, Polygon

from apak_scene.errors import SceneError
from apak_scene.mask_import import read_mask_container, trace_mask


def write_image(path, pixels: np.ndarray, fmt="uint8"):
    pixels = np.asarray(pixels)
    if pixels.ndim == 2:
        pixels = pixels[:, :, None]
    h, w, c = pixels.shape
    out = oiio.ImageOutput.create(str(path))
    assert out is not None, oiio.geterror()
    assert out.open(str(path), oiio.ImageSpec(w, h, c, fmt)), out.geterror()
    assert out.write_image(pixels), out.geterror()
    out.close()
    return path


def disc_with_hole(n=240, r_out=100.0, r_in=40.0, cx=None, cy=None):
    cx = n / 2 if cx is None else cx
    cy = n / 2 if cy is None else cy
    yy, xx = np.mgrid[:n, :n] + 0.5  # pixel centres
    r = np.hypot(xx - cx, yy - cy)
    return (r <= r_out) & (r >= r_in)


def to_u8(mask):
    return (np.asarray(mask) * 255).astype(np.uint8)


def test_disc_with_hole_grey_png(tmp_path):
    p = write_image(tmp_path / "ring.png", to_u8(disc_with_hole()))
    c = read_mask_container(p)
    assert c.mask_asset == str(p)
    assert len(c.holes) == 1
    poly = Polygon(c.outer, c.holes)
    assert poly.is_valid
    assert poly.area == pytest.approx(math.pi * (100**2 - 40**2), rel=0.02)
    assert Polygon(c.holes[0]).area == pytest.approx(math.pi * 40**2, rel=0.03)
    assert LinearRing(c.outer).is_ccw and not LinearRing(c.holes[0]).is_ccw
    # the outline lies on the circle, within a pixel
    r = np.hypot(c.outer[:, 0] - 120, c.outer[:, 1] - 120)
    assert np.all(np.abs(r - 100) < 1.0)
    # simplified: far fewer vertices than boundary pixels
    assert len(c.outer) < 2 * math.pi * 100


def test_alpha_channel_used(tmp_path):
    m = disc_with_hole()
    rgba = np.zeros(m.shape + (4,), np.uint8)
    rgba[..., :3] = 255  # white everywhere: luminance would be a full mask
    rgba[..., 3] = to_u8(m)
    c = read_mask_container(write_image(tmp_path / "alpha.png", rgba))
    assert Polygon(c.outer, c.holes).area == pytest.approx(math.pi * (100**2 - 40**2), rel=0.02)
    assert len(c.holes) == 1


def test_opaque_rgba_uses_luminance(tmp_path):
    m = disc_with_hole()
    rgba = np.full(m.shape + (4,), 255, np.uint8)
    rgba[..., :3] = to_u8(m)[..., None]
    c = read_mask_container(write_image(tmp_path / "opaque.png", rgba))
    assert Polygon(c.outer, c.holes).area == pytest.approx(math.pi * (100**2 - 40**2), rel=0.02)


def test_rgb_luminance_and_threshold(tmp_path):
    img = np.zeros((64, 80, 3), np.float32)
    img[10:40, 20:60] = (0.6, 0.6, 0.6)  # a grey block, 30 x 40 pixels
    p = write_image(tmp_path / "grey.tif", img, "float")
    c = read_mask_container(p, threshold=0.5)
    # the boundary is interpolated: 0.5 lies 5/6 of the way from 0 to 0.6, a third of a pixel
    # inside the block's edge (and its corners are cut a little)
    assert Polygon(c.outer).area == pytest.approx((30 - 2 / 3) * (40 - 2 / 3), rel=0.01)
    with pytest.raises(SceneError, match="empty"):
        read_mask_container(p, threshold=0.7)


def test_y_up_pixel_frame(tmp_path):
    m = np.zeros((100, 50), np.uint8)
    m[0:20, 10:30] = 255  # top rows of the image
    c = read_mask_container(write_image(tmp_path / "top.png", m))
    xs, ys = c.outer[:, 0], c.outer[:, 1]
    # x from column 10 to 30, y up: the block sits at the top, y in [80, 100]
    assert xs.min() == pytest.approx(10, abs=0.6) and xs.max() == pytest.approx(30, abs=0.6)
    assert ys.min() == pytest.approx(80, abs=0.6) and ys.max() == pytest.approx(100, abs=0.6)


def test_largest_component_kept(tmp_path):
    n = 200
    yy, xx = np.mgrid[:n, :n] + 0.5
    big = np.hypot(xx - 60, yy - 100) <= 50
    small = np.hypot(xx - 165, yy - 100) <= 25
    c = read_mask_container(write_image(tmp_path / "two.png", to_u8(big | small)))
    assert Polygon(c.outer).area == pytest.approx(math.pi * 50**2, rel=0.02)
    assert c.outer[:, 0].max() < 115


def test_island_in_hole_nests():
    m = np.zeros((40, 40))
    m[2:38, 2:38] = 1
    m[8:32, 8:32] = 0
    m[15:25, 15:25] = 1
    polys = trace_mask(m, 0.5)
    assert len(polys) == 2
    assert len(polys[0].interiors) == 1 and len(polys[1].interiors) == 0
    assert polys[0].area == pytest.approx(36 * 36 - 24 * 24, abs=2)
    assert polys[1].area == pytest.approx(100, abs=1)


def test_empty_mask(tmp_path):
    with pytest.raises(SceneError, match="empty") as ei:
        read_mask_container(write_image(tmp_path / "empty.png", np.zeros((32, 32), np.uint8)))
    assert ei.value.file.endswith("empty.png")


def test_full_mask(tmp_path):
    with pytest.raises(SceneError, match="full"):
        read_mask_container(write_image(tmp_path / "full.png", np.full((32, 32), 255, np.uint8)))


def test_tiny_mask(tmp_path):
    m = np.zeros((32, 32), np.uint8)
    m[10:12, 10:12] = 255
    with pytest.raises(SceneError, match="too small"):
        read_mask_container(write_image(tmp_path / "tiny.png", m))


def test_not_an_image(tmp_path):
    p = tmp_path / "mask.png"
    p.write_text("this is not a PNG")
    with pytest.raises(SceneError, match="not a readable image") as ei:
        read_mask_container(p)
    assert ei.value.file == str(p)
    with pytest.raises(SceneError):
        read_mask_container(tmp_path / "missing.png")
