"""The packed stage: written per the contract, readable by plain pxr, valid, read back exactly, written atomically."""

from __future__ import annotations

import os

import numpy as np
import pytest

from apak_scene.errors import SceneError  # isort: skip  (registers the schema before pxr is used)
from pxr import Sdf, Usd, UsdGeom  # isort: skip
from packings import FRAMES, make_element, make_packing

import exporters.usd_stage.write  # noqa: F401  (its module is monkeypatched below)
from exporters import usd_stage
from exporters.usd_stage import read_packed_stage, unique_identifiers, validate_stage, write_packed_stage
from solver.result.frames import frames_from_packing

TOL = 1e-6


METRICS = {"closestGap": np.float64(0.05), "overlapArea": 0.0, "perFrame": np.array([0.1, 0.2, 0.3]), "ok": True}


@pytest.fixture
def written(tmp_path):
    packing = make_packing()
    frames = frames_from_packing(packing, FRAMES)
    out = tmp_path / "packed.usda"
    result = write_packed_stage(packing, out, frames=frames, metrics=METRICS)
    assert result == str(out)
    return packing, frames, out


def open_stage(path) -> Usd.Stage:
    return Usd.Stage.Open(Sdf.Layer.OpenAsAnonymous(str(path)))


# --------------------------------------------------------------------------------------------
# the stage per the contract, read with plain pxr


def test_layout_and_time_samples(written):
    _packing, _frames, out = written
    stage = open_stage(out)
    assert stage.GetDefaultPrim().GetPath() == Sdf.Path("/Packing")
    assert stage.GetDefaultPrim().IsA(UsdGeom.Xform)
    elements = stage.GetPrimAtPath("/Packing/Elements")
    assert [c.GetName() for c in elements.GetChildren()] == ["alpha", "beta"]
    # The squares move on straight lines at constant speed: linear between the first frame and the
    # last, so the key reduction keeps those two alone.
    expected_codes = [0.0, float(FRAMES - 1)]
    for child in elements.GetChildren():
        outline = UsdGeom.BasisCurves(child.GetChild("Outline"))
        assert outline.GetTypeAttr().Get() == UsdGeom.Tokens.linear
        assert outline.GetWrapAttr().Get() == UsdGeom.Tokens.periodic
        assert list(outline.GetCurveVertexCountsAttr().Get()) == [4]
        assert outline.GetCurveVertexCountsAttr().GetNumTimeSamples() == 0
        assert outline.GetPointsAttr().GetTimeSamples() == expected_codes
        assert outline.GetExtentAttr().GetTimeSamples() == expected_codes

        fill = UsdGeom.Mesh(child.GetChild("Fill"))
        assert fill.GetPointsAttr().GetTimeSamples() == expected_codes
        assert fill.GetExtentAttr().GetTimeSamples() == expected_codes
        for attr in (fill.GetFaceVertexCountsAttr(), fill.GetFaceVertexIndicesAttr()):
            assert attr.GetNumTimeSamples() == 0 and attr.HasAuthoredValue()
        assert list(fill.GetFaceVertexCountsAttr().Get()) == [3, 3, 3, 3]
        assert fill.GetSubdivisionSchemeAttr().Get() == UsdGeom.Tokens.none
        assert fill.GetDoubleSidedAttr().Get() is True
        color = fill.GetDisplayColorPrimvar()
        assert color.GetInterpolation() == UsdGeom.Tokens.uniform
        assert len(color.Get()) == 4

        path = UsdGeom.BasisCurves(child.GetChild("Paths").GetChild("body"))
        assert path.GetPointsAttr().GetTimeSamples() == expected_codes
        assert path.GetDisplayColorPrimvar().GetInterpolation() == UsdGeom.Tokens.constant

    # the moving square: first and last frame at the slice positions
    fill = UsdGeom.Mesh(stage.GetPrimAtPath("/Packing/Elements/alpha/Fill"))
    first = np.asarray(fill.GetPointsAttr().Get(0))
    last = np.asarray(fill.GetPointsAttr().Get(FRAMES - 1))
    np.testing.assert_allclose(first[4], [-3.0, -1.0, 0.0], atol=TOL)
    np.testing.assert_allclose(last[4], [3.0, -1.0, 0.0], atol=TOL)
    ext = np.asarray(fill.GetExtentAttr().Get(FRAMES - 1))
    np.testing.assert_allclose(ext, [[2.5, -1.5, 0.0], [3.5, -0.5, 0.0]], atol=TOL)


