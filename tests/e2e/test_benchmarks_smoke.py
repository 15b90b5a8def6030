"""A fast smoke run of the benchmark harness on the tiny scene: the tables and JSON carry their fields."""

import json
from pathlib import Path

import pytest

# benchmarks/ is not an installed package; make it importable however pytest was started.
from benchmarks import profile_iteration, scaling, step_threads, table1  # noqa: E402
from benchmarks.scenes import PAPER, ROWS, build_scene, scene_sizes, sizes_table  # noqa: E402


def test_tiny_scene_sizes_and_table():
    sizes = scene_sizes(build_scene("tiny"))
    assert sizes["elements"] == 6 and sizes["slices"] == 8
    assert sizes["vertices"] > 0 and sizes["springs"] > sizes["vertices"] and sizes["triangles"] > 0
    assert "| tiny | 6 |" in sizes_table({"tiny": sizes})
    assert set(PAPER) < set(ROWS)


def test_table1_on_tiny_writes_every_field(tmp_path, capsys):
    out = tmp_path / "t1.json"
    rc = table1.main(
        [
            "--row",
            "tiny",
            "--max-iterations",
            "20",
            "--repeat",
            "1",
            "--json",
            str(out),
            "--quality-times",
            "4",
            "--option",
            "coarseSlices=4",
            "--option",
            "refineIterations=5",
            "--option",
            "refineUntilStalled=1",
        ]
    )
    assert rc == 0
    table = capsys.readouterr().out
    for column in (
        "elements",
        "vertices",
        "springs",
        "triangles",
        "iterations",
        "wall",
        "s/iter",
        "peak RSS",
        "stop",
        "coverage",
        "overlap",
        "containment",
        "device",
        "solver / MuJoCo",
    ):
        assert column in table
    assert "| tiny | cpu |" in table
    data = json.loads(out.read_text())
    row = data["rows"][0]
    for key in (
        "elements",
        "vertices",
        "springs",
        "triangles",
        "iterations",
        "wall_s",
        "s_per_iteration",
        "peak_rss_mib",
        "device",
        "stop_reason",
        "capped",
        "estimated_total_s",
        "quality",
        "runs",
    ):
        assert key in row, key
    assert row["iterations"] == 20 and row["capped"] and row["stop_reason"] == "max-iterations"
    assert row["runs"][0]["coarse_slices"] == 4 and row["runs"][0]["options_set"]["refine_iterations"] == 5
    contacts = row["contacts"]
    assert contacts["frames"] == 4 and contacts["solver_detect_ms"] > 0 and contacts["mujoco_collision_ms"] > 0
    assert contacts["ratio"] == pytest.approx(contacts["solver_detect_ms"] / contacts["mujoco_collision_ms"])
    assert row["peak_rss_mib"] > 10
    assert row["estimated_total_s"] == pytest.approx(row["s_per_iteration"] * row["estimated_iterations"])
    q = row["quality"]
    assert q["times"] == 4
    assert 0.0 < q["coverage_mean"] <= 1.0 and q["overlap_max"] >= 0.0 and 0.0 < q["containment_min"] <= 1.0
    assert data["machine"]["solver_digest"]


def test_profile_iteration_on_tiny():
    result = profile_iteration.profile(build_scene("tiny"), repeat=3, after=2)
    items = {r["item"] for r in result["rows"]}
    assert any("collision" in item for item in items)
    assert "launch overhead (argument packing, all launches)" in items
    assert sum(r["share"] for r in result["rows"]) == pytest.approx(1.0)
    assert "| stage | kernel / operation |" in profile_iteration.markdown(result)


def test_scaling_point_and_fit_on_tiny():
    point = scaling.measure(build_scene("tiny"), iterations=3, warmup=1)
    assert point["vertices"] > 0 and point["median_step_s"] > 0 and point["total_s"] >= point["build_s"]
    fake = [{"vertices": v, "median_step_s": 1e-6 * v**1.5} for v in (1000, 2000, 4000)]
    assert scaling.fit_exponent(fake) == pytest.approx(1.5)


def test_estimate_from_capped_run_and_grown_profile():
    from benchmarks import estimate

    table = {"rows": [{"row": "lion", "vertices": 39000, "s_per_iteration": 0.04, "cpu_s_per_iteration": 0.03}]}
    profiles = {
        "lion": {
            "grown": {
                "row": "lion",
                "step_s": 0.1,
                "start": "grown packing (20000 iterations at 10 slices, stop-distance)",
            }
        }
    }
    [row] = estimate.estimate_rows(table, profiles)
    assert row["iterations"] == 20000
    assert row["estimate_s"] == pytest.approx(2000.0) and row["lower_bound_s"] == pytest.approx(600.0)
    assert "| lion | 39,000 | 20,000" in estimate.markdown([row])


