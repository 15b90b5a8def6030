"""`apak sweep` (apak.sweep): parsing --set and --seeds, and sweeps on a local Ray cluster."""

from __future__ import annotations

import csv
import json
import os
import re
import time

import pytest
from scenes import small_scene

from apak.sweep import (
    DONE,
    TAIL_COLUMNS,
    check_overrides,
    parse_seeds,
    parse_set,
    run_sweep,
    run_variant,
    variants,
)
from apak_scene.author import write_scene
from apak_scene.errors import SceneError


def _processes() -> dict[int, tuple[int, str]]:
    """pid -> (parent pid, command line) of this user's processes."""
    out = {}
    me = os.getuid()
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            if os.stat(f"/proc/{entry}").st_uid != me:
                continue
            with open(f"/proc/{entry}/stat") as f:
                ppid = int(f.read().rpartition(")")[2].split()[1])
            with open(f"/proc/{entry}/cmdline", "rb") as f:
                cmd = f.read().replace(b"\0", b" ").decode(errors="replace")
        except (OSError, ValueError, IndexError):
            continue
        out[int(entry)] = (ppid, cmd)
    return out


def ray_processes() -> set[int]:
    """Ray processes this test process started: its raylet, GCS server and agents (their command
    lines name the session folder, which ends in the starting driver's pid), and their children
    (the workers). Other Ray clusters on the machine (say, another test run) do not count."""
    procs = _processes()
    session = re.compile(rf"/session_[^/ ]*_{os.getpid()}(/| |$)")
    found = {pid for pid, (_, cmd) in procs.items() if pid != os.getpid() and session.search(cmd)}
    grew = True
    while grew:
        more = {pid for pid, (ppid, _) in procs.items() if ppid in found} - found
        found |= more
        grew = bool(more)
    return found


@pytest.fixture
def tiny(tmp_path):
    path = tmp_path / "tiny.usda"
    write_scene(small_scene(count=3, slices=6, frames=6, max_iterations=30), path)
    return str(path)


@pytest.fixture
def no_ray_left():
    """Ray starts and stops within the test: afterwards no Ray process it started is left."""
    import ray

    yield
    assert not ray.is_initialized()
    deadline = time.monotonic() + 15.0
    left = ray_processes()
    while left and time.monotonic() < deadline:
        time.sleep(0.25)
        left = ray_processes()
    assert not left, f"Ray processes left running: {sorted(left)}"


def read_table(out) -> list[dict]:
    with open(os.path.join(out, "summary.csv"), newline="") as f:
        return list(csv.DictReader(f))


# --------------------------------------------------------------------------------------------
# parsing (no Ray)


def test_parse_set_maps_attribute_names_to_option_fields():
    assert parse_set("kTime=0.002,0.00002") == ("k_time", [0.002, 2e-05])
    assert parse_set("slices=6,8") == ("slices", [6, 8])
    assert parse_set("elementCount=3") == ("element_count", [3])
    assert parse_set("apak:option:growthRate=0.1,0.2,0.1") == ("growth_rate", [0.1, 0.2])
    assert parse_set("loop=true,off") == ("loop", [True, False])
    assert parse_set("device=cpu") == ("device", ["cpu"])


@pytest.mark.parametrize(
    "text", ["ktime=1", "kTime", "kTime=", "kTime=abc", "slices=1.5", "loop=maybe", "kTime=nan", "k_time=0.1"]
)
def test_parse_set_rejects_unknown_names_and_bad_values(text):
    with pytest.raises(SceneError) as err:
        parse_set(text)
    assert "\n" not in str(err.value)


def test_parse_seeds():
    assert parse_seeds("0..3") == [0, 1, 2, 3]
    assert parse_seeds("5") == [5]
    assert parse_seeds("2,0,2") == [2, 0]
    for bad in ("3..1", "a..b", "-1", ""):
        with pytest.raises(SceneError):
            parse_seeds(bad)


def test_variants_cross_product_and_names():
    vs = variants([parse_set("kTime=0.002,0.00002"), "initialScale=0.07"], parse_seeds("0..1"))
    assert [v["name"] for v in vs] == [
        "kTime=0.002_initialScale=0.07_seed=0",
        "kTime=0.002_initialScale=0.07_seed=1",
        "kTime=2e-05_initialScale=0.07_seed=0",
        "kTime=2e-05_initialScale=0.07_seed=1",
    ]
    assert vs[3]["overrides"] == {"k_time": 2e-05, "initial_scale": 0.07, "seed": 1}
    assert vs[3]["values"] == {"kTime": 2e-05, "initialScale": 0.07}
    assert variants([], None)[0]["name"] == "default"
    assert variants(["device=cuda:0"], None)[0]["name"] == "device=cuda-0"
    with pytest.raises(SceneError):
        variants(["seed=1,2"], [0])
    with pytest.raises(SceneError):
        variants(["kTime=0.1", "kTime=0.2"], None)


def test_bad_values_and_scenes_fail_before_ray_starts(tiny, tmp_path):
    import ray

    check_overrides(tiny, {"k_time": 0.01, "seed": 3})
    with pytest.raises(SceneError, match="apak:option:slices"):
        run_sweep(tiny, ["slices=6,0"], None, tmp_path / "out", workers=2, progress=False)
    bad = tmp_path / "bad.usda"
    bad.write_text('#usda 1.0\ndef Xform "Scene" {}\n')
    with pytest.raises(SceneError):
        run_sweep(str(bad), ["kTime=0.1"], None, tmp_path / "out2", workers=2, progress=False)
    assert not ray.is_initialized()
    assert not (tmp_path / "out2").exists()


