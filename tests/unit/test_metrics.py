"""Packing-quality metrics on hand-built frames whose values are known, the plots, and a packed stage."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

from apak_scene.errors import SceneError  # isort: skip  (registers the schema before pxr is used)
from exporters.metrics import check_frames, check_packed_stage, even_odd_shape
from exporters.plots import write_metric_plots
from solver.result.frames import ContainerShape, ElementFrame, Frame

GREY = np.array([0.5, 0.5, 0.5])


def element(name: str, loop, holes=()) -> ElementFrame:
    """An element whose fill is a fan from the loop's vertex mean (fine for star-shaped loops)."""
    loop = np.asarray(loop, dtype=np.float64)
    n = len(loop)
    fill = np.vstack([loop, loop.mean(axis=0)])
    faces = np.array([[n, i, (i + 1) % n] for i in range(n)], dtype=np.int64)
    return ElementFrame(
        name=name,
        paths=[],
        silhouette=[loop, *[np.asarray(h, float) for h in holes]],
        fill_points=fill,
        fill_faces=faces,
        fill_colors=np.tile(GREY, (n, 1)),
    )


def rect(x0, y0, x1, y1) -> np.ndarray:
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=np.float64)


def square(cx, cy, side) -> np.ndarray:
    h = side / 2.0
    return rect(cx - h, cy - h, cx + h, cy + h)


def circle(cx, cy, r, n=256) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)])


def box_container(w=10.0, h=10.0) -> ContainerShape:
    return ContainerShape(outer=rect(0.0, 0.0, w, h), holes=[])


def single(elements, t=0.0) -> list[Frame]:
    return [Frame(index=0, time=t, elements=elements)]


def frames_of(loops_per_frame, times, names=None) -> list[Frame]:
    out = []
    for k, (loops, t) in enumerate(zip(loops_per_frame, times)):
        names_k = names or [f"e{i}" for i in range(len(loops))]
        out.append(Frame(index=k, time=float(t), elements=[element(n, lp) for n, lp in zip(names_k, loops)]))
    return out


def test_two_squares_overlap_by_known_area():
    # 2x2 squares at (3, 3) and (4.5, 3.5): they share a 0.5 x 1.5 rectangle.
    frames = single([element("a", square(3, 3, 2)), element("b", square(4.5, 3.5, 2)), element("c", square(8, 8, 1))])
    report = check_frames(box_container(), frames, {"fps": 24, "loop": False})
    assert report["container_area"] == pytest.approx(100.0)
    assert report["container_size"] == pytest.approx(10.0)
    assert report["overlap"]["per_frame"][0] == pytest.approx(0.75 / 100.0)
    worst = report["overlap"]["worst_pair"]
    assert (worst["a"], worst["b"]) == ("a", "b")
    assert worst["area"] == pytest.approx(0.75)
    assert worst["fraction"] == pytest.approx(0.0075)
    assert report["coverage"]["per_frame"][0] == pytest.approx((4 + 4 - 0.75 + 1) / 100.0)
    assert report["containment"]["per_frame"][0] == pytest.approx(0.0)
    assert report["containment"]["worst_element"] is None
    assert report["frames"] == 1 and report["elements"] == 3
    json.dumps(report, allow_nan=False)  # plain JSON, no NaN anywhere


def test_circle_coverage_of_a_square_container():
    n, r = 256, 2.0
    frames = single([element("disc", circle(5, 5, r, n))])
    report = check_frames(box_container(), frames, {})
    polygon_area = 0.5 * n * r * r * math.sin(2.0 * math.pi / n)  # the inscribed 256-gon
    assert report["coverage"]["mean"] == pytest.approx(polygon_area / 100.0, rel=1e-9)
    assert report["coverage"]["mean"] == pytest.approx(math.pi * r * r / 100.0, rel=1e-3)
    assert report["overlap"]["mean"] == 0.0 and report["overlap"]["worst_pair"] is None


def test_holes_are_even_odd():
    # A 4x4 square with a 2x2 hole covers 12.
    frames = single([element("ring", square(5, 5, 4), holes=[square(5, 5, 2)])])
    report = check_frames(box_container(), frames, {})
    assert report["coverage"]["mean"] == pytest.approx(12.0 / 100.0)
    assert even_odd_shape([square(0, 0, 4), square(0, 0, 2)]).area == pytest.approx(12.0)


