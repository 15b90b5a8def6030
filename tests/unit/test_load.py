"""Loading stages into Scenes: round trips, composition, time mapping, examples, artwork."""

from __future__ import annotations

import math
import os
from dataclasses import replace

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, Vt
from shapely.geometry import Polygon

from apak_scene import (
    Element,
    Guide,
    Options,
    PathKey,
    Scene,
    SceneBuilder,
    SceneError,
    TransformKeys,
    VectorPath,
    artwork,
    load,
    summarize,
    write_scene,
)
from apak_scene.examples import demo_scene, example_scenes
from apak_scene.load import signed_area

EXAMPLES = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "examples")
F32 = dict(rtol=1e-6, atol=1e-4)  # points and targets are float32 in USD


# --------------------------------------------------------------------------- helpers


def assert_loops_equal(a, b, **tol):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        np.testing.assert_allclose(x, y, **(tol or F32))


def assert_element_equal(a: Element, b: Element):
    assert a.name == b.name
    for f in ("offset", "weight", "orientation", "preferred_angle", "torsion"):
        assert getattr(a, f) == getattr(b, f), f
    assert len(a.paths) == len(b.paths)
    for p, q in zip(a.paths, b.paths):
        np.testing.assert_allclose(p.color, q.color, atol=1e-6)
        assert len(p.keys) == len(q.keys)
        for k, m in zip(p.keys, q.keys):
            assert abs(k.t - m.t) <= 1e-9
            assert_loops_equal(k.loops, m.loops)
    for op in ("translate", "rotate", "scale"):
        x, y = getattr(a.transform, op), getattr(b.transform, op)
        assert x.shape == y.shape, op
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-9)


def assert_scene_equal(a: Scene, b: Scene):
    assert_loops_equal([a.container.outer], [b.container.outer])
    assert_loops_equal(a.container.holes, b.container.holes)
    assert a.container.mask_asset == b.container.mask_asset
    assert a.container.orientation_field == b.container.orientation_field
    ga, gb = a.container.orientation_grid, b.container.orientation_grid
    assert (ga is None) == (gb is None)
    if ga is not None:
        assert ga.shape == gb.shape
        np.testing.assert_allclose(ga, gb, **F32)
    assert a.options == b.options
    assert [e.name for e in a.library] == [e.name for e in b.library]
    for x, y in zip(a.library, b.library):
        assert_element_equal(x, y)
    assert [g.name for g in a.guides] == [g.name for g in b.guides]
    for g, h in zip(a.guides, b.guides):
        assert_element_equal(g.element, h.element)
        np.testing.assert_allclose(g.targets, h.targets, **F32)
        for attr in ("scales", "orientations"):
            u, v = getattr(g, attr), getattr(h, attr)
            assert (u is None) == (v is None), attr
            if u is not None:
                np.testing.assert_allclose(u, v, **F32)
        assert g.loop_to == h.loop_to


def square(c=(0.0, 0.0), r=1.0):
    x, y = c
    return np.array([[x - r, y - r], [x + r, y - r], [x + r, y + r], [x - r, y + r]], dtype=np.float64)


