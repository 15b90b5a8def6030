"""benchmarks.experiments.growth_pauses: what holds each element's smallest slice, on hand-made flags."""

from pathlib import Path
from types import SimpleNamespace

import numpy as np

from benchmarks.experiments import growth_pauses
from benchmarks.experiments.collision_parts import COLLISION_SOURCE, variant_source


class _Array:
    """What the function reads of a Warp array: `.numpy()`."""

    def __init__(self, values):
        self.values = np.asarray(values)

    def numpy(self):
        return self.values


def _case(vertex_overlap, probe_overlap, vertex_outside, slice_gap, slice_scale):
    # Three elements of two slices, two vertices a slice; element 2 is guided. One probe between
    # vertices 0 and 2 (element 0's time edge), one between 4 and 6 (element 1's).
    model = SimpleNamespace(
        slice_count=6,
        vertex_count=12,
        vertex_slice=_Array(np.repeat(np.arange(6), 2)),
        slice_element=_Array([0, 0, 1, 1, 2, 2]),
        element_guided=_Array([0, 0, 1]),
        probe_a=_Array([0, 4]),
        probe_b=_Array([2, 6]),
        options=SimpleNamespace(growth_threshold=3.0),
    )
    work = SimpleNamespace(
        vertex_overlap=_Array(vertex_overlap),
        probe_overlap=_Array(probe_overlap),
        vertex_outside=_Array(vertex_outside),
    )
    state = SimpleNamespace(slice_gap=_Array(slice_gap), slice_scale=_Array(slice_scale))
    return growth_pauses.held_by(model, state, work)


def test_each_elements_smallest_slice_is_held_by_its_first_reason():
    held = _case(
        # Element 0's smallest slice (1) has a vertex of its own inside another element; the probe on
        # its time edge lies in one too, so its vertices 0 and 2 carry the probe's flag.
        vertex_overlap=[1, 0, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0],
        probe_overlap=[1, 0],
        vertex_outside=[0] * 12,
        slice_gap=[9.0, 9.0, 9.0, 9.0, 0.0, 0.0],
        slice_scale=[2.0, 1.5, 1.2, 1.8, 0.5, 0.5],
    )
    # Element 0: slice 1's vertex 3 overlaps on its own (vertex 2's flag is the probe's) -> overlap.
    # Element 1: slice 2 (g 1.2) has room and no flag -> free. Element 2 is guided: not counted.
    assert held["held_by"] == {"overlap": 1, "crossing": 0, "outside": 0, "tight": 0, "free": 1}
    assert held["mean_g"] == np.mean([2.0, 1.5, 1.2, 1.8]) and held["min_g"] == 1.2


def test_a_crossing_between_slices_an_outside_vertex_and_no_gap():
    held = _case(
        vertex_overlap=[0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0],  # vertex 2's flag came from its probe
        probe_overlap=[1, 0],
        vertex_outside=[0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0],
        slice_gap=[9.0, 9.0, 9.0, 9.0, 9.0, 9.0],
        slice_scale=[2.0, 1.5, 1.8, 1.2, 1.0, 1.0],
    )
    # Element 0's smallest (slice 1, vertices 2-3) is held only by the probe: crossing. Element 1's
    # (slice 3, vertices 6-7) has vertex 7 outside the container.
    assert held["held_by"] == {"overlap": 0, "crossing": 1, "outside": 1, "tight": 0, "free": 0}
    tight = _case([0] * 12, [0, 0], [0] * 12, [9.0, 2.0, 1.0, 9.0, 9.0, 9.0], [2.0, 1.5, 1.2, 1.8, 1.0, 1.0])
    assert tight["held_by"] == {"overlap": 0, "crossing": 0, "outside": 0, "tight": 2, "free": 0}


def test_the_variant_changes_the_shipped_kernel_once():
    source = Path(COLLISION_SOURCE).read_text()
    for passage in growth_pauses.VARIANTS.values():
        if passage is not None:
            changed = variant_source(source, *passage)
            assert changed != source and passage[0] not in changed
