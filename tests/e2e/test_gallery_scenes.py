"""The gallery of example scenes (the paper's Figs. 1, 11-17): every file in examples/ loads, validates
and is what make_examples.py writes; each scene has the features its figure is about; each has a
reduced-resolution variant for packing in tests.

The packing tests of the gallery live elsewhere; these need no solver.
"""

from __future__ import annotations

import glob
import importlib.util
import os
from dataclasses import fields

import numpy as np
import pytest
from shapely.affinity import scale as shapely_scale
from shapely.geometry import Polygon

from apak.cli import main as cli_main
from apak_scene import Options, SceneBuilder, artwork, load, write_scene
from apak_scene.author import validate_scene
from apak_scene.examples import IMPORTED_EXAMPLES, REDUCED, USES_LIBRARY, example_scenes

EXAMPLES = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "examples")
FILES = sorted(glob.glob(os.path.join(EXAMPLES, "*.usda")))
NAMES = sorted(example_scenes())
# Scenes an importer writes are loaded and validated with the rest (tests/e2e/test_lottie_import_pack.py
# packs lottie_icons).
IMPORTED = IMPORTED_EXAMPLES
F32 = dict(rtol=1e-6, atol=1e-4)


def _make_examples():
    spec = importlib.util.spec_from_file_location("make_examples", os.path.join(EXAMPLES, "make_examples.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _region(container) -> Polygon:
    return Polygon(container.outer, container.holes)


def _mirror_error(container, axis: str) -> float:
    region = _region(container)
    lo, hi = container.outer.min(axis=0), container.outer.max(axis=0)
    c = (lo + hi) / 2
    fx, fy = (-1.0, 1.0) if axis == "x" else (1.0, -1.0)
    mirrored = shapely_scale(region, xfact=fx, yfact=fy, origin=(float(c[0]), float(c[1])))
    return region.symmetric_difference(mirrored).area / region.area


# --------------------------------------------------------------------------- the files


def test_every_example_has_a_file_and_every_file_an_example():
    assert sorted(os.path.splitext(os.path.basename(f))[0] for f in FILES) == sorted([*NAMES, *IMPORTED])
    assert {
        "aquatic",
        "snake_bird",
        "heart_stars",
        "demo",
        "penguins_giraffes",
        "lion_mane",
        "time_springs_low",
        "blender",
    } <= set(NAMES)


@pytest.mark.parametrize("path", FILES, ids=[os.path.basename(f) for f in FILES])
def test_example_file_loads_and_validates(path, capsys):
    scene = load(path)
    assert scene.library, "every example draws unguided elements from a library"
    assert cli_main(["validate", path]) == 0
    out = capsys.readouterr().out
    assert "ok" in out and os.path.basename(path) in out


def test_library_file_loads():
    from pxr import Usd

    stage = Usd.Stage.Open(os.path.join(EXAMPLES, "library", "animals.usda"))
    names = [p.GetName() for p in stage.GetPrimAtPath("/Library").GetChildren()]
    assert {"penguin_giraffe", "mane_lock", "beam", "circle", "fish"} <= set(names)


def test_files_are_what_make_examples_writes(tmp_path):
    written = _make_examples().main(str(tmp_path))
    rel = sorted(os.path.relpath(p, tmp_path) for p in written)
    assert rel == sorted([os.path.join("library", "animals.usda")] + [f"{n}.usda" for n in NAMES])
    for r in rel:
        with open(os.path.join(EXAMPLES, r), encoding="utf-8") as a, open(tmp_path / r, encoding="utf-8") as b:
            assert a.read() == b.read(), f"examples/{r} is stale: run python examples/make_examples.py"


@pytest.mark.parametrize("name", NAMES)
def test_file_matches_the_in_memory_scene(name):
    loaded = load(os.path.join(EXAMPLES, f"{name}.usda"))
    scene = example_scenes()[name]
    assert loaded.options == scene.options
    assert loaded.container.orientation_field == scene.container.orientation_field
    np.testing.assert_allclose(loaded.container.outer, scene.container.outer, **F32)
    assert [e.name for e in loaded.library] == [e.name for e in scene.library]
    assert [g.name for g in loaded.guides] == [g.name for g in scene.guides]
    for a, b in zip(
        loaded.library + [g.element for g in loaded.guides], scene.library + [g.element for g in scene.guides]
    ):
        for f in ("orientation", "preferred_angle", "torsion", "weight", "offset"):
            assert getattr(a, f) == getattr(b, f), (a.name, f)


# --------------------------------------------------------------------------- what each scene is about


@pytest.mark.parametrize("name", NAMES)
def test_house_options(name):
    o = example_scenes()[name].options
    assert o.k_boundary == 40.0
    if name in ("aquatic", "snake_bird", "time_springs_low"):
        assert o.element_count == 35
    elif name == "demo":
        assert o.element_count == 10
    elif name == "animals":
        assert o.element_count == 32  # with the two guided Pac-Man fish, Table 1's 34 elements
    elif name == "animals_static":
        assert o.element_count == 34
    else:
        assert 12 <= o.element_count <= 30, o.element_count


def test_time_springs_low_is_aquatic_with_weak_time_springs():
    s = example_scenes()
    low, aq = s["time_springs_low"], s["aquatic"]
    assert low.options.k_time == pytest.approx(0.01 * Options().k_time)
    assert aq.options.k_time == Options().k_time
    # Slices that loosely tied jump farther between slices: more probes keep their tubes apart.
    assert (low.options.time_probes, aq.options.time_probes) == (3, Options().time_probes)
    for f in fields(Options):
        if f.name not in ("k_time", "time_probes"):
            assert getattr(low.options, f.name) == getattr(aq.options, f.name), f.name
    assert [e.name for e in low.library] == [e.name for e in aq.library]
    assert "time_springs_low" in USES_LIBRARY and "aquatic" in USES_LIBRARY


def test_penguins_giraffes():
    s = example_scenes()["penguins_giraffes"]
    assert s.library and all(e.torsion and e.orientation == "preferred" for e in s.library)
    for e in s.library:
        rot = e.transform.rotate
        assert abs(np.interp(0.5, rot[:, 0], rot[:, 1])) == pytest.approx(180.0)  # upside down: giraffes
        assert abs(rot[-1, 1] - rot[0, 1]) == pytest.approx(360.0)  # and back upright when it loops


def test_lion_mane():
    s = load(os.path.join(EXAMPLES, "lion_mane.usda"))
    assert s.options.mirror == "x"
    assert s.container.orientation_field == "radial"
    assert len(s.container.holes) == 1  # the face
    assert all(e.orientation == "field" and e.torsion for e in s.library)
    assert all(e.is_animated for e in s.library)


def test_lion_container_is_mirror_symmetric():
    for container in (load(os.path.join(EXAMPLES, "lion_mane.usda")).container, artwork.lion_container()):
        assert _mirror_error(container, "x") < 1e-6
        assert _mirror_error(container, "y") > 1e-3  # a head, not a ring: the face sits off the horizontal axis


def test_heart_stars_turn_both_ways_and_pulsate():
    s = example_scenes()["heart_stars"]
    turns = {np.sign(e.transform.rotate[-1, 1]) for e in s.library}
    assert turns == {-1.0, 1.0}
    for e in s.library:
        assert len(e.transform.scale) >= 3 and np.ptp(e.transform.scale[:, 1]) > 0.1, e.name
    # clockwise and counter-clockwise stars breathe out of phase
    at_half = {np.sign(e.transform.rotate[-1, 1]): e.transform.scale[1, 1] > e.transform.scale[0, 1] for e in s.library}
    assert at_half[1.0] != at_half[-1.0]


def test_blender():
    s = example_scenes()["blender"]
    assert len(s.guides) == 1
    g = s.guides[0]
    np.testing.assert_allclose(g.targets[:, :2], 0.0)  # held at the centre of the disc
    rot = g.element.transform.rotate
    assert rot[-1, 1] - rot[0, 1] == pytest.approx(-360.0)  # one clockwise turn
    assert g.scales is not None and np.all(g.scales > 2.0)  # a long beam among small circles
    assert g.element.torsion
    assert [e.name for e in s.library] == ["circle"] and not s.library[0].is_animated
    assert s.options.element_count == 12


# --------------------------------------------------------------------------- reduced variants


@pytest.mark.parametrize("name", NAMES)
def test_reduced_variant(name):
    full, small = example_scenes()[name], example_scenes(reduced=True)[name]
    o = small.options
    static = full.options.slices == 1
    for k, v in REDUCED.items():
        assert getattr(o, k) == (getattr(full.options, k) if static and k in ("slices", "frames") else v), k
    assert (o.boundary_samples, o.growth_rate, o.max_iterations) == (10, 0.2, 1500)
    assert (o.slices, o.frames) == ((1, 1) if static else (8, 16))  # a static packing stays static
    assert o.element_count == max(1, full.options.element_count // 2)
    assert o.coarse_slices == 0  # 8 slices are packed directly
    for f in fields(Options):
        if f.name not in REDUCED and f.name not in ("element_count", "coarse_slices"):
            assert getattr(o, f.name) == getattr(full.options, f.name), f.name
    assert [g.name for g in small.guides] == [g.name for g in full.guides]
    validate_scene(small)  # every check of load
    assert full.options.slices != 8  # the full scene is untouched


def test_reduced_variants_write_and_load(tmp_path):
    for name, scene in example_scenes(reduced=True).items():
        path = tmp_path / f"{name}.usda"
        write_scene(scene, path)
        assert load(path).options == scene.options


# --------------------------------------------------------------------------- orientation grid


def test_orientation_grid_round_trip(tmp_path):
    c = artwork.lion_container()
    lo, hi = c.outer.min(axis=0), c.outer.max(axis=0)
    ys, xs = np.linspace(lo[1], hi[1], 6), np.linspace(lo[0], hi[0], 7)
    gx, gy = np.meshgrid(xs, ys)  # (rows = y, cols = x), row 0 at min y
    grid = np.dstack([gx - 0.5 * (lo[0] + hi[0]), gy - 0.5 * (lo[1] + hi[1])])  # radial, sampled
    grid[np.hypot(grid[..., 0], grid[..., 1]) < 1e-9] = (1.0, 0.0)  # the centre sample needs a direction
    b = SceneBuilder.from_container(c)
    b.set_orientation_field("grid", grid)
    b.add_element(artwork.mane_lock(), orientation="field", torsion=True)
    b.set_options(element_count=8, mirror="x")
    path = tmp_path / "grid.usda"
    b.save(path)
    s = load(path)
    assert s.container.orientation_field == "grid" and s.options.mirror == "x"
    assert s.container.orientation_grid.shape == (6, 7, 2)
    np.testing.assert_allclose(s.container.orientation_grid, grid, rtol=1e-6, atol=1e-3)
    assert s.container.orientation_grid[0, 0, 1] < 0 and s.container.orientation_grid[-1, -1, 0] > 0
    write_scene(s, tmp_path / "again.usda")
    np.testing.assert_allclose(load(tmp_path / "again.usda").container.orientation_grid, s.container.orientation_grid)