def rich_scene() -> Scene:
    """A scene touching every field the writer and loader carry."""
    ring = np.array([[np.cos(a), np.sin(a)] for a in np.linspace(0, 2 * np.pi, 64, endpoint=False)]) * 200
    hole = square((60.0, 0.0), 20.0)[::-1].copy()  # clockwise
    keyed = VectorPath(
        name="body",
        prim_path="",
        color=np.array([0.25, 0.5, 0.75]),
        keys=[
            PathKey(0.0, [square(r=1.0), square(r=0.25)[::-1].copy()]),
            PathKey(0.3, [square(r=1.5), square(r=0.5)[::-1].copy()]),
            PathKey(1.0, [square(r=1.0), square(r=0.25)[::-1].copy()]),
        ],
    )
    eye = VectorPath(
        name="eye", prim_path="", color=np.array([1.0, 1.0, 0.0]), keys=[PathKey(0.0, [square((0.5, 0.5), 0.1)])]
    )
    tk = TransformKeys(
        rotate=np.array([[0.0, 0.0], [0.5, 45.0], [1.0, 90.0]]),
        scale=np.array([[0.0, 1.0, 1.0], [0.5, 1.25, 0.75], [1.0, 1.0, 1.0]]),
        translate=np.array([[0.0, 0.0, 0.0], [0.7, 3.5, -2.25], [1.0, 0.0, 0.0]]),
    )
    lib = [
        Element(
            name="blob",
            prim_path="",
            paths=[keyed, eye],
            transform=tk,
            offset=0.06,
            weight=2.5,
            orientation="preferred",
            preferred_angle=30.0,
            torsion=True,
        ),
        artwork.star(5, +1, name="star"),
        replace(artwork.circle(), orientation="field", preferred_angle=-15.0, torsion=True),
    ]
    guide_el = artwork.fish("lead")
    g1 = Guide(
        element=guide_el,
        targets=np.array([[0, 100, 0], [-100, 0, 0.5], [0, -100, 1]], dtype=float),
        scales=np.array([1.0, 1.5, 1.0]),
        orientations=np.array([0.0, 90.0, 180.0]),
        loop_to="follow",
    )
    g2 = Guide(
        element=artwork.fish("follow"),
        targets=np.array([[0, -100, 0], [100, 0, 0.25], [0, 100, 1]], dtype=float),
        loop_to="lead",
    )
    opts = Options(
        slices=40,
        frames=120,
        frames_per_second=24.0,
        timestep=0.04,
        growth_rate=0.05,
        seed=7,
        loop=True,
        element_count=12,
        k_repulsion=8.0,
        k_edge_end=4.0,
        device="cuda:0",
        interior_spacing=0.25,
        mirror="y",
    )  # ring and hole are symmetric about y = 0
    from apak_scene.scene import Container

    grid = np.random.default_rng(3).normal(size=(3, 4, 2)) + np.array([2.0, 0.0])
    return Scene(
        path="",
        container=Container(
            prim_path="", outer=ring, holes=[hole], mask_asset=None, orientation_field="grid", orientation_grid=grid
        ),
        library=lib,
        guides=[g1, g2],
        options=opts,
    )


# --------------------------------------------------------------------------- round trips


@pytest.mark.parametrize("ext", [".usda", ".usdc"])
def test_round_trip(tmp_path, ext):
    scene = rich_scene()
    path = tmp_path / f"rich{ext}"
    assert write_scene(scene, path) == str(path)
    loaded = load(path)
    assert_scene_equal(scene, loaded)
    assert loaded.path == str(path)
    assert loaded.settings_prim == "/Scene"
    assert loaded.start_time_code == 0 and loaded.end_time_code == 100
    assert loaded.library[0].paths[0].prim_path == "/Scene/Library/blob/body"
    # writing the loaded scene again gives the same scene
    again = tmp_path / f"again{ext}"
    write_scene(loaded, again)
    assert_scene_equal(scene, load(again))


def test_round_trip_time_codes_other_than_100(tmp_path):
    scene = rich_scene()
    write_scene(scene, tmp_path / "s.usda", time_codes=7.0)
    assert_scene_equal(scene, load(tmp_path / "s.usda"))


def test_overwrite_reloads_the_new_file(tmp_path):
    path = tmp_path / "s.usda"
    scene = rich_scene()
    write_scene(scene, path)
    first = load(path)
    scene.options.seed = 99
    write_scene(scene, path)
    assert load(path).options.seed == 99
    assert first.options.seed == 7


def test_write_is_atomic_and_leaves_nothing_on_error(tmp_path):
    path = tmp_path / "s.usda"
    good = rich_scene()
    write_scene(good, path)
    before = path.read_bytes()
    bad = rich_scene()
    bad.guides[0].targets[1, :2] = [5000.0, 0.0]  # outside the container
    with pytest.raises(SceneError) as e:
        write_scene(bad, path)
    assert "outside the container" in str(e.value)
    assert str(path) in str(e.value)
    assert path.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["s.usda"]
    with pytest.raises(SceneError):
        write_scene(bad, tmp_path / "new.usda")
    assert not (tmp_path / "new.usda").exists()
    assert sorted(os.listdir(tmp_path)) == ["s.usda"]


def test_write_rejects_bad_extension_and_folder(tmp_path):
    with pytest.raises(SceneError):
        write_scene(rich_scene(), tmp_path / "s.txt")
    with pytest.raises(SceneError):
        write_scene(rich_scene(), tmp_path / "missing" / "s.usda")


def test_outline_probes_out_of_range_name_the_attribute(tmp_path):
    path = tmp_path / "s.usda"
    write_scene(rich_scene(), path)
    stage = Usd.Stage.Open(str(path))
    attribute = stage.GetPrimAtPath("/Scene").CreateAttribute("apak:option:outlineProbes", Sdf.ValueTypeNames.Int)
    for value in (-1, 4):
        attribute.Set(value)
        stage.Save()
        with pytest.raises(SceneError) as e:
            load(path)
        assert "apak:option:outlineProbes" in str(e.value) and "from 0 (outline vertices only) to 3" in str(e.value)
    attribute.Set(2)
    stage.Save()
    assert load(path).options.outline_probes == 2