def test_pack_example_writes_the_stage_and_its_figures(tmp_path, capsys):
    from benchmarks import pack_example

    assert pack_example.overrides(["growth_rate=0.1", "slices=8"]) == {"growth_rate": 0.1, "slices": 8}
    assert pack_example.main(["demo", "max_iterations=20", "--reduced", "--out", str(tmp_path)]) == 0
    figures = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert (figures["iterations"], figures["stop"]) == (20, "max-iterations")
    assert 0.0 < figures["coverage"] < 1.0 and figures["crossing_frames"] >= 0
    assert json.loads((tmp_path / "summary.json").read_text()) == figures
    assert (tmp_path / "demo.usda").stat().st_size > 0 and (tmp_path / "demo.png").stat().st_size > 0


def test_pack_example_offset_reaches_every_element_guided_too():
    from apak_scene.examples import example_scenes
    from apak_scene.scene import Element
    from benchmarks import pack_example

    scene = example_scenes(reduced=True)["aquatic"]
    assert scene.guides and {e.offset for e in scene.library} == {Element.offset} != {0.045}
    pack_example.set_offset(scene, 0.045)
    assert {e.offset for e in [*scene.library, *(g.element for g in scene.guides)]} == {0.045}
    with pytest.raises(SystemExit, match="--offset must be >= 0"):
        pack_example.set_offset(scene, float("nan"))


def test_pack_example_guide_scale_multiplies_the_targets_scales():
    import numpy as np

    from apak_scene.examples import example_scenes
    from benchmarks import pack_example

    scene = example_scenes(reduced=True)["aquatic"]
    assert [g.scales for g in scene.guides] == [None, None]
    pack_example.scale_guides(scene, 2.0)
    assert all(np.array_equal(g.scales, np.full(len(g.targets), 2.0)) for g in scene.guides)
    scene.guides[0].scales = np.linspace(1.0, 1.5, len(scene.guides[0].targets))
    pack_example.scale_guides(scene, 0.5)
    np.testing.assert_allclose(scene.guides[0].scales, np.linspace(0.5, 0.75, len(scene.guides[0].targets)))
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(SystemExit, match="--guide-scale must be a positive number"):
            pack_example.scale_guides(scene, bad)


