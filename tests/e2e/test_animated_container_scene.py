"""Animated containers in the scene layer: loading time samples on the container's points into
ContainerKeys, the checks at every key and between keys, authoring them back, and the artwork
helpers that build them.

Each bad case is a small stage built with pxr (time codes 0 to 100, so time code c is t = c / 100).
"""

from __future__ import annotations

import contextlib
import io

import numpy as np
import pytest
from pxr import Gf, Usd, UsdGeom, UsdPhysics, Vt

from apak.cli import main as cli_main
from apak_scene import SceneError, artwork, load
from apak_scene.author import SceneBuilder, write_scene
from apak_scene.polygon import signed_area
from apak_scene.scene import ContainerKeys

CONTAINER = "/World/Container"
SETTINGS = "/World/physicsScene"


def square(c=(0.0, 0.0), r=100.0):
    x, y = c
    return [(x - r, y - r), (x + r, y - r), (x + r, y + r), (x - r, y + r)]


def notched(bottom_tip, top_tip):
    """A 100-unit square with a thin notch from the bottom edge and one from the top, both at x = 50,
    their tips where told: leaning apart they pass each other; upright (the mean of two leanings) they cross."""
    pts = [(0, 0), (45, 0), bottom_tip, (55, 0), (100, 0), (100, 100), (55, 100), top_tip, (45, 100), (0, 100)]
    return [[(float(x), float(y)) for x, y in pts]]


def points(shape):
    return Vt.Vec3fArray([(float(x), float(y), 0.0) for loop in shape for x, y in loop])


class Stage:
    """A scene whose container's points are set at time codes by the test, saved and loaded on demand."""

    def __init__(self, tmp_path, rest, loop: bool = True, name: str = "scene"):
        self.path = str(tmp_path / f"{name}.usda")
        st = self.stage = Usd.Stage.CreateNew(self.path)
        st.SetStartTimeCode(0)
        st.SetEndTimeCode(100)
        st.SetDefaultPrim(UsdGeom.Xform.Define(st, "/World").GetPrim())
        settings = UsdPhysics.Scene.Define(st, SETTINGS).GetPrim()
        settings.ApplyAPI("ApakSceneAPI")
        settings.GetAttribute("apak:option:loop").Set(loop)
        self.settings = settings
        c = self.curves = UsdGeom.BasisCurves.Define(st, CONTAINER)
        c.CreateTypeAttr("linear")
        c.CreateWrapAttr("periodic")
        c.CreateCurveVertexCountsAttr([len(lp) for lp in rest])
        c.GetPrim().ApplyAPI("ApakContainerAPI")
        self.attr = c.CreatePointsAttr()

    def at(self, code, shape):
        self.attr.Set(points(shape), Usd.TimeCode(code))
        return self

    def closed(self):
        """The closing sample a looping scene needs: at the end time code, the first sample's shape."""
        first = self.attr.GetTimeSamples()[0]
        self.attr.Set(self.attr.Get(Usd.TimeCode(first)), Usd.TimeCode(100))
        return self

    def load(self):
        self.stage.GetRootLayer().Save()
        return load(self.path)

    def fails(self, *words):
        """The one-line error naming the file, the container prim and its points (or the given attribute)."""
        self.stage.GetRootLayer().Save()
        with pytest.raises(SceneError) as info:
            load(self.path)
        e = info.value
        text = str(e)
        assert "\n" not in text and e.file == self.path and e.prim == CONTAINER, text
        for w in words:
            assert w in text, text
        return e


def loaded_keys(s: Stage):
    keys = s.load().container.keys
    assert keys is not None
    return keys


# --------------------------------------------------------------------------- loading


def test_samples_become_looping_keys_and_the_closing_sample_is_dropped(tmp_path):
    s = Stage(tmp_path, [square()])
    s.at(0, [square()]).at(25, [square(r=110.0)]).at(50, [square(r=120.0)]).at(100, [square()])
    keys = loaded_keys(s)
    assert keys.periodic and keys.times.tolist() == [0.0, 0.25, 0.5]
    assert keys.outer.shape == (3, 4, 2)
    assert np.allclose(keys.outer[1], square(r=110.0))
    # Past the last key the loop runs back to the first: halfway from t = 0.5 to t = 1 is r = 110.
    outer, _ = keys.at(0.75)
    assert np.allclose(outer, square(r=110.0))
    c = s.load().container
    assert np.array_equal(c.outer, keys.outer[0]) and signed_area(c.outer) > 0


def test_a_closing_sample_within_tolerance_of_the_start_is_dropped(tmp_path):
    s = Stage(tmp_path, [square()])
    near = [[(x + 1e-5, y) for x, y in square()]]  # 1e-5 of 200 units: well inside 1e-6 of the size
    s.at(0, [square()]).at(50, [square(r=120.0)]).at(100, near)
    assert loaded_keys(s).times.tolist() == [0.0, 0.5]


