"""--flatten: what rlottie renders, traced frame by frame into one keyframed outline.

For files whose features cannot be mapped (masks, mattes, trim paths, expressions, text): every
frame ip..op-1 is rendered by rlottie (the `rlottie-python` package) with its longer side
`RENDER_SIZE` pixels, its alpha traced at 0.5 with the mask tracer of `apak_scene.mask_import`,
and the largest region's outline kept (holes and smaller regions cannot keep their count from
frame to frame). The outlines are resampled to one point count by arc length, each frame's start
point the one nearest the previous frame's, turned counter-clockwise; the element's colour is the
mean rendered colour. The loop closes as a player's does, frame op being frame ip again.
Keys are chosen as for mapped files (`sample.point_keys`).
"""

from __future__ import annotations

import json

import numpy as np
import shapely

from ..errors import SceneError
from ..mask_import import trace_mask
from ..polygon import signed_area
from ..scene import Element, PathKey, VectorPath
from ..svg.colour import srgb_to_linear
from .document import read_document
from .geometry import resample_loop
from .sample import KEY_TOLERANCE, LOOP_CLOSE_FRACTION, close_loop, point_keys

RENDER_SIZE = 512  # pixels along the longer side
MAX_BAKED_FRAMES = 600  # frames rendered at most; longer animations are rendered at evenly spaced frames
MAX_OUTLINE_POINTS = 400
_SIMPLIFY_PX = 0.25


def rlottie_player(doc: dict, path: str | None = None):
    """rlottie (rlottie-python's LottieAnimation) playing the Lottie document `doc`, read from `path`
    (named in the error where rlottie-python is missing), with rlottie's model cache off. For
    --flatten, and for anything else that plays a document in rlottie (benchmarks.lottie_playback)."""
    try:
        from rlottie_python import LottieAnimation
    except ImportError:
        raise SceneError("--flatten needs rlottie-python (pip install rlottie-python)", file=path) from None
    # rlottie caches models by a key that rlottie-python leaves empty: without this, every file
    # after the first would render as the first.
    animation = LottieAnimation.from_data(json.dumps(doc))
    animation.lottie_configure_model_cache_size(0)
    return LottieAnimation.from_data(json.dumps(doc))


def read_baked_element(path: str, name: str, *, loop_close: bool = False) -> Element:
    doc = read_document(path)
    width, height = float(doc["w"]), float(doc["h"])
    scale = RENDER_SIZE / max(width, height)
    pixels_w, pixels_h = max(1, round(width * scale)), max(1, round(height * scale))
    ip, op = float(doc["ip"]), float(doc["op"])
    count = int(min(np.ceil(op - ip), MAX_BAKED_FRAMES))
    times = np.arange(count) / count
    animation = rlottie_player(doc, path)
    outlines, colours = [], []
    for t in times:
        frame = int(np.floor(ip + t * (op - ip)))
        rgba = np.asarray(
            animation.render_pillow_frame(frame_num=frame, width=pixels_w, height=pixels_h).convert("RGBA"),
            dtype=np.float64,
        )
        alpha = rgba[..., 3] / 255.0
        polys = trace_mask(alpha, 0.5)
        if not polys:
            raise SceneError(f"frame {frame} renders nothing", file=path, prim=f"frame {frame}")
        ring = polys[0].exterior.simplify(_SIMPLIFY_PX)
        loop = np.asarray(ring.coords)[:-1]
        # Pixels (y down) to the composition's units with y up, as mapped imports give.
        loop = np.column_stack([loop[:, 0] / scale, height - loop[:, 1] / scale])
        if signed_area(loop) < 0:
            loop = loop[::-1]
        outlines.append(loop)
        inside = alpha >= 0.5
        colours.append(rgba[..., :3][inside].mean(axis=0) / 255.0)
    points = min(MAX_OUTLINE_POINTS, max(len(lp) for lp in outlines))
    keyed = [resample_loop(outlines[0], points)]
    for loop in outlines[1:]:
        start = int(np.argmin(np.linalg.norm(loop - keyed[-1][0], axis=1)))
        keyed.append(resample_loop(np.roll(loop, -start, axis=0), points))
    keyed.append(keyed[0])  # frame op is frame ip again
    samples = np.stack(keyed)
    sample_t = np.concatenate([times, [1.0]])
    size = float(np.ptp(samples.reshape(-1, 2), axis=0).max())
    if loop_close:
        samples = close_loop(sample_t, samples, LOOP_CLOSE_FRACTION)
    tol = max(KEY_TOLERANCE * size, 0.5 / scale)  # a traced outline is no truer than half a pixel
    keys = point_keys(sample_t, samples, tol)
    colour = srgb_to_linear(np.clip(np.mean(colours, axis=0), 0.0, 1.0))
    if not shapely.Polygon(samples[0]).is_valid:
        raise SceneError("the traced outline of the first frame crosses itself", file=path)
    path_keys = [PathKey(float(sample_t[k]), [samples[k]]) for k in keys]
    return Element(name=name, prim_path="", paths=[VectorPath("baked", "", colour, path_keys)])
