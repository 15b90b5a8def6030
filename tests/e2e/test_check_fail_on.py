"""Crossing between slices and size steadiness on hand-made packings, the scriptedArea provenance
of a written stage, and `apak check --fail-on` through the real command line."""

from __future__ import annotations

import json

import numpy as np
import pytest

from apak.cli import main  # isort: skip  (registers the schema before pxr is used)
from exporters.metrics import broken_bounds, check_frames, check_packed_stage, parse_bounds
from exporters.usd_stage import read_packed_stage, write_packed_stage
from solver.elements.bound_art import BoundFill, BoundPoints
from solver.result.frames import container_shape, frames_from_packing, scripted_areas
from solver.result.packing import PackedElement, Packing

# Its tests share a module fixture: one xdist worker runs them all, and the fixture once.
pytestmark = pytest.mark.xdist_group("check_fail_on")

GREY = np.array([0.5, 0.5, 0.5])
# Five slice vertices: the square's corners, then its centre; a fan of four triangles.
TRIS = np.array([[4, 0, 1], [4, 1, 2], [4, 2, 3], [4, 3, 0]], dtype=np.int64)
CORNERS = BoundPoints(triangle=np.arange(4), bary=np.tile([0.0, 1.0, 0.0], (4, 1)))
FILL = BoundPoints(triangle=np.array([0, 1, 2, 3, 0]), bary=np.array([[0, 1, 0]] * 4 + [[1, 0, 0]], dtype=np.float64))


def square_slice(cx, cy, side) -> np.ndarray:
    h = side / 2.0
    return np.array([[cx - h, cy - h], [cx + h, cy - h], [cx + h, cy + h], [cx - h, cy + h], [cx, cy]])


def two_slices(name, start, end, rest=None) -> PackedElement:
    """An element with slices at t = 0 and t = 1: squares (cx, cy, side); `rest` the same for its
    scripted animation alone (None: not kept)."""
    return PackedElement(
        name=name,
        source_prim=f"/Scene/Library/{name}",
        guided=False,
        slice_times=np.array([0.0, 1.0]),
        slice_vertices=np.stack([square_slice(*start), square_slice(*end)]),
        triangles=TRIS,
        boundary=np.arange(4),
        paths=[],
        silhouette=[CORNERS],
        fill=BoundFill(points=FILL, faces=TRIS, face_colors=np.tile(GREY, (4, 1))),
        envelope_faces=np.zeros((0, 3), np.int64),
        rest_slice_vertices=None if rest is None else np.stack([square_slice(*rest[0]), square_slice(*rest[1])]),
    )


def packing_of(elements, frames) -> Packing:
    return Packing(
        scene_path="",
        container_outer=np.array([[0, 0], [10, 0], [10, 10], [0, 10]], dtype=np.float64),
        container_holes=[],
        elements=elements,
        loop=False,
        frames=frames,
        frames_per_second=24.0,
        iterations=1,
        stop_reason="max-iterations",
        wall_time_s=0.0,
        seed=0,
        device="cpu",
        options={"slices": 2},
    )


def crossing_packing() -> Packing:
    """A (unit square) moves from x = 2 to x = 6 at y = 5 past B (unit square at (4, 5.5)).

    Over 9 frames t = k / 8, A's centre is at x = 2 + k / 2, so the pair overlaps by
    max(0, 1 - |x - 4|) in x and by 0.5 in y: areas 0, 0, 0 (touching), .25, .5, .25, 0, 0, 0.
    At both slices (k = 0 and 8) they are 1.5 apart: every crossing comes from the motion between.
    """
    return packing_of([two_slices("A", (2, 5, 1), (6, 5, 1)), two_slices("B", (4, 5.5, 1), (4, 5.5, 1))], 9)


