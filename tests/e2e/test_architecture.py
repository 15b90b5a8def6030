"""The layers the README promises, checked: one-way imports, modules of a readable size, no
settings changed as a side effect of importing a library module."""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LIBRARY_PACKAGES = ("apak_scene", "solver", "exporters")
MAX_MODULE_LINES = 800


def _modules(packages):
    for package in packages:
        for folder, _, files in os.walk(os.path.join(ROOT, package)):
            for name in files:
                if name.endswith(".py"):
                    yield os.path.join(folder, name)


def test_import_contract_holds():
    """`lint-imports` (import-linter, contract in pyproject.toml): apak -> exporters -> solver -> apak_scene."""
    exe = shutil.which("lint-imports", path=os.path.dirname(sys.executable)) or shutil.which("lint-imports")
    assert exe, "import-linter is part of the test extras: pip install -e '.[test]'"
    done = subprocess.run([exe, "--no-cache"], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    assert "0 broken" in done.stdout


def test_no_library_module_is_oversized():
    long = {
        os.path.relpath(p, ROOT): n
        for p in _modules(LIBRARY_PACKAGES)
        if (n := sum(1 for _ in open(p, encoding="utf-8"))) > MAX_MODULE_LINES
    }
    assert not long


def test_library_modules_leave_warp_settings_to_the_front():
    """No `wp.config.X = ...` at a library module's top level (the front sets Warp's log level)."""
    offenders = []
    for path in _modules(LIBRARY_PACKAGES):
        tree = ast.parse(open(path, encoding="utf-8").read())
        for node in tree.body:
            targets = node.targets if isinstance(node, ast.Assign) else []
            if any(ast.unparse(t).startswith(("wp.config", "warp.config")) for t in targets):
                offenders.append(f"{os.path.relpath(path, ROOT)}:{node.lineno}")
    assert not offenders


def test_the_readme_layout_names_every_package_and_only_what_exists():
    text = open(os.path.join(ROOT, "README.md"), encoding="utf-8").read()
    section = text.split("## Layout", 1)[1].split("\n## ", 1)[0]
    named = [p for row in section.splitlines() if row.startswith("| `") for p in row.split("|")[1].split("`")[1::2]]
    assert named and [p for p in named if not os.path.exists(os.path.join(ROOT, p.rstrip("/")))] == []
    packages = ["apak/", "apak_scene/", "exporters/"] + [
        f"solver/{name}/"
        for name in sorted(os.listdir(os.path.join(ROOT, "solver")))
        if os.path.isfile(os.path.join(ROOT, "solver", name, "__init__.py"))
    ]
    assert [p for p in packages if p not in named] == []