def test_a_first_sample_after_the_start_is_held_back_to_it(tmp_path):
    s = Stage(tmp_path, [square()])
    s.at(20, [square()]).at(60, [square(r=120.0)]).at(100, [square()])
    keys = loaded_keys(s)
    # The closing sample keys the start, so the hold before time code 20 stays a hold.
    assert keys.times.tolist() == [0.0, 0.2, 0.6]
    assert np.allclose(keys.at(0.1)[0], square())
    assert np.allclose(keys.at(0.8)[0], square(r=110.0))


def test_a_scene_that_does_not_loop_keeps_every_sample_and_holds_the_ends(tmp_path):
    s = Stage(tmp_path, [square()], loop=False)
    s.at(20, [square()]).at(60, [square(r=120.0)])
    keys = loaded_keys(s)
    assert not keys.periodic and keys.times.tolist() == [0.2, 0.6]
    assert np.allclose(keys.at(0.9)[0], square(r=120.0)) and np.allclose(keys.at(0.0)[0], square())


def test_one_sample_or_equal_samples_make_a_static_container(tmp_path):
    s = Stage(tmp_path, [square()])
    s.at(30, [square(r=50.0)])
    c = s.load().container
    assert c.keys is None and np.allclose(c.outer, square(r=50.0))
    s.at(70, [square(r=50.0)])
    assert s.load().container.keys is None


def test_holes_are_keyed_clockwise_in_the_outer_loops_order(tmp_path):
    # Authored hole first and both loops clockwise: the outer loop is the larger curve at the first key.
    rest = [square((20.0, 0.0), 10.0)[::-1], square()[::-1]]
    moved = [square((-20.0, 0.0), 10.0)[::-1], square(r=110.0)[::-1]]
    s = Stage(tmp_path, rest)
    s.at(0, rest).at(50, moved).closed()
    keys = loaded_keys(s)
    assert len(keys.holes) == 1
    assert all(signed_area(o) > 0 for o in keys.outer) and all(signed_area(h) < 0 for h in keys.holes[0])
    assert np.allclose(keys.outer[1], square(r=110.0))
    assert np.allclose(keys.holes[0][1], square((-20.0, 0.0), 10.0)[::-1])


def test_the_static_transform_applies_at_every_key(tmp_path):
    s = Stage(tmp_path, [square()])
    s.at(0, [square()]).at(50, [square(r=120.0)]).closed()
    UsdGeom.Xformable(s.curves).AddTranslateOp().Set(Gf.Vec3d(10.0, -5.0, 0.0))
    keys = loaded_keys(s)
    assert np.allclose(keys.outer[1], square((10.0, -5.0), 120.0))


# --------------------------------------------------------------------------- bad animated containers


def test_a_point_count_change_between_samples(tmp_path):
    s = Stage(tmp_path, [square()])
    s.at(0, [square()]).at(50, [square() + [(0.0, 100.0)]])
    e = s.fails("time code 50", "5 points")
    assert e.attribute == "points"


def test_a_bow_tie_at_one_time_code(tmp_path):
    s = Stage(tmp_path, [square()])
    bow_tie = [[(-100, -100), (100, 100), (100, -100), (-100, 100)]]
    s.at(0, [square()]).at(40, bow_tie).at(80, [square(r=90.0)]).closed()
    e = s.fails("curve 0 is self-intersecting at time code 40")
    assert e.attribute == "points"


def test_a_fold_only_between_two_valid_samples(tmp_path):
    leaning_left, leaning_right = notched((25, 75), (75, 25)), notched((75, 75), (25, 25))
    for k, shape in enumerate((leaning_left, leaning_right)):  # each on its own is a good container
        ok = Stage(tmp_path, shape, name=f"static{k}")
        ok.attr.Set(points(shape))
        assert ok.load().container.keys is None
    s = Stage(tmp_path, leaning_left)
    s.at(0, leaning_left).at(50, leaning_right).closed()
    e = s.fails("curve 0 is self-intersecting between time codes 0 and 50")
    assert e.attribute == "points"


def test_the_fold_on_the_wrap_back_to_the_first_key(tmp_path):
    leaning_left, upright_apart = notched((25, 75), (75, 25)), notched((50, 30), (50, 70))
    leaning_right = notched((75, 75), (25, 25))
    s = Stage(tmp_path, leaning_left)
    # Left to upright to right is fine, right back to left (through upright and crossing) is not.
    s.at(0, leaning_left).at(30, upright_apart).at(60, leaning_right).closed()
    s.fails("between time codes 60 and 100")


def test_the_loop_must_close(tmp_path):
    s = Stage(tmp_path, [square()])
    s.at(0, [square()]).at(50, [square(r=120.0)]).at(100, [square(r=101.0)])
    e = s.fails("the container's animation must loop: points at time code 100 differ from time code 0")
    assert e.attribute == "points"


