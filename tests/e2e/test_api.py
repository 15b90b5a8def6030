"""The README's Python API example runs as written, and the API's own checks hold."""

from __future__ import annotations

import os
import re

import pytest

import apak

README = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "README.md")


def readme_example() -> str:
    text = open(README, encoding="utf-8").read()
    found = re.search(r"<!-- api-example[^>]*-->\s*```python\n(.*?)```", text, re.S)
    assert found, "README.md has no marked Python API example"
    return found.group(1)


def test_readme_api_example_runs(tmp_path, monkeypatch, capsys):
    code = readme_example()
    assert len(code.strip().splitlines()) <= 16  # the README promises a short example
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "README.md", "exec"), {})
    for name in ("my_scene.usda", "my_packed.usda", "my_strip.png", "my_loop.gif"):
        assert (tmp_path / name).stat().st_size > 0, name
    assert not list(tmp_path.glob("*.checkpoint.npz"))
    printed = capsys.readouterr().out
    assert re.search(r"coverage 0\.\d{3}, bounds broken: \d", printed)
    # The packed stage holds the packing the API returned: the same frames, read back.
    report = apak.check(tmp_path / "my_packed.usda")
    assert report["frames"] == 24 and report["elements"] == 6


def test_unknown_option_is_refused_by_name():
    with pytest.raises(TypeError, match="unknown option.*slicez"):
        apak.with_options(None, slicez=3)


def test_overrides_are_range_checked_like_a_file(tmp_path):
    scene = apak.SceneBuilder([(0, 0), (100, 0), (100, 100), (0, 100)]).build(validate=False)
    with pytest.raises(apak.SceneError, match="slices"):
        apak.with_options(scene, slices=0)
    assert apak.with_options(scene, slices=12).options.slices == 12
    assert scene.options.slices != 12  # the scene itself is left as it was


def test_check_with_a_malformed_bound_fails_before_reading(tmp_path):
    with pytest.raises(ValueError):
        apak.check(tmp_path / "missing.usda", fail_on="crossing")