def test_containment_of_a_square_half_outside():
    # [-1, 1] x [2, 4]: half of its area 4 lies left of x = 0.
    frames = single([element("out", rect(-1, 2, 1, 4)), element("in", square(5, 5, 2))])
    report = check_frames(box_container(), frames, {})
    assert report["containment"]["per_frame"][0] == pytest.approx(2.0 / 100.0)
    assert report["containment"]["worst_element"]["name"] == "out"
    assert report["containment"]["worst_element"]["area"] == pytest.approx(2.0)
    assert report["coverage"]["per_frame"][0] == pytest.approx((2.0 + 4.0) / 100.0)


def test_constant_velocity_has_zero_acceleration():
    times = np.linspace(0.0, 1.0, 7)
    loops = [[square(2 + 0.7 * k, 3 + 0.2 * k, 1.0)] for k in range(7)]
    report = check_frames(box_container(), frames_of(loops, times), {"fps": 24, "loop": False})
    tc = report["temporal_coherence"]
    assert tc["elements"]["e0"]["acceleration"] == pytest.approx(0.0, abs=1e-9)
    assert tc["elements"]["e0"]["shape_change"] == pytest.approx(0.0, abs=1e-9)
    assert report["deformation"]["elements"]["e0"]["max"] == pytest.approx(0.0, abs=1e-12)


def test_constant_acceleration_is_measured():
    # x_k = 1 + 0.05 k^2: second difference 0.1 per frame^2 -> 0.1 * fps^2 / L.
    fps, n = 10.0, 6
    loops = [[square(1 + 0.05 * k * k, 5, 1.0)] for k in range(n)]
    report = check_frames(box_container(), frames_of(loops, np.linspace(0, 1, n)), {"fps": fps, "loop": False})
    assert report["temporal_coherence"]["elements"]["e0"]["acceleration"] == pytest.approx(0.1 * fps * fps / 10.0)


def test_shape_change_of_a_rotating_square():
    # A square turning 0.1 rad per frame about its centre: each fill point moves by the chord
    # 2 r sin(0.05), r = sqrt(2)/2 for the corners and 0 for the centre point.
    n, fps = 8, 20.0
    base = square(0, 0, 1.0)
    loops = []
    for k in range(n):
        a = 0.1 * k
        rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
        loops.append([base @ rot.T + [5.0, 5.0]])
    report = check_frames(box_container(), frames_of(loops, np.linspace(0, 1, n)), {"fps": fps, "loop": False})
    chord = 2.0 * (math.sqrt(2.0) / 2.0) * math.sin(0.05)
    expected = (4 * chord / 5) * fps / 10.0
    assert report["temporal_coherence"]["elements"]["e0"]["shape_change"] == pytest.approx(expected, rel=1e-9)
    assert report["temporal_coherence"]["elements"]["e0"]["acceleration"] == pytest.approx(0.0, abs=1e-9)
    assert report["deformation"]["elements"]["e0"]["max"] == pytest.approx(0.0, abs=1e-9)


def _orbit(n):
    """A square orbiting the container centre at uniform speed: a perfect loop."""
    times = np.arange(n) / n
    loops = [[square(5 + 3 * math.cos(2 * math.pi * t), 5 + 3 * math.sin(2 * math.pi * t), 1.0)] for t in times]
    return frames_of(loops, times), times


def test_perfect_loop_gives_zero_loop_error():
    frames, _ = _orbit(12)
    closing = frames_of([[square(5 + 3 * math.cos(2 * math.pi), 5 + 3 * math.sin(2 * math.pi), 1.0)]], [1.0])[0]
    exact = check_frames(box_container(), frames, {"loop": True}, closing_frame=closing)["loop_error"]
    assert exact["method"] == "exact"
    assert exact["value"] == pytest.approx(0.0, abs=1e-12)
    estimate = check_frames(box_container(), frames, {"loop": True})["loop_error"]
    assert estimate["method"] == "estimate"
    assert estimate["value"] == pytest.approx(0.0, abs=1e-12)


def test_broken_loop_has_a_known_loop_error():
    # Translating 4 units over t in [0, 1) at constant speed and never coming back: no second
    # difference inside, and both second differences at the seam are the whole 4-unit jump.
    n = 10
    times = np.arange(n) / n
    loops = [[square(2 + 4 * t, 5, 1.0)] for t in times]
    report = check_frames(box_container(), frames_of(loops, times), {"loop": True})
    assert report["loop_error"]["value"] == pytest.approx(4.0 / 10.0)  # the seam jolts by the whole jump
    not_looping = check_frames(box_container(), frames_of(loops, times), {"loop": False})["loop_error"]
    assert not_looping["value"] is None and not_looping["method"] == "not-looping"


