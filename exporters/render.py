"""`apak render`: every picture, video and vector output of a packed stage, from the stage alone.

Each frame is rasterised once and shared by the PNG sequence, the GIF and the MP4.
The animated outputs (GIF, MP4, Lottie, animated SVG) play the chosen frames at the stage's
frame rate.

With `meshes`, every raster output (PNG, EXR, GIF, MP4, strip) also shows what the solver
simulated: each element's slice triangulation, interpolated at the frame's time exactly as
`solver.result.frames.slice_vertices_at` does, drawn over the artwork; the spacetime envelopes of
the stage (`read_spacetime`) hold the slices.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from exporters.images import LINEAR_COLORSPACE, SRGB_COLORSPACE, ensure_folder, ensure_parent, frame_name, write_image
from exporters.key_reduction import check_tolerance
from exporters.lottie import write_lottie
from exporters.raster import SliceMesh, premultiply, rasterize_frame, to_uint8
from exporters.spacetime_view import render_spacetime_picture, write_envelope_mesh
from exporters.svg_animated import write_animated_svg
from exporters.svg_export import write_svg_sequence
from exporters.usd_stage import read_packed_stage, read_spacetime
from exporters.video import write_gif, write_mp4
from solver.result.frames import slice_vertices_at


def pick_frames(frames: list, count: int | None) -> list:
    """`count` evenly spaced frames of the animation (all of them when count is None or too large)."""
    if count is None or count >= len(frames):
        return frames
    if count < 1:
        raise ValueError("--frames must be at least 1")
    picks = np.floor(np.arange(count) * len(frames) / count).astype(int)
    return [frames[i] for i in picks]


MESH_DARKEN = 0.35  # the mesh is drawn in its element's colour times this: dark enough to stand out on the art
MESH_LIGHTEN = 0.7  # ... or, for an element dark already, moved this far towards white
DARK_LUMINANCE = 0.05  # linear luminance below which an element counts as dark
NO_COLOR = (0.0, 0.0, 0.0)


def frame_meshes(frame, tubes: list | None) -> list[SliceMesh] | None:
    """Each element's slice mesh at the frame's time, coloured after the element; None without `tubes`.

    `tubes` (from `read_spacetime`) come in the stage's element order, as do the frame's
    elements; a colour is taken only where the names agree, so a hand-edited stage still draws."""
    if tubes is None:
        return None
    meshes = []
    for k, tube in enumerate(tubes):
        art = frame.elements[k] if k < len(frame.elements) else None
        color = _mesh_color(art) if art is not None and art.name == tube.name else NO_COLOR
        meshes.append(
            SliceMesh(
                vertices=slice_vertices_at(tube, frame.time),
                triangles=tube.triangles,
                boundary=tube.boundary,
                color=color,
            )
        )
    return meshes


def _mesh_color(art) -> tuple:
    """The element's mean colour darkened; lightened instead when it is dark already, so the
    lines still show on the element's own art."""
    colors = np.asarray(art.fill_colors, dtype=np.float64).reshape(-1, 3)
    if not len(colors):
        return NO_COLOR
    mean = colors.mean(axis=0)
    luminance = float(mean @ (0.2126, 0.7152, 0.0722))
    shade = mean * MESH_DARKEN if luminance > DARK_LUMINANCE else mean + (1.0 - mean) * MESH_LIGHTEN
    return tuple(float(c) for c in shade)


def write_strip(
    frames: list, container, path, size: int, count: int = 4, outlines: bool = False, tubes: list | None = None
) -> None:
    """`count` evenly spaced frames side by side in one PNG: a quick picture of the whole animation.
    With `tubes` (`read_spacetime`), each frame's slice meshes are drawn over it."""
    picks = pick_frames(frames, count)
    tiles = [
        to_uint8(rasterize_frame(f, container, size, outlines=outlines, meshes=frame_meshes(f, tubes)), alpha=True)
        for f in picks
    ]
    ensure_parent(path)
    write_image(path, np.concatenate(tiles, axis=1), "uint8", SRGB_COLORSPACE)


