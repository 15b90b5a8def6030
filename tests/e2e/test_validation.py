"""Every validation error of `load`: one line naming the file, the prim path and the attribute.

Each test builds a bad stage with pxr directly (in tmp_path) from a good base scene.
"""

from __future__ import annotations

import contextlib
import io
import math

import pytest
from pxr import Sdf, Usd, UsdGeom, UsdPhysics, Vt

from apak.cli import main as cli_main
from apak_scene import SceneError, load

SETTINGS = "/World/physicsScene"
CONTAINER = "/World/Container"
BLOB = "/World/Library/blob"
GA = "/World/Guides/ga"
GB = "/World/Guides/gb"


def square(c=(0.0, 0.0), r=1.0):
    x, y = c
    return [(x - r, y - r), (x + r, y - r), (x + r, y + r), (x - r, y + r)]


def curves(stage, path, loops, wrap="periodic"):
    c = UsdGeom.BasisCurves.Define(stage, path)
    c.CreateTypeAttr("linear")
    c.CreateWrapAttr(wrap)
    c.CreateCurveVertexCountsAttr([len(lp) for lp in loops])
    c.CreatePointsAttr(Vt.Vec3fArray([(float(x), float(y), 0.0) for lp in loops for x, y in lp]))
    return c


def element(stage, path, guide=False):
    p = UsdGeom.Xform.Define(stage, path).GetPrim()
    p.ApplyAPI("ApakElementAPI")
    curves(stage, path + "/shape", [square()])
    if guide:
        p.ApplyAPI("ApakGuideAPI")
    return p


def set_targets(prim, rows):
    prim.GetAttribute("apak:guide:targets").Set(Vt.Vec3fArray([tuple(map(float, r)) for r in rows]))


class Bad:
    """A good scene on disk, to be broken by a test and then loaded."""

    def __init__(self, tmp_path):
        self.path = str(tmp_path / "scene.usda")
        st = self.stage = Usd.Stage.CreateNew(self.path)
        st.SetStartTimeCode(0)
        st.SetEndTimeCode(100)
        st.SetDefaultPrim(UsdGeom.Xform.Define(st, "/World").GetPrim())
        self.settings = UsdPhysics.Scene.Define(st, SETTINGS).GetPrim()
        self.settings.ApplyAPI("ApakSceneAPI")
        self.settings.GetAttribute("apak:option:elementCount").Set(3)
        self.container = curves(st, CONTAINER, [square(r=100.0), square((50.0, 50.0), 10.0)])
        self.container.GetPrim().ApplyAPI("ApakContainerAPI")
        self.blob = element(st, BLOB)
        self.ga = element(st, GA, guide=True)
        self.gb = element(st, GB, guide=True)
        set_targets(self.ga, [(0, 0, 0), (10, 0, 0.5), (20, 0, 1)])
        set_targets(self.gb, [(0, 10, 0), (0, 20, 1)])

    def points(self, path, loops):
        a = UsdGeom.BasisCurves(self.stage.GetPrimAtPath(path))
        a.GetCurveVertexCountsAttr().Set([len(lp) for lp in loops])
        a.GetPointsAttr().Set(Vt.Vec3fArray([(float(x), float(y), 0.0) for lp in loops for x, y in lp]))

    def fails(self, prim, attribute, *words):
        self.stage.GetRootLayer().Save()
        with pytest.raises(SceneError) as info:
            load(self.path)
        e = info.value
        text = str(e)
        assert "\n" not in text, text
        assert e.file == self.path, text
        assert e.prim == prim, text
        assert e.attribute == attribute, text
        assert text.startswith(f"{self.path}: {prim}: " if prim else f"{self.path}: "), text
        if attribute:
            assert f": {attribute}: " in text, text
        for w in words:
            assert w.lower() in text.lower(), text
        # The CLI says the same in one line on stderr, exit status 2, no traceback.
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            assert cli_main(["validate", self.path]) == 2
        lines = err.getvalue().strip().splitlines()
        assert len(lines) == 1 and text in lines[0] and "Traceback" not in err.getvalue(), err.getvalue()
        return e


@pytest.fixture
def bad(tmp_path):
    return Bad(tmp_path)


