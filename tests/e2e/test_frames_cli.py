"""Frames from a packing, and the CLI end to end: pack, render, demo."""

import os

import numpy as np
import OpenImageIO as oiio
import pytest
from pxr import Usd, UsdGeom
from scenes import circle, element, small_scene

from apak.cli import main
from apak_scene.author import write_scene
from exporters.plots import PLOT_NAMES
from exporters.video import count_gif_frames, count_mp4_frames
from solver.elements.spacetime import extrude
from solver.result.frames import element_frame, frame_times
from solver.result.packing import PackedElement

# Its tests share a module fixture: one xdist worker runs them all, and the fixture once.
pytestmark = pytest.mark.xdist_group("frames_cli")


def unpacked_element(e, n_s=4):
    """A PackedElement straight from the extrusion, in the element's own coordinates: no deformation."""
    st = extrude(e, n_s, 14, 0.2)
    mesh = st.mesh
    return PackedElement(
        name=e.name,
        source_prim="",
        guided=False,
        slice_times=st.slice_times,
        slice_vertices=np.stack([mesh.from_unit(s) for s in st.rest_slices]),
        triangles=mesh.triangles,
        boundary=np.arange(mesh.boundary_count),
        paths=mesh.paths,
        silhouette=mesh.silhouette,
        fill=mesh.fill,
        envelope_faces=st.envelope_faces,
    )


def test_without_deformation_replay_gives_the_input_paths():
    e = element("disc", circle(2.0, 30, centre=(5.0, -1.0)))
    packed = unpacked_element(e)
    frame = element_frame(packed, 0.37)
    np.testing.assert_allclose(frame.paths[0].loops[0], e.paths[0].keys[0].loops[0], atol=1e-9)


def test_frames_at_slice_times_equal_the_slice_geometry():
    packed = unpacked_element(element("disc", circle(1.0, 24)), n_s=5)
    rng = np.random.default_rng(1)
    packed.slice_vertices = packed.slice_vertices + rng.normal(0, 0.01, packed.slice_vertices.shape)
    for i, t in enumerate(packed.slice_times):
        frame = element_frame(packed, float(t))
        expected = packed.fill.points.replay(packed.slice_vertices[i], packed.triangles)
        np.testing.assert_allclose(frame.fill_points, expected, atol=1e-12)


def test_looping_frame_times_leave_out_t1():
    np.testing.assert_allclose(frame_times(4, loop=True), [0, 0.25, 0.5, 0.75])
    np.testing.assert_allclose(frame_times(3, loop=False), [0, 0.5, 1.0])