def test_an_element_that_stays_put_keeps_two_samples(tmp_path):
    """Key reduction leaves an element that does not move (or drifts less than the tolerance) its
    first and last frame, never one sample: its points stay time-varying, so DCC importers (Blender's
    MeshSequenceCache) still bind each Fill as one deforming mesh."""
    packing = make_packing()
    packing.elements[0] = make_element("alpha", (-3.0, -1.0), (-3.0, -1.0), (0.9, 0.2, 0.1))  # still
    packing.elements[1] = make_element("beta", (0.0, -3.0), (1.0e-5, -3.0), (0.1, 0.4, 0.9))  # drifts 1e-5
    frames = frames_from_packing(packing, FRAMES)
    out = tmp_path / "still.usda"
    write_packed_stage(packing, out, frames=frames)
    stage = open_stage(out)
    for name in ("alpha", "beta"):
        element = stage.GetPrimAtPath(f"/Packing/Elements/{name}")
        for prim in (element.GetChild("Fill"), element.GetChild("Outline"), element.GetChild("Paths").GetChild("body")):
            points = prim.GetAttribute("points")
            assert points.GetTimeSamples() == [0.0, float(FRAMES - 1)], prim.GetPath()
            assert points.ValueMightBeTimeVarying(), prim.GetPath()
    _container, got, info = read_packed_stage(out)
    assert info["provenance"]["keyTolerance"] > 1.0e-5  # the default, which the drift stays under
    assert_frames_equal(got, frames)

    # The samples are the first and last frame's points: beta's drift is kept at its end.
    beta = np.asarray(stage.GetPrimAtPath("/Packing/Elements/beta/Fill").GetAttribute("points").Get(FRAMES - 1))
    np.testing.assert_allclose(beta[:, :2], frames[-1].elements[1].fill_points, atol=1e-7)


def test_container_static_outer_then_hole(written):
    stage = open_stage(written[2])
    container = UsdGeom.BasisCurves(stage.GetPrimAtPath("/Packing/Container"))
    assert container.GetTypeAttr().Get() == UsdGeom.Tokens.linear
    assert container.GetWrapAttr().Get() == UsdGeom.Tokens.periodic
    assert list(container.GetCurveVertexCountsAttr().Get()) == [32, 16]
    assert container.GetPointsAttr().GetNumTimeSamples() == 0
    assert container.GetExtentAttr().HasAuthoredValue()


def test_every_gprim_has_an_extent(written):
    stage = open_stage(written[2])
    gprims = [p for p in stage.Traverse() if p.IsA(UsdGeom.Gprim)]
    assert len(gprims) == 1 + 2 * 3 + 2 + 1  # container curves, 3 per element, 2 spacetime, container mesh
    for prim in gprims:
        boundable = UsdGeom.Boundable(prim)
        attr = boundable.GetExtentAttr()
        assert attr.HasAuthoredValue(), prim.GetPath()
        points_sampled = boundable.GetPrim().GetAttribute("points").GetNumTimeSamples() > 0
        assert (attr.GetNumTimeSamples() > 0) == points_sampled, prim.GetPath()
        for code in (0, 5, FRAMES - 1):
            want = np.asarray(UsdGeom.Boundable.ComputeExtentFromPlugins(boundable, Usd.TimeCode(code)))
            np.testing.assert_allclose(np.asarray(attr.Get(code)), want, atol=TOL, err_msg=str(prim.GetPath()))


def test_spacetime_guide_in_xyt(written):
    packing, _frames, out = written
    stage = open_stage(out)
    time_scale = stage.GetPrimAtPath("/Packing/Spacetime").GetCustomData()["timeScale"]
    assert time_scale == pytest.approx(10.0)  # the circle's diameter
    for element in packing.elements:
        mesh = UsdGeom.Mesh(stage.GetPrimAtPath(f"/Packing/Spacetime/{element.name}"))
        assert mesh.GetPurposeAttr().Get() == UsdGeom.Tokens.guide
        assert mesh.GetPointsAttr().GetNumTimeSamples() == 0
        pts = np.asarray(mesh.GetPointsAttr().Get())
        assert pts.shape == (15, 3)
        np.testing.assert_allclose(pts[:, :2], element.slice_vertices.reshape(-1, 2), atol=TOL)
        np.testing.assert_allclose(pts[:, 2], np.repeat(element.slice_times * time_scale, 5), atol=TOL)
        assert len(mesh.GetFaceVertexCountsAttr().Get()) == len(element.envelope_faces)
        assert mesh.GetExtentAttr().HasAuthoredValue()