def _swap(n):
    """Two squares on opposite sides of a circle, each travelling half way round: at t = 1 each
    stands where the other started, the guides' permutation loop."""
    times = np.arange(n) / n

    def at(t, phase):
        a = phase + math.pi * t
        return square(5 + 3 * math.cos(a), 5 + 3 * math.sin(a), 1.0)

    frames = frames_of([[at(t, 0.0), at(t, math.pi)] for t in times], times)
    closing = frames_of([[at(1.0, 0.0), at(1.0, math.pi)]], [1.0])[0]
    return frames, closing


def test_swapping_guides_close_their_loop():
    n, fps = 12, 24.0
    frames, closing = _swap(n)
    exact = check_frames(box_container(), frames, {"loop": True, "fps": fps}, closing_frame=closing)
    assert exact["loop_error"]["value"] == pytest.approx(0.0, abs=1e-12)
    assert exact["loop_error"]["partners"] == {"e0": "e1", "e1": "e0"}
    assert exact["loop_error"]["partners_from"] == "matched"
    report = check_frames(box_container(), frames, {"loop": True, "fps": fps})
    assert report["loop_error"]["method"] == "estimate"
    assert report["loop_error"]["value"] == pytest.approx(0.0, abs=1e-12)
    # Uniform circular motion, seams included: |second difference| = 2 r (1 - cos(pi / n)).
    expected = 2 * 3 * (1 - math.cos(math.pi / n)) * fps * fps / 10.0
    for name in ("e0", "e1"):
        assert report["temporal_coherence"]["elements"][name]["acceleration"] == pytest.approx(expected, rel=1e-9)
    told = check_frames(
        box_container(),
        frames,
        {"loop": True, "provenance": {"loopTo": {"e0": "e1", "e1": "e0"}}},
        closing_frame=closing,
    )["loop_error"]
    assert told["partners_from"] == "provenance" and told["value"] == pytest.approx(0.0, abs=1e-12)
    # A guide's target at t = 1 is where its partner starts.
    guides = {"e0": {"targets": [[8.0, 5.0, 0.0], [2.0, 5.0, 1.0]]}}
    g = check_frames(box_container(), frames, {"loop": True, "provenance": {"guides": guides}})["guides"]
    assert g["elements"]["e0"]["distances"] == pytest.approx([0.0, 0.0], abs=1e-9)
    wrong = check_frames(
        box_container(),
        frames,
        {"loop": True, "provenance": {"loopTo": {"e0": "e0", "e1": "e1"}}},
        closing_frame=closing,
    )["loop_error"]
    assert wrong["value"] == pytest.approx(6.0 / 10.0)  # each square ends a diameter away from its own start


def test_evenness_on_a_symmetric_configuration():
    # A 10 x 1 strip with unit squares at both ends: the free points at x in (1, 9) lie
    # min(x - 1, 9 - x) from an element, uniformly spread over [0, 4]: mean 2, cv 1/sqrt(3).
    container = ContainerShape(outer=rect(0, 0, 10, 1), holes=[])
    frames = single([element("left", rect(0, 0, 1, 1)), element("right", rect(9, 0, 10, 1))])
    report = check_frames(container, frames, {})
    ev = report["evenness"]
    assert ev["mean"]["per_frame"][0] == pytest.approx(2.0, rel=1e-9)  # the grid is symmetric too
    assert ev["cv"]["per_frame"][0] == pytest.approx(1.0 / math.sqrt(3.0), rel=2e-3)
    assert ev["mean_relative"]["per_frame"][0] == pytest.approx(0.2, rel=1e-9)
    assert ev["points_per_frame"][0] == 64 * 8  # spacing 10/80: 64 free columns, 8 rows


