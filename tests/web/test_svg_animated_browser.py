"""The animated SVG in a real browser: headless Chromium, driven over the DevTools protocol
(docs/check_site.py's Page), shows at time k / fps the picture of the PNG frame k, at two times of a disc
going round, one of them a frame the key reduction left out (the browser interpolates it). Skipped
where no Chromium is installed; `make test-web` installs it (Debian's `chromium`) and runs this."""

from __future__ import annotations

import base64
import io
import sys
from pathlib import Path

import numpy as np
import pytest

from exporters.raster import DEFAULT_CONTAINER_COLOR, rasterize_frame, to_uint8
from exporters.svg_animated import write_animated_svg
from exporters.svg_export import srgb_color
from solver.result.frames import ContainerShape, ElementFrame, Frame, PathFrame

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "docs"))
from check_site import Page, find_browser, start  # noqa: E402  (docs/ is no package)

BROWSER = find_browser(None)
pytestmark = pytest.mark.skipif(BROWSER is None, reason="no Chromium installed (make test-web installs it)")

FRAMES, FPS = 48, 24.0
# A tenth of a pixel short of a pixel: a chord over two frames of the disc's circle strays less.
TOLERANCE = 0.005
SIDE = 120  # the SVG's pixels; the container fills them
# The raster view leaves a margin of 2 % of the container's side on each side (exporters.raster.MARGIN):
# at SIDE * 1.04 pixels the container spans SIDE pixels exactly, from pixel 2.4 on.
RASTER_SIZE, RASTER_OFFSET = 125, 2
# Both antialias, so they differ on edge pixels only (as the Lottie test finds for rlottie): bounds on
# the mean absolute sRGB difference and on the overlap of the disc's pixels.
MAX_MEAN_DIFFERENCE = 0.01
MIN_DISC_IOU = 0.85


def _disc_frames() -> tuple[ContainerShape, list[Frame]]:
    """A disc going round a circle in a square container: every frame is a turn."""
    square = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])
    angles = np.linspace(0.0, 2.0 * np.pi, 48, endpoint=False)
    disc = 0.12 * np.column_stack([np.cos(angles), np.sin(angles)])
    frames = []
    for k in range(FRAMES):
        a = 2.0 * np.pi * k / FRAMES
        loop = disc + 0.3 * np.array([np.cos(a), np.sin(a)])
        element = ElementFrame(
            name="disc",
            paths=[PathFrame(np.array([0.8, 0.1, 0.1]), [loop])],
            silhouette=[loop],
            fill_points=np.zeros((0, 2)),
            fill_faces=np.zeros((0, 3), dtype=np.int64),
            fill_colors=np.zeros((0, 3)),
        )
        frames.append(Frame(index=k, time=k / FRAMES, elements=[element]))
    return ContainerShape(outer=square, holes=[]), frames


@pytest.fixture
def page(tmp_path):
    """A page of a headless Chromium (docs/check_site.py's), without scrollbars over the picture."""
    process, port = start(BROWSER, str(tmp_path / "profile"), "--hide-scrollbars")
    page = Page(port)
    try:
        yield page
    finally:
        page.close()
        process.kill()
        process.wait()


def _screenshot(page: Page, seconds: float) -> np.ndarray:
    """The page at animation time `seconds`, as sRGB floats (H, W, 3)."""
    import imageio.v3 as iio

    page.evaluate(
        f"document.documentElement.pauseAnimations(); document.documentElement.setCurrentTime({seconds!r});"
        "new Promise(done => requestAnimationFrame(() => requestAnimationFrame(done)))"
    )
    shot = page.call(
        "Page.captureScreenshot", format="png", clip={"x": 0, "y": 0, "width": SIDE, "height": SIDE, "scale": 1}
    )
    rgba = iio.imread(io.BytesIO(base64.b64decode(shot["data"])))
    return np.asarray(rgba, dtype=np.float64)[..., :3] / 255.0


def _png_frame(frame: Frame, container: ContainerShape) -> np.ndarray:
    """The project's PNG frame of the container's pixels, as sRGB floats (H, W, 3)."""
    rgba = to_uint8(rasterize_frame(frame, container, RASTER_SIZE), alpha=True)
    crop = rgba[RASTER_OFFSET : RASTER_OFFSET + SIDE, RASTER_OFFSET : RASTER_OFFSET + SIDE]
    return np.asarray(crop, dtype=np.float64)[..., :3] / 255.0


def _disc(rgb: np.ndarray) -> np.ndarray:
    return np.abs(rgb - srgb_color(DEFAULT_CONTAINER_COLOR)).max(axis=2) > 0.25


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max(int((a | b).sum()), 1))


def test_chromium_plays_the_animated_svg_as_the_png_frames(page, tmp_path):
    container, frames = _disc_frames()
    svg = write_animated_svg(frames, container, tmp_path / "disc.svg", FPS, SIDE, tolerance=TOLERANCE, loop=True)
    keyed = svg.read_text().split('keyTimes="')[1].split('"')[0].split(";")
    # Frame 9 is no key, frame 30 is (every other frame is left out of the turning motion).
    assert len(keyed) < FRAMES and f"{9 / FRAMES:.8g}" not in keyed and f"{30 / FRAMES:.8g}" in keyed
    page.call("Emulation.setDeviceMetricsOverride", width=SIDE, height=SIDE, deviceScaleFactor=1, mobile=False)
    page.goto(Path(svg).as_uri())
    shown = {k: _screenshot(page, k / FPS) for k in (9, 30)}
    for k, picture in shown.items():
        png = _png_frame(frames[k], container)
        assert picture.shape == png.shape
        assert float(np.abs(picture - png).mean()) < MAX_MEAN_DIFFERENCE, k
        assert _iou(_disc(picture), _disc(png)) >= MIN_DISC_IOU, k
    # The two times show two pictures: the disc has gone round.
    assert _iou(_disc(shown[9]), _disc(shown[30])) < 0.1
