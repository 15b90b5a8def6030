"""Kernel launches split over a persistent pool of CPU threads, and replayed.

Warp runs a CPU kernel as a serial loop over its indices, but calls it through ctypes, which
releases the GIL: N Python threads that each launch a contiguous part of [0, dim) run the parts
at the same time. Warp 1.20's `wp.launch` takes no index offset (its launch bounds are a shape
and nothing else), so a kernel that may be split takes `offset: int` as its first parameter and
reads its index as `wp.tid() + offset`; each part is one launch of dim = the part's length.

Only a kernel whose every index writes nothing but its own output slots, and reads nothing that
another index of the same launch writes, may go through `Launcher.launch`: each index then
computes the same bits whatever the split, so a run is bit-identical for every thread count.
Reductions, scatters and anything with `wp.atomic_*` go through `Launcher.launch_whole`, one
launch each.

On CPU every launch is replayed. `wp.launch` checks and packs each argument into ctypes on every
call, holding the GIL: about 50 us for the collision kernel's 33 parameters, 10 to 30 us for the
others (2-core VM), on the main thread for a whole launch and on a pool thread for every part. A
launch recorded once (`wp.launch(..., record_cmd=True)`, a `wp.Launch`) keeps its packed
parameters and replays in a fifth of that. Recordings are kept by kernel, launch bounds and the
argument arrays; the other arguments (numbers, vectors, structs) are written into the recording
before each replay, so a changed number never replays a stale one. The same kernel code runs on
the same parameter bytes, so a replay gives the bits of a plain launch. On CUDA every launch is a
plain `wp.launch`, whole, as before.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Sequence

import warp as wp

# Recordings kept per launcher, least recently used dropped first: a step makes a few dozen, so
# this holds a few models' worth, and an argument array that changes every call cannot grow it
# without bound.
RECORDINGS_KEPT = 256

# Parameter types Warp packs as `ctype(value)` from a Python bool, int or float, so the recorded
# ctype can be set in place with the same result (float16 and bfloat16 are packed as bit patterns).
_PLAIN_SCALARS = (
    wp.bool,
    wp.int8,
    wp.uint8,
    wp.int16,
    wp.uint16,
    wp.int32,
    wp.uint32,
    wp.int64,
    wp.uint64,
    wp.float32,
    wp.float64,
)
_PYTHON_SCALARS = (bool, int, float)

# Warp's own wp.launch. Where something has wrapped it (benchmarks.profile_iteration times every
# launch through it), every launch goes through the wrapper, whole and not replayed, so it sees each.
_WARP_LAUNCH = wp.launch


class SplitFrom:
    """The least dim at which a launch is split, by how much work each index does. A split costs
    host time (a pool hand-over, and a replay per part holding the GIL), so it pays only where half
    the kernel's work is more than that."""

    LIGHT = 32768  # a few flops per index: integration, one vertex's target or temporal term
    MEDIUM = 2048  # a loop over the container's edges or over a slice's vertices, or trigonometry
    HEAVY = 1024  # a neighbour gather: a probe's collision search, the springs at a vertex
    SEARCH = 256  # a vertex's collision search over the 5x5x5 cells around it


