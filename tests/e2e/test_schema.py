"""The codeless Apak schema: registration, application, documentation and defaults."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import MISSING, fields

import pytest
from pxr import Plug, Usd, UsdGeom

import apak_scene
from apak_scene import Element, Options
from apak_scene.load import camel_to_snake
from apak_scene.schema import generate

SCHEMAS = ["ApakSceneAPI", "ApakContainerAPI", "ApakElementAPI", "ApakGuideAPI"]
PREFIX = {
    "ApakSceneAPI": ("apak:option:", "apak:force:"),
    "ApakContainerAPI": ("apak:container:",),
    "ApakElementAPI": ("apak:element:",),
    "ApakGuideAPI": ("apak:guide:",),
}


def definition(schema):
    d = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition(schema)
    assert d is not None, f"{schema} is not registered"
    return d


def test_plugin_registered():
    assert Plug.Registry().GetPluginWithName("apak") is not None
    for s in SCHEMAS:
        definition(s)
        assert Usd.SchemaRegistry.GetSchemaKind(s) == Usd.SchemaKind.SingleApplyAPI


@pytest.mark.parametrize("schema", SCHEMAS)
def test_apply_and_has_api(schema):
    stage = Usd.Stage.CreateInMemory()
    prim = UsdGeom.Xform.Define(stage, "/p").GetPrim()
    assert not prim.HasAPI(schema)
    assert prim.ApplyAPI(schema)
    assert prim.HasAPI(schema)
    assert schema in prim.GetAppliedSchemas()
    # the schema's properties appear on the prim with their fallbacks
    d = definition(schema)
    for name in d.GetPropertyNames():
        assert prim.GetProperty(name), name
        attr = prim.GetAttribute(name)
        if attr:
            assert attr.Get() == d.GetAttributeFallbackValue(name), name


@pytest.mark.parametrize("schema", SCHEMAS)
def test_every_property_documented_namespaced_with_default(schema):
    d = definition(schema)
    assert d.GetDocumentation()
    names = d.GetPropertyNames()
    assert names
    for name in names:
        assert name.startswith(PREFIX[schema]), name
        assert d.GetPropertyDocumentation(name).strip(), f"{name} has no doc"
        if d.GetAttributeDefinition(name):
            assert d.GetSchemaAttributeSpec(name).HasDefaultValue(), f"{name} has no default"


def test_scene_api_defaults_match_options_field_by_field():
    d = definition("ApakSceneAPI")
    defaults = Options()
    seen = set()
    for name in d.GetPropertyNames():
        fname = camel_to_snake(name.split(":")[-1])
        assert hasattr(defaults, fname), f"{name} has no Options field {fname}"
        fallback = d.GetAttributeFallbackValue(name)
        want = getattr(defaults, fname)
        assert type(fallback) is type(want), (name, fallback, want)
        assert fallback == pytest.approx(want) if isinstance(want, float) else fallback == want, name
        seen.add(fname)
    assert seen == {f.name for f in fields(Options)}, "every Options field needs a schema attribute"


def test_element_api_defaults_match_element():
    d = definition("ApakElementAPI")
    defaults = {f.name: f.default for f in fields(Element)}
    for name in d.GetPropertyNames():
        fname = camel_to_snake(name.split(":")[-1])
        assert d.GetAttributeFallbackValue(name) == defaults[fname], name
    tokens = d.GetPropertyMetadata("apak:element:orientation", "allowedTokens")
    assert list(tokens) == ["random", "preferred", "field"]


def test_guide_and_container_api():
    g = definition("ApakGuideAPI")
    assert str(g.GetSchemaAttributeSpec("apak:guide:targets").typeName) == "float3[]"
    assert len(g.GetAttributeFallbackValue("apak:guide:targets")) == 0
    assert g.GetRelationshipDefinition("apak:guide:loopTo")
    c = definition("ApakContainerAPI")
    assert str(c.GetSchemaAttributeSpec("apak:container:mask").typeName) == "asset"


def test_container_api_defaults_match_container():
    from apak_scene.load import ORIENTATION_FIELDS
    from apak_scene.scene import Container

    c = definition("ApakContainerAPI")
    assert set(c.GetPropertyNames()) == {
        "apak:container:mask",
        "apak:container:orientationField",
        "apak:container:orientationGrid",
        "apak:container:orientationGridSize",
    }
    defaults = {f.name: f.default for f in fields(Container) if f.default is not MISSING}
    assert c.GetAttributeFallbackValue("apak:container:orientationField") == defaults["orientation_field"] == "none"
    assert list(c.GetPropertyMetadata("apak:container:orientationField", "allowedTokens")) == list(ORIENTATION_FIELDS)
    assert str(c.GetSchemaAttributeSpec("apak:container:orientationGrid").typeName) == "float2[]"
    assert len(c.GetAttributeFallbackValue("apak:container:orientationGrid")) == 0
    assert defaults["orientation_grid"] is None
    assert str(c.GetSchemaAttributeSpec("apak:container:orientationGridSize").typeName) == "int2"
    assert tuple(c.GetAttributeFallbackValue("apak:container:orientationGridSize")) == (0, 0)


def test_token_attributes_list_their_allowed_values():
    from apak_scene.load import BOUNDARY_SAMPLINGS, ELEMENT_ORIENTATIONS, MIRRORS
    from solver.elements import slice_mesh

    d = definition("ApakSceneAPI")
    sampling = list(d.GetPropertyMetadata("apak:option:boundarySampling", "allowedTokens"))
    assert sampling == list(BOUNDARY_SAMPLINGS) == list(slice_mesh.BOUNDARY_SAMPLINGS) == ["even", "fitted"]
    assert d.GetAttributeFallbackValue("apak:option:boundarySampling") == Options().boundary_sampling == "fitted"
    assert list(d.GetPropertyMetadata("apak:option:mirror", "allowedTokens")) == list(MIRRORS) == ["none", "x", "y"]
    assert d.GetAttributeFallbackValue("apak:option:mirror") == Options().mirror == "none"
    e = definition("ApakElementAPI")
    assert list(e.GetPropertyMetadata("apak:element:orientation", "allowedTokens")) == list(ELEMENT_ORIENTATIONS)


def test_generated_files_in_sync_with_schema_usda():
    assert generate.main(["--check"]) == 0, "run python apak_scene/schema/generate.py"


def test_registered_in_a_fresh_process():
    code = (
        "import apak_scene\n"
        "from pxr import Usd\n"
        "s = Usd.Stage.CreateInMemory(); p = s.DefinePrim('/e', 'Xform')\n"
        "assert p.ApplyAPI('ApakElementAPI') and p.HasAPI('ApakElementAPI')\n"
        "assert p.GetAttribute('apak:element:offset').Get() == 0.02\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and "ok" in out.stdout, out.stderr


def test_import_after_registry_use_fails_loudly():
    code = (
        "from pxr import Usd\nUsd.SchemaRegistry().FindAppliedAPIPrimDefinition('CollectionAPI')\nimport apak_scene\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode != 0
    assert "import apak_scene before opening any USD stage" in out.stderr


def test_public_api_exports():
    for name in (
        "load",
        "summarize",
        "write_scene",
        "SceneBuilder",
        "SceneError",
        "Scene",
        "Container",
        "Element",
        "VectorPath",
        "PathKey",
        "TransformKeys",
        "Guide",
        "Options",
    ):
        assert hasattr(apak_scene, name), name