def test_builder(tmp_path):
    c = artwork.circle_container(100.0)
    b = SceneBuilder(c.outer[::-1])  # clockwise on purpose: the builder orients it
    b.add_element("blob", [square(r=1.0)], weight=2.0)
    b.add_element("two_tone", [([square(r=1.0)], (1, 0, 0)), ([square((0.2, 0.2), 0.3)], (0, 0, 1))])
    b.add_element(artwork.fish())
    b.add_guide("fish", [(0, 50, 0), (0, -50, 1)], name="lead", loop_to="lead")
    b.set_options(element_count=5, slices=8)
    with pytest.raises(TypeError):
        b.set_options(slicez=3)
    scene = b.build()
    assert signed_area(scene.container.outer) > 0
    assert [e.name for e in scene.library] == ["blob", "two_tone", "fish"]
    assert scene.library[0].weight == 2.0 and scene.options.slices == 8
    assert scene.guides[0].element.name == "lead"
    b.save(tmp_path / "b.usda")
    assert_scene_equal(scene, load(tmp_path / "b.usda"))


def test_builder_build_validates():
    b = SceneBuilder(artwork.circle_container(100.0).outer)
    b.add_element(artwork.fish())
    b.add_guide("fish", [(0, 0, 0), (0, 0, 0.5)], name="lead")  # does not end at t = 1
    with pytest.raises(SceneError) as e:
        b.build()
    assert "apak:guide:targets" in str(e.value)
    assert b.build(validate=False).guides[0].name == "lead"


# --------------------------------------------------------------------------- composition


def _curves(stage, path, loops, wrap="periodic"):
    c = UsdGeom.BasisCurves.Define(stage, path)
    c.CreateTypeAttr("linear")
    c.CreateWrapAttr(wrap)
    c.CreateCurveVertexCountsAttr([len(lp) for lp in loops])
    c.CreatePointsAttr(Vt.Vec3fArray([(float(x), float(y), 0.0) for lp in loops for x, y in lp]))
    return c


def test_references_and_inherits(tmp_path):
    lib = Usd.Stage.CreateNew(str(tmp_path / "lib.usda"))
    cls = lib.CreateClassPrim("/_Defaults")
    cls.ApplyAPI("ApakElementAPI")
    cls.GetAttribute("apak:element:offset").Set(0.08)
    cls.GetAttribute("apak:element:torsion").Set(True)
    e = UsdGeom.Xform.Define(lib, "/Lib/blob").GetPrim()
    e.GetInherits().AddInherit("/_Defaults")
    e.ApplyAPI("ApakElementAPI")
    _curves(lib, "/Lib/blob/shape", [square()])
    lib.GetRootLayer().Save()

    st = Usd.Stage.CreateNew(str(tmp_path / "scene.usda"))
    root = UsdGeom.Xform.Define(st, "/World").GetPrim()
    st.SetDefaultPrim(root)
    root.ApplyAPI("ApakSceneAPI")
    root.GetAttribute("apak:option:elementCount").Set(4)
    _curves(st, "/World/Container", [square(r=50.0)]).GetPrim().ApplyAPI("ApakContainerAPI")
    # a local class with inherited weight, and a referenced library element
    lc = st.CreateClassPrim("/_Heavy")
    lc.ApplyAPI("ApakElementAPI")
    lc.GetAttribute("apak:element:weight").Set(4.0)
    r = UsdGeom.Xform.Define(st, "/World/blob_ref").GetPrim()
    r.GetReferences().AddReference("./lib.usda", "/Lib/blob")
    r.GetInherits().AddInherit("/_Heavy")
    st.GetRootLayer().Save()

    scene = load(tmp_path / "scene.usda")
    assert scene.settings_prim == "/World"
    assert [e.name for e in scene.library] == ["blob_ref"]
    el = scene.library[0]
    assert el.offset == pytest.approx(0.08) and el.torsion is True and el.weight == 4.0
    assert el.paths[0].prim_path == "/World/blob_ref/shape"
    assert_loops_equal(el.paths[0].rest_loops, [square()])


def test_class_prims_are_not_elements(tmp_path):
    scene = load(os.path.join(EXAMPLES, "heart_stars.usda"))
    assert all(not e.prim_path.startswith("/_") for e in scene.library)
    assert len(scene.library) == 4
    assert {e.orientation for e in scene.library} == {"preferred"}  # from the class prim
    layer = Sdf.Layer.FindOrOpen(os.path.join(EXAMPLES, "heart_stars.usda"))
    assert layer.GetPrimAtPath("/_ElementDefaults").specifier == Sdf.SpecifierClass