def test_a_hole_that_leaves_the_outer_loop_at_one_time(tmp_path):
    rest = [square(), square((50.0, 50.0), 10.0)]
    s = Stage(tmp_path, rest)
    s.at(0, rest).at(50, [square(), square((95.0, 0.0), 10.0)]).at(75, rest).closed()
    e = s.fails("hole (curve 1) is not inside the outer loop (curve 0) at time code 50")
    assert e.attribute == "points"


def test_a_curve_that_turns_round(tmp_path):
    s = Stage(tmp_path, [square()])
    s.at(0, [square()]).at(50, [square(r=120.0)[::-1]]).closed()
    s.fails("curve 0 runs clockwise at time code 50, but counter-clockwise at time code 0")


def test_a_looping_scene_needs_the_closing_sample(tmp_path):
    s = Stage(tmp_path, [square()])
    s.at(0, [square()]).at(50, [square(r=120.0)])
    s.fails(
        "need a closing sample at the end time code 100 equal to the one at time code 0", "the last sample is at 50"
    )


def test_a_sample_outside_the_time_range(tmp_path):
    s = Stage(tmp_path, [square()])
    s.at(0, [square()]).at(120, [square(r=120.0)])
    s.fails("time code 120", "outside the stage's time range")


def test_animated_curve_vertex_counts(tmp_path):
    s = Stage(tmp_path, [square()])
    s.at(0, [square()]).at(50, [square(r=120.0)])
    s.curves.GetCurveVertexCountsAttr().Set(Vt.IntArray([4]), Usd.TimeCode(50))
    e = s.fails("must not be animated")
    assert e.attribute == "curveVertexCounts"


def test_mirror_needs_a_static_container(tmp_path):
    s = Stage(tmp_path, [square()])
    s.settings.GetAttribute("apak:option:mirror").Set("x")
    s.at(0, [square()]).at(50, [square(r=120.0)]).closed()  # symmetric at every time, but moving
    s.stage.GetRootLayer().Save()
    with pytest.raises(SceneError) as info:
        load(s.path)
    text = str(info.value)
    assert info.value.prim == SETTINGS and info.value.attribute == "apak:option:mirror", text
    assert "is animated: a mirrored packing needs a static container" in text, text


def test_apak_validate_says_it_in_one_line_with_exit_status_2(tmp_path):
    s = Stage(tmp_path, [square()])
    s.at(0, [square()]).at(40, [[(-100, -100), (100, 100), (100, -100), (-100, 100)]]).closed()
    s.stage.GetRootLayer().Save()
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        assert cli_main(["validate", s.path]) == 2
    lines = err.getvalue().strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err.getvalue(), err.getvalue()
    assert f"{s.path}: {CONTAINER}: points: curve 0 is self-intersecting at time code 40" in lines[0], lines[0]


def test_apak_validate_describes_an_animated_container(tmp_path):
    # A square of side 200 growing to side 300 at time code 50 and back: area 40,000 to 90,000.
    s = Stage(tmp_path, [square()])
    s.at(0, [square()]).at(50, [square(r=150.0)]).closed()
    s.stage.GetRootLayer().Save()
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert cli_main(["validate", s.path]) == 0
    assert "area 40000, animated (2 keys, looping, area 40000 to 90000)" in out.getvalue(), out.getvalue()


def test_a_guide_target_is_checked_against_the_container_at_its_own_time(tmp_path):
    # The container slides 300 units right by t = 0.5: a target at x = 250 lies inside it then, not at t = 0.
    from apak_scene.load.guide import check_targets
    from apak_scene.scene import Container

    moving = ContainerKeys(times=np.array([0.0, 0.5]), outer=np.stack([np.array(square()), np.array(square((300, 0)))]))
    container = Container(prim_path=CONTAINER, outer=moving.at(0.0)[0], keys=moving)

    class Context:
        def error(self, message, prim=None, attribute=None):
            return ValueError(message)

    ok = np.array([[0.0, 0.0, 0.0], [250.0, 0.0, 0.5], [0.0, 0.0, 1.0]])
    assert check_targets(Context(), None, container, ok.copy(), "apak:guide:targets")[1, 0] == 250.0
    early = np.array([[250.0, 0.0, 0.0], [250.0, 0.0, 0.5], [0.0, 0.0, 1.0]])
    with pytest.raises(ValueError, match=r"target 0 \(250, 0\) at t = 0 is outside"):
        check_targets(Context(), None, container, early, "apak:guide:targets")


# --------------------------------------------------------------------------- authoring


