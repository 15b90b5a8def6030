"""GIF / MP4 writers and the SVG exporter, on hand-built frames."""

from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from PIL import Image
from shapely.geometry import Polygon

from exporters.images import write_png_sequence
from exporters.raster import rasterize_frame, to_uint8
from exporters.svg_export import frame_to_svg, hex_color, write_svg_sequence
from exporters.video import count_gif_frames, count_mp4_frames, read_gif, read_mp4, write_gif, write_mp4
from solver.result.frames import ContainerShape, ElementFrame, Frame, PathFrame

SVG = "{http://www.w3.org/2000/svg}"


def circle(center, radius, n=96):
    th = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.column_stack([center[0] + radius * np.cos(th), center[1] + radius * np.sin(th)])


def square(center, side):
    h = side / 2.0
    cx, cy = center
    return np.array([[cx - h, cy - h], [cx + h, cy - h], [cx + h, cy + h], [cx - h, cy + h]])


def element(name, paths):
    return ElementFrame(
        name=name,
        paths=paths,
        silhouette=[paths[0].loops[0]],
        fill_points=np.zeros((0, 2)),
        fill_faces=np.zeros((0, 3), dtype=np.int64),
        fill_colors=np.zeros((0, 3)),
    )


def container():
    return ContainerShape(outer=circle((1.0, 2.0), 10.0, 160), holes=[circle((6.0, 7.0), 1.5, 48)])


def moving_frames(count=5):
    """A square sliding right and a ring with a hole; every frame differs from the last."""
    frames = []
    for i in range(count):
        sq = square((-5.0 + 2.0 * i, 0.0), 3.0)
        ring = [circle((2.0, -4.0), 2.5), circle((2.0, -4.0), 1.0, 48)]
        frames.append(
            Frame(
                index=i,
                time=i / count,
                elements=[
                    element("square <1>", [PathFrame(np.array([0.9, 0.1, 0.05]), [sq])]),
                    element("ring", [PathFrame(np.array([0.05, 0.5, 0.1]), ring)]),
                ],
            )
        )
    return frames


def test_gif_from_arrays_and_from_pngs(tmp_path):
    frames = moving_frames(5)
    images = [to_uint8(rasterize_frame(f, container(), 64)) for f in frames]
    gif = write_gif(images, tmp_path / "anim" / "a.gif", fps=10)
    assert count_gif_frames(gif) == 5
    assert read_gif(gif).shape[1:3] == (64, 64)
    with Image.open(gif) as im:
        assert im.info.get("loop") == 0 and im.info.get("duration") == 100

    pngs = write_png_sequence(frames, container(), tmp_path / "png", 48)
    once = write_gif(pngs, tmp_path / "once.gif", fps=5, loop=False)
    assert count_gif_frames(once) == 5
    with Image.open(once) as im:
        assert "loop" not in im.info
    assert sorted(os.listdir(tmp_path)) == ["anim", "once.gif", "png"]  # no temporary left


def test_mp4_has_every_frame_and_even_size(tmp_path):
    frames = moving_frames(6)
    images = [to_uint8(rasterize_frame(f, container(), (65, 49)), alpha=False) for f in frames]
    mp4 = write_mp4(images, tmp_path / "a.mp4", fps=12)
    assert count_mp4_frames(mp4) == 6
    decoded = read_mp4(mp4)
    assert decoded.shape == (6, 50, 66, 3)
    # The picture survives the encoding: the first frame's corner is the white background.
    assert decoded[0, 2, 2].min() > 230
    assert os.listdir(tmp_path) == ["a.mp4"]


def test_video_rejects_mismatched_frames(tmp_path):
    a = np.zeros((16, 16, 3), dtype=np.uint8)
    b = np.zeros((16, 18, 3), dtype=np.uint8)
    with pytest.raises(ValueError):
        write_gif([a, b], tmp_path / "x.gif", fps=10)
    with pytest.raises(ValueError):
        write_mp4([], tmp_path / "x.mp4", fps=10)
    assert os.listdir(tmp_path) == []


def parse_path_data(d):
    """Loops from 'M x y L x y ... Z' path data, back in scene coordinates (y up)."""
    loops = []
    for sub in re.findall(r"M([^Z]*)Z", d):
        nums = np.array([float(v) for v in sub.replace("L", " ").split()])
        pts = nums.reshape(-1, 2)
        pts[:, 1] = -pts[:, 1]
        loops.append(pts)
    return loops


def evenodd_area(loops):
    """Area covered under the even-odd rule: the symmetric difference of the loops."""
    region = Polygon(loops[0])
    for loop in loops[1:]:
        region = region.symmetric_difference(Polygon(loop))
    return region.area


def test_svg_parses_and_keeps_geometry():
    frame = moving_frames(1)[0]
    cont = container()
    root = ET.fromstring(frame_to_svg(frame, cont))
    assert root.tag == f"{SVG}svg"
    vb = [float(v) for v in root.get("viewBox").split()]
    lo, hi = cont.bounds
    np.testing.assert_allclose(vb, [lo[0], -hi[1], hi[0] - lo[0], hi[1] - lo[1]], rtol=1e-5)

    paths = root.findall(f".//{SVG}path")
    assert len(paths) == 3  # the container, the square, the ring
    for p in paths:
        assert p.get("fill-rule") == "evenodd"
        assert re.fullmatch(r"#[0-9a-f]{6}", p.get("fill"))
    expected = [
        evenodd_area([cont.outer, *cont.holes]),
        evenodd_area(frame.elements[0].paths[0].loops),
        evenodd_area(frame.elements[1].paths[0].loops),
    ]
    for p, area in zip(paths, expected):
        assert abs(evenodd_area(parse_path_data(p.get("d"))) - area) / area < 1e-5
    assert paths[1].get("fill") == hex_color([0.9, 0.1, 0.05]) == "#f3593f"
    # The ring's hole really is a hole, and y was flipped: the square sits at y = 0, the ring below it.
    ring_loops = parse_path_data(paths[2].get("d"))
    assert len(ring_loops) == 2 and np.allclose(ring_loops[0].mean(axis=0), (2.0, -4.0), atol=1e-4)
    groups = root.findall(f"{SVG}g")
    assert [g.find(f"{SVG}title").text for g in groups] == ["square <1>", "ring"]


def test_svg_sequence_files(tmp_path):
    frames = moving_frames(3)
    paths = write_svg_sequence(frames, container(), tmp_path / "svg")
    assert [p.name for p in paths] == ["frame_0000.svg", "frame_0001.svg", "frame_0002.svg"]
    assert sorted(os.listdir(tmp_path / "svg")) == [p.name for p in paths]
    for p, frame in zip(paths, frames):
        root = ET.parse(p).getroot()
        sq = root.findall(f".//{SVG}path")[1]
        centre = parse_path_data(sq.get("d"))[0].mean(axis=0)
        np.testing.assert_allclose(centre, (-5.0 + 2.0 * frame.index, 0.0), atol=1e-4)
