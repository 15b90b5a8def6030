"""benchmarks.experiments.time_budget: its rows of the full packs, its table and its arguments."""

import json

import pytest

from benchmarks.experiments import time_budget


def _capped(name: str, count: int, coverage: float, broken: list[str], bar) -> dict:
    return {
        "scene_name": name,
        "max_iterations": count,
        "wall_s": 184.7,
        "coverage": coverage,
        "broken": broken,
        "full": {"wall_s": 663.5, "iterations": 15650, "coverage": 0.3974, "broken": [], "commit": "5915e23"},
        "bar": bar,
        "commit": "6e777b4f6d0123",
    }


def test_a_row_gives_both_packs_side_by_side():
    table = time_budget.markdown(
        {
            "snake_bird/5000": _capped("snake_bird", 5000, 0.27874, ["crossing"], 0.35489),
            "disc_fish/900": _capped("disc_fish", 900, 0.41, [], None),
        }
    )
    lines = table.splitlines()
    assert lines[-2] == (
        "| disc_fish | 900 | 185 | 0.410 | all kept | 664 | 15,650 | 0.397 | - | 6e777b4f6d |"
    )  # sorted by key, and a scene with no gallery row has no bar
    assert lines[-1] == (
        "| snake_bird | 5,000 | 185 | 0.279 | broken: crossing | 664 | 15,650 | 0.397 | 0.355 | 6e777b4f6d |"
    )


def test_the_full_packs_come_from_the_gallery_and_the_default_set(tmp_path, monkeypatch):
    gallery, defaults = tmp_path / "gallery.json", tmp_path / "defaults.json"
    gallery.write_text(
        json.dumps({"aquatic": {"seconds": 209.0, "iterations": 8050, "coverage": 0.53, "broken": [], "commit": "c1"}})
    )
    defaults.write_text(
        json.dumps(
            {
                "disc_fish/defaults": {
                    "wall_s": 18.0,
                    "iterations": 2200,
                    "coverage": 0.47,
                    "broken": [],
                    "commit": "c2",
                },
                "disc_fish/timestep_0.1": {"wall_s": 15.0, "iterations": 1900, "coverage": 0.52, "broken": []},
            }
        )
    )
    monkeypatch.setattr(time_budget, "GALLERY_JSON", str(gallery))
    monkeypatch.setattr(time_budget, "DEFAULTS_JSON", str(defaults))
    assert time_budget.full_row("aquatic") == {
        "wall_s": 209.0,
        "iterations": 8050,
        "coverage": 0.53,
        "broken": [],
        "commit": "c1",
    }
    assert time_budget.full_row("disc_fish")["iterations"] == 2200  # the defaults row, not a candidate's


def test_a_run_without_its_iterations_is_refused_before_any_pack(capsys):
    with pytest.raises(SystemExit) as exit_info:
        time_budget.main(["snake_bird"])
    assert exit_info.value.code == 2
    assert "expected SCENE=ITERATIONS" in capsys.readouterr().err


def test_an_unknown_scene_is_named_before_any_pack(monkeypatch):
    monkeypatch.setattr(time_budget, "pack_and_check", lambda *a, **k: pytest.fail("packed before checking names"))
    with pytest.raises(SystemExit, match="no_such_scene: neither an example nor a default-set scene"):
        time_budget.main(["demo=10", "no_such_scene=10"])