def test_base_scene_is_good(bad):
    bad.stage.GetRootLayer().Save()
    scene = load(bad.path)
    assert [e.name for e in scene.library] == ["blob"]
    assert [g.name for g in scene.guides] == ["ga", "gb"]
    assert len(scene.container.holes) == 1


# --------------------------------------------------------------------------- files


def test_missing_file(tmp_path):
    p = str(tmp_path / "nope.usda")
    with pytest.raises(SceneError) as e:
        load(p)
    assert e.value.file == p and "not found" in str(e.value)


def test_not_a_usd_file(tmp_path):
    p = tmp_path / "junk.usda"
    p.write_text("this is not usd\n")
    with pytest.raises(SceneError) as e:
        load(p)
    assert str(e.value).startswith(str(p)) and "not a readable USD file" in str(e.value)
    assert "\n" not in str(e.value)


def test_usda_syntax_error_names_the_line(tmp_path):
    p = tmp_path / "syntax.usda"
    p.write_text('#usda 1.0\ndef Xform "A" {\n  int x = \n}\n')
    with pytest.raises(SceneError) as e:
        load(p)
    assert "syntax.usda:3:" in str(e.value) and "\n" not in str(e.value)


def test_unknown_extension(tmp_path):
    p = tmp_path / "scene.txt"
    p.write_text("#usda 1.0\n")
    with pytest.raises(SceneError) as e:
        load(p)
    assert "not a USD file" in str(e.value)


def test_corrupt_crate_file(tmp_path):
    p = tmp_path / "scene.usdc"
    p.write_bytes(b"PXR-USDC" + bytes(range(256)) * 4)
    with pytest.raises(SceneError) as e:
        load(p)
    assert "not a readable USD file" in str(e.value) and "\n" not in str(e.value)


def test_folder_is_not_a_file(tmp_path):
    d = tmp_path / "x.usda"
    d.mkdir()
    with pytest.raises(SceneError):
        load(d)


def test_missing_reference(bad):
    bad.blob.GetReferences().AddReference("./no_such_library.usda", "/Lib/fish")
    bad.fails(BLOB, "references", "no_such_library.usda")


def test_unresolved_reference_prim_path(bad, tmp_path):
    lib = Usd.Stage.CreateNew(str(tmp_path / "lib.usda"))
    element(lib, "/Lib/fish")
    lib.GetRootLayer().Save()
    bad.blob.GetReferences().AddReference("./lib.usda", "/Lib/shark")
    bad.fails(BLOB, "references", "/Lib/shark")


def test_missing_sublayer(bad):
    bad.stage.GetRootLayer().subLayerPaths.append("./missing_layer.usda")
    bad.fails("/", "subLayers", "missing_layer.usda")


def test_missing_payload(bad):
    bad.blob.GetPayloads().AddPayload("./missing_payload.usda")
    bad.fails(BLOB, "payload", "missing_payload.usda")


# --------------------------------------------------------------------------- container


def test_no_container(bad):
    bad.stage.RemovePrim(CONTAINER)
    bad.fails("", "", "no container", "ApakContainerAPI")


def test_two_containers(bad):
    curves(bad.stage, "/World/C2", [square(r=5.0)]).GetPrim().ApplyAPI("ApakContainerAPI")
    bad.fails("/World/C2", "apiSchemas", "more than one container")


def test_container_not_basis_curves(bad):
    bad.stage.RemovePrim(CONTAINER)
    m = UsdGeom.Mesh.Define(bad.stage, CONTAINER).GetPrim()
    m.ApplyAPI("ApakContainerAPI")
    bad.fails(CONTAINER, "apiSchemas", "BasisCurves")


def test_container_open_curve(bad):
    bad.container.GetWrapAttr().Set("nonperiodic")
    bad.fails(CONTAINER, "wrap", "open")


def test_container_cubic_curves(bad):
    bad.container.GetTypeAttr().Set("cubic")
    bad.fails(CONTAINER, "type", "linear")


def test_container_too_few_points(bad):
    bad.points(CONTAINER, [square(r=100.0), [(40, 40), (60, 40)]])
    bad.fails(CONTAINER, "points", "at least 3")


def test_container_point_count_mismatch(bad):
    UsdGeom.BasisCurves(bad.container.GetPrim()).GetCurveVertexCountsAttr().Set([4, 5])
    bad.fails(CONTAINER, "points", "curveVertexCounts")


