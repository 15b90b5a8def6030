"""Animated GIF and H.264 MP4 from rendered frames (arrays or PNG files).

GIF goes through imageio's Pillow plugin, MP4 through imageio-ffmpeg's bundled ffmpeg
(libx264, yuv420p, so that browsers and editors play it). Both are written to a temporary
file beside the target and renamed into place. Frames with alpha are composited over an
opaque background first (in linear light), since neither format keeps a useful alpha.

Pillow stores a run of identical consecutive frames as one GIF frame shown for the sum
of their durations: the animation plays the same, but `count_gif_frames` then reports
fewer frames than were given.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from apak_scene.atomic import atomic_path
from exporters.images import ensure_parent, read_image
from exporters.raster import linear_to_srgb, srgb_to_linear


def _load(image) -> np.ndarray:
    """An image given as an array or a file path, as uint8 (H, W, 3|4)."""
    if isinstance(image, (str, os.PathLike)):
        pixels = read_image(image, "uint8")
    else:
        pixels = np.asarray(image)
        if pixels.dtype != np.uint8:
            raise ValueError(f"frames must be uint8 arrays, got {pixels.dtype}")
    if pixels.ndim == 2:
        pixels = pixels[..., None]
    if pixels.shape[-1] == 1:
        pixels = np.repeat(pixels, 3, axis=-1)
    if pixels.ndim != 3 or pixels.shape[-1] not in (3, 4):
        raise ValueError(f"frames must be (H, W, 3) or (H, W, 4), got shape {pixels.shape}")
    return pixels


def _opaque(pixels: np.ndarray, background) -> np.ndarray:
    """uint8 sRGB(A) to uint8 sRGB, alpha composited over `background` (8-bit sRGB) in linear light."""
    if pixels.shape[-1] == 3:
        return pixels
    a = pixels[..., 3:4].astype(np.float32) / 255.0
    if np.all(a >= 1.0):
        return np.ascontiguousarray(pixels[..., :3])
    fg = srgb_to_linear(pixels[..., :3].astype(np.float32) / 255.0)
    bg = srgb_to_linear(np.asarray(background, dtype=np.float32)[:3] / 255.0)
    out = linear_to_srgb(fg * a + bg * (1.0 - a))
    return np.round(out * 255.0).astype(np.uint8)


def _frames(images: Sequence, background) -> list[np.ndarray]:
    frames = [_opaque(_load(im), background) for im in images]
    if not frames:
        raise ValueError("no frames to write")
    shape = frames[0].shape
    for i, f in enumerate(frames):
        if f.shape != shape:
            raise ValueError(f"frame {i} is {f.shape[1]}x{f.shape[0]}, frame 0 is {shape[1]}x{shape[0]}")
    return frames


def write_gif(images: Sequence, path, fps: float, loop: bool = True, background=(255, 255, 255)) -> Path:
    """Write an animated GIF of `images` (uint8 (H, W, 3|4) arrays or image paths) at `fps`
    frames per second; `loop` repeats it forever, otherwise it plays once. Returns the path."""
    import imageio.v3 as iio

    if fps <= 0:
        raise ValueError("fps must be positive")
    target = ensure_parent(path)
    frames = _frames(images, background)
    kwargs = {"duration": 1000.0 / float(fps)}  # milliseconds per frame (GIF keeps 1/100 s)
    if loop:
        kwargs["loop"] = 0  # the NETSCAPE extension: 0 repeats forever; without it, it plays once
    with atomic_path(target) as tmp:
        iio.imwrite(tmp, np.stack(frames), plugin="pillow", extension=".gif", is_batch=True, **kwargs)
    return target


def _even(pixels: np.ndarray) -> np.ndarray:
    """Pad by repeating the last row / column so that both dimensions are even (yuv420p needs it)."""
    h, w = pixels.shape[:2]
    ph, pw = h % 2, w % 2
    if ph or pw:
        pixels = np.pad(pixels, ((0, ph), (0, pw), (0, 0)), mode="edge")
    return np.ascontiguousarray(pixels)


def write_mp4(images: Sequence, path, fps: float, quality: float = 8.0, background=(255, 255, 255)) -> Path:
    """Write an H.264 MP4 (yuv420p) of `images` (uint8 arrays or image paths) at `fps`.
    Odd sizes are padded by one pixel to even. Returns the path."""
    import imageio_ffmpeg

    if fps <= 0:
        raise ValueError("fps must be positive")
    target = ensure_parent(path)
    frames = [_even(f) for f in _frames(images, background)]
    h, w = frames[0].shape[:2]
    with atomic_path(target) as tmp:
        writer = imageio_ffmpeg.write_frames(
            str(tmp),
            (w, h),
            pix_fmt_in="rgb24",
            pix_fmt_out="yuv420p",
            fps=float(fps),
            codec="libx264",
            quality=quality,
            macro_block_size=1,  # sizes are already even; never let it rescale
            ffmpeg_log_level="error",
            output_params=["-movflags", "+faststart"],
        )
        writer.send(None)
        try:
            for f in frames:
                writer.send(f)
        finally:
            writer.close()
        if not os.path.exists(tmp) or os.path.getsize(tmp) == 0:
            raise OSError(f"ffmpeg wrote nothing for {target}")
    return target


def count_gif_frames(path) -> int:
    """The number of frames stored in a GIF."""
    import imageio.v3 as iio

    props = iio.improps(path, plugin="pillow", index=None)
    return int(props.n_images) if props.n_images is not None else int(props.shape[0])


def count_mp4_frames(path) -> int:
    """The number of frames in a video, counted by decoding it with ffmpeg."""
    import imageio_ffmpeg

    frames, _seconds = imageio_ffmpeg.count_frames_and_secs(str(path))
    return int(frames)


def read_gif(path) -> np.ndarray:
    """All frames of a GIF as (N, H, W, C) uint8."""
    import imageio.v3 as iio

    return iio.imread(path, plugin="pillow", index=None)


def read_mp4(path) -> np.ndarray:
    """All frames of a video as (N, H, W, 3) uint8."""
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(path), pix_fmt="rgb24")
    meta = reader.__next__()
    w, h = meta["size"]
    frames = [np.frombuffer(buf, dtype=np.uint8).reshape(h, w, 3) for buf in reader]
    return np.stack(frames) if frames else np.zeros((0, h, w, 3), dtype=np.uint8)
