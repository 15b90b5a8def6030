"""A small packed stage imported by Blender's own USD importer (bpy 4.2, `bpy.ops.wm.usd_import`)
into an empty scene: every element's Fill arrives as a mesh animated by a MeshSequenceCache modifier
(its vertices at each frame the stage's points at that time code), with the UsdPreviewSurface material
of its colour as a Principled BSDF; the camera arrives orthographic, looking down -z; the scene's
frame range is the stage's time range (docs/packed_stage.md, README "Using the result in usdview,
Blender, Houdini and on the web").

The stage is packed, and what it holds read back with usd-core's pxr, by the main venv's Python in a
subprocess (tests/dcc/pack_stage.py; `APAK_PYTHON`, by default .venv/bin/python): bpy carries its
own USD build, which must not share a process with usd-core's. Run by `make test-dcc` in its own venv
`.venv-dcc` (bpy 4.2 exists for Python 3.11 only) and skipped everywhere else."""

from __future__ import annotations

import json
import os
import subprocess

import numpy as np
import pytest

# The whole folder is this one module: wherever Blender's Python module is not importable (the main
# venv's `make test`, or `pytest tests/dcc` there) it is one skip, collected in no time.
bpy = pytest.importorskip("bpy", reason="needs Blender's Python module bpy 4.2 (Python 3.11): make test-dcc")
from blender_mesh import vertices_at  # noqa: E402  (it imports bpy)

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
PYTHON = os.environ.get("APAK_PYTHON", os.path.join(ROOT, ".venv", "bin", "python"))


