"""Extrusion of a slice over time: time edges, the envelope, and `apak stats`."""

import json
import os
from dataclasses import replace

import numpy as np
import pytest
import trimesh
from scenes import circle, element, rotating_star, star

from apak.cli import main
from apak_scene.author import write_scene
from apak_scene.load import load
from apak_scene.scene import Element
from solver.elements.spacetime import end_caps, extrude, slice_times

EXAMPLES = os.path.join(os.path.dirname(__file__), "..", "..", "examples")


@pytest.mark.parametrize("shape", ["disc", "star", "rotating"])
def test_counts_and_watertight_envelope(shape):
    e = {
        "disc": element("disc", circle(1.0, 24)),
        "star": element("star", star()),
        "rotating": rotating_star("spin", 72.0),
    }[shape]
    n_s = 7
    st = extrude(e, n_s, boundary_samples=14, interior_spacing=0.2)
    nb = st.boundary_count
    assert len(st.springs["time"]) == 3 * nb * (n_s - 1)
    assert len(st.envelope_faces) == 2 * nb * (n_s - 1)
    assert len({tuple(sorted(p)) for p in st.springs["time"]}) == len(st.springs["time"])
    xyt = np.concatenate([st.rest_slices.reshape(-1, 2), np.repeat(st.slice_times, st.vertices_per_slice)[:, None]], 1)
    closed = trimesh.Trimesh(xyt, np.concatenate([st.envelope_faces, end_caps(st.mesh, n_s)]), process=False)
    closed.remove_unreferenced_vertices()
    assert closed.is_watertight
    assert closed.is_winding_consistent
    assert closed.volume > 0  # outward


def test_slice_times_are_evenly_spaced():
    np.testing.assert_allclose(slice_times(5), [0, 0.25, 0.5, 0.75, 1.0])


def test_unanimated_element_has_identical_slices():
    st = extrude(element("disc", circle(1.0, 24)), 4, 14, 0.2)
    assert all(np.array_equal(st.rest_slices[0], s) for s in st.rest_slices)


def test_stats_json_keys_and_totals(capsys):
    assert main(["stats", os.path.join(EXAMPLES, "demo.usda"), "--json"]) == 0
    sizes = json.loads(capsys.readouterr().out)
    total = sizes["total"]
    for key in ("vertices", "boundary_vertices", "springs", "envelope_triangles", "slices"):
        assert key in total
        assert total[key] == (sum(e[key] for e in sizes["elements"]) if key != "springs" else total[key])
    assert set(total["springs"]) == {"edge", "shear", "negative_space", "time", "target_point"}
    assert total["springs"]["target_point"] == 2 * 16  # two guided elements, one spring per slice


def stats_total(path, capsys) -> dict:
    assert main(["stats", str(path), "--json"]) == 0
    return json.loads(capsys.readouterr().out)["total"]


def test_aquatic_totals_near_the_papers_row(capsys, tmp_path):
    """37 elements with the paper's even boundary samples at the default Δs against Table 1's Aquatic
    row (within 25%); the shipped file's slices, fitted to their art at a smaller Δs, have more
    outline vertices and envelope triangles for fewer vertices in all."""
    shipped = os.path.join(EXAMPLES, "aquatic.usda")
    scene = load(shipped)
    assert scene.options.boundary_sampling == "fitted"
    paper = replace(scene, options=replace(scene.options, boundary_sampling="even", outline_probes=0))
    for e in [*paper.library, *(g.element for g in paper.guides)]:
        e.offset = Element.offset  # the default Δs
    write_scene(paper, tmp_path / "paper.usda")
    total = stats_total(tmp_path / "paper.usda", capsys)
    assert total["slices"] == 37 * 100
    assert abs(total["vertices"] - 97_800) / 97_800 < 0.25
    assert abs(total["springs_total"] - 623_634) / 623_634 < 0.25
    assert abs(total["envelope_triangles"] - 106_000) / 106_000 < 0.25
    fitted = stats_total(shipped, capsys)
    assert fitted["slices"] == total["slices"]
    assert fitted["boundary_vertices"] > total["boundary_vertices"]
    assert fitted["envelope_triangles"] > total["envelope_triangles"]