def test_physics_scene_settings_prim_and_no_settings(tmp_path):
    from pxr import UsdPhysics

    st = Usd.Stage.CreateNew(str(tmp_path / "s.usda"))
    st.SetDefaultPrim(UsdGeom.Xform.Define(st, "/W").GetPrim())
    _curves(st, "/W/Container", [square(r=50.0)]).GetPrim().ApplyAPI("ApakContainerAPI")
    st.GetRootLayer().Save()
    scene = load(tmp_path / "s.usda")
    assert scene.options == Options() and scene.settings_prim == "/W"
    ps = UsdPhysics.Scene.Define(st, "/W/physicsScene").GetPrim()
    ps.ApplyAPI("ApakSceneAPI")
    ps.GetAttribute("apak:option:slices").Set(12)
    st.GetRootLayer().Save()
    scene = load(tmp_path / "s.usda")
    assert scene.settings_prim == "/W/physicsScene" and scene.options.slices == 12


def test_container_orientation_and_transform(tmp_path):
    st = Usd.Stage.CreateNew(str(tmp_path / "s.usda"))
    outer_cw = square(r=50.0)[::-1]
    hole_ccw = square((10.0, 10.0), 5.0)
    closed = [np.vstack([outer_cw, outer_cw[:1]]), np.vstack([hole_ccw, hole_ccw[:1]])]
    x = UsdGeom.Xform.Define(st, "/W")
    x.AddTranslateOp().Set((100.0, 0.0, 0.0))
    c = _curves(st, "/W/Container", closed, wrap="nonperiodic")  # closed by repeating the first point
    c.GetPrim().ApplyAPI("ApakContainerAPI")
    st.GetRootLayer().Save()
    cont = load(tmp_path / "s.usda").container
    assert len(cont.outer) == 4 and signed_area(cont.outer) > 0
    assert len(cont.holes) == 1 and signed_area(cont.holes[0]) < 0
    assert cont.outer[:, 0].min() == pytest.approx(50.0)  # the world transform applies


# --------------------------------------------------------------------------- time


def _timed_stage(tmp_path, start, end, samples):
    st = Usd.Stage.CreateNew(str(tmp_path / "t.usda"))
    st.SetStartTimeCode(start)
    st.SetEndTimeCode(end)
    st.SetDefaultPrim(UsdGeom.Xform.Define(st, "/W").GetPrim())
    _curves(st, "/W/Container", [square(r=50.0)]).GetPrim().ApplyAPI("ApakContainerAPI")
    e = UsdGeom.Xform.Define(st, "/W/e")
    e.GetPrim().ApplyAPI("ApakElementAPI")
    c = _curves(st, "/W/e/shape", [square()])
    rot = e.AddRotateZOp()
    for code, r in samples:
        c.GetPointsAttr().Set(Vt.Vec3fArray([(x * r, y * r, 0.0) for x, y in square()]), code)
        rot.Set(10.0 * r, code)
    st.GetRootLayer().Save()
    return load(tmp_path / "t.usda").library[0]


def test_time_mapping(tmp_path):
    e = _timed_stage(tmp_path, 10.0, 30.0, [(10.0, 1.0), (15.0, 2.0), (30.0, 1.0)])
    assert [k.t for k in e.paths[0].keys] == [0.0, 0.25, 1.0]
    assert_loops_equal(e.paths[0].keys[1].loops, [2.0 * square()])
    np.testing.assert_allclose(e.transform.rotate, [[0.0, 10.0], [0.25, 20.0], [1.0, 10.0]])


def test_samples_outside_the_range_are_clamped(tmp_path):
    e = _timed_stage(tmp_path, 10.0, 30.0, [(0.0, 1.0), (20.0, 3.0), (40.0, 1.0)])
    keys = e.paths[0].keys
    assert [k.t for k in keys] == [0.0, 0.5, 1.0]
    assert_loops_equal(keys[0].loops, [2.0 * square()])  # USD's value at start code 10: halfway 1 -> 3
    assert_loops_equal(keys[2].loops, [2.0 * square()])
    np.testing.assert_allclose(e.transform.rotate, [[0.0, 20.0], [0.5, 30.0], [1.0, 20.0]])


# --------------------------------------------------------------------------- examples


EXAMPLE_NAMES = [
    "aquatic",
    "snake_bird",
    "heart_stars",
    "demo",
    "penguins_giraffes",
    "lion_mane",
    "time_springs_low",
    "blender",
    "animals",
    "animals_static",
    "beating_heart",
    "fish_school",
]