def test_stage_metadata(written):
    stage = open_stage(written[2])
    assert stage.GetStartTimeCode() == 0.0
    assert stage.GetEndTimeCode() == FRAMES - 1
    assert stage.GetFramesPerSecond() == 24.0
    assert stage.GetTimeCodesPerSecond() == 24.0
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert stage.GetRootLayer().HasMetersPerUnit() if hasattr(stage.GetRootLayer(), "HasMetersPerUnit") else True
    assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(0.01)


def test_fps_override_and_meters_per_unit(tmp_path):
    out = tmp_path / "fps.usdc"
    write_packed_stage(make_packing(), out, frames_per_second=30, meters_per_unit=1.0)
    stage = open_stage(out)
    assert stage.GetFramesPerSecond() == 30.0 and stage.GetTimeCodesPerSecond() == 30.0
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert stage.GetEndTimeCode() == FRAMES - 1  # packing.frames by default


def test_custom_data_round_trip(written):
    packing, frames, out = written
    stage = open_stage(out)
    data = stage.GetPrimAtPath("/Packing").GetCustomData()
    assert data["seed"] == 7
    assert data["iterations"] == 321
    assert data["stopReason"] == "stop-distance"
    assert data["wallTimeSeconds"] == pytest.approx(1.25)
    assert data["device"] == "cpu"
    assert data["scenePath"] == "/scenes/test_scene.usda"
    assert isinstance(data["toolVersion"], str) and data["toolVersion"]
    assert data["options"]["apak:option:slices"] == 3
    assert data["options"]["apak:option:timestep"] == pytest.approx(0.01)
    assert data["options"]["apak:option:loop"] is False
    assert data["sizes"]["springs"]["edge"] == 48
    assert data["metrics"]["closestGap"] == pytest.approx(0.05)
    assert list(data["metrics"]["perFrame"]) == pytest.approx([0.1, 0.2, 0.3])
    assert data["metrics"]["ok"] is True
    assert data["frames"] == FRAMES and data["loop"] is False
    assert list(data["frameTimes"]) == pytest.approx([f.time for f in frames])
    assert data["spacetimeTimeScale"] == pytest.approx(10.0)

    _container, _frames, info = read_packed_stage(out)
    prov = info["provenance"]
    assert "userDocBrief" not in prov
    assert prov["sizes"] == {"vertices": 30, "springs": {"edge": 48, "time": 10}, "envelopeTriangles": 64}
    assert prov["metrics"]["perFrame"] == pytest.approx([0.1, 0.2, 0.3])
    assert info["frames"] == FRAMES and info["fps"] == 24.0 and info["loop"] is False
    assert info["up_axis"] == "Z"


def test_validate_stage_has_no_errors(written):
    assert validate_stage(written[2]) == []
    report = usd_stage.validate_stage_report(written[2])
    assert report["errors"] == []


def test_validate_stage_reports_errors(tmp_path):
    bare = tmp_path / "bare.usda"
    stage = Usd.Stage.CreateNew(str(bare))
    UsdGeom.Xform.Define(stage, "/World")
    stage.GetRootLayer().Save()
    errors = validate_stage(bare)
    assert any("upAxis" in e for e in errors)
    assert any("defaultPrim" in e for e in errors)
    assert all(str(bare) in e or "/" in e for e in errors)


# --------------------------------------------------------------------------------------------
# read back


