"""The Blender extension (blender/animationpak) run in bpy 4.2 headless: a scene of curve objects packed
with bpy.ops.apak.pack(), its result imported, the error paths, the modal path's timer callback with
cancel and resume, and the extension zip built and installed by Blender's own tools.

The packs run the main venv's `apak` in a subprocess (APAK, by default next to APAK_PYTHON, as
`make test-dcc` sets it); what a packed stage holds is read from its .usda text and with `apak check`,
never with pxr in this process. Skipped wherever bpy is not importable."""

import math
import os
import re
import subprocess
import sys
import time

import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="needs Blender's Python module bpy 4.2 (Python 3.11): make test-dcc")
from blender_mesh import vertices_at  # noqa: E402  (it imports bpy)

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "blender"))

import animationpak  # noqa: E402
from animationpak import pack_job  # noqa: E402

PYTHON = os.environ.get("APAK_PYTHON", os.path.join(ROOT, ".venv", "bin", "python"))
APAK = os.path.join(os.path.dirname(PYTHON), "apak")
FIRST, LAST = 0, 24  # the scene's frame range: 24 frames of loop, frame 24 closing it
DRAFT_BUDGET_S = 30.0  # the bound on the DRAFT pack of this scene, check and import included


def run_apak(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([APAK, *args], capture_output=True, text=True, timeout=300, check=False)


def polygon(n: int, radius: float, inner: float | None = None) -> list[tuple[float, float]]:
    """A regular n-gon, or an n-pointed star with `inner` as its inner radius."""
    corners = 2 * n if inner else n
    return [
        ((inner if inner and k % 2 else radius) * math.cos(2 * math.pi * k / corners),
         (inner if inner and k % 2 else radius) * math.sin(2 * math.pi * k / corners))
        for k in range(corners)
    ]  # fmt: skip


def curve_object(name: str, points, collection, cyclic: bool = True, color=None):
    curve = bpy.data.curves.new(name, "CURVE")
    curve.dimensions = "2D"
    spline = curve.splines.new("POLY")
    spline.points.add(len(points) - 1)
    for point, (x, y) in zip(spline.points, points):
        point.co = (x, y, 0.0, 1.0)
    spline.use_cyclic_u = cyclic
    obj = bpy.data.objects.new(name, curve)
    collection.objects.link(obj)
    if color is not None:
        material = bpy.data.materials.new(name)
        material.use_nodes = True
        material.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (*color, 1.0)
        curve.materials.append(material)
    return obj


COLORS = {
    "Star": (0.9, 0.7, 0.1),
    "Square": (0.2, 0.4, 0.9),
    "Blob": (0.8, 0.2, 0.3),
    "Triangle": (0.3, 0.8, 0.4),
    "Walker": (0.95, 0.95, 0.95),
}


def build_scene(folder) -> bpy.types.Scene:
    """An empty file saved in `folder` (so the extension writes there): a circle container, four
    library elements (the star and the square turn, the blob squashes by a shape key, the triangle is
    still) and one guide walking a circle, the settings pointing at them."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = FIRST, LAST
    library = bpy.data.collections.new("Library")
    guides = bpy.data.collections.new("Guides")
    scene.collection.children.link(library)
    scene.collection.children.link(guides)
    container = curve_object("Container", polygon(48, 10.0), scene.collection)
    star = curve_object("Star", polygon(5, 1.0, 0.45), library, color=COLORS["Star"])
    square = curve_object("Square", [(-1, -1), (1, -1), (1, 1), (-1, 1)], library, color=COLORS["Square"])
    for obj, degrees in ((star, 72.0), (square, -90.0)):
        obj.rotation_euler.z = 0.0
        obj.keyframe_insert("rotation_euler", index=2, frame=FIRST)
        obj.rotation_euler.z = math.radians(degrees)
        obj.keyframe_insert("rotation_euler", index=2, frame=LAST)
    blob = curve_object("Blob", polygon(12, 1.0), library, color=COLORS["Blob"])
    blob.shape_key_add(name="Basis")
    squash = blob.shape_key_add(name="Squash", from_mix=False)
    for point in squash.data:
        point.co.x, point.co.y = point.co.x * 1.4, point.co.y * 0.7
    for frame, value in ((FIRST, 0.0), ((FIRST + LAST) // 2, 1.0), (LAST, 0.0)):
        squash.value = value
        squash.keyframe_insert("value", frame=frame)
    curve_object("Triangle", polygon(3, 1.0), library, color=COLORS["Triangle"])
    walker = curve_object("Walker", polygon(16, 0.8), guides, color=COLORS["Walker"])
    for k in range(5):
        angle = math.pi / 2 * k
        walker.location = (5 * math.cos(angle), 5 * math.sin(angle), 0.0)
        walker.keyframe_insert("location", frame=FIRST + k * (LAST - FIRST) // 4)
    settings = scene.apak
    settings.container, settings.elements, settings.guides = container, library, guides
    settings.element_count, settings.preset, settings.seed = 6, "DRAFT", 1
    bpy.ops.wm.save_as_mainfile(filepath=str(folder / "packing.blend"))
    return scene


@pytest.fixture(scope="module")
def extension():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    animationpak.register()
    yield
    animationpak.unregister()


@pytest.fixture
def preferences(extension):
    """The add-on's preferences: they live on its entry, which Blender makes when it enables an
    add-on (and which reading factory settings drops)."""
    entry = bpy.context.preferences.addons.new()
    entry.module = "animationpak"
    yield entry.preferences
    bpy.context.preferences.addons.remove(entry)


@pytest.fixture(scope="module")
def apak_on_env(extension):
    if not os.path.exists(APAK):
        pytest.fail(f"no apak at {APAK}: run `make install` (or set APAK_PYTHON)")
    previous = os.environ.get("APAK")
    os.environ["APAK"] = APAK
    yield APAK
    if previous is None:
        del os.environ["APAK"]
    else:
        os.environ["APAK"] = previous


@pytest.fixture(scope="module")
def packed(apak_on_env, tmp_path_factory):
    """The DRAFT pack of build_scene's scene through the operator, timed."""
    scene = build_scene(tmp_path_factory.mktemp("extension"))
    started = time.monotonic()
    assert bpy.ops.apak.pack(wait=True) == {"FINISHED"}
    seconds = time.monotonic() - started
    print(f"\nDRAFT pack through bpy.ops.apak.pack(wait=True): {seconds:.1f} s (pack, check and import)")
    path = scene.apak.result_path
    with open(path, encoding="utf-8") as f:
        text = f.read()
    # Each element of the packing: its prim name and the prim of the scene it was drawn from.
    sources = dict(re.findall(r'def Xform "(\w+)" \(\s*customData = \{[^}]*?string sourcePrim = "([^"]+)"', text))
    figures = (scene.apak.result_coverage, scene.apak.result_crossing)
    return {"scene": scene, "seconds": seconds, "path": path, "text": text, "sources": sources, "figures": figures}


def element_meshes(scene) -> dict[str, bpy.types.Object]:
    """The result's animated meshes by the packed element they read."""
    found = {}
    for obj in scene.collection.children["AnimationPak"].all_objects:
        for modifier in obj.modifiers:
            if obj.type == "MESH" and modifier.type == "MESH_SEQUENCE_CACHE" and modifier.object_path.endswith("/Fill"):
                found[modifier.object_path.split("/")[-2]] = obj
    return found


def test_the_written_scene_is_an_apak_scene(packed):
    """The file the operator wrote packs from the command line too: `apak validate` reads every
    animation the Blender objects carry."""
    scene_file = os.path.join(os.path.dirname(packed["path"]), "Scene.usda")
    done = run_apak("validate", scene_file)
    assert done.returncode == 0, done.stderr
    summary = done.stdout
    assert "library: 4 elements" in summary and "guides: 1" in summary
    assert re.search(r"Blob: .*animated \(25 outline keys\)", summary)  # the shape key, every frame
    assert re.search(r"Star: .*animated \(rotate 25 keys\)", summary)
    assert re.search(r"Square: .*animated \(rotate 25 keys\)", summary)
    assert re.search(r"Triangle: .*static", summary)
    assert re.search(r"Walker: .*25 targets", summary)  # its keyed location, one target per frame


def test_every_packed_element_arrives_as_an_animated_mesh(packed):
    scene = packed["scene"]
    meshes = element_meshes(scene)
    assert sorted(meshes) == sorted(packed["sources"])
    assert len(meshes) == scene.apak.result_elements == 6 + 1  # the count, and the guide
    for name, obj in meshes.items():
        first, middle = vertices_at(scene, obj, 0), vertices_at(scene, obj, 12)
        assert np.abs(first - middle).max() > 1e-4, f"{name} does not move"


def test_each_mesh_has_the_material_of_its_element_colour(packed):
    for name, obj in element_meshes(packed["scene"]).items():
        source = packed["sources"][name].rsplit("/", 1)[-1]
        bsdf = next(n for n in obj.active_material.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
        np.testing.assert_allclose(bsdf.inputs["Base Color"].default_value[:3], COLORS[source], atol=1e-4)


def test_the_frame_range_is_the_loop(packed):
    """The import sets the scene's range to the loop, one frame short of the animation's: the settings
    keep the range the pack read, for the next pack."""
    scene = packed["scene"]
    assert tuple(scene.apak.animation_frames) == (FIRST, LAST)
    start = float(re.search(r"startTimeCode = ([\d.]+)", packed["text"])[1])
    end = float(re.search(r"endTimeCode = ([\d.]+)", packed["text"])[1])
    assert (scene.frame_start, scene.frame_end) == (start, end) == (0, LAST - FIRST - 1)


def test_the_result_passes_apak_check_and_its_figures_are_shown(packed):
    done = run_apak("check", packed["path"], "--fail-on", "crossing=0.1,overlap=0.005", "--quiet")
    assert done.returncode == 0, done.stdout + done.stderr
    settings = packed["scene"].apak
    coverage = float(re.search(r"coverage\s+mean ([\d.]+)", done.stdout)[1])
    crossing = float(re.search(r"crossing\s+max ([\d.]+)", done.stdout)[1])
    assert settings.result_coverage == pytest.approx(coverage, abs=1e-4) and coverage > 0.1
    assert settings.result_crossing == pytest.approx(crossing, abs=1e-4)
    assert settings.result_seconds > 0


def test_the_draft_pack_takes_at_most_30_s(packed):
    assert packed["seconds"] <= DRAFT_BUDGET_S


def test_a_new_pack_replaces_the_result(packed):
    """Another seed, another packing: the collection holds only the new one, read from its own file."""
    scene = packed["scene"]
    before = {name: vertices_at(scene, obj, 0) for name, obj in element_meshes(scene).items()}
    scene.apak.seed = 2
    try:
        assert bpy.ops.apak.pack(wait=True) == {"FINISHED"}
    finally:
        scene.apak.seed = 1
    assert scene.apak.result_path != packed["path"] and not os.path.exists(packed["path"])
    after = element_meshes(scene)
    assert len(after) == 7 and [c.name for c in scene.collection.children].count("AnimationPak") == 1
    now = {name: vertices_at(scene, obj, 0) for name, obj in after.items()}
    same = [name for name in now if name in before and now[name].shape == before[name].shape
            and np.abs(now[name] - before[name]).max() <= 1e-4]  # fmt: skip
    assert len(same) < len(now), "the new result shows the old packing"
    assert not [m for m in bpy.data.materials if m.users == 0], "the old result's materials stayed"


def scene_state(scene) -> dict:
    """What an error must not change: the objects and their placement, collections, frames, result."""
    return {
        "objects": {o.name: [list(row) for row in o.matrix_world] for o in bpy.data.objects},
        "collections": sorted(c.name for c in bpy.data.collections),
        "frames": (scene.frame_start, scene.frame_end, scene.frame_current),
        "result": scene.apak.result_path,
    }


def one_line_error(scene) -> str:
    before = scene_state(scene)
    with pytest.raises(RuntimeError) as raised:
        bpy.ops.apak.pack(wait=True)
    message = str(raised.value).strip()
    assert message.startswith("Error: ") and "\n" not in message and "Traceback" not in message
    assert scene_state(scene) == before
    return message


@pytest.fixture
def failing_scene(packed):
    """The packed scene, its settings and objects put back after each error test."""
    scene = packed["scene"]
    settings = scene.apak
    kept = settings.container, settings.elements, os.environ["APAK"]
    yield scene
    settings.container, settings.elements = kept[:2]
    os.environ["APAK"] = kept[2]


def test_no_container_is_one_line(failing_scene):
    failing_scene.apak.container = None
    assert "no container" in one_line_error(failing_scene)


def test_no_elements_is_one_line(failing_scene):
    failing_scene.apak.elements = None
    assert "no elements" in one_line_error(failing_scene)


def test_an_open_curve_is_one_line(failing_scene):
    open_curve = curve_object("OpenContainer", polygon(24, 10.0), failing_scene.collection, cyclic=False)
    try:
        failing_scene.apak.container = open_curve
        assert "'OpenContainer' is open" in one_line_error(failing_scene)
    finally:
        bpy.data.objects.remove(open_curve)


def test_a_missing_executable_is_one_line(failing_scene, preferences):
    os.environ["APAK"] = "/nonexistent/apak"
    assert "'/nonexistent/apak' (from APAK) does not exist" in one_line_error(failing_scene)
    preferences.apak_executable = "/nonexistent/preferred/apak"  # the preference comes before APAK
    assert "'/nonexistent/preferred/apak' (from the add-on preference)" in one_line_error(failing_scene)
    os.environ["APAK"] = ""
    preferences.apak_executable = APAK  # then the preference alone finds apak: the check passes it
    failing_scene.apak.container = None
    assert "no container" in one_line_error(failing_scene)


def test_a_failed_pack_is_apaks_one_line(failing_scene):
    """A guide standing outside the container: the scene writes, and apak refuses it."""
    stray = curve_object("Stray", polygon(8, 0.5), failing_scene.apak.guides)
    stray.location = (30.0, 0.0, 0.0)  # far outside the radius-10 container
    failing_scene.frame_set(failing_scene.frame_current)
    try:
        message = one_line_error(failing_scene)
    finally:
        bpy.data.objects.remove(stray)
    assert "apak pack failed:" in message and "/Scene/Guides/Stray" in message and "outside the container" in message


def test_the_modal_path_shows_progress_and_cancel_leaves_a_checkpoint(packed):
    """The modal operator's timer callback is the job's tick (a headless bpy has no window to run
    the event loop in): ticks show apak's progress, Cancel stops the pack with a checkpoint, and
    Resume continues from it to a result."""
    scene = packed["scene"]
    settings = scene.apak
    job = pack_job.start_pack(bpy.context, resume=False)
    assert not bpy.ops.apak.pack.poll() and bpy.ops.apak.cancel.poll()  # one pack at a time
    shown = []
    while (outcome := job.tick(bpy.context)) is None:
        if settings.progress_text.startswith("iteration") and settings.progress_text not in shown:
            shown.append(settings.progress_text)
            assert job.status_line() == f"AnimationPak: {settings.progress_text}"
            assert 0.0 < settings.progress_fraction < 1.0
            if len(shown) == 3:
                assert bpy.ops.apak.cancel() == {"FINISHED"}
        time.sleep(0.02)
    assert len(shown) >= 3, f"not three progress updates before the end: {shown}"  # more come as it stops
    assert re.fullmatch(r"iteration \d+/400, growth \d\.\d{3}, (about \d+:\d\d left|time left unknown)", shown[0])
    iterations = [int(re.match(r"iteration (\d+)", text)[1]) for text in shown]
    assert iterations == sorted(iterations) and len(set(iterations)) == len(shown)
    assert outcome.state == "CANCELLED" and "Resume continues from" in outcome.message
    assert os.path.exists(settings.checkpoint_path) and settings.progress_text == ""
    assert pack_job.active_job() is None and bpy.ops.apak.resume.poll()
    assert bpy.ops.apak.resume(wait=True) == {"FINISHED"}
    assert not os.path.exists(job.packed + pack_job.CHECKPOINT_SUFFIX) and settings.checkpoint_path == ""
    assert settings.result_path == job.packed and len(element_meshes(scene)) == 7
    # The same scene read from the same frames, and resumed where it stopped: the first pack's packing.
    assert (settings.result_coverage, settings.result_crossing) == packed["figures"]


def test_the_extension_zip_builds_and_installs(tmp_path):
    """Blender's own extension tool builds and validates the zip, and installs it from disk into a
    fresh user folder, where it enables and registers its operators (in a separate bpy process)."""
    tool = os.path.join(bpy.utils.system_resource("SCRIPTS"), "addons_core", "bl_pkg", "cli", "blender_ext.py")
    zip_path = tmp_path / "animationpak.zip"
    built = subprocess.run(
        [sys.executable, tool, "build", "--source-dir", os.path.join(ROOT, "blender", "animationpak"),
         "--output-filepath", str(zip_path)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert built.returncode == 0, built.stdout + built.stderr
    validated = subprocess.run([sys.executable, tool, "validate", str(zip_path)], capture_output=True, text=True)
    assert validated.returncode == 0, validated.stdout + validated.stderr
    install = (
        "import bpy, sys\n"
        f"bpy.ops.extensions.package_install_files(filepath={str(zip_path)!r}, repo='user_default', "
        "enable_on_install=True)\n"
        "print('enabled' if 'bl_ext.user_default.animationpak' in bpy.context.preferences.addons else 'absent')\n"
        "print('pack' if hasattr(bpy.types, 'APAK_OT_pack') and hasattr(bpy.types.Scene, 'apak') else 'no operator')\n"
    )
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "user"))
    done = subprocess.run(
        [sys.executable, "-c", install], capture_output=True, text=True, env=env, timeout=120, check=False
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert "enabled" in done.stdout and "\npack" in done.stdout, done.stdout + done.stderr