@pytest.mark.parametrize("name", EXAMPLE_NAMES)
def test_examples_load_and_match_the_in_memory_scenes(name):
    loaded = load(os.path.join(EXAMPLES, f"{name}.usda"))
    assert_scene_equal(example_scenes()[name], loaded)
    text = summarize(loaded)
    for e in loaded.library + [g.element for g in loaded.guides]:
        assert e.name in text


def test_aquatic_uses_the_library_by_reference():
    layer = Sdf.Layer.FindOrOpen(os.path.join(EXAMPLES, "aquatic.usda"))
    refs = layer.GetPrimAtPath("/Scene/Library/fish").referenceList.GetAddedOrExplicitItems()
    assert refs and refs[0].assetPath == "library/animals.usda"
    scene = load(os.path.join(EXAMPLES, "aquatic.usda"))
    assert {g.name: g.loop_to for g in scene.guides} == {"penguin_a": "penguin_b", "penguin_b": "penguin_a"}
    # clockwise: the angle of the targets decreases
    for g in scene.guides:
        a = np.unwrap(np.arctan2(g.targets[:, 1], g.targets[:, 0]))
        assert np.all(np.diff(a) < 0)


def test_make_examples_writes_what_is_checked_in(tmp_path):
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_examples", os.path.join(EXAMPLES, "make_examples.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    written = mod.main(str(tmp_path))
    assert sorted(os.path.relpath(p, tmp_path) for p in written) == sorted(
        [os.path.join("library", "animals.usda")] + [f"{n}.usda" for n in EXAMPLE_NAMES]
    )
    for name in ("aquatic", "demo"):
        assert_scene_equal(load(os.path.join(EXAMPLES, f"{name}.usda")), load(tmp_path / f"{name}.usda"))


def test_demo_scene_is_small():
    s = demo_scene()
    assert s.options.slices == 16 and s.options.frames == 60 and s.options.element_count == 10
    assert s.options.growth_rate >= 0.1 and s.options.loop
    assert len(s.guides) == 2 and {g.loop_to for g in s.guides} == {g.name for g in s.guides}


def test_summarize_mentions_container_and_options():
    text = summarize(load(os.path.join(EXAMPLES, "snake_bird.usda")))
    assert "1 hole" in text and "elementCount=35" in text and "snake_lead" in text


# --------------------------------------------------------------------------- artwork


ALL = [
    artwork.fish(),
    artwork.shark(),
    artwork.pacman_fish(),
    artwork.star(5),
    artwork.star(4, -1, pulsate=True),
    artwork.star(6, +1, name="star6_late", pulsate=True, pulse_phase=0.5),
    artwork.penguin(),
    artwork.bird(),
    artwork.snake(),
    artwork.circle(),
    artwork.beam(),
    artwork.beam("beam_cw", direction=-1),
    artwork.penguin_giraffe(),
    artwork.mane_lock(),
    artwork.mane_lock("mane_lock_down", curl_deg=-80.0, sway_deg=16.0),
]


@pytest.mark.parametrize("element", ALL, ids=[e.name for e in ALL])
def test_artwork_is_valid_and_loops(element):
    assert element.is_animated or element.name == "circle"
    main = element.paths[0]
    assert 30 <= len(main.rest_loops[0]) <= 80
    for p in element.paths:
        assert [k.t for k in p.keys][0] == 0.0
        for k in p.keys:
            assert [len(lp) for lp in k.loops] == [len(lp) for lp in p.rest_loops]
            for lp in k.loops:
                assert Polygon(lp).is_valid and signed_area(lp) > 0, (p.name, k.t)
        if len(p.keys) > 1:
            assert p.keys[-1].t == 1.0
            assert_loops_equal(p.keys[-1].loops, p.keys[0].loops, atol=1e-12, rtol=0)
    tk = element.transform
    if len(tk.scale):
        np.testing.assert_allclose(tk.scale[-1, 1:], tk.scale[0, 1:])
    if len(tk.translate):
        np.testing.assert_allclose(tk.translate[-1, 1:], tk.translate[0, 1:])
    if len(tk.rotate):  # a whole number of turns, or a turn by the outline's own symmetry (stars)
        turn = tk.rotate[-1, 1] - tk.rotate[0, 1]
        rest = [Polygon(lp) for lp in main.rest_loops]
        turned = [Polygon(artwork._rot(lp, turn)) for lp in main.rest_loops]
        for a, b in zip(rest, turned):
            assert a.symmetric_difference(b).area < 1e-6 * a.area, (element.name, turn)