def assert_frames_equal(got, want):
    assert len(got) == len(want)
    for g, w in zip(got, want):
        assert g.index == w.index
        assert g.time == pytest.approx(w.time, abs=1e-12)
        assert [e.name for e in g.elements] == [e.name for e in w.elements]
        for ge, we in zip(g.elements, w.elements):
            assert len(ge.silhouette) == len(we.silhouette)
            for a, b in zip(ge.silhouette, we.silhouette):
                np.testing.assert_allclose(a, b, atol=TOL)
            assert len(ge.paths) == len(we.paths)
            for gp, wp in zip(ge.paths, we.paths):
                np.testing.assert_allclose(gp.color, wp.color, atol=TOL)
                assert len(gp.loops) == len(wp.loops)
                for a, b in zip(gp.loops, wp.loops):
                    np.testing.assert_allclose(a, b, atol=TOL)
            np.testing.assert_allclose(ge.fill_points, we.fill_points, atol=TOL)
            np.testing.assert_array_equal(ge.fill_faces, we.fill_faces)
            np.testing.assert_allclose(ge.fill_colors, we.fill_colors, atol=TOL)


def test_read_back_equals_written(written):
    packing, frames, out = written
    container, got, info = read_packed_stage(out)
    np.testing.assert_allclose(container.outer, packing.container_outer, atol=TOL)
    assert len(container.holes) == 1
    np.testing.assert_allclose(container.holes[0], packing.container_holes[0], atol=TOL)
    assert_frames_equal(got, frames)
    assert info["frames"] == len(got) == FRAMES


def test_looping_single_frame_and_usdc(tmp_path):
    packing = make_packing(loop=True)
    frames = frames_from_packing(packing, 5)
    out = tmp_path / "loop.usdc"
    write_packed_stage(packing, out, frames=frames)
    _c, got, info = read_packed_stage(out)
    assert info["loop"] is True
    assert [f.time for f in got] == pytest.approx([0.0, 0.2, 0.4, 0.6, 0.8])
    assert_frames_equal(got, frames)
    assert validate_stage(out) == []

    one = tmp_path / "one.usda"
    single = frames_from_packing(make_packing(), 1)
    write_packed_stage(make_packing(), one, frames=single)
    stage = open_stage(one)
    assert stage.GetStartTimeCode() == stage.GetEndTimeCode() == 0.0
    _c, got, info = read_packed_stage(one)
    assert info["frames"] == 1
    assert_frames_equal(got, single)


def test_names_sanitised_and_unique(tmp_path):
    packing = make_packing(names=("my element", "my element", "3d-shape"))
    out = tmp_path / "names.usda"
    write_packed_stage(packing, out, frames=frames_from_packing(packing, 3))
    stage = open_stage(out)
    prims = [c.GetName() for c in stage.GetPrimAtPath("/Packing/Elements").GetChildren()]
    assert prims == ["my_element", "my_element_2", "_3d_shape"]
    assert [c.GetName() for c in stage.GetPrimAtPath("/Packing/Spacetime").GetChildren()] == prims
    _c, got, _info = read_packed_stage(out)
    assert [e.name for e in got[0].elements] == ["my element", "my element", "3d-shape"]
    assert validate_stage(out) == []


def test_unique_identifiers():
    assert unique_identifiers(["a", "a", "a_2", "", "x y", "__"], fallback="e") == [
        "a",
        "a_2",
        "a_2_2",
        "e",
        "x_y",
        "e_2",
    ]
    for name in unique_identifiers(["1", "ü", "a/b", "a.b"]):
        assert Sdf.Path.IsValidIdentifier(name)


# --------------------------------------------------------------------------------------------
# atomic writes


def leftovers(folder):
    return sorted(p for p in os.listdir(folder) if p.startswith("."))


def test_missing_folder_is_an_error(tmp_path):
    missing = tmp_path / "nope"
    with pytest.raises(SceneError) as info:
        write_packed_stage(make_packing(), missing / "out.usda")
    assert str(missing) in str(info.value)
    assert not missing.exists()


def test_parent_is_a_file_is_an_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(SceneError, match="does not exist"):
        write_packed_stage(make_packing(), blocker / "out.usda")


def test_unwritable_folder_is_an_error(tmp_path, monkeypatch):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        # root writes anywhere: have the permission check see what a user would
        real_access = os.access
        monkeypatch.setattr(
            usd_stage.write.os, "access", lambda p, mode: False if os.fspath(p) == str(locked) else real_access(p, mode)
        )
    try:
        with pytest.raises(SceneError, match="not writable") as info:
            write_packed_stage(make_packing(), locked / "out.usda")
        assert str(locked) in str(info.value)
        assert os.listdir(locked) == []
    finally:
        locked.chmod(0o700)


