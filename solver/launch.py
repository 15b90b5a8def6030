"""Kernel launches split over a persistent pool of CPU threads (issue 17).

Warp runs a CPU kernel as a serial loop over its indices, but calls it through ctypes, which
releases the GIL: N Python threads that each launch a contiguous part of [0, dim) run the parts
at the same time. Warp 1.20's `wp.launch` takes no index offset (its launch bounds are a shape
and nothing else), so a kernel that may be split takes `offset: int` as its first parameter and
reads its index as `wp.tid() + offset`; each part is one launch of dim = the part's length.

Only a kernel whose every index writes nothing but its own output slots, and reads nothing that
another index of the same launch writes, may go through `Launcher.launch`: each index then
computes the same bits whatever the split, so a run is bit-identical for every thread count.
Reductions, scatters and anything with `wp.atomic_*` stay single `wp.launch` calls.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor, wait

import warp as wp


class SplitFrom:
    """The least dim at which a launch is split, by how much work each index does. A split costs
    about 50 us of host time (a pool hand-over and a wp.launch per part, whose argument packing
    holds the GIL; measured on the 2-core VM), so it pays only where half the kernel's work is
    more than that."""

    LIGHT = 32768  # a few flops per index: integration, one vertex's target or temporal term
    MEDIUM = 2048  # a loop over the container's edges or over a slice's vertices, or trigonometry
    HEAVY = 1024  # a neighbour gather: the collision search, the springs at a vertex


def part_bounds(start: int, stop: int, parts: int) -> list[tuple[int, int]]:
    """[start, stop) cut into `parts` contiguous ranges as equal as integers allow, none empty."""
    parts = max(1, min(parts, stop - start))
    length = stop - start
    cuts = [start + (length * k) // parts for k in range(parts + 1)]
    return [(cuts[k], cuts[k + 1]) for k in range(parts) if cuts[k] < cuts[k + 1]]


class Launcher:
    """Launches kernels of a run, on CPU split over `threads` threads of a pool kept for the run.

    Use as a context manager (or call `close`) so that the pool's threads end with the run. With
    threads == 1 there is no pool and every launch is a plain `wp.launch`."""

    def __init__(self, threads: int = 1):
        if int(threads) < 1:
            raise ValueError(f"threads must be at least 1, not {threads}")
        self.threads = int(threads)
        self._pool = ThreadPoolExecutor(self.threads, thread_name_prefix="apak-launch") if self.threads > 1 else None
        # Kernels launched once already: Warp loads (compiles) a kernel's module on its first launch,
        # without a lock, so that launch runs whole on the calling thread.
        self._loaded: set[tuple[int, str]] = set()

    def __enter__(self) -> Launcher:
        return self

    def __exit__(self, *_exc) -> None:
        self.close()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    def launch(self, kernel, dim: int, inputs: Sequence, outputs: Sequence, device, *,
               min_split_dim: int | None = None, segments: Sequence[int] = ()) -> None:
        """Launch `kernel` (first parameter `offset: int`, not in `inputs`) over [0, dim).

        `min_split_dim` (default SplitFrom.LIGHT): the least dim split, by the kernel's work per index.
        `segments`: indices where the work per index changes (the collision kernel's vertices,
        then its cheaper probes); each stretch between them is split on its own, so that every
        thread gets its share of each kind."""
        dim = int(dim)
        if dim <= 0:
            return
        target = wp.get_device(device)
        key = (id(kernel), str(target))
        least = SplitFrom.LIGHT if min_split_dim is None else min_split_dim
        if self._pool is None or not target.is_cpu or dim < max(least, 2) or key not in self._loaded:
            wp.launch(kernel, dim=dim, inputs=[0, *inputs], outputs=outputs, device=target)
            self._loaded.add(key)
            return
        cuts = [0, *(c for c in segments if 0 < c < dim), dim]
        stretches = [part_bounds(a, b, self.threads) for a, b in zip(cuts, cuts[1:])]
        # Thread k runs part k of every stretch, one launch after another.
        work = [[s[k] for s in stretches if k < len(s)] for k in range(self.threads)]
        futures = [self._pool.submit(_launch_parts, kernel, parts, inputs, outputs, target) for parts in work if parts]
        wait(futures)  # all parts done before an error is raised: none still writes into the outputs
        for future in futures:
            future.result()


def _launch_parts(kernel, parts: list[tuple[int, int]], inputs: Sequence, outputs: Sequence, device) -> None:
    for start, stop in parts:
        wp.launch(kernel, dim=stop - start, inputs=[start, *inputs], outputs=outputs, device=device)
