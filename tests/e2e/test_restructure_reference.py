"""A fixed-seed pack written as a packed stage must stay the same file, byte for byte (its wall
time aside), across refactors.

A change that alters the numbers on purpose regenerates tests/data/reference_packed_stage.usda with
`.venv/bin/python tests/e2e/test_restructure_reference.py` and says why in its commit.
"""

from __future__ import annotations

import os
import re
import sys

REFERENCE = os.path.join(os.path.dirname(__file__), "..", "data", "reference_packed_stage.usda")
# The one line that is not the packing: how long this run took.
WALL_TIME = re.compile(rb"wallTimeSeconds = [0-9.e+-]+")


def reference_scene():
    from scenes import small_scene

    # Coarse to fine, guides and a permutation loop: the run loop's stages all take part.
    return small_scene(count=4, slices=8, max_iterations=240, coarse_slices=4, refine_iterations=60, seed=3)


def write_reference(path: str) -> None:
    from exporters.usd_stage import write_packed_stage
    from solver.result.frames import frames_from_packing
    from solver.run.loop import pack

    packing = pack(reference_scene())
    write_packed_stage(packing, path, frames=frames_from_packing(packing))


def test_fixed_seed_pack_writes_the_reference_stage_byte_for_byte(tmp_path):
    written = tmp_path / "packed.usda"
    write_reference(str(written))
    with open(REFERENCE, "rb") as f:
        expected = f.read()
    assert WALL_TIME.sub(b"", written.read_bytes()) == WALL_TIME.sub(b"", expected)


if __name__ == "__main__":
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))  # tests/scenes.py
    write_reference(REFERENCE)
