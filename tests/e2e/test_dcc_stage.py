"""The packed stage as DCC apps and renderers take it: the scene's units, axis and rate
carried through; frames and frame rate from the scene's own time range; model kinds, a camera,
materials and the container as a mesh; .usdc; and OpenUSD's validators clean on every stage the
project writes (docs/packed_stage.md)."""

from __future__ import annotations

import glob
import os
from dataclasses import replace

import numpy as np
import pytest
from shapely.geometry import Polygon

from apak_scene import Options, SceneBuilder, SceneError, artwork, load, write_scene  # isort: skip
from pxr import Kind, Sdf, Usd, UsdGeom, UsdShade  # isort: skip
from packings import make_packing
from scenes import circle, element, small_scene

from exporters.usd_stage import read_packed_stage, validate_stage_report, write_packed_stage
from exporters.usd_stage.dcc import triangulate_region
from solver.run.loop import pack

# Its tests share a module fixture: one xdist worker runs them all, and the fixture once.
pytestmark = pytest.mark.xdist_group("dcc_stage")

EXAMPLES = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "examples")
EXAMPLE_FILES = sorted(glob.glob(os.path.join(EXAMPLES, "**", "*.usda"), recursive=True))
TIME_CODES = 6  # the scene's time range, so its frames when it authors none
RATE = 12.0


# --------------------------------------------------------------------------------------------
# a scene at 1 m per unit, said Y up by another tool, packed


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    """A small scene written at 1 m per unit with frames and frame rate left to its stage, then
    switched to upAxis Y as a Y-up app would save it."""
    scene = small_scene(count=2, slices=4, max_iterations=30)
    scene.options = replace(scene.options, frames=TIME_CODES, frames_per_second=RATE)
    scene.meters_per_unit = 1.0
    path = str(tmp_path_factory.mktemp("scene") / "scene.usda")
    write_scene(scene, path, time_codes=TIME_CODES)
    stage = Usd.Stage.Open(path)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    stage.GetRootLayer().Save()
    return scene, path


@pytest.fixture(scope="module")
def packed(scene_file, tmp_path_factory):
    loaded = load(scene_file[1])
    out = str(tmp_path_factory.mktemp("packed") / "packed.usda")
    write_packed_stage(pack(loaded), out)
    return loaded, out


def test_scene_says_its_units_axis_and_rate(scene_file):
    scene, path = scene_file
    stage = Usd.Stage.Open(Sdf.Layer.OpenAsAnonymous(path))
    settings = stage.GetPrimAtPath("/Scene")
    # Frames and frame rate are what the stage gives, so the options are not authored.
    assert not settings.GetAttribute("apak:option:frames").HasAuthoredValue()
    assert not settings.GetAttribute("apak:option:framesPerSecond").HasAuthoredValue()
    loaded = load(path)
    assert loaded.meters_per_unit == 1.0 and loaded.up_axis == "Y" and loaded.time_codes_per_second == RATE
    assert loaded.authored_metadata == {"metersPerUnit", "upAxis", "timeCodesPerSecond"}
    assert (loaded.options.frames, loaded.options.frames_per_second) == (TIME_CODES, RATE)
    assert loaded.options == scene.options
    # Y up or Z up, the artwork's xy is read as it is.
    np.testing.assert_allclose(loaded.container.outer, scene.container.outer, atol=1e-4)


def test_packed_stage_carries_the_units_and_rate_and_says_z_up(packed):
    loaded, out = packed
    stage = Usd.Stage.Open(Sdf.Layer.OpenAsAnonymous(out))
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert stage.GetTimeCodesPerSecond() == RATE and stage.GetFramesPerSecond() == RATE
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0.0, TIME_CODES - 1.0)
    data = stage.GetPrimAtPath("/Packing").GetCustomData()
    assert data["sourceUpAxis"] == "Y" and data["sourceTimeCodesPerSecond"] == RATE
    _container, frames, info = read_packed_stage(out)
    assert len(frames) == TIME_CODES and info["fps"] == RATE and info["meters_per_unit"] == 1.0