def test_star_turns_by_its_symmetry_and_direction():
    assert artwork.star(5).transform.rotate[-1, 1] == pytest.approx(72.0)
    assert artwork.star(4, -1).transform.rotate[-1, 1] == pytest.approx(-90.0)
    assert artwork.beam().transform.rotate[-1, 1] == pytest.approx(360.0)
    assert artwork.beam(direction=-1).transform.rotate[-1, 1] == pytest.approx(-360.0)
    # keys at most a quarter turn apart, so no interpolation takes the short way round
    assert np.abs(np.diff(artwork.beam().transform.rotate[:, 1])).max() <= 90.0
    late = artwork.star(5, pulsate=True, pulse_phase=0.5).transform.scale
    np.testing.assert_allclose(late[:, 1], [1.15, 1.0, 1.15])
    with pytest.raises(ValueError):
        artwork.star(5, pulsate=True, pulse_phase=0.3)
    assert len(artwork.fish().paths) >= 2 and not np.allclose(
        artwork.fish().paths[0].color, artwork.fish().paths[1].color
    )


def test_containers():
    a = artwork.annulus_container(250, 90)
    assert signed_area(a.outer) > 0 and signed_area(a.holes[0]) < 0
    lion = artwork.lion_container()
    assert len(lion.holes) == 1 and signed_area(lion.holes[0]) < 0
    for c in (artwork.circle_container(100), a, artwork.heart_container(), artwork.rectangle_container(), lion):
        assert signed_area(c.outer) > 0
        assert Polygon(c.outer, c.holes).is_valid
    r = artwork.rectangle_container(500, 400)
    assert Polygon(r.outer).area == pytest.approx(200000.0)


def test_penguin_giraffe_turns_upside_down_at_half_time_and_back():
    e = artwork.penguin_giraffe()
    rot = e.transform.rotate
    assert rot[0, 1] == 0.0 and rot[-1, 1] == pytest.approx(360.0)
    assert np.interp(0.5, rot[:, 0], rot[:, 1]) == pytest.approx(180.0)
    assert np.all(np.diff(rot[:, 1]) >= 0) and np.abs(np.diff(rot[:, 1])).max() < 90.0
    body = e.paths[0].rest_loops[0]
    np.testing.assert_allclose(sorted(body[:, 0]), sorted(-body[:, 0]), atol=1e-12)  # left-right symmetric
    assert artwork.penguin_giraffe(direction=-1).transform.rotate[-1, 1] == pytest.approx(-360.0)


def test_mane_lock_points_along_x_and_its_highlight_stays_inside():
    e = artwork.mane_lock()
    for body, streak in zip(e.paths[0].keys, e.paths[1].keys):
        b, h = Polygon(body.loops[0]), Polygon(streak.loops[0])
        assert b.buffer(1e-9).contains(h)
        lo, hi = np.asarray(body.loops[0]).min(axis=0), np.asarray(body.loops[0]).max(axis=0)
        assert hi[0] - lo[0] > hi[1] - lo[1]  # longer along x: the field direction
    # the sway moves the tip: keys at t = 0.25 and 0.75 differ
    assert not np.allclose(e.paths[0].keys[1].loops[0], e.paths[0].keys[3].loops[0])


# --------------------------------------------------------------------------- orientation field and mirror


class FieldStage:
    """A good scene on disk (square container with a hole centred on x = 0) to break one attribute of."""

    def __init__(self, tmp_path):
        self.path = str(tmp_path / "field.usda")
        st = self.stage = Usd.Stage.CreateNew(self.path)
        st.SetDefaultPrim(UsdGeom.Xform.Define(st, "/W").GetPrim())
        self.settings = st.GetPrimAtPath("/W")
        self.settings.ApplyAPI("ApakSceneAPI")
        self.settings.GetAttribute("apak:option:elementCount").Set(3)
        self.container = _curves(st, "/W/Container", [square(r=100.0), square((0.0, 40.0), 10.0)[::-1]]).GetPrim()
        self.container.ApplyAPI("ApakContainerAPI")
        self.blob = UsdGeom.Xform.Define(st, "/W/blob").GetPrim()
        self.blob.ApplyAPI("ApakElementAPI")
        _curves(st, "/W/blob/shape", [square()])

    def grid(self, vectors, size=None, type_name=Sdf.ValueTypeNames.Float2Array):
        self.container.GetAttribute("apak:container:orientationField").Set("grid")
        array = {
            Sdf.ValueTypeNames.Float2Array: Vt.Vec2fArray,
            Sdf.ValueTypeNames.Double2Array: Vt.Vec2dArray,
            Sdf.ValueTypeNames.Float3Array: Vt.Vec3fArray,
        }[type_name]
        value = array.FromNumpy(np.array(vectors, dtype=np.float64))
        if type_name == Sdf.ValueTypeNames.Float2Array:
            self.container.GetAttribute("apak:container:orientationGrid").Set(value)
        else:  # an attribute spec of another type (the Usd API refuses types that contradict the schema)
            spec = self.stage.GetRootLayer().GetPrimAtPath(self.container.GetPath())
            Sdf.AttributeSpec(spec, "apak:container:orientationGrid", type_name).default = value
        if size is not None:
            self.container.GetAttribute("apak:container:orientationGridSize").Set(Gf.Vec2i(*size))

    def load(self):
        self.stage.GetRootLayer().Save()
        return load(self.path)

    def fails(self, prim, attribute, *words):
        with pytest.raises(SceneError) as info:
            self.load()
        e = info.value
        text = str(e)
        assert "\n" not in text, text
        assert (e.file, e.prim, e.attribute) == (self.path, prim, attribute), text
        assert text.startswith(f"{self.path}: {prim}: {attribute}: "), text
        for w in words:
            assert w.lower() in text.lower(), text
        return e


