"""The two test lanes: tests/unit (kernels, builders, loaders and exporters on small arrays; `make
test-fast`) and tests/e2e (packs, CLI runs, subprocesses), marked here by folder so that `-m unit`
and `-m e2e` pick a lane. tests/scenes.py (small scenes both lanes share) and the repository root
(for `benchmarks`) are importable from every test."""

import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
for path in (TESTS, TESTS.parent):
    if str(path) not in sys.path:
        sys.path.insert(0, str(path))


def pytest_collection_modifyitems(config, items):
    for item in items:
        lane = Path(item.fspath).resolve().relative_to(TESTS).parts[0]
        if lane in ("unit", "e2e"):
            item.add_marker(getattr(pytest.mark, lane))