def test_builder_authors_its_meters_per_unit(tmp_path):
    builder = SceneBuilder(artwork.circle_container(2.5).outer, meters_per_unit=1.0)
    builder.add_element(artwork.circle())
    builder.set_options(element_count=2)
    path = builder.save(tmp_path / "metres.usda")
    stage = Usd.Stage.Open(Sdf.Layer.OpenAsAnonymous(str(path)))
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0 and UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert stage.GetTimeCodesPerSecond() == Options().frames_per_second
    assert load(path).meters_per_unit == 1.0


def test_scene_takes_the_rate_of_the_library_it_references(tmp_path):
    """USD rescales a reference's time samples when its layer says another rate: a scene that
    references a library of USD's fallback rate (24, as libraries written before said) says 24,
    so its fish swims as the library's does, and keeps its 30 frames per second as an option."""
    from apak_scene.author import write_library

    fish = artwork.fish()
    library = write_library([fish], tmp_path / "old_library.usda")
    layer = Sdf.Layer.FindOrOpen(library)
    layer.ClearTimeCodesPerSecond()
    layer.Save()
    builder = SceneBuilder(artwork.circle_container(250.0).outer)
    builder.add_element(fish)
    builder.set_options(element_count=2)
    path = builder.save(tmp_path / "scene.usda", library_file="old_library.usda")
    loaded = load(path)
    assert loaded.time_codes_per_second == 24.0 and loaded.options.frames_per_second == Options().frames_per_second
    assert [k.t for k in loaded.library[0].paths[0].keys] == [k.t for k in fish.paths[0].keys]


# --------------------------------------------------------------------------------------------
# frames and frame rate from the scene's own time range and rate


def static_scene_file(tmp_path, edit) -> str:
    """A scene with static art, written, then its stage changed by `edit(stage, settings prim)`."""
    from apak_scene.scene import Container, Scene

    scene = Scene(
        path="",
        container=Container(prim_path="", outer=circle(10.0, 32)),
        library=[element("disc", circle(1.0, 16))],
        guides=[],
        options=Options(element_count=2),
    )
    path = str(tmp_path / "static.usda")
    write_scene(scene, path)
    stage = Usd.Stage.Open(path)
    settings = stage.GetPrimAtPath("/Scene")
    for name in ("apak:option:frames", "apak:option:framesPerSecond"):
        settings.RemoveProperty(name)
    for clear in (Sdf.Layer.ClearStartTimeCode, Sdf.Layer.ClearEndTimeCode, Sdf.Layer.ClearTimeCodesPerSecond):
        clear(stage.GetRootLayer())
    edit(stage, settings)
    stage.GetRootLayer().Save()
    return path


def _range_and_rate(start, end, rate):
    def edit(stage, _settings):
        stage.SetStartTimeCode(start)
        stage.SetEndTimeCode(end)
        if rate is not None:
            stage.SetTimeCodesPerSecond(rate)

    return edit


def _authored_options(stage, settings):
    _range_and_rate(0, 48, 24)(stage, settings)
    settings.GetAttribute("apak:option:frames").Set(7)
    settings.GetAttribute("apak:option:framesPerSecond").Set(5.0)


def _frames_per_second_only(stage, _settings):
    stage.SetFramesPerSecond(25)


@pytest.mark.parametrize(
    "edit, frames, fps",
    [
        (_range_and_rate(0, 48, 24), 48, 24.0),  # one frame per time code, at the stage's rate
        (_range_and_rate(10, 20.4, None), 10, Options().frames_per_second),  # rounded; no rate: the fallback
        (_range_and_rate(0, 0.3, 60), 1, 60.0),  # at least one frame
        (_authored_options, 7, 5.0),  # authored options stay overrides
        (_frames_per_second_only, Options().frames, 25.0),  # USD takes framesPerSecond as the rate
        (lambda stage, settings: None, Options().frames, Options().frames_per_second),  # neither: the fallbacks
    ],
    ids=["range-and-rate", "rounded", "at-least-one", "authored", "frames-per-second", "neither"],
)
def test_frames_and_rate_default_from_the_stage(tmp_path, edit, frames, fps):
    options = load(static_scene_file(tmp_path, edit)).options
    assert (options.frames, options.frames_per_second) == (frames, fps)