def test_straight_motion_between_slices_crosses():
    packing = crossing_packing()
    frames = frames_from_packing(packing)
    report = check_frames(container_shape(packing), frames, {"provenance": {"options": {"slices": 2}}})
    crossing = report["crossing"]
    assert crossing["per_frame"] == pytest.approx([0, 0, 0, 0.25, 0.5, 0.25, 0, 0, 0], abs=1e-12)
    assert crossing["worst"] == {"frame": 4, "time": 0.5, "a": "A", "b": "B", "fraction": pytest.approx(0.5)}
    assert crossing["frames_over"] == 3 and crossing["frames_over_list"] == [3, 4, 5]
    slices = report["overlap"]["slices"]["frames"]
    assert slices == [0, 8] and all(crossing["per_frame"][k] == 0.0 for k in slices)
    # The container share of the same overlap: 0.5 / 100 at the middle frame.
    assert report["overlap"]["max"] == pytest.approx(0.005)


def test_scripted_areas_interpolate_the_rest_slices():
    # Rest slices of side 1 and 1.2: at t = 0.5 the interpolated square has side 1.1.
    element = two_slices("grow", (5, 5, 1), (5, 5, 1), rest=[(5, 5, 1.0), (5, 5, 1.2)])
    assert scripted_areas(element, [0.0, 0.5, 1.0]) == pytest.approx([1.0, 1.21, 1.44])
    assert scripted_areas(two_slices("kept-none", (5, 5, 1), (5, 5, 1)), [0.0]) is None


def size_packing() -> Packing:
    """grow: packed side 1 -> 1.2 with a static script (rest side 1): areas 1, 1.21, 1.44, steadiness 1.44.
    pulse: packed and scripted both side 1 -> 1.2: steadiness 1. plain: keeps no rest slices."""
    return packing_of(
        [
            two_slices("grow", (2, 2, 1.0), (2, 2, 1.2), rest=[(2, 2, 1.0), (2, 2, 1.0)]),
            two_slices("pulse", (5, 5, 1.0), (5, 5, 1.2), rest=[(5, 5, 1.0), (5, 5, 1.2)]),
            two_slices("plain", (8, 8, 1.0), (8, 8, 1.0)),
        ],
        3,
    )


def test_scripted_area_round_trip_through_a_stage(tmp_path):
    path = write_packed_stage(size_packing(), tmp_path / "size.usda")
    _, _, info = read_packed_stage(path)
    scripted = info["provenance"]["scriptedArea"]
    assert set(scripted) == {"grow", "pulse"}  # plain kept no rest slices
    assert json.loads(scripted["grow"]) == pytest.approx([1.0, 1.0, 1.0])
    assert json.loads(scripted["pulse"]) == pytest.approx([1.0, 1.21, 1.44])
    size = check_packed_stage(path)["size_steadiness"]
    grow, pulse, plain = (size["elements"][n] for n in ("grow", "pulse", "plain"))
    assert grow["packed_ratio"] == pytest.approx(1.44, rel=1e-5)  # float32 points in the stage
    assert grow["scripted_ratio"] == pytest.approx(1.0) and grow["scripted_from"] == "provenance"
    assert grow["steadiness"] == pytest.approx(1.44, rel=1e-5)
    assert pulse["scripted_ratio"] == pytest.approx(1.44) and pulse["steadiness"] == pytest.approx(1.0, rel=1e-5)
    assert plain["scripted_from"] == "static" and plain["steadiness"] == pytest.approx(1.0, rel=1e-5)
    assert size["median"] == pytest.approx(1.0, rel=1e-5) and size["worst"] == "grow"


def test_repeated_names_keep_one_scripted_entry_each(tmp_path):
    packing = packing_of(
        [
            two_slices("star", (2, 2, 1.0), (2, 2, 1.0), rest=[(2, 2, 1.0), (2, 2, 1.0)]),
            two_slices("star", (6, 6, 1.0), (6, 6, 1.2), rest=[(6, 6, 1.0), (6, 6, 1.2)]),
        ],
        3,
    )
    path = write_packed_stage(packing, tmp_path / "stars.usda")
    size = check_packed_stage(path)["size_steadiness"]
    assert set(size["elements"]) == {"star", "star#2"}
    assert size["elements"]["star#2"]["scripted_ratio"] == pytest.approx(1.44)
    assert size["elements"]["star#2"]["steadiness"] == pytest.approx(1.0, rel=1e-5)


# --------------------------------------------------------------------------------------------
# --fail-on