def test_a_pulsing_square_round_trips_through_write_scene(tmp_path):
    c = artwork.pulsing(artwork.rectangle_container(200.0, 200.0, per_side=2), keys=4, beats=1)
    path = write_scene(SceneBuilder.from_container(c).build(), tmp_path / "pulse.usda")
    stage = Usd.Stage.Open(path)
    pts = stage.GetPrimAtPath("/Scene/Container").GetAttribute("points")
    # Every key, and the closing sample at the end time code, equal to the first, for viewers to loop.
    assert pts.GetTimeSamples() == [0.0, 25.0, 50.0, 75.0, 100.0]
    assert np.array_equal(np.array(pts.Get(100.0)), np.array(pts.Get(0.0)))
    back = load(path).container.keys
    assert back.periodic and np.array_equal(back.times, c.keys.times)
    assert np.allclose(back.outer, c.keys.outer, rtol=0, atol=1e-4)
    for t in (0.1, 0.6, 0.9):
        assert np.allclose(back.at(t)[0], c.at(t)[0], rtol=0, atol=1e-4)


def test_keys_that_do_not_start_at_zero_are_written_to_give_the_same_shape_at_every_t(tmp_path):
    c = artwork.pulsing(artwork.annulus_container(100.0, 30.0, n=24), keys=4, beats=1)
    c.keys.times = c.keys.times + 0.1  # keys at 0.1 .. 0.85: the loop wraps through t = 0
    c.outer, c.holes = c.keys.at(0.0)
    path = write_scene(SceneBuilder.from_container(c).build(), tmp_path / "late.usda")
    back = load(path).container
    assert back.keys.times.tolist()[0] == 0.0 and len(back.keys.holes) == 1
    for t in np.linspace(0.0, 0.99, 12):
        (o1, (h1,)), (o2, (h2,)) = back.at(t), c.at(t)
        assert np.allclose(o1, o2, rtol=0, atol=1e-4) and np.allclose(h1, h2, rtol=0, atol=1e-4), t


# --------------------------------------------------------------------------- artwork


@pytest.mark.parametrize("beats,keys", [(2, 16), (1, 8)])
def test_pulsing_swings_the_area_by_the_promised_share(beats, keys):
    rest = artwork.heart_container(250.0)
    c = artwork.pulsing(rest, keys=keys, area_change=0.15, beats=beats)
    a0 = signed_area(rest.outer)
    areas = np.array([signed_area(o) for o in c.keys.outer]) / a0
    t = np.arange(keys) / keys
    assert np.allclose(areas, 1.0 + 0.15 * (1.0 - np.cos(2 * np.pi * beats * t)) / 2.0, rtol=0, atol=1e-12)
    assert areas.min() == pytest.approx(1.0) and areas.max() == pytest.approx(1.15)
    assert np.allclose(c.outer, rest.outer, rtol=0, atol=1e-12)
    SceneBuilder.from_container(c).build()  # every check of load, at every key and in between


def test_the_swimming_fish_bends_its_tail_and_bobs():
    size, bob = 250.0, 0.03
    c = artwork.swimming_fish_container(size=size, keys=16, swings=2, bob=bob)
    assert c.keys.outer.shape == (16, 100, 2)
    SceneBuilder.from_container(c).build()
    rest = c.keys.outer[0]
    front = rest[:, 0] > 0.0  # ahead of the joint: carried up and down, never bent
    t = c.keys.times
    lift = bob * size * np.sin(2 * np.pi * t)
    assert np.allclose(c.keys.outer[:, front, 1] - rest[front, 1], lift[:, None])
    assert np.allclose(c.keys.outer[:, front, 0], rest[front, 0])
    # The tail's tip swings to either side, twice per loop: the turn, counter-clockwise about a joint
    # ahead of it, takes it down at t = 1/8 and up at t = 3/8; at t = 1/4 it is straight.
    tip = int(np.argmin(rest[:, 0]))
    swing = c.keys.outer[:, tip, 1] - lift - rest[tip, 1]
    assert swing[2] < -0.1 * size and swing[6] > 0.1 * size and abs(swing[4]) < 1e-9
    assert np.allclose(swing[8:], swing[:8])


def test_keys_of_a_scene_that_does_not_loop_are_written_with_their_held_ends(tmp_path):
    shapes = np.stack([np.array(square(r=r)) for r in (100.0, 130.0)])
    c = artwork.rectangle_container(200.0, 200.0, per_side=1)
    c.keys = ContainerKeys(times=np.array([0.2, 0.6]), outer=shapes, periodic=False)
    b = SceneBuilder.from_container(c).set_options(loop=False)
    back = load(write_scene(b.build(), tmp_path / "once.usda")).container.keys
    assert not back.periodic and back.times.tolist() == [0.0, 0.2, 0.6, 1.0]
    for t in (0.0, 0.1, 0.4, 0.8, 1.0):
        assert np.allclose(back.at(t)[0], c.keys.at(t)[0], rtol=0, atol=1e-4), t