def test_failed_rename_leaves_old_file_and_no_temp(tmp_path, monkeypatch):
    out = tmp_path / "packed.usda"
    out.write_text("previous contents")

    def broken_replace(src, dst):
        assert os.path.dirname(src) == str(tmp_path) and str(src).endswith(".usda")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(usd_stage.write.os, "replace", broken_replace)
    with pytest.raises(SceneError, match="No space left") as info:
        write_packed_stage(make_packing(), out)
    assert str(out) in str(info.value)
    assert out.read_text() == "previous contents"
    assert leftovers(tmp_path) == []


def test_exception_mid_write_leaves_old_file(tmp_path, monkeypatch):
    out = tmp_path / "packed.usda"
    out.write_text("previous contents")
    calls = []

    def fail_on_second(*args, **kwargs):
        calls.append(args)
        if len(calls) == 2:
            raise RuntimeError("injected")
        return original(*args, **kwargs)

    original = usd_stage.write._author_element
    monkeypatch.setattr(usd_stage.write, "_author_element", fail_on_second)
    with pytest.raises(RuntimeError, match="injected"):
        write_packed_stage(make_packing(), out)
    assert out.read_text() == "previous contents"
    assert sorted(os.listdir(tmp_path)) == ["packed.usda"]


def test_failed_export_removes_temp(tmp_path, monkeypatch):
    out = tmp_path / "new.usda"
    monkeypatch.setattr(usd_stage.write, "_build_stage", lambda *a, **k: _FailingStage())
    with pytest.raises(SceneError, match="could not write"):
        write_packed_stage(make_packing(), out)
    assert os.listdir(tmp_path) == []


class _FailingLayer:
    def Export(self, path):
        with open(path, "w") as f:
            f.write("half a stag")
        return False


class _FailingStage:
    def GetRootLayer(self):
        return _FailingLayer()


def test_rewrite_replaces_and_is_read_fresh(tmp_path):
    out = tmp_path / "packed.usda"
    write_packed_stage(make_packing(), out, frames=frames_from_packing(make_packing(), 4))
    assert read_packed_stage(out)[2]["frames"] == 4
    write_packed_stage(make_packing(), out, frames=frames_from_packing(make_packing(), 6))
    assert read_packed_stage(out)[2]["frames"] == 6
    assert leftovers(tmp_path) == []


# --------------------------------------------------------------------------------------------
# bad inputs


def test_bad_write_inputs(tmp_path):
    packing = make_packing()
    with pytest.raises(SceneError, match="extension"):
        write_packed_stage(packing, tmp_path / "out.txt")
    with pytest.raises(SceneError, match="positive"):
        write_packed_stage(packing, tmp_path / "out.usda", frames_per_second=0)
    with pytest.raises(SceneError, match="no frames"):
        write_packed_stage(packing, tmp_path / "out.usda", frames=[])
    other = frames_from_packing(make_packing(names=("gamma", "beta")), 3)
    with pytest.raises(SceneError, match="elements") as info:
        write_packed_stage(packing, tmp_path / "out.usda", frames=other)
    assert str(tmp_path / "out.usda") in str(info.value)
    assert os.listdir(tmp_path) == []


def test_read_not_a_usd_file(tmp_path):
    junk = tmp_path / "junk.usda"
    junk.write_text("this is not usd\n")
    with pytest.raises(SceneError, match="not a USD file") as info:
        read_packed_stage(junk)
    assert str(junk) in str(info.value)
    with pytest.raises(SceneError, match="no such file"):
        read_packed_stage(tmp_path / "missing.usda")
    text = tmp_path / "notes.txt"
    text.write_text("hello")
    with pytest.raises(SceneError, match="not a USD file"):
        read_packed_stage(text)
    with pytest.raises(SceneError):
        validate_stage(junk)


def test_read_not_a_packed_stage(tmp_path):
    plain = tmp_path / "plain.usda"
    stage = Usd.Stage.CreateNew(str(plain))
    UsdGeom.Xform.Define(stage, "/World")
    stage.GetRootLayer().Save()
    with pytest.raises(SceneError, match="no /Packing") as info:
        read_packed_stage(plain)
    assert info.value.prim == "/Packing" and info.value.file == str(plain)


