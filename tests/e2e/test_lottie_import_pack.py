"""The Lottie icons example end to end: imported from its Lottie files, packed quickly, every frame
within the bounds `apak check` gates on, and the packing's Lottie output played back in rlottie."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from rlottie_python import LottieAnimation

from apak.cli import main as apak
from benchmarks.lottie_playback import container_iou

ROOT = Path(__file__).resolve().parents[2]
ICONS = ROOT / "examples" / "lottie_icons"
BOUNDS = "crossing=0.1,overlap=0.005,size=1.15,size_max=1.5,outside=0.005"
FRAMES = 16
# rlottie's antialiased rim against a polygon filled at pixel centres: measured 0.986 at 160 x 120
# px. The curve chain held only at its vertices, which bowed the straight sides in, scored 0.77.
MIN_CONTAINER_IOU = 0.98


def test_lottie_icons_import_pack_check_and_play(tmp_path, capsys):
    scene, packed, film = tmp_path / "icons.usda", tmp_path / "packed.usda", tmp_path / "packed.json"
    files = [
        str(ICONS / f"{name}.json") for name in ("turning_star", "morphing_blob", "flapping_bird", "bouncing_drop")
    ]
    assert apak(["import-lottie", *files, "--container", str(ICONS / "frame.json"), "-o", str(scene)]) == 0
    # A quick pack: the draft preset's short run, with enough slices for a star that turns once round.
    pack = ["pack", str(scene), "-o", str(packed), "--preset", "draft", "--slices", "16", "--frames", str(FRAMES)]
    assert apak([*pack, "--set", "elementCount=6", "--threads", "1", "--quiet"]) == 0
    assert apak(["check", str(packed), "--fail-on", BOUNDS, "--quiet"]) == 0, capsys.readouterr().out
    assert apak(["render", str(packed), "--lottie", str(film), "--size", "160", "--quiet"]) == 0
    doc = json.loads(film.read_text())
    assert doc["op"] == FRAMES and len(doc["layers"]) == 7  # six elements and the container
    animation = LottieAnimation.from_file(str(film))
    animation.lottie_configure_model_cache_size(0)  # rlottie-python's cache key is empty: never share models
    animation = LottieAnimation.from_file(str(film))
    assert animation.lottie_animation_get_totalframe() == FRAMES + 1  # rlottie counts ip..op inclusive
    first, middle = (
        np.asarray(animation.render_pillow_frame(frame_num=k, width=doc["w"], height=doc["h"]).convert("RGB"))
        for k in (0, FRAMES // 2)
    )
    assert first.std() > 10  # elements drawn over the container, not a blank frame
    assert np.abs(first.astype(int) - middle).mean() > 1  # and they move
    # The container layer, played alone, covers the pixels of the packed stage's container outline:
    # the rounded rectangle, not a curve chain bowed in between its corners.
    iou = container_iou(doc, packed)
    assert iou >= MIN_CONTAINER_IOU, iou