def test_growth_blocks_reports_every_200_iterations(capsys):
    from benchmarks import growth_blocks

    assert growth_blocks.main(["demo", "--slices", "4", "--iterations", "200", "--reduced"]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert line.startswith("iteration 200: g ") and "smallest slice held by" in line and "step median" in line
    assert "guided: g median" in line and "by probes only" in line  # the demo has two guided penguins


def test_growth_blocks_tells_a_probe_only_overlap_from_a_vertex_inside():
    from types import SimpleNamespace

    import numpy as np

    from benchmarks.growth_blocks import probe_only_overlap

    def arrays(**values):
        return SimpleNamespace(**{k: SimpleNamespace(numpy=lambda v=v: np.asarray(v)) for k, v in values.items()})

    # Vertex 0: flagged by the overlapping probe on its time edge to vertex 1, itself outside (gap 2).
    # Vertex 1: the same probe's other end, but inside something itself (gap 0). Vertex 2: flagged
    # with no probe. Vertices 3 and 4: an overlapping probe between them; only 4 is flagged.
    model = arrays(probe_a=[0, 3], probe_b=[1, 4])
    work = arrays(vertex_overlap=[1, 1, 1, 0, 1], probe_overlap=[1, 1], vertex_gap=[2.0, 0.0, 0.5, 1.0, 1.0])
    assert probe_only_overlap(model, work).tolist() == [True, False, False, False, True]


def test_slice_drift_times_the_limit_only_where_it_is_on(tmp_path):
    from benchmarks import slice_drift

    out = tmp_path / "drift.json"
    assert (
        slice_drift.main(["--slices", "4", "--iterations", "2", "--rounds", "1", "--warm", "1", "--json", str(out)])
        == 0
    )
    figures = json.loads(out.read_text())["figures"]
    assert set(figures) == {"off", "10"}
    # The limit is timed inside the step, so it is a part of it.
    assert all(0.0 <= f["drift limit"] <= f["step"] for f in figures.values())


def test_checkpoint_steps_gives_one_state_for_every_thread_count(tmp_path, capsys):
    from apak.api import load, with_options
    from benchmarks import checkpoint_steps
    from solver.run.loop import pack

    demo = str(Path(__file__).resolve().parents[2] / "examples" / "demo.usda")
    checkpoint = str(tmp_path / "demo.npz")
    pack(with_options(load(demo), max_iterations=20), checkpoint=checkpoint, threads=1)
    out = tmp_path / "steps.json"
    assert checkpoint_steps.main([checkpoint, demo, "--steps", "2", "--rounds", "1", "--json", str(out)]) == 0
    assert "(the same)" in capsys.readouterr().out
    data = json.loads(out.read_text())
    assert [r["threads"] for r in data["runs"]] == [1, 2] and len(data["digests"]) == 1
    assert data["collision"]["boundary_vertices"] > 0 and data["collision"]["us_per_vertex"] > 0


def test_stage_write_writes_the_same_stage_every_time(tmp_path, capsys):
    from benchmarks import stage_write
    from exporters.usd_stage import read_packed_stage

    demo = str(Path(__file__).resolve().parents[2] / "examples" / "demo.usda")
    out = tmp_path / "write.json"
    assert (
        stage_write.main([demo, "--iterations", "2", "--repeat", "2", "--out", str(tmp_path), "--json", str(out)]) == 0
    )
    data = json.loads(out.read_text())
    assert len(data["sha256"]) == 2 and data["sha256"][0] == data["sha256"][1]
    assert data["bytes"] == (tmp_path / "stage.usda").stat().st_size
    _, frames, _ = read_packed_stage(tmp_path / "stage.usda")
    assert len(frames) == data["frames"] > 1 and len(frames[0].elements) == data["elements"]
    assert "sha256" in capsys.readouterr().out


def test_stage_digest_leaves_out_only_the_wall_time(tmp_path):
    from benchmarks.user_pack import stage_digest

    a, b, c = (tmp_path / n for n in ("a.usda", "b.usda", "c.usda"))
    a.write_text('#usda 1.0\n    "wallTimeSeconds": 12.5,\n    double x = 1\n')
    b.write_text('#usda 1.0\n    "wallTimeSeconds": 99.0,\n    double x = 1\n')
    c.write_text('#usda 1.0\n    "wallTimeSeconds": 12.5,\n    double x = 2\n')
    assert stage_digest(str(a)) == stage_digest(str(b)) != stage_digest(str(c))


def test_user_pack_on_tiny_runs_each_thread_count_and_compares_the_stages(tmp_path, capsys):
    from dataclasses import replace

    from apak_scene.author import write_scene
    from benchmarks import user_pack

    scene = build_scene("tiny")
    scene = replace(scene, options=replace(scene.options, max_iterations=20, coarse_slices=0))
    write_scene(scene, str(tmp_path / "tiny.usda"))
    out = tmp_path / "runs.json"
    assert user_pack.main([str(tmp_path / "tiny.usda"), "--threads", "1,2", "--json", str(out)]) == 0
    assert "every run wrote the same packed stage" in capsys.readouterr().out
    data = json.loads(out.read_text())
    assert [r["threads"] for r in data["runs"]] == [1, 2] and data["same_stage"]
    assert [r["threads"] for r in data["medians"]] == [1, 2] and data["medians"][0]["speed"] == 1.0
    assert all(r["peak_rss_mib"] > 10 and r["wall_s"] > 0 for r in data["runs"])


def test_collision_stats_counts_no_search_for_a_probe_its_end_vertex_clears():
    import numpy as np

    from benchmarks.collision_stats import collision_counts, probe_skips
    from solver.model_build import build_model
    from solver.run.step import Solver

    scene = build_scene("tiny")
    model, state, _ = build_model(scene, device="cpu")
    solver = Solver(model)
    for _ in range(5):
        solver.step(state, scene.options.timestep)
    counts = collision_counts(model, state, solver.work)
    skips = probe_skips(model, state, solver.work)
    assert 0.0 < skips.mean() < 1.0  # at the start most probes lie in clear space, not all
    assert counts["probes"]["clear_radius_skips"] == pytest.approx(float(skips.mean()))
    # The searched probes walk their 27 cells; the skipped ones none, so the mean is that share of 27.
    cells = counts["probes"]["cells"]["mean"]
    assert cells <= 27.0 * (1.0 - skips.mean()) + 1e-9
    assert cells > 0.0 and np.isfinite(cells)


def test_step_threads_on_tiny_is_bit_identical_and_writes_its_medians(tmp_path, capsys):
    out = tmp_path / "steps.json"
    argv = ["--row", "tiny", "--grown-from-slices", "0", "--warm-up", "5", "--steps", "3", "--rounds", "2"]
    assert step_threads.main([*argv, "--threads", "1,2", "--stages", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["bit_identical"] is True and data["vertices"] > 0
    for run in data["runs"]:  # the stages are inside the step, and the collision pass is one of them
        assert "eval_collision_forces" in run["stages_ms"] and 0.0 < sum(run["stages_ms"].values()) < run["wall_ms"]
    assert [(r["round"], r["threads"]) for r in data["runs"]] == [(0, 1), (0, 2), (1, 1), (1, 2)]
    assert data["medians"]["1"]["speedup_wall"] == 1.0 and data["medians"]["2"]["wall_ms"] > 0.0
    printed = capsys.readouterr().out
    assert "the same positions at every count: True" in printed and "| eval_collision_forces |" in printed


def test_collision_parts_variants_each_change_one_passage_of_the_shipped_kernel():
    from benchmarks.experiments.collision_parts import COLLISION_SOURCE, VARIANTS, variant_source

    source = Path(COLLISION_SOURCE).read_text()
    for _left_out, shipped, replacement in VARIANTS.values():
        changed = variant_source(source, shipped, replacement)
        assert changed != source and changed.count(replacement) == 1 and shipped not in changed
    with pytest.raises(SystemExit, match="not there once"):
        variant_source(source, "no such passage in the kernel", "x")