def edited_copy(src, dst, edit):
    layer = Sdf.Layer.OpenAsAnonymous(str(src))
    stage = Usd.Stage.Open(layer)
    edit(stage)
    layer.Export(str(dst))
    return dst


def test_read_missing_elements(written, tmp_path):
    bad = edited_copy(written[2], tmp_path / "noelements.usda", lambda s: s.RemovePrim("/Packing/Elements"))
    with pytest.raises(SceneError, match="no Elements") as info:
        read_packed_stage(bad)
    assert info.value.prim == "/Packing/Elements"


def test_read_missing_fill(written, tmp_path):
    bad = edited_copy(written[2], tmp_path / "nofill.usda", lambda s: s.RemovePrim("/Packing/Elements/beta/Fill"))
    with pytest.raises(SceneError, match="Fill") as info:
        read_packed_stage(bad)
    assert info.value.prim == "/Packing/Elements/beta/Fill"


def test_a_sample_between_frames_is_read_as_usd_interpolates_it(written, tmp_path):
    """Time samples may sit between frames (the writer puts them at slice times): the reader gives
    each frame what USD's own linear interpolation gives at its time code, which is what a DCC
    app sampling per frame sees."""
    moved = np.array([[1.0, 2.0, 0.0]] * 5)

    def keys_at_0_5_5_5_and_8_5(stage):
        attr = stage.GetPrimAtPath("/Packing/Elements/alpha/Fill").GetAttribute("points")
        attr.Clear()
        attr.Set([tuple(p) for p in np.zeros((5, 3))], 0.5)
        attr.Set([tuple(p) for p in moved], 5.5)
        attr.Set([tuple(p) for p in np.zeros((5, 3))], 8.5)

    edited = edited_copy(written[2], tmp_path / "between.usda", keys_at_0_5_5_5_and_8_5)
    stage = open_stage(edited)
    assert stage.GetInterpolationType() == Usd.InterpolationTypeLinear  # USD's default: linear between samples
    attr = stage.GetPrimAtPath("/Packing/Elements/alpha/Fill").GetAttribute("points")
    _container, read, _info = read_packed_stage(edited)
    for k, frame in enumerate(read):
        np.testing.assert_allclose(frame.elements[0].fill_points, np.asarray(attr.Get(k))[:, :2], atol=1e-7)
    np.testing.assert_allclose(read[3].elements[0].fill_points, 0.5 * moved[:, :2], atol=1e-12)  # 0.5 .. 5.5
    np.testing.assert_allclose(read[7].elements[0].fill_points, 0.5 * moved[:, :2], atol=1e-12)  # 5.5 .. 8.5


def test_keys_sit_at_the_slice_times_and_give_every_frame(tmp_path):
    """An element whose motion turns at slice times between frames: the stage keys it at those
    slice times (fractional time codes), and USD's interpolation at every frame's time code gives
    that frame. The frames' kinks cost one key each, not the two frames on either side."""
    packing = make_packing()
    for element in packing.elements:
        element.slice_times = np.array([0.0, 0.37, 0.71, 1.0])
        base = np.asarray(element.slice_vertices[0], dtype=np.float64)
        turns = ([0.0, 0.0], [2.0, 0.3], [2.5, -1.5], [4.0, 0.0])
        element.slice_vertices = np.stack([base + np.asarray(offset) for offset in turns])
    frames = frames_from_packing(packing, FRAMES)
    out = tmp_path / "turns.usda"
    write_packed_stage(packing, out, frames=frames, tolerance=1e-6)
    stage = open_stage(out)
    fill = stage.GetPrimAtPath("/Packing/Elements/alpha/Fill").GetAttribute("points")
    times = [f.time for f in frames]
    slice_codes = np.interp([0.37, 0.71], times, np.arange(FRAMES))
    np.testing.assert_allclose(fill.GetTimeSamples(), [0.0, *slice_codes, FRAMES - 1.0], atol=1e-12)
    assert any(code != round(code) for code in fill.GetTimeSamples())
    for k, frame in enumerate(frames):
        np.testing.assert_allclose(np.asarray(fill.Get(k))[:, :2], frame.elements[0].fill_points, atol=1e-5)
    _container, read, info = read_packed_stage(out)
    assert_frames_equal(read, frames)
    np.testing.assert_allclose(info["key_times"][0], [times[0], 0.37, 0.71, times[-1]], atol=1e-12)


