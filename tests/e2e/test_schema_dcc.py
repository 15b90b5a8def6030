"""The Apak schema as DCC apps read it: uniform attributes, display names, the prim
types each API applies to, the plugin found through PXR_PLUGINPATH_NAME, and guide paths keyed
on xformOp:translate as a timeline plays them."""

from __future__ import annotations

import glob
import os
import subprocess
import sys

import numpy as np
import pytest

import apak_scene
from apak_scene import SceneBuilder, SceneError, artwork, load, write_scene
from apak_scene.schema import generate

from pxr import Sdf, Usd, UsdGeom  # isort: skip

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXAMPLE_FILES = sorted(glob.glob(os.path.join(ROOT, "examples", "**", "*.usda"), recursive=True))
SCHEMAS = ("ApakSceneAPI", "ApakContainerAPI", "ApakElementAPI", "ApakGuideAPI")
RESTRICTED = {"ApakSceneAPI": ["PhysicsScene", "Xform", "Scope"], "ApakContainerAPI": ["BasisCurves"]}
SCHEMA_DIR_COMMAND = 'python -c "import apak_scene, os; print(apak_scene.SCHEMA_DIR)"'


def definition(schema: str) -> Usd.PrimDefinition:
    return Usd.SchemaRegistry().FindAppliedAPIPrimDefinition(schema)


# --------------------------------------------------------------------------------------------
# what the registry says about every property


def test_every_option_and_force_is_uniform():
    d = definition("ApakSceneAPI")
    names = d.GetPropertyNames()
    assert names and all(n.startswith(("apak:option:", "apak:force:")) for n in names)
    for name in names:
        assert d.GetAttributeDefinition(name).GetVariability() == Sdf.VariabilityUniform, name


@pytest.mark.parametrize("schema", SCHEMAS)
def test_every_attribute_is_uniform(schema):
    """The loader reads no schema attribute over time, guide targets included (a time-sampled one
    is an error), so none should offer keyframes."""
    d = definition(schema)
    attrs = [n for n in d.GetPropertyNames() if d.GetAttributeDefinition(n)]
    assert attrs
    for name in attrs:
        assert d.GetAttributeDefinition(name).GetVariability() == Sdf.VariabilityUniform, name


def test_time_sampled_targets_are_still_refused(tmp_path):
    path = _walker_file(
        tmp_path, "sampled.usda", "uniform float3[] apak:guide:targets.timeSamples = {10: [(20, 20, 0), (80, 30, 1)]}"
    )
    with pytest.raises(SceneError, match="must not be time-sampled"):
        load(path)


@pytest.mark.parametrize("schema", SCHEMAS)
def test_every_property_has_a_display_name_and_a_doc(schema):
    d = definition(schema)
    labels = []
    for name in d.GetPropertyNames():
        label = d.GetPropertyMetadata(name, "displayName")
        assert label and label.strip() == label and len(label) <= 40, (name, label)
        assert ":" not in label, (name, label)  # a human label, not the attribute name
        assert d.GetPropertyDocumentation(name).strip(), name
        labels.append(label)
    assert len(set(labels)) == len(labels), "two properties share a label"


def test_display_names_read_as_labels():
    d = definition("ApakSceneAPI")
    assert d.GetPropertyMetadata("apak:option:slices", "displayName") == "Slices"
    assert d.GetPropertyMetadata("apak:force:kRepulsion", "displayName") == "Repulsion stiffness"


def test_device_is_documented_as_a_default_the_cli_overrides():
    doc = definition("ApakSceneAPI").GetPropertyDocumentation("apak:option:device")
    assert "default" in doc.lower() and "--device" in doc
    with open(os.path.join(ROOT, "docs", "guide", "using-the-result.md"), encoding="utf-8") as f:
        readme = f.read()
    assert "`apak:option:device` is a default only" in readme and "apak pack --device" in readme


# --------------------------------------------------------------------------------------------
# the prim types each API applies to