def test_container_self_intersecting(bad):
    bad.points(CONTAINER, [[(-100, -100), (100, 100), (100, -100), (-100, 100)]])
    bad.fails(CONTAINER, "points", "self-intersect")


def test_container_zero_area(bad):
    bad.points(CONTAINER, [[(-100, 0), (0, 0), (100, 0)]])
    bad.fails(CONTAINER, "points")


def test_hole_outside_outer(bad):
    bad.points(CONTAINER, [square(r=100.0), square((300.0, 0.0), 10.0)])
    bad.fails(CONTAINER, "points", "not inside the outer")


def test_holes_intersecting(bad):
    bad.points(CONTAINER, [square(r=100.0), square((0, 0), 10.0), square((5, 5), 10.0)])
    bad.fails(CONTAINER, "points", "intersect")


def test_container_nan(bad):
    bad.points(CONTAINER, [[(-100, -100), (100, -100), (float("nan"), 100)]])
    bad.fails(CONTAINER, "points", "NaN")


def test_animated_container_with_a_degenerate_sample(bad):
    bad.container.GetPointsAttr().Set(Vt.Vec3fArray([(0, 0, 0)] * 8), 5.0)
    bad.fails(CONTAINER, "points", "zero area at time code 5")


def test_animated_container_curve_counts(bad):
    bad.container.GetCurveVertexCountsAttr().Set(Vt.IntArray([8]), 5.0)
    bad.fails(CONTAINER, "curveVertexCounts", "animated")


# --------------------------------------------------------------------------- elements


def test_element_without_artwork(bad):
    bad.stage.RemovePrim(BLOB + "/shape")
    bad.fails(BLOB, "", "no artwork")


def test_element_open_outline(bad):
    UsdGeom.BasisCurves(bad.stage.GetPrimAtPath(BLOB + "/shape")).GetWrapAttr().Set("nonperiodic")
    bad.fails(BLOB + "/shape", "wrap", "open")


def test_element_zero_area_outline(bad):
    bad.points(BLOB + "/shape", [[(0, 0), (1, 1), (2, 2)]])
    bad.fails(BLOB + "/shape", "points", "zero area")


def test_keyframes_with_differing_point_counts(bad):
    pts = UsdGeom.BasisCurves(bad.stage.GetPrimAtPath(BLOB + "/shape")).GetPointsAttr()
    pts.Set(Vt.Vec3fArray([(x, y, 0) for x, y in square()]), 0.0)
    pts.Set(Vt.Vec3fArray([(x, y, 0) for x, y in square()] + [(0, 2, 0)]), 50.0)
    bad.fails(BLOB + "/shape", "points", "differing point counts")


def test_keyframes_with_differing_curve_counts(bad):
    counts = UsdGeom.BasisCurves(bad.stage.GetPrimAtPath(BLOB + "/shape")).GetCurveVertexCountsAttr()
    counts.Set([4], 0.0)
    counts.Set([5], 50.0)
    bad.fails(BLOB + "/shape", "curveVertexCounts", "differing point counts")


def test_time_samples_without_time_range(bad):
    layer = bad.stage.GetRootLayer()
    layer.ClearStartTimeCode()
    layer.ClearEndTimeCode()
    UsdGeom.Xformable(bad.blob).AddRotateZOp().Set(10.0, 5.0)
    bad.fails(BLOB, "xformOp:rotateZ", "time range")


def test_nan_in_xform_samples(bad):
    op = UsdGeom.Xformable(bad.blob).AddTranslateOp()
    op.Set((0.0, 0.0, 0.0), 0.0)
    op.Set((float("nan"), 0.0, 0.0), 50.0)
    bad.fails(BLOB, "xformOp:translate", "NaN")


def test_unsupported_xform_op(bad):
    UsdGeom.Xformable(bad.blob).AddRotateXOp().Set(30.0)
    bad.fails(BLOB, "xformOp:rotateX", "unsupported")


def test_rotate_xyz_about_x(bad):
    UsdGeom.Xformable(bad.blob).AddRotateXYZOp().Set((10.0, 0.0, 20.0))
    bad.fails(BLOB, "xformOp:rotateXYZ", "about z")


