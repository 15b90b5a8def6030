"""Per-step timings of prepared runs that take turns, for benchmarks that compare a few variants of
one scene: each variant's Solver and State stepped in rounds, so that a change in the machine's load
falls on all of them alike, and the medians over rounds of the time per step and of the parts of it
that `Clock`s wrap."""

from __future__ import annotations

import argparse
import statistics
import time


class Clock:
    """Wall seconds spent inside the wrapped calls since the last `take`."""

    def __init__(self):
        self.seconds = 0.0

    def wrap(self, fn):
        import warp as wp

        def timed(*args, **kwargs):
            wp.synchronize()
            started = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                wp.synchronize()
                self.seconds += time.perf_counter() - started

        return timed

    def take(self) -> float:
        seconds, self.seconds = self.seconds, 0.0
        return seconds


def turn_arguments(description: str, slices: int, iterations: int, warm: int) -> argparse.ArgumentParser:
    """The options every turn-taking benchmark has, with its own defaults."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--slices", type=int, default=slices)
    parser.add_argument("--iterations", type=int, default=iterations)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--warm", type=int, default=warm)
    parser.add_argument("--json", help="also write the figures here")
    return parser


def warmed(solver, state, dt: float, warm: int, clocks) -> None:
    """Step `warm` times, so that the elements have grown off their seeds; the clocks start at zero."""
    for _ in range(warm):
        solver.step(state, dt)
    for clock in clocks:
        clock.take()


def take_turns(runs: dict, clocks: dict, iterations: int, rounds: int) -> dict:
    """runs: name -> (solver, state, dt). Per run, ms per step (median over rounds) of the whole
    step ("step") and of each clock's part."""
    import warp as wp

    per_round = {name: {part: [] for part in ("step", *clocks)} for name in runs}
    for _ in range(rounds):
        for name, (solver, state, dt) in runs.items():
            wp.synchronize()
            started = time.perf_counter()
            for _ in range(iterations):
                solver.step(state, dt)
            wp.synchronize()
            per_round[name]["step"].append((time.perf_counter() - started) / iterations)
            for part, clock in clocks.items():
                per_round[name][part].append(clock.take() / iterations)
    return {name: {part: 1e3 * statistics.median(v) for part, v in parts.items()} for name, parts in per_round.items()}