def test_a_time_range_of_too_many_frames_is_refused(tmp_path):
    path = static_scene_file(tmp_path, _range_and_rate(0, 1e6, None))
    with pytest.raises(SceneError) as info:
        load(path)
    assert info.value.attribute == "endTimeCode" and "apak:option:frames" in str(info.value)


@pytest.mark.parametrize(
    "edit, attribute",
    [
        (lambda stage, _settings: UsdGeom.SetStageMetersPerUnit(stage, -1.0), "metersPerUnit"),
        (lambda stage, _settings: stage.SetTimeCodesPerSecond(0.0), "timeCodesPerSecond"),
    ],
    ids=["negative-meters-per-unit", "zero-rate"],
)
def test_bad_units_or_rate_are_refused(tmp_path, edit, attribute):
    with pytest.raises(SceneError) as info:
        load(static_scene_file(tmp_path, edit))
    assert info.value.attribute == attribute and info.value.prim == "/"


# --------------------------------------------------------------------------------------------
# the DCC-ready stage: kinds, camera, materials, container mesh, .usdc


@pytest.fixture
def written(tmp_path):
    packing = make_packing()
    out = str(tmp_path / "packed.usda")
    write_packed_stage(packing, out)
    return packing, out, Usd.Stage.Open(Sdf.Layer.OpenAsAnonymous(out))


def element_prims(stage):
    return stage.GetPrimAtPath("/Packing/Elements").GetChildren()


def test_kinds_make_a_model_hierarchy(written):
    _packing, _out, stage = written
    assert Usd.ModelAPI(stage.GetPrimAtPath("/Packing")).GetKind() == Kind.Tokens.assembly
    assert Usd.ModelAPI(stage.GetPrimAtPath("/Packing/Elements")).GetKind() == Kind.Tokens.group
    for prim in element_prims(stage):
        assert Usd.ModelAPI(prim).GetKind() == Kind.Tokens.component
        assert prim.IsComponent() and prim.IsModel()