def test_xform_ops_out_of_order(bad):
    x = UsdGeom.Xformable(bad.blob)
    x.AddScaleOp().Set((2.0, 2.0, 1.0))
    x.AddTranslateOp().Set((1.0, 0.0, 0.0))
    bad.fails(BLOB, "xformOpOrder", "translate, rotate, scale")


def test_negative_offset(bad):
    bad.blob.GetAttribute("apak:element:offset").Set(-0.1)
    bad.fails(BLOB, "apak:element:offset", ">= 0")


def test_negative_weight(bad):
    bad.blob.GetAttribute("apak:element:weight").Set(-1.0)
    bad.fails(BLOB, "apak:element:weight", ">= 0")


def test_all_weights_zero(bad):
    bad.blob.GetAttribute("apak:element:weight").Set(0.0)
    bad.fails(BLOB, "apak:element:weight", "weight 0")


def test_orientation_token_not_allowed(bad):
    bad.blob.GetAttribute("apak:element:orientation").Set("sideways")
    bad.fails(BLOB, "apak:element:orientation", "random, preferred")


def test_nan_offset(bad):
    bad.blob.GetAttribute("apak:element:offset").Set(float("nan"))
    bad.fails(BLOB, "apak:element:offset", "finite")


def test_nested_elements(bad):
    element(bad.stage, BLOB + "/inner")
    bad.fails(BLOB + "/inner", "apiSchemas", "nest")


def test_duplicate_element_names(bad):
    element(bad.stage, "/World/Other/blob")
    bad.fails("/World/Other/blob", "", "duplicate element name")


def test_element_count_without_library(bad):
    bad.stage.RemovePrim(BLOB)
    bad.fails(SETTINGS, "apak:option:elementCount", "no library element")


# --------------------------------------------------------------------------- guides


def test_guide_without_element_api(bad):
    p = bad.stage.DefinePrim("/World/Guides/lonely", "Xform")
    p.ApplyAPI("ApakGuideAPI")
    bad.fails("/World/Guides/lonely", "apiSchemas", "ApakElementAPI")


def test_targets_empty(bad):
    set_targets(bad.ga, [])
    bad.fails(GA, "apak:guide:targets", "needs targets")


def test_targets_not_starting_at_zero(bad):
    set_targets(bad.ga, [(0, 0, 0.1), (10, 0, 1)])
    bad.fails(GA, "apak:guide:targets", "start at t = 0")


def test_targets_not_ending_at_one(bad):
    set_targets(bad.ga, [(0, 0, 0), (10, 0, 0.9)])
    bad.fails(GA, "apak:guide:targets", "end at t = 1")


def test_single_target(bad):
    set_targets(bad.ga, [(0, 0, 0)])
    bad.fails(GA, "apak:guide:targets", "t = 1")


def test_targets_t_not_increasing(bad):
    set_targets(bad.ga, [(0, 0, 0), (5, 0, 0.6), (8, 0, 0.6), (10, 0, 1)])
    bad.fails(GA, "apak:guide:targets", "strictly increasing")


def test_target_outside_container(bad):
    set_targets(bad.ga, [(0, 0, 0), (500, 0, 0.5), (10, 0, 1)])
    bad.fails(GA, "apak:guide:targets", "outside the container", "target 1")


def test_target_in_a_hole(bad):
    set_targets(bad.ga, [(0, 0, 0), (50, 50, 0.5), (10, 0, 1)])
    bad.fails(GA, "apak:guide:targets", "outside the container")


def test_nan_target(bad):
    set_targets(bad.ga, [(0, 0, 0), (math.nan, 0, 0.5), (10, 0, 1)])
    bad.fails(GA, "apak:guide:targets", "NaN")


def test_scales_length_mismatch(bad):
    bad.ga.GetAttribute("apak:guide:scales").Set(Vt.FloatArray([1.0, 2.0]))
    bad.fails(GA, "apak:guide:scales", "2 values for 3 targets")


def test_orientations_length_mismatch(bad):
    bad.ga.GetAttribute("apak:guide:orientations").Set(Vt.FloatArray([0.0, 1.0, 2.0, 3.0]))
    bad.fails(GA, "apak:guide:orientations", "4 values for 3 targets")


def test_non_positive_scale(bad):
    bad.ga.GetAttribute("apak:guide:scales").Set(Vt.FloatArray([1.0, 0.0, 1.0]))
    bad.fails(GA, "apak:guide:scales", "> 0")