def test_deformation_ignores_uniform_growth_and_measures_stretch():
    base = square(5, 5, 2.0)
    grown = (base - 5.0) * 1.5 + 5.0
    stretched = (base - 5.0) * [2.0, 1.0] + 5.0
    frames = frames_of([[base, base], [grown, stretched]], [0.0, 1.0], names=["grow", "stretch"])
    report = check_frames(box_container(), frames, {"loop": False})
    deform = report["deformation"]
    assert deform["reference"] == "first-frame"
    assert deform["elements"]["grow"]["max"] == pytest.approx(0.0, abs=1e-12)
    # The fan's edges: 2 horizontal (ratio 2), 2 vertical (1), 4 spokes (sqrt(5/2)); median sqrt(5/2).
    m = math.sqrt(2.5)
    rel = [abs(2 / m - 1)] * 2 + [abs(1 / m - 1)] * 2 + [0.0] * 4
    assert deform["elements"]["stretch"]["max"] == pytest.approx(max(rel))
    assert deform["elements"]["stretch"]["mean"] == pytest.approx(np.mean(rel) / 2)  # frame 0 counts 0
    rest = {"stretch": (stretched).tolist() + [[5.0, 5.0]]}
    with_rest = check_frames(box_container(), frames, {"provenance": {"restFill": rest}})["deformation"]
    assert with_rest["reference"] == "rest"
    # Now frame 1 matches its rest shape and frame 0 is the squeezed one: ratios 1/2, 1, sqrt(2/5).
    m0 = math.sqrt(0.4)
    rel0 = [abs(0.5 / m0 - 1)] * 2 + [abs(1 / m0 - 1)] * 2 + [0.0] * 4
    assert with_rest["elements"]["stretch"]["max"] == pytest.approx(max(rel0))
    assert with_rest["elements"]["stretch"]["mean"] == pytest.approx(np.mean(rel0) / 2)


def test_guides_distance_to_targets():
    times = np.linspace(0.0, 1.0, 5)
    loops = [[square(2 + 4 * t, 5, 1.0), square(8, 8, 1.0)] for t in times]
    frames = frames_of(loops, times, names=["walker", "still"])
    assert check_frames(box_container(), frames, {"loop": False})["guides"] == {}
    guides = {
        "walker": {"targets": [[2.0, 5.0, 0.0], [4.0, 5.0, 0.5], [6.0, 8.0, 1.0], [2.5, 5.0, 0.125]]},
        "still": {"targets": json.dumps([[8.0, 8.5, 0.3]]), "anchor": 4},  # fill point 4 is the centre
    }
    g = check_frames(box_container(), frames, {"loop": False, "provenance": {"guides": guides}})["guides"]
    assert g["elements"]["walker"]["distances"] == pytest.approx([0.0, 0.0, 3.0, 0.0], abs=1e-9)
    assert g["elements"]["still"]["distances"] == pytest.approx([0.5])
    assert g["max"] == pytest.approx(3.0)
    assert g["elements"]["walker"]["relative"][2] == pytest.approx(0.3)
    bary = {"walker": {"targets": [[1.5, 4.5, 0.0]], "anchor": {"face": 0, "bary": [0.0, 1.0, 0.0]}}}
    g2 = check_frames(box_container(), frames, {"provenance": {"guides": bary}})["guides"]
    assert g2["elements"]["walker"]["distances"] == pytest.approx([0.0], abs=1e-12)  # face 0's corner 1 is vertex 0


def test_overlap_at_slice_times_and_between():
    # Five frames at t = 0, .25, .5, .75, 1 with 3 slices (t = 0, .5, 1): the pair overlaps
    # only at t = .25 and .75, between the slices.
    times = np.linspace(0.0, 1.0, 5)
    loops = [[square(3, 5, 2), square(5.0 if k % 2 == 0 else 4.5, 5, 2)] for k in range(5)]
    frames = frames_of(loops, times)
    info = {"loop": False, "provenance": {"options": {"slices": 3}}}
    report = check_frames(box_container(), frames, info)
    assert report["overlap"]["slices"]["frames"] == [0, 2, 4]
    assert report["overlap"]["slices"]["max"] == 0.0
    assert report["overlap"]["between"]["count"] == 2
    assert report["overlap"]["between"]["mean"] == pytest.approx(0.5 * 2 / 100.0)
    explicit = check_frames(box_container(), frames, {"loop": False}, slice_frames=[1])
    assert explicit["overlap"]["slices"]["mean"] == pytest.approx(0.01)
    everything = check_frames(box_container(), frames, {"loop": False})
    assert everything["overlap"]["slices"]["frames"] == [0, 1, 2, 3, 4] and everything["overlap"]["between"] is None


