"""How a packed stage's Lottie output plays in rlottie against the project's own PNG frames.

    python -m benchmarks.lottie_playback PACKED.usda [--size 400] [--every 10] [--json FILE]

Renders the stage's PNG frames and its Lottie file (`apak render --png --lottie`, default key
tolerance) into a temporary folder, then plays every `--every`-th frame in rlottie and counts the
pixels whose colour differs from the PNG frame's by more than STRONG in some channel: both
antialias their edges, so a faithful curve differs by a few single pixels on sharp tips, where a
curve that bows off its outline (a spike, a bowed side) paints whole runs of them. Also plays the
container layer alone and reports its IoU against the container outline filled at pixel centres.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from apak_scene.lottie.baked import rlottie_player  # noqa: E402

# A channel off by more than this is not an antialiasing difference: rlottie and the rasteriser
# both write the same 8-bit colour inside flat areas.
STRONG = 0.3


def _on_white(rgba: np.ndarray) -> np.ndarray:
    rgba = np.asarray(rgba, dtype=np.float64) / 255.0
    return rgba[..., :3] * rgba[..., 3:] + (1.0 - rgba[..., 3:])


def container_iou(document: dict, stage_path) -> float:
    """The container layer played alone against the packed stage's outer outline, both as masks."""
    from PIL import Image, ImageDraw

    from exporters.raster import make_view
    from exporters.usd_stage import read_packed_stage

    alone = dict(document, layers=[layer for layer in document["layers"] if layer["nm"] == "container"])
    if len(alone["layers"]) != 1:
        raise ValueError(f"the document has {len(alone['layers'])} layers named container, not one")
    width, height = document["w"], document["h"]
    frame = rlottie_player(alone).render_pillow_frame(frame_num=0, width=width, height=height)
    played = np.asarray(frame)[..., 3] > 127
    container, _, _ = read_packed_stage(stage_path)
    outline = Image.new("1", (width, height))
    pixels = make_view(container, (width, height)).to_pixels(container.outer) - 0.5
    ImageDraw.Draw(outline).polygon([tuple(p) for p in pixels], fill=1)
    drawn = np.asarray(outline)
    return float((played & drawn).sum() / (played | drawn).sum())


def strong_pixels(document: dict, png_folder, indices) -> list[tuple[int, int]]:
    """(frame index, pixels off by more than STRONG) for each frame index."""
    from exporters.images import read_image

    player = rlottie_player(document)
    counts = []
    for index in indices:
        played = _on_white(
            player.render_pillow_frame(frame_num=index, width=document["w"], height=document["h"]).convert("RGBA")
        )
        drawn = read_image(os.path.join(png_folder, f"frame_{index:04d}.png"), "uint8")
        drawn = _on_white(drawn) if drawn.shape[-1] == 4 else np.asarray(drawn, dtype=np.float64) / 255.0
        counts.append((index, int((np.abs(played - drawn).max(axis=-1) > STRONG).sum())))
    return counts


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("stage")
    parser.add_argument("--size", type=int, default=400)
    parser.add_argument("--every", type=int, default=10)
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)

    from exporters.render import render_packed_stage

    with tempfile.TemporaryDirectory() as folder:
        film, png = os.path.join(folder, "packed.json"), os.path.join(folder, "png")
        render_packed_stage(args.stage, png=png, lottie=film, size=args.size)
        with open(film) as f:
            document = json.load(f)
        frame_count = int(round(document["op"] - document["ip"]))
        counts = strong_pixels(document, png, range(0, frame_count, args.every))
        iou = container_iou(document, args.stage)
    values = [n for _, n in counts]
    worst = max(counts, key=lambda c: c[1])
    result = {
        "stage": args.stage,
        "size": [document["w"], document["h"]],
        "frames_compared": len(counts),
        "strong_pixels_median": statistics.median(values),
        "strong_pixels_max": worst[1],
        "strong_pixels_max_frame": worst[0],
        "container_iou": iou,
    }
    print(
        f"{args.stage}: {len(counts)} frames at {document['w']}x{document['h']}: pixels off by more than "
        f"{STRONG}: median {result['strong_pixels_median']}, max {worst[1]} (frame {worst[0]}); "
        f"container IoU {iou:.4f}"
    )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