def test_frames_between_samples_are_read_linear_and_held_past_the_ends(written, tmp_path):
    _packing, _frames, out = written
    moved = np.array([[1.0, 2.0, 0.0]] * 5)

    def keys_at_2_and_6(stage):
        attr = stage.GetPrimAtPath("/Packing/Elements/alpha/Fill").GetAttribute("points")
        attr.Clear()
        attr.Set([tuple(p) for p in np.zeros((5, 3))], 2)
        attr.Set([tuple(p) for p in moved], 6)

    edited = edited_copy(out, tmp_path / "keys.usda", keys_at_2_and_6)
    _container, read, _info = read_packed_stage(edited)
    points = [f.elements[0].fill_points for f in read]
    for k in (0, 1, 2):
        np.testing.assert_array_equal(points[k], np.zeros((5, 2)))  # held before the first sample
    np.testing.assert_allclose(points[4], 0.5 * moved[:, :2], atol=1e-12)  # halfway from 2 to 6
    np.testing.assert_allclose(points[5], 0.75 * moved[:, :2], atol=1e-12)
    for k in range(6, FRAMES):
        np.testing.assert_array_equal(points[k], moved[:, :2])  # held after the last


def test_read_mismatched_point_count(written, tmp_path):
    def short_sample(stage):
        attr = stage.GetPrimAtPath("/Packing/Elements/beta/Outline").GetAttribute("points")
        attr.Set(attr.Get(3)[:3], 3)

    bad = edited_copy(written[2], tmp_path / "points.usda", short_sample)
    with pytest.raises(SceneError) as info:
        read_packed_stage(bad)
    assert info.value.prim == "/Packing/Elements/beta/Outline" and info.value.attribute == "points"


def test_read_frames_disagree_with_time_codes(written, tmp_path):
    bad = edited_copy(written[2], tmp_path / "codes.usda", lambda s: s.SetEndTimeCode(20))
    with pytest.raises(SceneError, match="frames") as info:
        read_packed_stage(bad)
    assert info.value.prim == "/Packing"


def test_a_usdz_package_holds_the_stage_and_reads_back_the_same(tmp_path, written):
    import zipfile

    from exporters.usd_stage.read import validate_stage_report

    packing, frames, usda = written
    out = tmp_path / "packed.usdz"
    assert write_packed_stage(packing, out, frames=frames, metrics=METRICS) == str(out)
    # One .usdc inside, stored uncompressed as the format requires (UsdUtils' packager aligns it).
    with zipfile.ZipFile(out) as package:
        members = package.infolist()
    assert [m.filename for m in members] == ["packed.usdc"]
    assert members[0].compress_type == zipfile.ZIP_STORED
    container, got, info = read_packed_stage(out)
    _, want, want_info = read_packed_stage(usda)
    assert_frames_equal(got, want)
    assert info["frames"] == want_info["frames"] == FRAMES
    assert validate_stage_report(str(out))["errors"] == []
    assert leftovers(tmp_path) == []


def test_a_failed_usdz_write_leaves_the_earlier_package(tmp_path, written, monkeypatch):
    from pxr import UsdUtils

    packing, frames, _ = written
    out = tmp_path / "packed.usdz"
    out.write_bytes(b"an earlier package")
    monkeypatch.setattr(UsdUtils, "CreateNewUsdzPackage", lambda *args: False)
    with pytest.raises(SceneError, match="could not write the stage"):
        write_packed_stage(packing, out, frames=frames)
    assert out.read_bytes() == b"an earlier package"
    assert leftovers(tmp_path) == []


# --------------------------------------------------------------------------------------------
# a path that is the silhouette is stored once


def _local_points_spec(stage: Usd.Stage, prim_path: str):
    """The root layer's own opinion on a prim's points (None where it authors none)."""
    return stage.GetRootLayer().GetAttributeAtPath(f"{prim_path}.points")


