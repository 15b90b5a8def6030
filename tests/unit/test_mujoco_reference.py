"""MuJoCo's contact reference and the solver's inside test against polygon intersection, on hand-built frames."""

from __future__ import annotations

import json
import math
import os

import mujoco
import numpy as np
import pytest

from solver.analysis.frame_contacts import (
    agreement,
    compare_overlaps,
    polygon_overlaps,
    slab_triangles,
    solver_overlaps,
)
from solver.analysis.mujoco_reference import build_spec, export_mjcf, mujoco_overlaps
from solver.result.frames import ContainerShape, ElementFrame, Frame

GREY = np.array([0.5, 0.5, 0.5])


def fan(name, loop) -> ElementFrame:
    loop = np.asarray(loop, dtype=np.float64)
    n = len(loop)
    faces = np.array([[n, i, (i + 1) % n] for i in range(n)], dtype=np.int64)
    return ElementFrame(
        name=name,
        paths=[],
        silhouette=[loop],
        fill_points=np.vstack([loop, loop.mean(axis=0)]),
        fill_faces=faces,
        fill_colors=np.tile(GREY, (n, 1)),
    )


def meshed(name, loop, faces) -> ElementFrame:
    loop = np.asarray(loop, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    return ElementFrame(
        name=name,
        paths=[],
        silhouette=[loop],
        fill_points=loop,
        fill_faces=faces,
        fill_colors=np.tile(GREY, (len(faces), 1)),
    )


def rect(x0, y0, x1, y1):
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=np.float64)


def ngon(cx, cy, r, n, phase=0.0):
    a = phase + np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)])


CONTAINER = ContainerShape(outer=rect(0.0, 0.0, 10.0, 10.0), holes=[])

L_SHAPE = np.array([[6, 5], [9, 5], [9, 6], [7, 6], [7, 8], [6, 8]], dtype=np.float64)
L_FACES = [[0, 1, 2], [0, 2, 3], [0, 3, 5], [3, 4, 5]]


def test_packing() -> Frame:
    """Ten elements: three overlapping pairs, one pair sharing an edge, a square in an L's notch."""
    elements = [
        fan("A", rect(1, 1, 3, 3)),
        fan("B", rect(2.5, 1.2, 4.5, 3.2)),  # overlaps A by 0.5 x 1.8
        fan("C", [[6, 1], [9, 1], [7.5, 3.5]]),
        fan("I", rect(8.2, 2.0, 9.2, 3.0)),  # its corner (8.2, 2) pokes into C
        fan("D", ngon(2.0, 6.0, 1.0, 6)),
        fan("E", ngon(3.6, 6.0, 1.0, 6)),  # hexagons 1.6 apart: they overlap
        meshed("F", L_SHAPE, L_FACES),  # non-convex
        fan("G", rect(7.5, 6.5, 8.5, 7.5)),  # inside F's notch: its bounding box overlaps F, it does not
        fan("H", rect(6.0, 8.0, 7.0, 9.0)),  # shares F's top edge: touching, no overlap
        fan("J", ngon(5.0, 9.0, 0.8, 24)),
    ]
    return Frame(index=0, time=0.0, elements=elements)


test_packing.__test__ = False  # a fixture-like builder, not a test

EXPECTED = {(0, 1), (2, 3), (4, 5)}


def _pairs(result) -> set:
    return {(p["ia"], p["ib"]) for p in result["pairs"]}


def _report(name, found, truth):
    missing, extra = sorted(truth - found), sorted(found - truth)
    print(f"{name}: agreement {agreement(found, truth):.3f}, missed {missing}, extra {extra}")


def test_polygon_truth_is_what_was_built():
    truth = polygon_overlaps(test_packing(), container=CONTAINER)
    assert _pairs(truth) == EXPECTED
    areas = {(p["ia"], p["ib"]): p["area"] for p in truth["pairs"]}
    assert areas[(0, 1)] == pytest.approx(0.5 * 1.8)