@pytest.fixture(scope="module")
def stage(tmp_path_factory):
    """What the packed stage holds, as pack_stage.py read it back with pxr."""
    if not os.path.exists(PYTHON):
        pytest.fail(f"no project Python at {PYTHON}: run `make install` (or set APAK_PYTHON)")
    out = tmp_path_factory.mktemp("dcc") / "packed.usda"
    done = subprocess.run(
        [PYTHON, os.path.join(HERE, "pack_stage.py"), str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def scene(stage):
    """The stage imported into Blender's empty factory scene with the importer's defaults spelled out."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    result = bpy.ops.wm.usd_import(
        filepath=stage["stage"],
        set_frame_range=True,
        import_materials=True,
        import_usd_preview=True,
        import_cameras=True,
        import_guide=False,
    )
    assert result == {"FINISHED"}
    return bpy.context.scene


def cached_object(prim_path: str):
    """The object Blender made of the time-sampled prim at `prim_path`: its MeshSequenceCache modifier
    names the prim it reads."""
    found = [
        o
        for o in bpy.data.objects
        for m in o.modifiers
        if m.type == "MESH_SEQUENCE_CACHE" and m.object_path == prim_path
    ]
    assert len(found) == 1, f"{prim_path}: {len(found)} objects read it"
    return found[0]


def test_every_fill_arrives_as_an_animated_mesh(stage, scene):
    """Every Fill is a mesh its MeshSequenceCache animates: the stage samples its points (at least
    two keys, so that the importer binds it as deforming even where it stays put), and Blender's
    vertices are the stage's at every frame, keys and the frames USD interpolates between them alike.
    An element that moves in the stage moves in Blender; in the small test packing an element hemmed
    in may not move beyond the key tolerance (its keys then hold it still), so motion is asserted
    where the stage has it, and the guides, which swap places, always have it."""
    assert stage["elements"]
    codes = range(int(stage["startTimeCode"]), int(stage["endTimeCode"]) + 1)
    moving = []
    for element in stage["elements"]:
        obj = cached_object(element["fill"])
        assert obj.type == "MESH"
        assert obj.parent is not None and obj.parent.name == element["name"]  # under its component Xform
        cache = next(m for m in obj.modifiers if m.type == "MESH_SEQUENCE_CACHE")
        assert os.path.samefile(bpy.path.abspath(cache.cache_file.filepath), stage["stage"])
        assert len(element["pointSamples"]) >= 2, f"{element['name']}: {element['pointSamples']}"
        frames = {int(code): np.asarray(points) for code, points in element["points"].items()}
        assert sorted(frames) == list(codes)
        shown = {code: vertices_at(scene, obj, code) for code in codes}
        for code in codes:
            # Blender keeps USD's point order and the stage's axes (Z up, no conversion).
            np.testing.assert_allclose(shown[code], frames[code], atol=1e-5, err_msg=f"{element['name']} at {code}")
        first = min(codes)
        farthest = max(codes, key=lambda code: np.abs(frames[code] - frames[first]).max())
        if np.abs(frames[farthest] - frames[first]).max() > 1e-4:
            assert np.abs(shown[farthest] - shown[first]).max() > 1e-4, f"{element['name']} does not move"
            moving.append(element["name"])
    assert {"guide_a", "guide_b"} <= set(moving), moving


def test_each_fill_has_the_material_of_its_colour(stage, scene):
    for element in stage["elements"]:
        obj = cached_object(element["fill"])
        material = obj.active_material
        assert material is not None and material.name == element["material"]
        assert material.use_nodes
        bsdf = [n for n in material.node_tree.nodes if n.type == "BSDF_PRINCIPLED"]
        assert len(bsdf) == 1
        base = bsdf[0].inputs["Base Color"].default_value
        np.testing.assert_allclose(base[:3], element["color"], atol=1e-4)  # linear, as diffuseColor


def test_outlines_arrive_as_animated_curves(stage, scene):
    for element in stage["elements"]:
        obj = cached_object(element["fill"].rsplit("/", 1)[0] + "/Outline")
        assert obj.type == "CURVES"


def test_container_mesh_arrives_with_its_material(scene):
    obj = bpy.data.objects["ContainerMesh"]
    assert obj.type == "MESH" and not obj.modifiers  # static
    bsdf = next(n for n in obj.active_material.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    np.testing.assert_allclose(bsdf.inputs["Base Color"].default_value[:3], [0.85] * 3, atol=1e-4)


def test_guides_stay_out(scene):
    """The spacetime envelopes and the vector paths are of purpose guide: the importer skips them."""
    spacetime = bpy.data.objects["Spacetime"]
    assert not spacetime.children
    assert not [o for o in bpy.data.objects if o.name.startswith("Paths")]


def test_the_camera_arrives_orthographic_looking_down(stage, scene):
    assert stage["camera"]["projection"] == "orthographic"
    cameras = [o for o in bpy.data.objects if o.type == "CAMERA"]
    assert [o.name for o in cameras] == ["Camera"] and cameras[0].parent.name == "Packing"
    camera = cameras[0]
    assert camera.data.type == "ORTHO"
    looks = -np.array(camera.matrix_world.to_3x3().col[2])  # a camera looks down its own -z
    np.testing.assert_allclose(looks, [0.0, 0.0, -1.0], atol=1e-6)
    np.testing.assert_allclose(camera.matrix_world.to_3x3().col[1], [0.0, 1.0, 0.0], atol=1e-6)  # +y up
    assert camera.matrix_world.translation.z > 0.0
    aperture = max(stage["camera"]["horizontalAperture"], stage["camera"]["verticalAperture"])
    # USD's orthographic apertures are in tenths of a scene unit (the stage frames the container with
    # aperture / 10 units); Blender 4.2 takes the aperture itself as ortho_scale, a view 10 times wider.
    assert camera.data.ortho_scale == pytest.approx(aperture) or camera.data.ortho_scale == pytest.approx(aperture / 10)


def test_the_frame_range_is_the_stage_time_range(stage, scene):
    assert (scene.frame_start, scene.frame_end) == (stage["startTimeCode"], stage["endTimeCode"])


@pytest.mark.xfail(
    strict=True,
    reason="Blender 4.2's USD importer leaves the scene's frame rate at its "
    "default 24; the stage says framesPerSecond = timeCodesPerSecond = 30",
)
def test_the_frame_rate_is_the_stage_rate(stage, scene):
    assert scene.render.fps / scene.render.fps_base == pytest.approx(stage["framesPerSecond"])