def test_a_path_equal_to_the_outline_refers_to_it_and_reads_back_equal(written):
    _packing, frames, out = written
    stage = open_stage(out)
    for name in ("alpha", "beta"):
        base = f"/Packing/Elements/{name}"
        body = stage.GetPrimAtPath(f"{base}/Paths/body")
        # The square's one path is its silhouette: an internal reference to the Outline, no points of its own.
        assert body.HasAuthoredReferences()
        refs = stage.GetRootLayer().GetPrimAtPath(body.GetPath()).referenceList.GetAddedOrExplicitItems()
        assert [r.primPath for r in refs] == [Sdf.Path(f"{base}/Outline")] and not refs[0].assetPath
        assert _local_points_spec(stage, body.GetPath()) is None
        assert _local_points_spec(stage, f"{base}/Outline") is not None
        # Composition still gives a complete BasisCurves, with the path's own colour and guide purpose.
        curves = UsdGeom.BasisCurves(body)
        outline = UsdGeom.BasisCurves(stage.GetPrimAtPath(f"{base}/Outline"))
        assert curves.GetPointsAttr().GetTimeSamples() == outline.GetPointsAttr().GetTimeSamples()
        assert list(curves.GetCurveVertexCountsAttr().Get()) == [4]
        assert curves.GetExtentAttr().GetTimeSamples() == outline.GetExtentAttr().GetTimeSamples()
        assert UsdGeom.Imageable(body).ComputePurpose() == UsdGeom.Tokens.guide
        assert UsdGeom.Imageable(outline.GetPrim()).ComputePurpose() == UsdGeom.Tokens.default_
        color = np.asarray(curves.GetDisplayColorPrimvar().Get())[0]
        np.testing.assert_allclose(color, frames[0].elements[["alpha", "beta"].index(name)].paths[0].color, atol=1e-6)
        assert "outlineStart" not in body.GetCustomData()
    _container, got, _info = read_packed_stage(out)
    assert_frames_equal(got, frames)
    assert validate_stage(out) == []


def test_a_path_of_the_outline_from_another_vertex_on_says_where_it_starts(tmp_path):
    """The body loop is the silhouette started at its third corner: still one copy of the points,
    with customData outlineStart, and read back in the path's own order."""
    packing = make_packing()
    silhouette = packing.elements[0].silhouette[0]
    order = [2, 3, 0, 1]
    for element in packing.elements:
        loop = type(silhouette)(triangle=silhouette.triangle[order], bary=silhouette.bary[order])
        element.paths = [type(element.paths[0])(name="body", color=element.paths[0].color, loops=[loop])]
    frames = frames_from_packing(packing, FRAMES)
    np.testing.assert_array_equal(frames[3].elements[0].paths[0].loops[0], frames[3].elements[0].silhouette[0][order])
    out = tmp_path / "rotated.usda"
    write_packed_stage(packing, out, frames=frames)
    stage = open_stage(out)
    body = stage.GetPrimAtPath("/Packing/Elements/alpha/Paths/body")
    assert body.HasAuthoredReferences() and _local_points_spec(stage, body.GetPath()) is None
    assert list(body.GetCustomData()["outlineStart"]) == [2]
    _container, got, _info = read_packed_stage(out)
    assert_frames_equal(got, frames)


def test_a_path_that_differs_from_the_outline_is_stored_in_full(tmp_path):
    """A path that is the silhouette but at one corner keeps its own points: no reference."""
    packing = make_packing()
    silhouette = packing.elements[0].silhouette[0]
    bary = silhouette.bary.copy()
    bary[1] = [0.5, 0.5, 0.0]  # the second corner pulled halfway to the centre
    for element in packing.elements:
        loop = type(silhouette)(triangle=silhouette.triangle.copy(), bary=bary)
        element.paths = [type(element.paths[0])(name="body", color=element.paths[0].color, loops=[loop])]
    frames = frames_from_packing(packing, FRAMES)
    out = tmp_path / "differs.usda"
    write_packed_stage(packing, out, frames=frames)
    stage = open_stage(out)
    body = stage.GetPrimAtPath("/Packing/Elements/alpha/Paths/body")
    assert not body.HasAuthoredReferences()
    assert _local_points_spec(stage, body.GetPath()) is not None
    assert "outlineStart" not in body.GetCustomData()
    _container, got, _info = read_packed_stage(out)
    assert_frames_equal(got, frames)
    assert not np.allclose(got[0].elements[0].paths[0].loops[0], got[0].elements[0].silhouette[0])
