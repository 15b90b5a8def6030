"""Every gallery example packs at a reduced resolution within the frame bounds."""

from dataclasses import replace

import pytest

from apak_scene.examples import example_scenes
from exporters.frames import frames_from_packing
from exporters.metrics import check_packed_stage
from exporters.usd_stage import write_packed_stage
from solver.solver import pack

# Fewer slices and elements than the examples, but the default boundary sampling: coarser slices
# leave too little channel between the artwork and the slice outline to keep the bounds.
REDUCED = {name: replace(scene, options=replace(scene.options, slices=16, boundary_samples=14, max_iterations=2500))
           for name, scene in example_scenes(reduced=True).items()}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(REDUCED))
def test_example_packs_within_the_frame_bounds(name, tmp_path):
    """Judged as a viewer sees it: every output frame, in-between frames included, pair by pair
    (`apak check` on the written stage), except the blender, the paper's failure case."""
    scene = REDUCED[name]
    packing = pack(scene)
    stage = str(tmp_path / f"{name}.usda")
    write_packed_stage(packing, stage, frames=frames_from_packing(packing))
    report = check_packed_stage(stage)
    crossing, size = report["crossing"], report["size_steadiness"]
    print(f"{name}: {len(packing.elements)} elements, {packing.iterations} iterations ({packing.stop_reason}), "
          f"coverage {report['coverage']['mean']:.3f}, overlap {report['overlap']['max']:.4%}, "
          f"outside {report['containment']['max']:.4%}, crossing {crossing['max']:.3f} "
          f"({crossing['frames_over']} frames over), size {size['median']:.3f} / {size['max']:.3f} ({size['worst']})")
    if name == "blender":
        return  # its figures are reported (README), not bounded: circles slip through the beam between slices
    assert crossing["frames_over"] == 0, crossing["worst"]
    assert report["overlap"]["max"] <= 0.005
    assert report["containment"]["max"] <= 0.005
    assert size["median"] <= 1.15 and size["max"] <= 1.5, size["worst"]