def test_plots_written(tmp_path):
    frames, _ = _orbit(10)
    report = check_frames(box_container(), frames, {"loop": True, "fps": 12})
    paths = write_metric_plots(report, tmp_path / "plots")
    assert [os.path.basename(p) for p in paths] == [
        "coverage.png",
        "overlap.png",
        "containment.png",
        "evenness.png",
        "crossing.png",
        "size_steadiness.png",
    ]
    for p in paths:
        with open(p, "rb") as fh:
            assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    assert sorted(os.listdir(tmp_path / "plots")) == sorted(os.path.basename(p) for p in paths)  # no temporaries


def test_check_packed_stage_round_trip(tmp_path):
    from exporters.usd_stage import write_packed_stage
    from solver.elements.bound_art import BoundFill, BoundPoints
    from solver.result.packing import PackedElement, Packing

    tris = np.array([[4, 0, 1], [4, 1, 2], [4, 2, 3], [4, 3, 0]], dtype=np.int64)
    corners = BoundPoints(triangle=np.arange(4), bary=np.tile([0.0, 1.0, 0.0], (4, 1)))
    fill_points = BoundPoints(
        triangle=np.array([0, 1, 2, 3, 0]), bary=np.array([[0, 1, 0]] * 4 + [[1, 0, 0]], dtype=np.float64)
    )

    def packed(name, centre, drift=(0.0, 0.0)):
        centres = [np.asarray(centre) + t * np.asarray(drift) for t in (0.0, 0.5, 1.0)]
        slices = np.stack([np.vstack([square(*c, 2.0), c]) for c in centres])
        return PackedElement(
            name=name,
            source_prim=f"/Scene/Library/{name}",
            guided=False,
            slice_times=np.array([0.0, 0.5, 1.0]),
            slice_vertices=slices,
            triangles=tris,
            boundary=np.arange(4),
            paths=[],
            silhouette=[corners],
            fill=BoundFill(points=fill_points, faces=tris, face_colors=np.tile(GREY, (4, 1))),
            envelope_faces=np.zeros((0, 3), np.int64),
        )

    packing = Packing(
        scene_path="",
        container_outer=rect(0, 0, 10, 10),
        container_holes=[],
        elements=[packed("a", (3.0, 3.0)), packed("b", (4.5, 3.5)), packed("c", (8.0, 8.0), drift=(0.0, -1.5))],
        loop=True,
        frames=4,
        frames_per_second=24.0,
        iterations=1,
        stop_reason="max-iterations",
        wall_time_s=0.0,
        seed=0,
        device="cpu",
        options={"slices": 3},
    )
    path = write_packed_stage(packing, tmp_path / "packed.usda")
    report = check_packed_stage(path, mujoco=True, mujoco_frames=2)
    assert report["file"] == path
    assert report["frames"] == 4 and report["elements"] == 3 and report["loop"] is True
    assert report["overlap"]["mean"] == pytest.approx(0.0075, rel=1e-5)  # float32 points in the stage
    # c drifts 1.5 down over the loop and never returns: the slices say so exactly.
    assert report["loop_error"]["method"] == "slices"
    assert report["loop_error"]["value"] == pytest.approx(1.5 / 10.0, rel=1e-6)
    assert report["loop_error"]["partners"] == {}
    assert report["overlap"]["slices"]["frames"] == [0, 2]  # t = 0 and 0.5 of 0, .25, .5, .75
    mj = report["mujoco"]
    assert [r["frame"] for r in mj["frames"]] == [0, 3]
    assert mj["agreement"]["min"] == 1.0
    assert mj["frames"][0]["mujoco_pairs"][0]["depth"] == pytest.approx(0.5, rel=1e-3)
    assert report["guides"] == {}
    json.dumps(report, allow_nan=False)
    with pytest.raises(SceneError):
        check_packed_stage(tmp_path / "missing.usda")

    # The provenance the guides metric reads, written as customData the way the packed stage
    # writes its provenance (nested lists become JSON text there).
    from pxr import Sdf

    from exporters.usd_stage import usd_dict

    layer = Sdf.Layer.FindOrOpen(path)
    root = layer.GetPrimAtPath("/Packing")
    data = dict(root.customData)
    data["guides"] = usd_dict({"c": {"targets": [[8.0, 7.25, 0.5], [8.0, 8.0, 0.0]], "anchor": 4}})
    root.customData = data
    layer.Save()
    guides = check_packed_stage(path)["guides"]
    assert guides["elements"]["c"]["distances"] == pytest.approx([0.0, 0.0], abs=1e-6)


# --------------------------------------------------------------------------------------------
# crossing and size steadiness