def _loop(prim, *targets):
    prim.CreateRelationship("apak:guide:loopTo").SetTargets([Sdf.Path(t) for t in targets])


def test_loop_permutation_is_fine(bad):
    _loop(bad.ga, GB)
    _loop(bad.gb, GA)
    bad.stage.GetRootLayer().Save()
    assert {g.name: g.loop_to for g in load(bad.path).guides} == {"ga": "gb", "gb": "ga"}


def test_loop_to_not_a_guided_element(bad):
    _loop(bad.ga, BLOB)
    _loop(bad.gb, GA)
    bad.fails(GA, "apak:guide:loopTo", "not a guided element")


def test_loop_to_missing_prim(bad):
    _loop(bad.ga, "/World/Guides/nobody")
    _loop(bad.gb, GA)
    bad.fails(GA, "apak:guide:loopTo", "does not exist")


def test_loop_not_one_to_one(bad):
    _loop(bad.ga, GB)
    _loop(bad.gb, GB)
    bad.fails(GB, "apak:guide:loopTo", "one-to-one")


def test_loop_set_on_some_guides_only(bad):
    _loop(bad.ga, GA)
    bad.fails(GB, "apak:guide:loopTo", "every guide")


def test_loop_set_on_some_guides_is_fine_without_the_loop_option(bad):
    _loop(bad.ga, GA)
    bad.settings.GetAttribute("apak:option:loop").Set(False)
    bad.stage.GetRootLayer().Save()
    assert [g.loop_to for g in load(bad.path).guides] == ["ga", None]


def test_loop_to_two_targets(bad):
    _loop(bad.ga, GA, GB)
    bad.fails(GA, "apak:guide:loopTo", "exactly one")


def test_loop_to_authored_as_attribute(bad):
    bad.ga.CreateAttribute("apak:guide:loopTo", Sdf.ValueTypeNames.String).Set("gb")
    bad.fails(GA, "apak:guide:loopTo", "relationship")


# --------------------------------------------------------------------------- options and types


def raw_attr(bad, prim_path, name, type_name, value):
    """Author an attribute spec of any type (the Usd API refuses types that contradict the schema)."""
    spec = bad.stage.GetRootLayer().GetPrimAtPath(prim_path)
    attr = Sdf.AttributeSpec(spec, name, type_name)
    attr.default = value


def test_wrong_type_string(bad):
    raw_attr(bad, SETTINGS, "apak:option:slices", Sdf.ValueTypeNames.String, "many")
    bad.fails(SETTINGS, "apak:option:slices", "type string", "int")


def test_wrong_type_float(bad):
    raw_attr(bad, SETTINGS, "apak:option:slices", Sdf.ValueTypeNames.Float, 12.5)
    bad.fails(SETTINGS, "apak:option:slices", "type float")


def test_wrong_type_on_element(bad):
    raw_attr(bad, BLOB, "apak:element:torsion", Sdf.ValueTypeNames.Int, 1)
    bad.fails(BLOB, "apak:element:torsion", "expected bool")


def test_wrong_type_in_a_class(bad):
    cls = bad.stage.CreateClassPrim("/_Defaults")
    cls.ApplyAPI("ApakElementAPI")
    raw_attr(bad, "/_Defaults", "apak:element:offset", Sdf.ValueTypeNames.String, "wide")
    bad.blob.GetInherits().AddInherit("/_Defaults")
    bad.fails(BLOB, "apak:element:offset", "type string")


def test_float_accepted_for_double(bad):
    raw_attr(bad, SETTINGS, "apak:option:timestep", Sdf.ValueTypeNames.Float, 0.125)
    bad.stage.GetRootLayer().Save()
    assert load(bad.path).options.timestep == 0.125


