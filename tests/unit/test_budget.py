"""Memory estimates refuse scenes that cannot fit, before anything is allocated."""

import pytest
from scenes import small_scene

from solver.elements.budget import BudgetError, check_budget, estimate_bytes
from solver.model_build import layout_scene


def test_estimate_grows_with_slices_and_frames():
    base = estimate_bytes(small_scene(slices=16, frames=24), 8)
    assert estimate_bytes(small_scene(slices=32, frames=24), 8) > base
    assert estimate_bytes(small_scene(slices=16, frames=48), 8) > base


def test_huge_slice_count_is_refused_with_an_estimate():
    scene = small_scene(slices=9000, frames=100000, count=2000)
    with pytest.raises(BudgetError, match=r"would need about [0-9.]+ GiB"):
        layout_scene(scene)


def test_small_scene_fits():
    check_budget(small_scene(), 8, available=1 << 30)