@pytest.fixture(scope="module")
def packed_stage(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cli")
    scene_path = str(folder / "scene.usda")
    write_scene(small_scene(count=4, slices=8, frames=12, max_iterations=200, k_boundary=40.0), scene_path)
    out = str(folder / "packed.usda")
    assert main(["pack", scene_path, "-o", out, "--quiet"]) == 0
    return folder, out


def test_pack_writes_a_packed_stage_with_frame_samples(packed_stage):
    _, out = packed_stage
    stage = Usd.Stage.Open(out)
    assert stage.GetDefaultPrim().GetPath() == "/Packing"
    elements = stage.GetPrimAtPath("/Packing/Elements").GetChildren()
    assert len(elements) == 6
    for prim in elements:
        # Keys at the element's slice times (between frames), the first and last frame among them
        # (the rest where the reduction keeps them), one set for an element's Fill and Outline.
        fill = UsdGeom.Mesh(prim.GetChild("Fill")).GetPointsAttr().GetTimeSamples()
        assert fill[0] == 0.0 and fill[-1] == 11.0 and len(fill) < 12
        assert not set(fill[1:-1]) & set(range(12))  # slice times fall between this packing's frames
        assert UsdGeom.BasisCurves(prim.GetChild("Outline")).GetPointsAttr().GetTimeSamples() == fill
    assert stage.GetPrimAtPath("/Packing").GetCustomDataByKey("stopReason") in ("stop-distance", "max-iterations")


def test_render_every_output(packed_stage):
    folder, out = packed_stage
    o = lambda name: str(folder / name)  # noqa: E731
    assert (
        main(
            [
                "render",
                out,
                "--png",
                o("png"),
                "--exr",
                o("exr"),
                "--svg",
                o("svg"),
                "--gif",
                o("a.gif"),
                "--mp4",
                o("a.mp4"),
                "--strip",
                o("strip.png"),
                "--envelopes",
                o("env.glb"),
                "--spacetime",
                o("st.png"),
                "--size",
                "96",
            ]
        )
        == 0
    )
    assert len(os.listdir(o("png"))) == 12 and len(os.listdir(o("exr"))) == 12 and len(os.listdir(o("svg"))) == 12
    spec = oiio.ImageInput.open(os.path.join(o("png"), "frame_0000.png")).spec()
    assert (max(spec.width, spec.height), spec.nchannels) == (96, 4)
    assert count_mp4_frames(o("a.mp4")) == 12
    assert count_gif_frames(o("a.gif")) >= 10  # identical neighbours may merge
    for name in ("strip.png", "env.glb", "st.png"):
        assert os.path.getsize(o(name)) > 0


def test_render_with_no_output_is_a_usage_error(packed_stage, capsys):
    _, out = packed_stage
    assert main(["render", out]) == 2
    assert "name at least one output" in capsys.readouterr().err


def test_demo_end_to_end(tmp_path):
    # 1,000 of the demo's 12,000 iterations: every output and check of `make demo`, on a pack that
    # has grown well past its start (the finished pack is make gallery's demo row).
    assert main(["demo", "--out", str(tmp_path), "--quiet", "--size", "128", "--max-iterations", "1000"]) == 0
    for name in ("demo_scene.usda", "demo_packed.usda", "demo.gif", "demo.mp4", "demo_strip.png"):
        assert (tmp_path / name).exists()
    assert len(os.listdir(tmp_path / "frames")) == 60
    assert count_mp4_frames(str(tmp_path / "demo.mp4")) == 60
    # A clean packing on every output frame, in-between frames included.
    bounds = "overlap=0.005,containment=0.005,coverage=0.2,crossing=0.1,size=1.15"
    assert main(["check", str(tmp_path / "demo_packed.usda"), "--quiet", "--fail-on", bounds]) == 0


def test_demo_max_iterations_stops_the_pack_early(tmp_path, capsys):
    # A quick look: the pack stops at 30 iterations, and every output is still written.
    assert main(["demo", "--out", str(tmp_path), "--size", "32", "--max-iterations", "30"]) == 0
    printed = capsys.readouterr().out
    assert "30 iterations, stopped by max-iterations" in printed
    for name in ("demo_packed.usda", "demo.gif", "demo.mp4", "demo_strip.png"):
        assert (tmp_path / name).exists()


def test_demo_max_iterations_must_be_positive(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path / "d"), "--max-iterations", "0"]) == 2
    assert "--max-iterations must be >= 1" in capsys.readouterr().err
    assert not (tmp_path / "d").exists()


def test_check_writes_json_plots_and_mjcf(packed_stage, capsys):
    import json

    import mujoco

    folder, out = packed_stage
    report_path, plots, mjcf = str(folder / "check.json"), str(folder / "plots"), str(folder / "frame.xml")
    assert main(["check", out, "--json", report_path, "--plots", plots, "--mujoco", "--export-mjcf", "0", mjcf]) == 0
    report = json.load(open(report_path))
    for name in (
        "coverage",
        "evenness",
        "overlap",
        "containment",
        "temporal_coherence",
        "deformation",
        "guides",
        "loop_error",
        "crossing",
        "size_steadiness",
    ):
        assert name in report
    assert report["loop_error"]["value"] < 1e-6  # the loop constraint closes every loop exactly
    assert set(report["guides"]["elements"]) == {"guide_a", "guide_b"}
    assert sorted(os.listdir(plots)) == sorted(f"{name}.png" for name in PLOT_NAMES)
    assert mujoco.MjModel.from_xml_path(mjcf).nbody == 7  # world + 6 elements
    assert "coverage" in capsys.readouterr().out