@pytest.fixture
def fs(tmp_path):
    return FieldStage(tmp_path)


def test_field_stage_is_good_and_defaults(fs):
    s = fs.load()
    assert s.container.orientation_field == "none" and s.container.orientation_grid is None
    assert s.options.mirror == "none" and s.library[0].orientation == "random"


@pytest.mark.parametrize("field", ["radial", "tangential"])
def test_analytic_fields_load(fs, field):
    fs.container.GetAttribute("apak:container:orientationField").Set(field)
    fs.blob.GetAttribute("apak:element:orientation").Set("field")
    fs.blob.GetAttribute("apak:element:preferredAngle").Set(90.0)
    s = fs.load()
    assert s.container.orientation_field == field and s.container.orientation_grid is None
    assert s.library[0].orientation == "field" and s.library[0].preferred_angle == 90.0
    assert f"orientation field {field}" in summarize(s)


def test_grid_loads_row_major(fs):
    rows, cols = 2, 3
    vectors = [(1.0 + k, 0.5 * k) for k in range(rows * cols)]
    fs.grid(vectors, (rows, cols))
    g = fs.load().container.orientation_grid
    assert g.shape == (2, 3, 2)
    np.testing.assert_allclose(g[0, 2], vectors[2])  # row 0, column 2
    np.testing.assert_allclose(g[1, 0], vectors[3])  # row 1, column 0
    assert "2 x 3 grid" in summarize(fs.load())


def test_grid_as_double2_is_accepted(fs):
    fs.grid([(1, 0)] * 4, (2, 2), type_name=Sdf.ValueTypeNames.Double2Array)
    assert fs.load().container.orientation_grid.shape == (2, 2, 2)


def test_grid_size_not_matching(fs):
    fs.grid([(1, 0)] * 5, (2, 3))
    fs.fails("/W/Container", "apak:container:orientationGrid", "5 vectors", "needs 6")


def test_grid_without_size(fs):
    fs.grid([(1, 0)] * 4)
    fs.fails("/W/Container", "apak:container:orientationGridSize", "unset", "4 vectors")


def test_grid_size_too_small(fs):
    fs.grid([(1, 0)] * 3, (1, 3))
    fs.fails("/W/Container", "apak:container:orientationGridSize", "at least (2, 2)")


def test_grid_zero_vector(fs):
    fs.grid([(1, 0), (0, 1), (0, 0), (1, 1)], (2, 2))
    fs.fails("/W/Container", "apak:container:orientationGrid", "zero vector", "row 1, column 0")


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_grid_nan(fs, bad):
    fs.grid([(1, 0), (0, 1), (1, bad), (1, 1)], (2, 2))
    fs.fails("/W/Container", "apak:container:orientationGrid", "nan or infinite", "vector 2")


def test_grid_field_without_grid(fs):
    fs.container.GetAttribute("apak:container:orientationField").Set("grid")
    fs.fails("/W/Container", "apak:container:orientationGrid", "needs a grid")


def test_grid_values_with_another_field(fs):
    fs.grid([(1, 0)] * 4, (2, 2))
    fs.container.GetAttribute("apak:container:orientationField").Set("radial")
    fs.fails("/W/Container", "apak:container:orientationGrid", "'radial'")