def test_can_only_apply_to_is_registered_where_restricted():
    for schema in SCHEMAS:
        got = list(Usd.SchemaRegistry.GetAPISchemaCanOnlyApplyToTypeNames(schema))
        assert got == RESTRICTED.get(schema, []), schema


@pytest.mark.parametrize(
    "schema,good,bad",
    [
        ("ApakContainerAPI", ["BasisCurves"], ["Xform", "Scope", "Mesh", ""]),
        ("ApakSceneAPI", ["PhysicsScene", "Xform", "Scope"], ["BasisCurves", "Mesh", ""]),
        ("ApakElementAPI", ["Xform", "Scope", "BasisCurves", ""], []),
        ("ApakGuideAPI", ["Xform", "Scope", ""], []),
    ],
)
def test_can_apply_refuses_a_wrong_prim_type(schema, good, bad):
    # USD's CanApplyAPI is the check; its ApplyAPI does not consult it (and the loader keeps its
    # own, one-line errors: a container on anything but BasisCurves is refused there).
    stage = Usd.Stage.CreateInMemory()
    for k, type_name in enumerate(good + bad):
        prim = stage.DefinePrim(f"/p{k}", type_name)
        ok, why = prim.CanApplyAPI(schema)
        assert ok == (type_name in good), (schema, type_name, why)
        if not ok:
            assert all(t in why for t in RESTRICTED[schema]), why


@pytest.mark.parametrize("path", EXAMPLE_FILES, ids=[os.path.relpath(p, ROOT) for p in EXAMPLE_FILES])
def test_examples_apply_every_api_where_it_can_apply(path):
    stage = Usd.Stage.Open(path)
    seen = 0
    for prim in stage.Traverse(Usd.PrimAllPrimsPredicate):  # class prims too
        for schema in SCHEMAS:
            if prim.HasAPI(schema):
                seen += 1
                assert prim.CanApplyAPI(schema)[0], (str(prim.GetPath()), schema)
    assert seen


def test_loader_refuses_the_container_on_another_type(tmp_path):
    bad = tmp_path / "xform_container.usda"
    bad.write_text(WALKER.replace("PATH", TARGETS).replace('def BasisCurves "Container"', 'def Xform "Container"'))
    with pytest.raises(SceneError, match="must be applied to a BasisCurves prim"):
        load(bad)


def test_generator_enforces_display_name_and_uniform():
    layer = Sdf.Layer.CreateAnonymous(".usda")
    layer.ImportFromString("""#usda 1.0
class "ApakProbeAPI" (doc = "probe")
{
    double apak:option:probe = 1 (doc = "a varying attribute without a label")
}
""")
    with pytest.raises(SystemExit) as e:
        generate._check(layer.GetPrimAtPath("/ApakProbeAPI"))
    assert "missing displayName" in str(e.value) and "must be uniform" in str(e.value)


# --------------------------------------------------------------------------------------------
# the schema seen by another program through PXR_PLUGINPATH_NAME