def part_bounds(start: int, stop: int, parts: int) -> list[tuple[int, int]]:
    """[start, stop) cut into `parts` contiguous ranges as equal as integers allow, none empty."""
    parts = max(1, min(parts, stop - start))
    length = stop - start
    cuts = [start + (length * k) // parts for k in range(parts + 1)]
    return [(cuts[k], cuts[k + 1]) for k in range(parts) if cuts[k] < cuts[k + 1]]


class _Parameters:
    """Where a kernel's arguments go: `arrays`, the indices into the argument list (inputs, then
    outputs) of its array parameters, which key a recording; `scalars` and `values`, (argument
    index, parameter index) of its plain scalars and of the rest, rewritten before each replay.
    `first` parameters precede the argument list (the offset of a splittable kernel)."""

    def __init__(self, kernel, first: int):
        self.arrays, self.scalars, self.values = [], [], []
        for p, arg in enumerate(kernel.adj.args[first:], start=first):
            if wp.types.is_array(arg.type):
                self.arrays.append(p - first)
            elif arg.type in _PLAIN_SCALARS:
                self.scalars.append((p - first, p))
            else:
                self.values.append((p - first, p))


class Launcher:
    """Launches kernels of a run, on CPU split over `threads` threads of a pool kept for the run,
    and replayed from recordings.

    Use as a context manager (or call `close`) so that the pool's threads end with the run. With
    threads == 1 there is no pool and every launch runs whole on the calling thread."""

    def __init__(self, threads: int = 1):
        if int(threads) < 1:
            raise ValueError(f"threads must be at least 1, not {threads}")
        self.threads = int(threads)
        # The calling thread runs the first part of every split launch itself, so the pool holds
        # one thread fewer than the parts: one hand-over a launch saved, on a path that is mostly
        # hand-overs at 16 slices (benchmarks/results/HISTORY.md, "Threaded CPU launches").
        self._pool = [_Helper(f"apak-launch_{k}") for k in range(self.threads - 1)] if self.threads > 1 else None
        self._parameters: dict[tuple, _Parameters] = {}
        # key -> (launches per thread, the arguments): holding the arguments keeps every array of a
        # key alive while its recording is kept, so no new array can take one of the key's id()s.
        self._recorded: OrderedDict[tuple, tuple[list[list[wp.Launch]], tuple]] = OrderedDict()

    def __enter__(self) -> Launcher:
        return self

    def __exit__(self, *_exc) -> None:
        self.close()

    def close(self) -> None:
        if self._pool is not None:
            for helper in self._pool:
                helper.close()
            self._pool = None
        self.forget()

    def forget(self) -> None:
        """Drop every recording, and with it the arrays it holds (a run's next model uses none)."""
        self._recorded.clear()

    def launch(
        self,
        kernel,
        dim: int,
        inputs: Sequence,
        outputs: Sequence,
        device,
        *,
        min_split_dim: int | None = None,
        segments: Sequence[int] = (),
    ) -> None:
        """Launch `kernel` (first parameter `offset: int`, not in `inputs`) over [0, dim).

        `min_split_dim` (default SplitFrom.LIGHT): the least dim split, by the kernel's work per index.
        `segments`: indices where the work per index changes (the collision kernel's vertices,
        then its cheaper probes); each stretch between them is split on its own, so that every
        thread gets its share of each kind."""
        dim = int(dim)
        if dim <= 0:
            return
        target = wp.get_device(device)
        least = SplitFrom.LIGHT if min_split_dim is None else min_split_dim
        split = self._pool is not None and target.is_cpu and dim >= max(least, 2)
        cuts = (0, *(c for c in segments if 0 < c < dim), dim) if split else (0, dim)
        self._run(kernel, target, cuts, self.threads if split else 1, (*inputs, *outputs), offset=True)

    def launch_whole(self, kernel, dim: int, inputs: Sequence, outputs: Sequence, device) -> None:
        """Launch `kernel` (no offset parameter) over [0, dim) as one launch, replayed on CPU."""
        dim = int(dim)
        if dim > 0:
            self._run(kernel, wp.get_device(device), (0, dim), 1, (*inputs, *outputs), offset=False)

    def _run(self, kernel, target, cuts: tuple[int, ...], ways: int, args: tuple, offset: bool) -> None:
        """Each stretch between `cuts` split `ways` ways, thread k replaying part k of each. `args`:
        the inputs, then the outputs (`wp.launch` joins them so too); `offset`: whether the kernel's
        first parameter is the part's offset, before `args`."""
        key = self._key(kernel, target, (cuts, ways), args, offset)
        if key is None or wp.launch is not _WARP_LAUNCH:
            wp.launch(kernel, dim=cuts[-1], inputs=[0, *args] if offset else args, device=target)
            return
        work = self._recording(key, kernel, target, cuts, ways, args, offset)
        if len(work) == 1:
            for launch in work[0]:
                launch.launch()
            return
        helpers = self._pool[: len(work) - 1]
        for helper, launches in zip(helpers, work[1:]):
            helper.hand(kernel, launches)
        errors = []
        try:
            _launch_parts(kernel, work[0])
        finally:
            # All parts done before an error is raised: none still writes into the outputs.
            for helper in helpers:
                errors.append(helper.collect())
        for error in errors:
            if error is not None:
                raise error

    def _key(self, kernel, target, layout: tuple, args: tuple, offset: bool) -> tuple | None:
        """What a recording is kept by: the kernel, device, `layout` (stretches, ways) and, for each
        array argument, its id() and what Warp packs of it (data pointer, shape, strides: a kernel's
        forward pass reads nothing else of an array). None where no recording can be kept: off the
        CPU, for a generic kernel (Warp picks its overload at each launch), or where an array
        parameter is given anything but a wp.array (Warp converts it at each launch)."""
        if not target.is_cpu or kernel.is_generic:
            return None
        key = [kernel, target.alias, offset, layout]
        for i in self._parameters_of(kernel, offset).arrays:
            a = args[i]
            if type(a) is not wp.array:
                return None
            key.append((id(a), a.ptr, a.shape, a.strides))
        return tuple(key)

    def _parameters_of(self, kernel, offset: bool) -> _Parameters:
        parameters = self._parameters.get((kernel, offset))
        if parameters is None:
            parameters = self._parameters[(kernel, offset)] = _Parameters(kernel, int(offset))
        return parameters

    def _recording(
        self, key: tuple, kernel, target, cuts: tuple[int, ...], ways: int, args: tuple, offset: bool
    ) -> list[list[wp.Launch]]:
        """The launches each thread replays for `key`: recorded now if none is kept, else the kept
        ones with this call's numbers, vectors and structs written in."""
        kept = self._recorded.get(key)
        if kept is None:
            work = self._record(kernel, target, cuts, ways, args, offset)
            self._recorded[key] = (work, args)
            if len(self._recorded) > RECORDINGS_KEPT:
                self._recorded.popitem(last=False)
            return work
        self._recorded.move_to_end(key)
        parameters = self._parameters_of(kernel, offset)
        for launches in kept[0]:
            for launch in launches:
                _write_values(launch, parameters, args)
        return kept[0]

    def _record(
        self, kernel, target, cuts: tuple[int, ...], ways: int, args: tuple, offset: bool
    ) -> list[list[wp.Launch]]:
        """Record thread k's part of every stretch between `cuts`, on the calling thread: Warp loads
        (compiles) a kernel's module on its first launch or recording, without a lock, so no pool
        thread may be the first."""
        stretches = [part_bounds(a, b, ways) for a, b in zip(cuts, cuts[1:])]
        work = []
        for k in range(ways):
            parts = [s[k] for s in stretches if k < len(s)]
            work.append(
                [
                    wp.launch(
                        kernel,
                        dim=stop - start,
                        inputs=[start, *args] if offset else args,
                        device=target,
                        record_cmd=True,
                    )
                    for start, stop in parts
                ]
            )
        return [launches for launches in work if launches]


def _write_values(launch: wp.Launch, parameters: _Parameters, args: tuple) -> None:
    """Write this call's non-array arguments into a recording, as `wp.launch` would pack them."""
    for i, p in parameters.scalars:
        value = args[i]
        if type(value) in _PYTHON_SCALARS:
            launch.set_param_at_index_from_ctype(p, value)  # ctype.__init__(value), as pack_arg's ctype(value)
        else:
            launch.set_param_at_index(p, value)
    for i, p in parameters.values:
        value = args[i]
        # Warp keeps a vector of the parameter's own type as the parameter itself, and a replay
        # reads it then, so the very object recorded needs nothing; anything else (another vector,
        # one Warp converts, a struct, whose ctype Warp keeps apart from it) is packed again.
        if launch.params[p + 1] is not value:
            launch.set_param_at_index(p, value)


class _Helper:
    """One pool thread, handed one part of a launch at a time through two locks, each held by the
    side that waits on it: `hand` releases `_go`, the thread runs the part and releases `_done`,
    which `collect` takes. A lock's wait sleeps without the GIL and wakes in a few microseconds;
    a ThreadPoolExecutor's future, queue and `wait` took 50 to 240 us of the main thread's time
    per split launch (benchmarks/results/HISTORY.md, "Threaded CPU launches")."""

    def __init__(self, name: str):
        self._go, self._done = threading.Lock(), threading.Lock()
        self._go.acquire()
        self._done.acquire()
        self._work: tuple | None = None
        self._error: BaseException | None = None
        # A daemon, so that a Launcher left unclosed never holds the interpreter open at exit.
        self._thread = threading.Thread(target=self._serve, name=name, daemon=True)
        self._thread.start()

    def _serve(self) -> None:
        while True:
            self._go.acquire()
            work = self._work
            if work is None:
                return  # closed
            try:
                _launch_parts(*work)
            except BaseException as exc:  # handed back to the launching thread by `collect`
                self._error = exc
            self._done.release()

    def hand(self, kernel, launches: list[wp.Launch]) -> None:
        self._work, self._error = (kernel, launches), None
        self._go.release()

    def collect(self) -> BaseException | None:
        """Wait for the part handed last; the error it raised, if any."""
        self._done.acquire()
        self._work = None
        return self._error

    def close(self) -> None:
        self._work = None
        self._go.release()
        self._thread.join()


def _launch_parts(kernel, launches: list[wp.Launch]) -> None:
    """One thread's parts of a split launch, replayed in order. `kernel`, the one they all
    launch, is there for whoever watches the pool (the tests count split launches by it)."""
    for launch in launches:
        launch.launch()
