"""Every gallery example packs at a reduced resolution within the frame bounds."""

import functools
import os
import tempfile
from dataclasses import replace

import pytest

from apak.pipeline import run
from apak_scene.examples import example_scenes

# Fewer slices and elements than the examples, and 500 iterations (or fewer): the bounds are those of every
# frame, not of a finished pack. The scenes whose guides sweep far between two slices keep more of
# them: a guide's step from one slice to the next grows as the slices thin out, and a pack stopped
# mid-growth can have it drag its element through a neighbour between two slices. Those many
# slices make snake_bird the lane's longest pack, so it stops at 300 iterations (17 s, not 27).
SLICES = {"snake_bird": 48}
ITERATIONS = {"snake_bird": 300}
REDUCED = {
    name: replace(
        scene,
        options=replace(
            scene.options,
            slices=SLICES.get(name, 16) if scene.options.slices > 1 else 1,
            boundary_samples=14,
            max_iterations=ITERATIONS.get(name, 500),
        ),
    )
    for name, scene in example_scenes(reduced=True).items()
}


@functools.cache
def frame_report(name: str) -> dict:
    """Pack the reduced example once, write its stage and check it as `apak check` does: every output
    frame, in-between frames included, pair by pair."""
    with tempfile.TemporaryDirectory() as folder:
        result = run(REDUCED[name], os.path.join(folder, f"{name}.usda"), measured=True)
    packing, report = result.packing, result.report
    crossing, size = report["crossing"], report["size_steadiness"]
    print(
        f"{name}: {len(packing.elements)} elements, {packing.iterations} iterations ({packing.stop_reason}), "
        f"coverage {report['coverage']['mean']:.3f}, overlap {report['overlap']['max']:.4%}, "
        f"outside {report['containment']['max']:.4%}, crossing {crossing['max']:.3f} "
        f"({crossing['frames_over']} frames over), size {size['median']:.3f} / {size['max']:.3f} ({size['worst']})"
    )
    return report


# The blender is the paper's failure case: its figures are reported (README), not bounded.
# One xdist group per scene: both tests of a scene run in the worker that packed it.
BOUNDED = [pytest.param(n, marks=pytest.mark.xdist_group(f"gallery-{n}")) for n in sorted(REDUCED) if n != "blender"]


@pytest.mark.parametrize("name", BOUNDED)
def test_every_frame_is_clear(name):
    report = frame_report(name)
    assert report["crossing"]["frames_over"] == 0, report["crossing"]["worst"]
    assert report["overlap"]["max"] <= 0.005
    assert report["containment"]["max"] <= 0.005


@pytest.mark.parametrize("name", BOUNDED)
def test_every_element_keeps_its_size(name):
    size = frame_report(name)["size_steadiness"]
    assert size["median"] <= 1.15 and size["max"] <= 1.5, size["worst"]