def render_packed_stage(
    stage_path,
    png=None,
    exr=None,
    svg=None,
    gif=None,
    mp4=None,
    size=512,
    frames=None,
    outlines=False,
    strip=None,
    envelopes=None,
    spacetime=None,
    meshes=False,
    lottie=None,
    svg_animated=None,
    tolerance: float | None = None,
    progress: Callable[[str, int, int], None] | None = None,
) -> dict:
    """Write the requested outputs; returns {what: where}. `meshes` draws the slice meshes over
    the raster outputs (not the vector ones: SVG, Lottie, animated SVG). `tolerance` (scene
    units; default 0.01 % of the container's diagonal, 0 keeps every frame) bounds how far the
    key-reduced outputs (Lottie, animated SVG) stray from the frames. `progress` is called
    as progress(what, done, total): after each rasterised frame ("frames", i, frames), and before
    each other output is written ("writing gif", k, outputs)."""
    key_tolerance = None if tolerance is None else check_tolerance(tolerance)
    container, all_frames, info = read_packed_stage(stage_path)
    loop = bool(info.get("loop", False))
    key_times = info.get("key_times")  # where each element's motion turns: its keys in the stage
    tubes = read_spacetime(stage_path)[1] if meshes else None
    chosen = pick_frames(all_frames, frames)
    fps = float(info.get("fps", 30.0))
    png_dir = ensure_folder(png) if png else None
    exr_dir = ensure_folder(exr) if exr else None
    for target in (gif, mp4, strip, envelopes, spacetime, lottie, svg_animated):
        if target:
            ensure_parent(target)
    written: dict[str, str] = {}
    writers = [
        kind
        for kind, target in (
            ("svg", svg),
            ("svg_animated", svg_animated),
            ("lottie", lottie),
            ("gif", gif),
            ("mp4", mp4),
            ("strip", strip),
            ("envelopes", envelopes),
            ("spacetime", spacetime),
        )
        if target
    ]

    def writing(kind: str) -> None:
        if progress is not None:
            progress(f"writing {kind}", writers.index(kind), len(writers))

    video_frames = []
    for i, frame in enumerate(chosen):
        if not (png_dir or exr_dir or gif or mp4):
            break
        rgba = rasterize_frame(frame, container, size, outlines=outlines, meshes=frame_meshes(frame, tubes))
        if png_dir:
            write_image(png_dir / frame_name(i, "png"), to_uint8(rgba, alpha=True), "uint8", SRGB_COLORSPACE)
        if exr_dir:
            write_image(
                exr_dir / frame_name(i, "exr"),
                premultiply(rgba).astype(np.float16),
                "half",
                LINEAR_COLORSPACE,
                {"compression": "zip"},
            )
        if gif or mp4:
            video_frames.append(to_uint8(rgba, alpha=False))
        if progress is not None:
            progress("frames", i + 1, len(chosen))
    if png_dir:
        written["png"] = f"{png_dir} ({len(chosen)} frames)"
    if exr_dir:
        written["exr"] = f"{exr_dir} ({len(chosen)} frames)"
    if svg:
        writing("svg")
        write_svg_sequence(chosen, container, svg)
        written["svg"] = f"{svg} ({len(chosen)} frames)"
    if svg_animated:
        writing("svg_animated")
        write_animated_svg(
            chosen, container, svg_animated, fps, size, tolerance=key_tolerance, loop=loop, key_times=key_times
        )
        written["svg_animated"] = f"{svg_animated} ({len(chosen)} frames)"
    if lottie:
        writing("lottie")
        write_lottie(chosen, container, lottie, fps, size, tolerance=key_tolerance, loop=loop, key_times=key_times)
        written["lottie"] = f"{lottie} ({len(chosen)} frames)"
    if gif:
        writing("gif")
        write_gif(video_frames, gif, fps, loop=True)
        written["gif"] = str(gif)
    if mp4:
        writing("mp4")
        write_mp4(video_frames, mp4, fps)
        written["mp4"] = str(mp4)
    if strip:
        writing("strip")
        write_strip(all_frames, container, strip, size, outlines=outlines, tubes=tubes)
        written["strip"] = str(strip)
    if envelopes or spacetime:
        if tubes is None:
            tubes = read_spacetime(stage_path)[1]
        if envelopes:
            writing("envelopes")
            write_envelope_mesh(tubes, envelopes)
            written["envelopes"] = str(envelopes)
        if spacetime:
            writing("spacetime")
            render_spacetime_picture(tubes, container, spacetime, size)
            written["spacetime"] = str(spacetime)
    return written