@pytest.mark.parametrize(
    "name,value,words",
    [
        ("apak:option:slices", 0, ">= 1"),
        ("apak:option:slices", -3, ">= 1"),
        ("apak:option:frames", 0, ">= 1"),
        ("apak:option:maxIterations", 0, ">= 1"),
        ("apak:option:timestep", 0.0, "> 0"),
        ("apak:option:timestep", -0.05, "> 0"),
        ("apak:option:timestep", math.inf, "finite"),
        ("apak:option:velocityCap", math.nan, "finite"),
        ("apak:option:seed", -1, ">= 0"),
        ("apak:option:elementCount", -3, ">= 0"),
        ("apak:option:boundarySamples", 2, ">= 3"),
        ("apak:option:initialScale", 0.0, "> 0"),
        ("apak:option:density", -1.0, ">= 0"),
        ("apak:force:kRepulsion", -1.0, ">= 0"),
        ("apak:force:repulsionSoftness", 0.0, "> 0"),
        ("apak:option:device", "gpu", "cuda"),
    ],
)
def test_option_out_of_range(bad, name, value, words):
    bad.settings.GetAttribute(name).Set(value)
    bad.fails(SETTINGS, name, words)


def test_absurd_slices_refused_with_estimate(bad):
    bad.settings.GetAttribute("apak:option:slices").Set(20000)
    bad.fails(SETTINGS, "apak:option:slices", "MiB", "10000")


def test_absurd_frames_refused_with_estimate(bad):
    bad.settings.GetAttribute("apak:option:frames").Set(1_000_000)
    bad.fails(SETTINGS, "apak:option:frames", "MiB", "100000")


def test_absurd_memory_refused_with_estimate(bad):
    bad.settings.GetAttribute("apak:option:slices").Set(10000)
    bad.settings.GetAttribute("apak:option:elementCount").Set(5000)
    bad.fails(SETTINGS, "apak:option:slices", "GiB")


def test_absurd_density_refused(bad):
    bad.settings.GetAttribute("apak:option:elementCount").Set(0)
    bad.settings.GetAttribute("apak:option:density").Set(1e6)
    bad.fails(SETTINGS, "apak:option:density", "limit")


def test_time_sampled_option(bad):
    bad.settings.GetAttribute("apak:option:slices").Set(10, 5.0)
    bad.fails(SETTINGS, "apak:option:slices", "time-sampled")


def test_unknown_apak_attribute(bad):
    bad.settings.CreateAttribute("apak:option:slics", Sdf.ValueTypeNames.Int).Set(10)
    bad.fails(SETTINGS, "apak:option:slics", "unknown attribute")


def test_attribute_of_a_schema_not_applied(bad):
    bad.blob.CreateAttribute("apak:guide:targets", Sdf.ValueTypeNames.Float3Array).Set(Vt.Vec3fArray([(0, 0, 0)]))
    bad.fails(BLOB, "apak:guide:targets", "ApakGuideAPI")


def test_unknown_api_schema(bad):
    bad.blob.SetMetadata("apiSchemas", Sdf.TokenListOp.CreateExplicit(["ApakElementAPI", "ApakElemntAPI"]))
    bad.fails(BLOB, "apiSchemas", "ApakElemntAPI")


def test_two_settings_prims(bad):
    bad.stage.GetPrimAtPath("/World").ApplyAPI("ApakSceneAPI")
    bad.fails(SETTINGS, "apiSchemas", "more than one")


def test_error_in_a_referenced_library_names_the_composed_prim(bad, tmp_path):
    lib = Usd.Stage.CreateNew(str(tmp_path / "lib.usda"))
    fish = element(lib, "/Lib/fish")
    fish.GetAttribute("apak:element:offset").Set(-1.0)
    lib.GetRootLayer().Save()
    r = UsdGeom.Xform.Define(bad.stage, "/World/Library/fish_ref").GetPrim()
    r.GetReferences().AddReference("./lib.usda", "/Lib/fish")
    bad.fails("/World/Library/fish_ref", "apak:element:offset", ">= 0")


def test_class_values_are_checked_where_inherited(bad):
    cls = bad.stage.CreateClassPrim("/_Defaults")
    cls.ApplyAPI("ApakElementAPI")
    cls.GetAttribute("apak:element:weight").Set(-2.0)
    bad.blob.GetInherits().AddInherit("/_Defaults")
    bad.fails(BLOB, "apak:element:weight", ">= 0")


def test_errors_are_one_line_with_no_usd_noise(bad, capfd):
    bad.blob.GetReferences().AddReference("./no_such_library.usda")
    bad.stage.GetRootLayer().Save()
    capfd.readouterr()  # what authoring printed
    with pytest.raises(SceneError):
        load(bad.path)
    err = capfd.readouterr().err
    assert "Warning" not in err and err.strip() == ""