def test_mujoco_and_solver_agree_with_polygons():
    frame = test_packing()
    truth = _pairs(polygon_overlaps(frame, container=CONTAINER))
    result = compare_overlaps(frame, container=CONTAINER)
    mj, ours = _pairs(result["mujoco"]), _pairs(result["solver"])
    _report("mujoco", mj, truth)
    _report("solver", ours, truth)
    print("timing ms:", json.dumps(result["timing_ms"]))
    assert agreement(mj, truth) >= 0.95
    assert agreement(ours, truth) >= 0.95
    assert result["truth"]["mujoco_agreement"] >= 0.95 and result["truth"]["solver_agreement"] >= 0.95
    assert result["agreement"] >= 0.95
    assert {(r["ia"], r["ib"]) for r in result["both"]} == truth
    mj_depth = {(p["ia"], p["ib"]): p["depth"] for p in result["mujoco"]["pairs"]}
    solver_depth = {(p["ia"], p["ib"]): p["depth"] for p in result["solver"]["pairs"]}
    # A and B: MuJoCo's deepest prism pair reaches the 0.5 minimum translation distance; the
    # solver's deepest vertex of one square inside the other is 0.2 from the other's outline.
    assert mj_depth[(0, 1)] == pytest.approx(0.5, rel=1e-3)
    assert solver_depth[(0, 1)] == pytest.approx(0.2, abs=1e-4)
    # (8.2, 2) lies 0.2 * sin(atan(2.5 / 1.5)) from C's right edge.
    assert solver_depth[(2, 3)] == pytest.approx(0.2 * math.sin(math.atan2(2.5, 1.5)), abs=1e-4)
    largest = result["largest_depth_difference"]
    assert largest is not None and largest["difference"] == pytest.approx(
        max(abs(mj_depth[k] - solver_depth[k]) for k in truth)
    )
    json.dumps(result, allow_nan=False)


def test_mujoco_collision_matches_forward_and_keeps_bodies_apart():
    frame = test_packing()
    ref = build_spec(frame, container=CONTAINER)
    model = ref.spec.compile()
    assert model.nbody == 1 + len(frame.elements)
    assert model.njnt == len(frame.elements) and all(model.jnt_type == mujoco.mjtJoint.mjJNT_FREE)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    bodies = {tuple(sorted(model.geom_bodyid[g])) for g in data.contact.geom[: data.ncon]}
    assert all(a != b for a, b in bodies)  # no contact inside one element
    assert {(a - 1, b - 1) for a, b in bodies} >= EXPECTED  # body k + 1 is element k here
    assert _pairs(mujoco_overlaps(frame, container=CONTAINER)) == EXPECTED


def test_thin_prisms_underestimate_depth():
    # The measured MuJoCo fact the default height avoids: a prism thinner than the overlap
    # reports its own thickness as the depth.
    frame = test_packing()
    thin = mujoco_overlaps(frame, container=CONTAINER, height=0.05)
    deep = {(p["ia"], p["ib"]): p["depth"] for p in mujoco_overlaps(frame, container=CONTAINER)["pairs"]}
    thin_depth = {(p["ia"], p["ib"]): p["depth"] for p in thin["pairs"]}
    assert thin_depth[(0, 1)] == pytest.approx(0.1, rel=1e-3) and deep[(0, 1)] > 0.4


def test_mjcf_export_reloads(tmp_path):
    frame = test_packing()
    path = export_mjcf(frame, tmp_path / "frame.xml", container=CONTAINER)
    assert os.listdir(tmp_path) == ["frame.xml"]
    model = mujoco.MjModel.from_xml_path(path)
    assert model.nbody == 1 + len(frame.elements)
    prisms = sum(len(e.fill_faces) for e in frame.elements)
    assert model.nmesh == prisms
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    names = [model.body(int(b)).name for b in range(model.nbody)]
    index = {i: int(n.split("_")[0][1:]) for i, n in enumerate(names) if n.startswith("e")}
    found = set()
    for (g1, g2), dist in zip(data.contact.geom[: data.ncon], data.contact.dist[: data.ncon]):
        a, b = index.get(int(model.geom_bodyid[g1])), index.get(int(model.geom_bodyid[g2]))
        if a is not None and b is not None and -dist > 1e-4:
            found.add((min(a, b), max(a, b)))
    assert found == EXPECTED
    with pytest.raises(FileNotFoundError):
        export_mjcf(frame, tmp_path / "missing" / "frame.xml")