def test_grid_size_alone_with_no_field(fs):
    fs.container.GetAttribute("apak:container:orientationGridSize").Set(Gf.Vec2i(2, 2))
    fs.fails("/W/Container", "apak:container:orientationGridSize", "'none'")


def test_grid_of_the_wrong_type(fs):
    fs.grid([(1, 0, 0)] * 4, (2, 2), type_name=Sdf.ValueTypeNames.Float3Array)
    fs.fails("/W/Container", "apak:container:orientationGrid", "float3[]", "float2[]")


def test_unknown_field_token(fs):
    fs.container.GetAttribute("apak:container:orientationField").Set("spiral")
    fs.fails("/W/Container", "apak:container:orientationField", "none, radial, tangential, grid", "spiral")


def test_time_sampled_field(fs):
    fs.stage.SetStartTimeCode(0)
    fs.stage.SetEndTimeCode(10)
    fs.container.GetAttribute("apak:container:orientationField").Set("radial", 5.0)
    fs.fails("/W/Container", "apak:container:orientationField", "time-sampled")


def test_element_field_orientation_needs_a_field(fs):
    fs.blob.GetAttribute("apak:element:orientation").Set("field")
    fs.fails("/W/blob", "apak:element:orientation", "no apak:container:orientationField")


def test_unknown_element_orientation_lists_field(fs):
    fs.blob.GetAttribute("apak:element:orientation").Set("along")
    fs.fails("/W/blob", "apak:element:orientation", "random, preferred, field")


def test_unknown_mirror_token(fs):
    fs.settings.GetAttribute("apak:option:mirror").Set("xy")
    fs.fails("/W", "apak:option:mirror", "none, x, y", "xy")


def test_unknown_boundary_sampling_token(fs):
    fs.settings.GetAttribute("apak:option:boundarySampling").Set("uniform")
    fs.fails("/W", "apak:option:boundarySampling", "even, fitted", "uniform")


def test_mirror_x_on_a_symmetric_container(fs):
    fs.settings.GetAttribute("apak:option:mirror").Set("x")  # the hole is centred on x = 0
    assert fs.load().options.mirror == "x"


def test_mirror_y_on_a_container_not_symmetric_about_y(fs):
    fs.settings.GetAttribute("apak:option:mirror").Set("y")  # the hole sits above y = 0
    fs.fails("/W", "apak:option:mirror", "not mirror-symmetric", "horizontal line y = 0", "/W/Container")


def test_mirror_x_tolerance(fs):
    # a point off by 1e-3 of the container size breaks the symmetry; float32 rounding does not
    fs.settings.GetAttribute("apak:option:mirror").Set("x")
    outer = square(r=100.0)
    outer[2] = (100.0, 100.5)
    c = UsdGeom.BasisCurves(fs.container)
    pts = list(c.GetPointsAttr().Get())
    pts[2] = (100.0, 100.5, 0.0)
    c.GetPointsAttr().Set(pts)
    fs.fails("/W", "apak:option:mirror", "vertical line x = ")


def test_mirror_heart_and_lion_symmetric_about_x_only():
    for container in (artwork.heart_container(), artwork.lion_container()):
        b = SceneBuilder.from_container(container)
        b.add_element(artwork.circle())
        b.set_options(element_count=3, mirror="x")
        assert b.build().options.mirror == "x"
        b.set_options(mirror="y")
        with pytest.raises(SceneError) as e:
            b.build()
        assert "apak:option:mirror" in str(e.value) and "not mirror-symmetric" in str(e.value)


def test_builder_orientation_field_round_trip(tmp_path):
    grid = np.dstack(np.meshgrid(np.linspace(1, 2, 5), np.linspace(-1, 1, 4)))  # (4, 5, 2)
    b = SceneBuilder.from_container(artwork.circle_container(100.0))
    b.set_orientation_field("grid", grid)
    b.add_element(artwork.mane_lock(), orientation="field", torsion=True)
    b.set_options(element_count=4)
    scene = b.build()
    b.save(tmp_path / "g.usda")
    loaded = load(tmp_path / "g.usda")
    assert_scene_equal(scene, loaded)
    np.testing.assert_allclose(loaded.container.orientation_grid, grid, **F32)
    again = SceneBuilder.from_container(loaded.container)
    assert again.container.orientation_field == "grid"
    np.testing.assert_allclose(again.container.orientation_grid, loaded.container.orientation_grid)
    with pytest.raises(SceneError) as e:
        write_scene(
            replace(scene, container=replace(scene.container, orientation_grid=np.ones((4, 5)))), tmp_path / "bad.usda"
        )
    assert "apak:container:orientationGrid" in str(e.value) and not (tmp_path / "bad.usda").exists()
