"""The progress line of a long pack: iteration, growth, closest gap, speed and time left."""

from __future__ import annotations

import sys
import time


def _clock(seconds: float) -> str:
    if seconds != seconds or seconds == float("inf"):
        return "?"
    seconds = int(seconds)
    return f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


class ProgressLine:
    """Rewrites one status line on a terminal; on a pipe or log, prints a line every `interval` seconds."""

    def __init__(self, stream=None, interval: float = 5.0):
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.interval = interval
        self.last = 0.0
        self.shown = False
        self.history: list[tuple[float, int]] = []  # (elapsed seconds, slices still growing)

    def seconds_left(self, p) -> float:
        """Time to the stop criterion, from how fast slices have been settling lately,
        bounded by the time the iteration limit allows."""
        self.history.append((p.elapsed_s, p.open_slices))
        self.history = self.history[-50:]
        by_limit = (p.max_iterations - p.iteration) / max(p.iterations_per_second, 1e-9)
        (t0, open0), (t1, open1) = self.history[0], self.history[-1]
        if open1 == 0:
            return 0.0
        if open0 > open1 and t1 > t0:
            return min(by_limit, open1 * (t1 - t0) / (open0 - open1))
        return by_limit

    def __call__(self, p) -> None:
        now = time.monotonic()
        left = self.seconds_left(p)
        if not self.tty and now - self.last < self.interval:
            return
        self.last = now
        gap = "none yet" if p.closest_gap >= 1e8 else f"{p.closest_gap:.2f}"
        stage = "coarse stage, " if p.stage == "coarse" else ""
        text = (
            f"{stage}iteration {p.iteration}/{p.max_iterations}  g mean {p.mean_scale:.3f} min {p.min_scale:.3f}  "
            f"closest gap {gap}  growing {p.open_slices}/{p.slice_count} slices  "
            f"{p.iterations_per_second:.0f} it/s  {_clock(left)} left"
        )
        if self.tty:
            self.stream.write("\r" + text + "\x1b[K")
        else:
            self.stream.write(text + "\n")
        self.stream.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown and self.tty:
            self.stream.write("\n")
            self.stream.flush()