def test_camera_frames_the_container_from_above(written):
    packing, _out, stage = written
    prim = stage.GetPrimAtPath("/Packing/Camera")
    assert prim.IsA(UsdGeom.Camera)
    assert stage.GetPrimAtPath("/Packing").GetCustomData()["camera"] == "/Packing/Camera"
    camera = UsdGeom.Camera(prim)
    assert camera.GetProjectionAttr().Get() == UsdGeom.Tokens.orthographic
    frustum = camera.GetCamera(Usd.TimeCode.Default()).frustum
    np.testing.assert_allclose(frustum.ComputeViewDirection(), [0.0, 0.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(frustum.ComputeUpVector(), [0.0, 1.0, 0.0], atol=1e-12)
    corners = np.asarray([tuple(c) for c in frustum.ComputeCorners()])
    lo, hi = packing.container_outer.min(axis=0), packing.container_outer.max(axis=0)
    side = float(max(hi - lo))
    view_lo, view_hi = corners[:, :2].min(axis=0), corners[:, :2].max(axis=0)
    assert np.all(view_lo <= lo) and np.all(view_hi >= hi)  # the whole container in view
    assert np.all(lo - view_lo <= 0.1 * side) and np.all(view_hi - hi <= 0.1 * side)  # with a small margin
    # Everything between the spacetime guides' top (z = side) and the container mesh just below
    # z = 0 lies within the clipping range.
    assert corners[:, 2].max() > side and corners[:, 2].min() < -0.01 * side


def bound_color(prim: Usd.Prim) -> np.ndarray:
    material, _rel = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
    shader, _output, _kind = material.ComputeSurfaceSource()
    assert shader.GetIdAttr().Get() == "UsdPreviewSurface"
    return np.asarray(shader.GetInput("diffuseColor").Get(), dtype=np.float64)


def test_every_fill_has_a_preview_surface_of_its_colour(written):
    _packing, _out, stage = written
    for prim in element_prims(stage):
        fill = prim.GetChild("Fill")
        assert fill.HasAPI(UsdShade.MaterialBindingAPI)
        face_colors = np.asarray(UsdGeom.Mesh(fill).GetDisplayColorPrimvar().Get(), dtype=np.float64)
        np.testing.assert_allclose(bound_color(fill), face_colors.mean(axis=0), atol=1e-6)
        # Several colours: one face subset per colour, bound to that colour, covering every face once.
        subsets = UsdShade.MaterialBindingAPI(fill).GetMaterialBindSubsets()
        assert len(subsets) == len(np.unique(face_colors.astype(np.float32), axis=0))
        faces = np.concatenate([np.asarray(s.GetIndicesAttr().Get()) for s in subsets])
        assert sorted(faces) == list(range(len(face_colors)))
        for subset in subsets:
            indices = np.asarray(subset.GetIndicesAttr().Get())
            np.testing.assert_allclose(
                np.tile(bound_color(subset.GetPrim()), (len(indices), 1)), face_colors[indices], atol=1e-6
            )


def mesh_area(mesh: UsdGeom.Mesh) -> float:
    points = np.asarray(mesh.GetPointsAttr().Get(), dtype=np.float64)
    tris = points[np.asarray(mesh.GetFaceVertexIndicesAttr().Get()).reshape(-1, 3)]
    u, v = tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    return float(0.5 * np.sum(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]))


def test_container_mesh_fills_the_container_less_its_holes(written):
    packing, _out, stage = written
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Packing/ContainerMesh"))
    assert set(mesh.GetFaceVertexCountsAttr().Get()) == {3}
    region = Polygon(packing.container_outer, packing.container_holes)
    assert mesh_area(mesh) == pytest.approx(region.area, rel=1e-6)
    assert np.all(np.asarray(mesh.GetPointsAttr().Get())[:, 2] < 0.0)  # behind the elements
    assert bound_color(mesh.GetPrim()) == pytest.approx(np.asarray(mesh.GetDisplayColorPrimvar().Get()[0]))


def test_triangulated_region_of_a_container_with_a_hole():
    lion = artwork.lion_container(250.0)
    points, triangles = triangulate_region(lion.outer, lion.holes)
    u, v = points[triangles[:, 1]] - points[triangles[:, 0]], points[triangles[:, 2]] - points[triangles[:, 0]]
    areas = 0.5 * (u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
    assert np.all(areas > 0.0)  # counter-clockwise: normals face +z, towards the camera
    assert areas.sum() == pytest.approx(Polygon(lion.outer, lion.holes).area, rel=1e-9)


def test_usdc_is_binary_and_reads_back_the_same_frames(written, tmp_path):
    packing, out, _stage = written
    binary = tmp_path / "packed.usdc"
    write_packed_stage(packing, binary)
    assert binary.read_bytes()[:8] == b"PXR-USDC"
    _c, want, _info = read_packed_stage(out)
    _c, got, info = read_packed_stage(binary)
    assert info["frames"] == len(want) == len(got)
    for g, w in zip(got, want):
        for ge, we in zip(g.elements, w.elements):
            np.testing.assert_array_equal(ge.fill_points, we.fill_points)
            for a, b in zip(ge.silhouette, we.silhouette):
                np.testing.assert_array_equal(a, b)


def test_no_prim_authors_the_schema_docs_as_custom_data(written):
    # Usd.Prim.GetCustomData() also shows the userDocBrief of pxr's own schema definitions (their
    # fallback, not an opinion in the file); what the stage authors has none.
    _packing, out, stage = written
    assert "userDocBrief" not in open(out, encoding="utf-8").read()
    for prim in stage.Traverse():
        assert "userDocBrief" not in prim.GetAllAuthoredMetadata().get("customData", {}), prim.GetPath()
    assert "userDocBrief" not in read_packed_stage(out)[2]["provenance"]


# --------------------------------------------------------------------------------------------
# OpenUSD's validators


@pytest.mark.parametrize("path", EXAMPLE_FILES, ids=[os.path.relpath(p, EXAMPLES) for p in EXAMPLE_FILES])
def test_example_passes_the_usd_validators(path):
    assert validate_stage_report(path)["errors"] == []


def test_written_scene_and_packed_stages_pass_the_usd_validators(scene_file, packed, written, tmp_path):
    binary = tmp_path / "packed.usdc"
    write_packed_stage(written[0], binary)
    for path in (scene_file[1], packed[1], written[1], binary):
        assert validate_stage_report(path)["errors"] == [], path