# --------------------------------------------------------------------------------------------
# sweeps on a local Ray cluster


def test_failed_variant_is_reported_and_the_others_finish(tiny, tmp_path, no_ray_left):
    out = tmp_path / "sweep"
    # initialScale=5.0 passes the option checks but cannot be placed: the pack raises.
    rows = run_sweep(tiny, ["initialScale=0.07,5.0"], "0..1", out, workers=2, progress=False)
    by_name = {r["variant"]: r for r in rows}
    assert [r["status"] for r in rows] == ["done", "done", "failed", "failed"]
    failed = by_name["initialScale=5.0_seed=0"]
    assert "PlacementError" in failed["error"] and "initial scale 5.0" in failed["error"]
    assert "retry" in failed["error"] and failed["attempts"] == 2
    table = {t["variant"]: t for t in read_table(out)}
    assert table["initialScale=5.0_seed=1"]["status"] == "failed"
    assert "PlacementError" in table["initialScale=5.0_seed=1"]["error"]
    assert table["initialScale=5.0_seed=1"]["coverage"] == ""
    assert table["initialScale=0.07_seed=1"]["status"] == "done"
    assert not (out / "initialScale=5.0_seed=0" / DONE).exists()
    assert (out / "initialScale=5.0_seed=0" / "error.json").is_file()
    assert (out / "initialScale=0.07_seed=0" / DONE).is_file()


def test_rerun_skips_completed_variants_and_the_table_holds_every_variant(tiny, tmp_path, no_ray_left, capsys):
    # One test for both, since every sweep starts Ray: the widened rerun writes the four-variant table.
    out = tmp_path / "sweep"
    first = run_sweep(tiny, ["kTime=0.002"], "0..1", out, workers=2, progress=False)
    assert [r["status"] for r in first] == ["done", "done"]
    stamps = {r["variant"]: os.stat(out / r["variant"] / DONE).st_mtime_ns for r in first}
    before = {t["variant"]: t for t in read_table(out)}

    # Everything done: nothing runs (Ray is not even started).
    again = run_sweep(tiny, ["kTime=0.002"], "0..1", out, workers=2, progress=False)
    assert again == first

    # Widened: only the new variants run; the finished ones keep their files and rows.
    wider = run_sweep(tiny, [parse_set("kTime=0.002,0.00002")], parse_seeds("0..1"), out, workers=2)
    assert [r["status"] for r in wider] == ["done"] * 4
    for name, stamp in stamps.items():
        assert os.stat(out / name / DONE).st_mtime_ns == stamp
    after = {t["variant"]: t for t in read_table(out)}
    for name, row in before.items():
        assert after[name] == row
    assert {r["variant"]: r for r in wider}["kTime=0.002_seed=0"] == first[0]

    table = read_table(out)
    assert list(table[0]) == ["variant", "kTime"] + list(TAIL_COLUMNS)
    assert [t["variant"] for t in table] == [
        "kTime=0.002_seed=0",
        "kTime=0.002_seed=1",
        "kTime=2e-05_seed=0",
        "kTime=2e-05_seed=1",
    ]
    assert [t["seed"] for t in table] == ["0", "1", "0", "1"]
    assert [t["kTime"] for t in table] == ["0.002", "0.002", "2e-05", "2e-05"]
    for t in table:
        assert t["status"] == "done" and t["error"] == ""
        assert 0.0 < float(t["coverage"]) < 1.0
        assert float(t["overlap"]) >= 0.0 and float(t["containment"]) >= 0.0
        assert t["temporal"] != ""
        assert t["iterations"] == "30" and t["stop_reason"] == "max-iterations"
        assert float(t["run_time_s"]) > 0.0
        folder = out / t["variant"]
        for name in ("packed.usda", "check.json", "thumbnail.png", DONE):
            assert (folder / name).is_file(), name
    md = (out / "summary.md").read_text().splitlines()
    assert md[0].startswith("| variant | kTime | seed | coverage |") and len(md) == 2 + 4
    done = json.loads((out / "kTime=2e-05_seed=1" / DONE).read_text())
    assert done["overrides"] == {"k_time": 2e-05, "seed": 1} and done["seed"] == 1
    # seeds give different packings; the progress line went to stderr
    assert table[0]["coverage"] != table[1]["coverage"]
    err = capsys.readouterr().err
    assert "sweep: 4/4 finished, 0 failed" in err


def test_run_variant_in_process_measures_its_packed_stage(tiny, tmp_path):
    from apak.sweep import summary_metrics
    from exporters.metrics import check_packed_stage

    folder = tmp_path / "kTime=0.01_seed=2"
    row = run_variant(tiny, {"k_time": 0.01, "seed": 2}, folder)
    assert row["status"] == "done" and row["seed"] == 2 and row["values"] == {"kTime": 0.01}
    assert json.loads((folder / DONE).read_text()) == row
    for name in ("packed.usda", "check.json", "thumbnail.png"):
        assert os.stat(folder / name).st_mtime_ns <= os.stat(folder / DONE).st_mtime_ns
    # The row's figures are `apak check`'s of the variant's own packed stage, measured afresh here.
    again = summary_metrics(check_packed_stage(str(folder / "packed.usda")))
    assert set(again) == {"coverage", "overlap", "containment", "temporal"}
    assert all(v is not None and v >= 0.0 for v in again.values())
    for col, value in again.items():
        assert row[col] == pytest.approx(value, rel=1e-9, abs=1e-12)