def test_a_square_lying_on_a_bigger_one_crosses_fully():
    # A unit square inside a 4 x 4 one: the whole small square is covered (crossing 1), while
    # the pair's overlap is only 1 / 100 of the container.
    frames = single([element("big", square(5, 5, 4)), element("small", square(5.5, 4.5, 1))])
    report = check_frames(box_container(), frames, {})
    assert report["overlap"]["per_frame"][0] == pytest.approx(0.01)
    crossing = report["crossing"]
    assert crossing["per_frame"] == pytest.approx([1.0])
    assert crossing["worst"] == {"frame": 0, "time": 0.0, "a": "big", "b": "small", "fraction": pytest.approx(1.0)}
    assert crossing["threshold"] == 0.1
    assert crossing["frames_over"] == 1 and crossing["frames_over_list"] == [0]


def test_crossing_is_a_share_of_the_smaller_element():
    # 2 x 2 at (3, 3) and 1 x 1 at (4, 3.5): they share [3.5, 4] x [3, 4], area 0.5, which is
    # half of the small square (and 1/8 of the big one). Far apart: no pair, crossing 0.
    frames = frames_of([[square(3, 3, 2), square(4, 3.5, 1)], [square(2, 2, 2), square(8, 8, 1)]], [0.0, 1.0])
    crossing = check_frames(box_container(), frames, {})["crossing"]
    assert crossing["per_frame"] == pytest.approx([0.5, 0.0])
    assert crossing["mean"] == pytest.approx(0.25) and crossing["max"] == pytest.approx(0.5)
    assert crossing["min"] == 0.0
    assert (crossing["worst"]["a"], crossing["worst"]["b"], crossing["worst"]["frame"]) == ("e0", "e1", 0)
    assert crossing["frames_over"] == 1 and crossing["frames_over_list"] == [0]


def test_touching_squares_do_not_cross():
    frames = single([element("a", rect(1, 1, 2, 2)), element("b", rect(2, 1, 3, 2))])
    crossing = check_frames(box_container(), frames, {})["crossing"]
    assert crossing["per_frame"] == [0.0] and crossing["worst"] is None and crossing["frames_over"] == 0


def _pulse_frames():
    """e0 grows from side 1 to 1.2 and back (areas 1, 1.44, 1); e1 stays a unit square."""
    sides = [1.0, 1.2, 1.0]
    return frames_of([[square(3, 3, s), square(8, 8, 1.0)] for s in sides], [0.0, 0.5, 1.0])


def test_size_steadiness_against_a_static_script():
    size = check_frames(box_container(), _pulse_frames(), {})["size_steadiness"]
    e0, e1 = size["elements"]["e0"], size["elements"]["e1"]
    assert e0 == {
        "packed_ratio": pytest.approx(1.44),
        "scripted_ratio": 1.0,
        "steadiness": pytest.approx(1.44),
        "scripted_from": "static",
    }
    assert e1["steadiness"] == pytest.approx(1.0) and e1["scripted_from"] == "static"
    assert size["median"] == pytest.approx((1.44 + 1.0) / 2)
    assert size["max"] == pytest.approx(1.44) and size["worst"] == "e0"
    assert size["per_frame_area"]["e0"] == pytest.approx([1.0, 1.44, 1.0])


def test_size_steadiness_against_a_pulsating_script():
    # A script that pulses the same way (any scale: only its ratio counts), as a list or as JSON text.
    for scripted in ([2.0, 2.88, 2.0], json.dumps([1.0, 1.44, 1.0])):
        info = {"provenance": {"scriptedArea": {"e0": scripted}}}
        size = check_frames(box_container(), _pulse_frames(), info)["size_steadiness"]
        assert size["elements"]["e0"]["scripted_ratio"] == pytest.approx(1.44)
        assert size["elements"]["e0"]["steadiness"] == pytest.approx(1.0)
        assert size["elements"]["e0"]["scripted_from"] == "provenance"
        assert size["elements"]["e1"]["scripted_from"] == "static"
        assert size["max"] == pytest.approx(1.0)
    # A script that pulses twice as much as the packing (ratio 2.0736 = 1.44^2): steadier than 1.
    info = {"provenance": {"scriptedArea": json.dumps({"e0": [1.0, 1.44**2, 1.0]})}}
    e0 = check_frames(box_container(), _pulse_frames(), info)["size_steadiness"]["elements"]["e0"]
    assert e0["steadiness"] == pytest.approx(1.0 / 1.44)