def test_slab_is_closed_and_outward():
    tris = slab_triangles(L_SHAPE, 2.0)
    normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    # Divergence theorem: a closed, outward-wound surface encloses volume area(L) * 2h = 5 * 4.
    volume = np.sum(np.einsum("ij,ij->i", tris[:, 0], normals)) / 6.0
    assert volume == pytest.approx(5.0 * 4.0)
    edges = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    keys = {tuple(np.round(np.concatenate(e), 9)) for e in edges}
    reverse = {tuple(np.round(np.concatenate(e[::-1]), 9)) for e in edges}
    assert keys == reverse  # every directed edge has its opposite: watertight, consistently wound


def _crowd(seed=3):
    """37 convex elements on a jittered hexagonal lattice, some grown into their neighbours."""
    rng = np.random.default_rng(seed)
    elements, k = [], 0
    for row in range(7):
        for col in range(6):
            if k == 37:
                break
            cx = 0.8 + col * 1.6 + (0.8 if row % 2 else 0.0) + rng.uniform(-0.1, 0.1)
            cy = 0.8 + row * 1.4 + rng.uniform(-0.1, 0.1)
            r = rng.choice([0.6, 0.75, 0.95])
            sides = int(rng.choice([12, 20, 26, 32, 40]))  # about 26 prisms per element on average
            elements.append(fan(f"el{k}", ngon(cx, cy, r, sides, phase=rng.uniform(0, np.pi))))
            k += 1
    return Frame(index=0, time=0.0, elements=elements)


def test_a_crowded_frame_agrees_and_reports_timings():
    frame = _crowd()
    container = ContainerShape(outer=rect(0.0, 0.0, 10.6, 10.0), holes=[])
    result = compare_overlaps(frame, container=container)
    truth = {tuple(k) for k in ((p["ia"], p["ib"]) for p in result["truth"]["pairs"])}
    mj, ours = _pairs(result["mujoco"]), _pairs(result["solver"])
    _report("mujoco", mj, truth)
    _report("solver", ours, truth)
    t = result["timing_ms"]
    print(
        f"37 elements, {result['mujoco']['prisms']} prisms, {result['solver']['points']} vertices: "
        f"solver {t['solver']:.2f} ms (kernel {t['solver_detect']:.2f} ms), "
        f"MuJoCo {t['mujoco']:.2f} ms (mj_collision {t['mujoco_collision']:.2f} ms)"
    )
    assert len(frame.elements) == 37 and len(truth) >= 10
    assert agreement(mj, truth) >= 0.95
    assert agreement(ours, truth) >= 0.95


def test_holes_filled_for_the_solver_only():
    # A square sitting in a ring's hole: no overlap for the polygons, nor for MuJoCo (whose
    # prisms are the ring's fill triangles); the solver's test sees the hole as filled, as its
    # slices do (a documented limitation, not a bug of this reference).
    outer, inner = rect(1, 1, 7, 7), rect(3, 3, 5, 5)
    ring_faces = [[0, 1, 5], [0, 5, 4], [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]]
    ring = ElementFrame(
        name="ring",
        paths=[],
        silhouette=[outer, inner[::-1]],
        fill_points=np.vstack([outer, inner]),
        fill_faces=np.asarray(ring_faces),
        fill_colors=np.tile(GREY, (8, 1)),
    )
    frame = Frame(index=0, time=0.0, elements=[ring, fan("pip", rect(3.5, 3.5, 4.5, 4.5))])
    assert _pairs(polygon_overlaps(frame, container=CONTAINER)) == set()
    assert _pairs(mujoco_overlaps(frame, container=CONTAINER)) == set()
    ours = solver_overlaps(frame, container=CONTAINER, device="cpu")
    assert _pairs(ours) == {(0, 1)}
    assert ours["pairs"][0]["depth"] == pytest.approx(2.5, abs=1e-4)  # pip's corners lie 2.5 inside the ring's outline
    assert ours["pairs"][0]["vertices"] == 4