def test_parse_bounds():
    assert parse_bounds("crossing=0.1, overlap=0.005,size=1.15") == {"crossing": 0.1, "overlap": 0.005, "size": 1.15}
    for bad in ("crossing", "bogus=1", "crossing=abc", "crossing=nan", "crossing=inf", "", "size=1,", "size=1,size=2"):
        with pytest.raises(ValueError):
            parse_bounds(bad)


def test_broken_bounds_on_the_crossing_packing():
    packing = crossing_packing()
    report = check_frames(container_shape(packing), frames_from_packing(packing), {})
    broken = broken_bounds(report, parse_bounds("crossing=0.4,crossing_frames=3,overlap=0.004,coverage=0.03"))
    assert [(b["name"], b["kind"]) for b in broken] == [("crossing", "max"), ("overlap", "max"), ("coverage", "min")]
    assert broken[0]["value"] == pytest.approx(0.5) and broken[0]["bound"] == 0.4
    assert "frame 4" in broken[0]["where"] and "A / B" in broken[0]["where"]
    assert broken[1]["value"] == pytest.approx(0.005) and "frame 4" in broken[1]["where"]
    # Coverage: 2 / 100 less the pair's overlap; lowest at the middle frame.
    areas = [0, 0, 0, 0.25, 0.5, 0.25, 0, 0, 0]
    assert broken[2]["value"] == pytest.approx(np.mean([(2.0 - a) / 100.0 for a in areas]))
    assert "frame 4" in broken[2]["where"]
    assert broken_bounds(report, parse_bounds("crossing=0.5,crossing_frames=3,containment=0")) == []
    assert [b["name"] for b in broken_bounds(report, {"crossing_frames": 2})] == ["crossing_frames"]


@pytest.fixture(scope="module")
def stages(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fail_on")
    return (
        write_packed_stage(crossing_packing(), folder / "crossing.usda"),
        write_packed_stage(size_packing(), folder / "size.usda"),
    )


def test_fail_on_broken_exits_1_naming_the_bound(stages, capsys):
    crossing, size = stages
    assert main(["check", crossing, "--fail-on", "crossing=0.1,overlap=0.01"]) == 1
    out = capsys.readouterr().out
    assert "crossing     max 0.5000 (A / B, frame 4)  frames over 10%: 3 of 9" in out
    failed = [line for line in out.splitlines() if "FAILED" in line]
    assert len(failed) == 1
    assert failed[0].strip().startswith("FAILED crossing: 0.5 > bound 0.1 (frame 4, t = 0.5, pair A / B)")
    assert main(["check", crossing, "--fail-on", "crossing_frames=2"]) == 1
    assert "FAILED crossing_frames: 3 > bound 2 (frames 3, 4, 5;" in capsys.readouterr().out
    assert main(["check", size, "--fail-on", "size_max=1.3"]) == 1
    out = capsys.readouterr().out
    assert "size         steadiness median 1.000  max 1.440 (grow)" in out
    assert "FAILED size_max: 1.44 > bound 1.3 (element grow)" in out


def test_fail_on_kept_exits_0(stages, capsys):
    crossing, size = stages
    assert (
        main(
            [
                "check",
                crossing,
                "--fail-on",
                "crossing=0.5,crossing_frames=3,overlap=0.006,containment=0,coverage=0.01,size=1.0001,size_max=1.0001",
            ]
        )
        == 0
    )
    assert "all 7 bounds kept" in capsys.readouterr().out
    assert main(["check", size, "--fail-on", "size=1.01"]) == 0  # the median is pulse's and plain's 1
    assert main(["check", size]) == 0


@pytest.mark.parametrize("spec", ["crossing", "bogus=1", "crossing=abc", "crossing=NaN", ""])
def test_malformed_fail_on_is_a_usage_error_before_the_stage_is_read(tmp_path, capsys, spec):
    missing = str(tmp_path / "missing.usda")
    assert main(["check", missing, "--fail-on", spec]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("apak: error: --fail-on:")
    assert "missing.usda" not in captured.err and "Traceback" not in captured.err  # the stage was never read
    assert captured.out == ""
