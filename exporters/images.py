"""Frame sequences as image files through OpenImageIO: 8-bit sRGB PNG and half-float linear EXR.

Every file is written to a temporary name in its own folder and then renamed over the
final name, so a reader never sees half a file and an interrupted run leaves no partial
frame behind. The folder is checked (created if missing, tested for writing) before the
first frame is rendered, and a folder that cannot be written raises `SceneError`.

The small file helpers here (`ensure_folder`, `ensure_parent`) are shared by the other
file-writing exporters (video, SVG, envelope meshes).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from apak_scene.atomic import atomic_path
from apak_scene.errors import SceneError
from exporters.raster import DEFAULT_CONTAINER_COLOR, premultiply, rasterize_frame, to_uint8
from solver.result.frames import ContainerShape, Frame

SRGB_COLORSPACE = "srgb_rec709_scene"  # OIIO 3 name (the colour interop ID) for "sRGB"
LINEAR_COLORSPACE = "lin_rec709_scene"  # linear Rec.709 primaries, OIIO's "linear"


def ensure_folder(folder) -> Path:
    """Create `folder` if missing and make sure files can be written in it; SceneError if not."""
    path = Path(folder)
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".apak-probe-", dir=path)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise SceneError(f"cannot write output files in folder {str(path)!r}: {reason}") from None
    return path


def ensure_parent(path) -> Path:
    """The folder of an output file, checked as `ensure_folder` does; SceneError if unwritable."""
    target = Path(path)
    ensure_folder(target.parent if str(target.parent) else Path("."))
    return target


def write_image(path, pixels: np.ndarray, channel_format: str, colorspace: str, attributes: dict | None = None) -> Path:
    """Write an (H, W, C) array with OpenImageIO, atomically. `channel_format` is an OIIO
    type name ('uint8', 'half', 'float'); the array is converted to it on output."""
    target = Path(path)
    pixels = np.ascontiguousarray(pixels)
    h, w, c = pixels.shape
    spec = oiio.ImageSpec(w, h, c, channel_format)
    spec.channelnames = ("R", "G", "B", "A")[:c] if c in (3, 4) else tuple(f"c{i}" for i in range(c))
    if c == 4:
        spec.alpha_channel = 3
    spec.attribute("oiio:ColorSpace", colorspace)
    for key, value in (attributes or {}).items():
        spec.attribute(key, value)
    with atomic_path(target) as tmp:
        out = oiio.ImageOutput.create(str(tmp))
        if out is None:
            raise OSError(f"OpenImageIO cannot write {target}: {oiio.geterror()}")
        try:
            if not out.open(str(tmp), spec):
                raise OSError(f"OpenImageIO cannot open {target}: {out.geterror()}")
            if not out.write_image(pixels):
                raise OSError(f"OpenImageIO failed writing {target}: {out.geterror()}")
        finally:
            out.close()
    return target


def frame_name(index: int, extension: str, prefix: str = "frame_") -> str:
    return f"{prefix}{index:04d}.{extension}"


def write_png_sequence(
    frames: Sequence[Frame],
    container: ContainerShape,
    folder,
    size,
    alpha: bool = True,
    background=(1.0, 1.0, 1.0),
    container_color=DEFAULT_CONTAINER_COLOR,
    outlines: bool = False,
    supersample: int = 4,
    prefix: str = "frame_",
) -> list[Path]:
    """Render every frame to `folder/frame_0000.png`, ... : 8-bit, sRGB encoded from linear.

    With `alpha`, RGBA with straight alpha (transparent outside the container and in its
    holes); without, RGB flattened over `background` (linear). Files are numbered by
    position in `frames`. Returns the paths written, in order.
    """
    out_dir = ensure_folder(folder)
    return [
        write_image(
            out_dir / frame_name(i, "png", prefix),
            to_uint8(rgba, alpha=alpha, background=background),
            "uint8",
            SRGB_COLORSPACE,
        )
        for i, rgba in enumerate(
            _rasterized(
                frames,
                container,
                size,
                background=background,
                container_color=container_color,
                outlines=outlines,
                supersample=supersample,
            )
        )
    ]


def write_exr_sequence(
    frames: Sequence[Frame],
    container: ContainerShape,
    folder,
    size,
    background=(1.0, 1.0, 1.0),
    container_color=DEFAULT_CONTAINER_COLOR,
    outlines: bool = False,
    supersample: int = 4,
    prefix: str = "frame_",
    compression: str = "zip",
) -> list[Path]:
    """Render every frame to `folder/frame_0000.exr`, ... : half float, linear Rec.709,
    RGBA premultiplied by alpha (the OpenEXR convention). Returns the paths written."""
    out_dir = ensure_folder(folder)
    return [
        write_image(
            out_dir / frame_name(i, "exr", prefix),
            premultiply(rgba).astype(np.float16),
            "half",
            LINEAR_COLORSPACE,
            {"compression": compression},
        )
        for i, rgba in enumerate(
            _rasterized(
                frames,
                container,
                size,
                background=background,
                container_color=container_color,
                outlines=outlines,
                supersample=supersample,
            )
        )
    ]


def _rasterized(frames: Sequence[Frame], container: ContainerShape, size, **style):
    """Each frame's linear RGBA, one at a time (a sequence is never held in memory whole)."""
    for frame in frames:
        yield rasterize_frame(frame, container, size, **style)


def read_image(path, channel_format: str = "float") -> np.ndarray:
    """Read an image file with OpenImageIO as (H, W, C) in `channel_format` ('uint8', 'float')."""
    buf = oiio.ImageBuf(str(path))
    if buf.has_error:
        raise OSError(f"cannot read {path}: {buf.geterror()}")
    fmt = {"uint8": oiio.UINT8, "float": oiio.FLOAT, "half": oiio.HALF}[channel_format]
    pixels = buf.get_pixels(fmt)
    if pixels.ndim == 2:
        pixels = pixels[..., None]
    return pixels
