"""Replayed launches (solver.kernels.launch): a kept recording never gives a stale result. Each launch
below changes one argument, array or number, and its output is checked against values derived
by hand; the recordings made are counted, so that the checks are of replays."""

from __future__ import annotations

import gc
import weakref

import numpy as np
import pytest
import warp as wp

from solver.kernels import launch as launch_module
from solver.kernels.launch import Launcher

N = 6  # indices of every launch; split in two and three parts by the pooled launchers


@wp.kernel
def affine_kernel(
    offset: int, x: wp.array(dtype=wp.float32), scale: float, shift: wp.vec2, count: int, y: wp.array(dtype=wp.float32)
):
    i = wp.tid() + offset
    y[i] = x[i] * scale + shift[0] + float(count)


@wp.kernel
def fill_kernel(offset: int, value: float, y: wp.array(dtype=wp.float32)):
    y[wp.tid() + offset] = value


@wp.struct
class Pair:
    a: wp.array(dtype=wp.float32)
    b: wp.array(dtype=wp.float32)


@wp.kernel
def pair_sum_kernel(pair: Pair, y: wp.array(dtype=wp.float32)):
    i = wp.tid()
    y[i] = pair.a[i] + pair.b[i]


def cpu(values) -> wp.array:
    return wp.array(np.asarray(values, dtype=np.float32), dtype=wp.float32, device="cpu")


@pytest.fixture
def recordings(monkeypatch):
    """The launches recorded (wp.Launch objects made), by kernel key."""
    made: list[str] = []
    make = wp.Launch.__init__

    def counted(self, kernel, *args, **kwargs):
        made.append(kernel.key)
        make(self, kernel, *args, **kwargs)

    monkeypatch.setattr(wp.Launch, "__init__", counted)
    return made


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_a_replay_sees_every_changed_argument(threads, recordings):
    parts = min(threads, N)
    x, y = cpu([0, 1, 2, 3, 4, 5]), cpu(np.zeros(N))
    with Launcher(threads) as launcher:

        def run(x, scale, shift, count, y=y):
            launcher.launch(affine_kernel, N, [x, scale, shift, count], [y], "cpu", min_split_dim=2)
            return y.numpy()

        assert run(x, 2.0, wp.vec2(1.0, 0.0), 0).tolist() == [1, 3, 5, 7, 9, 11]
        assert len(recordings) == parts
        assert run(x, 3.0, wp.vec2(1.0, 0.0), 0).tolist() == [1, 4, 7, 10, 13, 16]  # a new scale
        assert run(x, 3.0, wp.vec2(-2.0, 7.0), 0).tolist() == [-2, 1, 4, 7, 10, 13]  # a new vector
        assert run(x, 3.0, (0.5, 0.0), 4).tolist() == [4.5, 7.5, 10.5, 13.5, 16.5, 19.5]  # a tuple, a count
        assert run(x, np.float32(0.5), (0.0, 0.0), 0).tolist() == [0, 0.5, 1, 1.5, 2, 2.5]  # a numpy scalar
        shift = wp.vec2(1.0, 0.0)
        run(x, 1.0, shift, 0)
        shift[0] = 10.0  # the same vector, changed in place
        assert run(x, 1.0, shift, 0).tolist() == [10, 11, 12, 13, 14, 15]
        assert len(recordings) == parts  # all of these were replays

        other = cpu([5, 4, 3, 2, 1, 0])  # another input array: recorded anew
        assert run(other, 1.0, wp.vec2(0.0, 0.0), 0).tolist() == [5, 4, 3, 2, 1, 0]
        assert len(recordings) == 2 * parts
        z = cpu(np.zeros(N))  # another output array
        assert run(x, 1.0, wp.vec2(0.0, 0.0), 0, y=z).tolist() == [0, 1, 2, 3, 4, 5]
        assert y.numpy().tolist() == [5, 4, 3, 2, 1, 0]  # the earlier output is untouched

        del other
        gc.collect()
        renewed = cpu([9, 9, 9, 9, 9, 9])  # a new array, perhaps where the freed one was
        assert run(renewed, 1.0, wp.vec2(0.0, 0.0), 0).tolist() == [9] * N


@pytest.mark.parametrize("threads", [1, 2])
def test_a_replay_keeps_the_sign_of_zero(threads):
    """-0.0 == 0.0 in Python, but not in the bits a kernel writes."""
    y = cpu(np.zeros(N))
    with Launcher(threads) as launcher:
        for value in (0.0, -0.0, 0.0, -0.0):
            launcher.launch(fill_kernel, N, [value], [y], "cpu", min_split_dim=2)
            assert (np.signbit(y.numpy()) == np.signbit(value)).all() and not y.numpy().any()


def test_a_whole_launch_replays_with_a_struct_changed_in_place(recordings):
    y = cpu(np.zeros(3))
    pair = Pair()
    pair.a, pair.b = cpu([1, 2, 3]), cpu([10, 20, 30])
    with Launcher(2) as launcher:
        launcher.launch_whole(pair_sum_kernel, 3, [pair], [y], "cpu")
        assert y.numpy().tolist() == [11, 22, 33]
        pair.b = cpu([100, 200, 300])  # the same struct, holding another array
        launcher.launch_whole(pair_sum_kernel, 3, [pair], [y], "cpu")
        assert y.numpy().tolist() == [101, 202, 303]
        fresh = Pair()
        fresh.a, fresh.b = pair.b, pair.b
        launcher.launch_whole(pair_sum_kernel, 3, [fresh], [y], "cpu")
        assert y.numpy().tolist() == [200, 400, 600]
    assert recordings == ["pair_sum_kernel"]


def test_recordings_are_bounded_and_let_their_arrays_go(monkeypatch):
    monkeypatch.setattr(launch_module, "RECORDINGS_KEPT", 4)
    y = cpu(np.zeros(N))
    with Launcher(1) as launcher:
        first = cpu(np.ones(N))
        gone = weakref.ref(first)
        launcher.launch(affine_kernel, N, [first, 1.0, wp.vec2(0.0, 0.0), 0], [y], "cpu")
        del first
        gc.collect()
        assert gone() is not None  # kept alive by its recording: its id() cannot be taken
        for k in range(5):
            launcher.launch(affine_kernel, N, [cpu(np.full(N, k)), 1.0, wp.vec2(0.0, 0.0), 0], [y], "cpu")
            assert y.numpy().tolist() == [k] * N
        gc.collect()
        assert gone() is None  # its recording was the least recently used, dropped
        kept = cpu(np.ones(N))
        launcher.launch(affine_kernel, N, [kept, 1.0, wp.vec2(0.0, 0.0), 0], [y], "cpu")
        held = weakref.ref(kept)
        del kept
    gc.collect()
    assert held() is None  # closing the launcher drops every recording