def test_plugin_path_makes_the_schema_visible_without_importing_apak_scene(tmp_path):
    # The guide's command gives the folder.
    with open(os.path.join(ROOT, "docs", "guide", "using-the-result.md"), encoding="utf-8") as f:
        assert f"export PXR_PLUGINPATH_NAME=$({SCHEMA_DIR_COMMAND})" in f.read()
    out = subprocess.run(
        [sys.executable, "-c", "import apak_scene, os; print(apak_scene.SCHEMA_DIR)"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    folder = out.stdout.strip()
    assert folder == apak_scene.SCHEMA_DIR and os.path.isfile(os.path.join(folder, "plugInfo.json"))

    code = (
        "import sys\n"
        "from pxr import Usd\n"
        "d = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition('ApakSceneAPI')\n"
        "if d is None:\n"
        "    print('missing'); sys.exit(0)\n"
        "assert d.GetAttributeFallbackValue('apak:option:slices') == 100\n"
        "assert d.GetPropertyMetadata('apak:option:slices', 'displayName') == 'Slices'\n"
        "assert list(Usd.SchemaRegistry.GetAPISchemaCanOnlyApplyToTypeNames('ApakContainerAPI')) == "
        "['BasisCurves']\n"
        f"s = Usd.Stage.Open({os.path.join(ROOT, 'examples', 'demo.usda')!r})\n"
        "p = s.GetPrimAtPath('/Scene')\n"
        "assert p.HasAPI('ApakSceneAPI') and p.GetAttribute('apak:option:seed').Get() == 0\n"
        "assert 'apak_scene' not in sys.modules\n"
        "print('found')\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "PXR_PLUGINPATH_NAME"}
    # Run from elsewhere, so that nothing of the checkout is importable by accident.
    found = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
        env=dict(env, PXR_PLUGINPATH_NAME=folder),
    )
    assert found.returncode == 0 and found.stdout.strip() == "found", found.stderr
    # Without the variable the same program does not see it: the variable is what does it.
    missing = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=tmp_path, env=env
    )
    assert missing.returncode == 0 and missing.stdout.strip() == "missing", missing.stderr


# --------------------------------------------------------------------------------------------
# guide paths keyed on xformOp:translate

WALKER = """#usda 1.0
(
    defaultPrim = "Scene"
    startTimeCode = 10
    endTimeCode = 60
    metersPerUnit = 0.01
    upAxis = "Z"
)

def Xform "Scene" (
    prepend apiSchemas = ["ApakSceneAPI"]
)
{
    uniform int apak:option:slices = 4
    uniform int apak:option:frames = 8
    uniform int apak:option:maxIterations = 20

    def BasisCurves "Container" (
        prepend apiSchemas = ["ApakContainerAPI"]
    )
    {
        uniform token type = "linear"
        uniform token wrap = "periodic"
        int[] curveVertexCounts = [4]
        point3f[] points = [(0, 0, 0), (100, 0, 0), (100, 100, 0), (0, 100, 0)]
    }

    def Xform "Walker" (
        prepend apiSchemas = ["ApakElementAPI", "ApakGuideAPI"]
    )
    {
        PATH

        def BasisCurves "body"
        {
            uniform token type = "linear"
            uniform token wrap = "periodic"
            int[] curveVertexCounts = [4]
            point3f[] points = [(-3, -3, 0), (3, -3, 0), (3, 3, 0), (-3, 3, 0)]
        }
    }
}
"""
TARGETS = "uniform float3[] apak:guide:targets = [(20, 20, 0), (50, 80, 0.5), (80, 30, 1)]"
# The same path keyed at time codes 10, 35 and 60 of the range 10 .. 60: t = 0, 0.5 and 1.
KEYS = (
    "double3 xformOp:translate.timeSamples = {10: (20, 20, 0), 35: (50, 80, 0), 60: (80, 30, 0)}\n"
    '        uniform token[] xformOpOrder = ["xformOp:translate"]'
)


def _walker_file(tmp_path, name: str, path_lines: str) -> str:
    path = tmp_path / name
    path.write_text(WALKER.replace("PATH", path_lines))
    return str(path)


def test_translate_keys_load_as_the_same_targets(tmp_path):
    by_array = load(_walker_file(tmp_path, "array.usda", TARGETS))
    by_keys = load(_walker_file(tmp_path, "keys.usda", KEYS))
    (ga,), (gk,) = by_array.guides, by_keys.guides
    np.testing.assert_allclose(gk.targets, [[20, 20, 0], [50, 80, 0.5], [80, 30, 1]], atol=0)
    np.testing.assert_allclose(gk.targets, ga.targets, atol=1e-6)
    # The keys are the path, not a translate animation of the element as well.
    assert len(gk.element.transform.translate) == 0 and gk.element.transform.is_static
    assert gk.element.paths[0].rest_loops[0].tolist() == ga.element.paths[0].rest_loops[0].tolist()


def test_translate_keys_outside_the_range_are_clamped(tmp_path):
    keys = KEYS.replace("10: (20, 20, 0)", "0: (0, 0, 0), 10: (20, 20, 0)")
    guide = load(_walker_file(tmp_path, "early.usda", keys)).guides[0]
    np.testing.assert_allclose(guide.targets[:, 2], [0, 0.5, 1])
    np.testing.assert_allclose(guide.targets[0, :2], [20, 20])


def test_keyed_guide_validates_and_packs(tmp_path):
    path = _walker_file(tmp_path, "keys.usda", KEYS)
    out = subprocess.run(
        [sys.executable, "-m", "apak.cli", "validate", path], capture_output=True, text=True, timeout=300, cwd=ROOT
    )
    assert out.returncode == 0, out.stderr
    from solver.run.loop import pack

    packing = pack(load(path), max_iterations=5)
    assert packing is not None


def test_both_authored_is_one_error(tmp_path):
    path = _walker_file(tmp_path, "both.usda", TARGETS + "\n        " + KEYS)
    with pytest.raises(SceneError) as e:
        load(path)
    err = e.value
    assert (err.file, err.prim, err.attribute) == (path, "/Scene/Walker", "apak:guide:targets")
    assert "xformOp:translate is time-sampled too" in err.message and "\n" not in str(err)


def test_a_static_translate_with_targets_is_still_a_placement(tmp_path):
    static = (
        TARGETS + "\n        double3 xformOp:translate = (1, 2, 0)\n"
        '        uniform token[] xformOpOrder = ["xformOp:translate"]'
    )
    guide = load(_walker_file(tmp_path, "static.usda", static)).guides[0]
    np.testing.assert_allclose(guide.targets[:, :2], [[20, 20], [50, 80], [80, 30]], atol=1e-6)
    np.testing.assert_allclose(guide.element.transform.translate, [[0, 1, 2]])


def _builder() -> SceneBuilder:
    b = SceneBuilder(artwork.circle_container(250.0).outer)
    b.add_element(artwork.fish("fish"))
    b.add_guide("fish", targets=[(0, 100, 0), (-100, 0, 0.37), (0, -100, 1)], name="lead", scales=[1.0, 1.5, 1.0])
    b.set_options(element_count=3, slices=8)
    return b


def test_write_scene_guides_as_xform_round_trips(tmp_path):
    b = _builder()
    as_array = load(b.save(tmp_path / "array.usda"))
    path = b.save(tmp_path / "keys.usda", guides_as="xform")
    stage = Usd.Stage.Open(Sdf.Layer.OpenAsAnonymous(path))
    prim = stage.GetPrimAtPath("/Scene/Guides/lead")
    assert not prim.GetAttribute("apak:guide:targets").HasAuthoredValue()
    op = UsdGeom.Xformable(prim).GetOrderedXformOps()[0]
    assert op.GetOpName() == "xformOp:translate" and op.GetNumTimeSamples() == 3
    as_keys = load(path)
    np.testing.assert_allclose(as_keys.guides[0].targets, as_array.guides[0].targets, atol=1e-5)
    np.testing.assert_array_equal(as_keys.guides[0].scales, as_array.guides[0].scales)
    assert as_keys.guides[0].element.transform.is_static
    assert as_keys.options == as_array.options


def test_a_guide_with_its_own_translate_animation_is_refused_when_written(tmp_path):
    from apak_scene import TransformKeys

    b = _builder()
    b.guides[0].element.transform = TransformKeys(translate=np.array([[0.0, 0.0, 0.0], [1.0, 5.0, 0.0]]))
    for guides_as in ("targets", "xform"):
        with pytest.raises(SceneError, match="cannot have a translate animation of its own") as e:
            write_scene(b.build(validate=False), tmp_path / f"{guides_as}.usda", guides_as=guides_as)
        assert e.value.attribute == "xformOp:translate" and e.value.prim == "/Scene/Guides/lead"
    assert not list(tmp_path.iterdir())
    with pytest.raises(SceneError, match="guides_as must be one of targets, xform"):
        write_scene(_builder().build(validate=False), tmp_path / "x.usda", guides_as="curves")
