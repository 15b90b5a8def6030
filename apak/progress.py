"""Status lines on stderr: a long pack's progress (`ProgressLine`) and a render's or check's
(`WorkLine`).

The pack's time left comes from the trend of its stop criteria (`TimeLeft`): how fast the
growth of mean g per stall window falls towards the stall test's threshold, and how fast
slices stop growing, bounded by the iteration limit and never below the settle period still
ahead. While neither trend is known (fewer than two growth windows, open slices not clearly
falling) only the elapsed time is shown. During a coarse stage it is a lower bound: the coarse
stage's time left and the full stage's settle period; how long the full stage runs after that
is not known before it starts.
"""

from __future__ import annotations

import math
import sys
import time
from collections import deque
from dataclasses import dataclass
from typing import NamedTuple

HISTORY = 100  # the progress records (one per check, ten iterations apart) the open-slice trend and rate use
GROWTH_TREND = 6  # the latest growth windows the stall estimate fits
SETTLED_CHANCE = 1e-3  # the stall estimate sums windows until the chance of still growing is below this
SIGNIFICANT = 3.0  # a fitted decline of open slices counts when it is this many standard errors from flat
LOG_INTERVAL_S = 5.0  # on a pipe or log (not a terminal), a status line at most this often


class _Fit(NamedTuple):
    """A least-squares line y = at + slope * x."""

    at: float
    slope: float
    residual: float  # standard deviation of the points about the line (0 for two points)
    slope_error: float  # standard error of the slope (0 for two points)


def _line_fit(points: list[tuple[float, float]]) -> _Fit | None:
    """The least-squares line through (x, y) points; None under two points or with all x alike."""
    n = len(points)
    if n < 2:
        return None
    mean_x = sum(x for x, _ in points) / n
    mean_y = sum(y for _, y in points) / n
    sxx = sum((x - mean_x) ** 2 for x, _ in points)
    if sxx == 0:
        return None
    slope = sum((x - mean_x) * (y - mean_y) for x, y in points) / sxx
    at = mean_y - slope * mean_x
    if n == 2:
        return _Fit(at, slope, 0.0, 0.0)
    residual = math.sqrt(sum((y - at - slope * x) ** 2 for x, y in points) / (n - 2))
    return _Fit(at, slope, residual, residual / math.sqrt(sxx))


def _clock(seconds: float) -> str:
    seconds = int(seconds)
    return f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


@dataclass(frozen=True)
class StopCriteria:
    """What ends a pack, as solver.run.loop tests it; the defaults (no stall test, no settle period)
    leave only the open-slice trend and the iteration limit. Whether the run has a coarse stage, and
    how many slices it has, the records say (Progress.coarse_share): the solver plans it from the
    script, which the options alone do not tell."""

    stall_window: int = 0  # iterations per growth window; 0: no stall test
    stall_growth: float = 0.0  # growth of mean g over a window below which the stage has stalled
    refine_iterations: int = 0  # the settle period of a full stage after a coarse one, and of a secondary pass
    refine_only: bool = False  # a full stage after a coarse one ends after its settle period (refineUntilStalled off)

    @classmethod
    def of(cls, options) -> StopCriteria:
        """The criteria of a scene's Options (apak_scene.scene.Options)."""
        return cls(
            stall_window=options.stall_window if options.stall_growth > 0 else 0,
            stall_growth=options.stall_growth,
            refine_iterations=options.refine_iterations,
            refine_only=not options.refine_until_stalled,
        )


class TimeLeft:
    """Seconds to the end of a pack from a stream of solver Progress records; None while unknown."""

    def __init__(self, criteria: StopCriteria | None = None):
        self.criteria = criteria or StopCriteria()
        self.stage: str | None = None
        self.stage_start: int | None = None  # None: the stage began before the records did (a resumed run)
        self.last_iteration = 0
        self.samples: deque[tuple[int, float, int]] = deque(maxlen=HISTORY)  # (iteration, elapsed s, open slices)
        self.window_means: dict[int, float] = {}  # mean g at this stage's window boundaries, by iteration
        self.stall_at: float | None = None  # the iteration the stall test is expected to stop the stage at

    def settle(self, p) -> int:
        """The settle period of p's run, as solver.run.loop sets it: the full stage's after a coarse
        stage, the secondary pass's always; none in a run without a coarse stage."""
        if p.stage != "secondary" and not p.coarse_share:
            return 0
        return min(self.criteria.refine_iterations, p.max_iterations - 1)

    def update(self, p) -> float | None:
        if p.stage != self.stage:
            # A new stage starts its growth windows afresh (solver.run.loop resets the stall reference).
            # It began where the previous stage's last record was; a run's first stage at 0, unless
            # this is the full stage of a coarse-to-fine run resumed from a checkpoint.
            if self.stage is not None:
                self.stage_start = self.last_iteration
            else:
                first_of_run = p.stage == "coarse" or not p.coarse_share
                self.stage_start = 0 if first_of_run else None
            self.stage = p.stage
            self.samples.clear()
            self.window_means.clear()
            self.stall_at = None
        self.last_iteration = p.iteration
        while self.samples and self.samples[-1][0] >= p.iteration:
            self.samples.pop()  # a rolled-back step repeats iterations: keep the latest pass only
        self.samples.append((p.iteration, p.elapsed_s, p.open_slices))
        window = self.criteria.stall_window
        if window and p.iteration % window == 0:
            # The stall trend changes only with a new window: fit it then, not at every record.
            self.window_means[p.iteration] = p.mean_scale
            self.stall_at = self.stall_stop(p, *self.stage_bounds(p))
        return self.seconds(p)

    def rate(self, p) -> float:
        """Iterations per second over the recent records of the stage (steadier than one check's)."""
        (i0, t0, _), (i1, t1, _) = self.samples[0], self.samples[-1]
        if i1 > i0 and t1 > t0:
            return (i1 - i0) / (t1 - t0)
        return max(p.iterations_per_second, 1e-9)

    def stall_stop(self, p, settle_end: int, stage_limit: int) -> float | None:
        """The iteration at which the stall test is expected to end the stage; None before two
        growth figures, or while growth is not slowing.

        Growth of mean g per window slows like a power of the iterations the stage has run: a
        straight line in log growth against log iterations, fitted to the latest windows. The
        points scatter about it, so each later window stalls with the chance that its growth,
        scattered as much, falls below `stall_growth` (none before the settle period ends);
        the expected stop sums the chances of not having stopped yet."""
        window, threshold = self.criteria.stall_window, self.criteria.stall_growth
        if not window:
            return None
        boundaries = sorted(self.window_means)
        growth = [
            (b, self.window_means[b] / self.window_means[a] - 1.0)
            for a, b in zip(boundaries, boundaries[1:])
            if b - a == window and self.window_means[a] > 0
        ]
        if len(growth) < 2:
            return None
        last_boundary, last = growth[-1]
        settled_boundary = -(-settle_end // window) * window  # the first boundary the test runs at
        if last < threshold:
            # Already below: the test fires now, or at the first boundary after the settle period.
            return max(last_boundary, settled_boundary)
        first_tested = max(last_boundary + window, settled_boundary)
        origin = self.stage_start if self.stage_start is not None else boundaries[0] - window
        fit = _line_fit([(math.log(b - origin), math.log(g)) for b, g in growth[-GROWTH_TREND:] if g > 0])
        if fit is None or fit.slope >= 0:
            return None
        expected, still_going = float(last_boundary), 1.0
        for boundary in range(last_boundary + window, stage_limit + 1, window):
            expected += window * still_going
            if boundary < first_tested:
                continue
            margin = math.log(threshold) - fit.at - fit.slope * math.log(boundary - origin)
            if fit.residual > 0:
                stall_chance = 0.5 * math.erfc(-margin / (fit.residual * math.sqrt(2.0)))
            else:
                stall_chance = 1.0 if margin > 0 else 0.0
            still_going *= 1.0 - stall_chance
            if still_going < SETTLED_CHANCE:
                break
        return expected  # where growth may outlast the stage's iterations, the limit ends it

    def open_slice_iterations(self, p) -> int | None:
        """Iterations until no slice grows, from a straight-line fit of log open slices against
        iterations over the recent records (slices close at a rate that falls with how many are
        still open); None while the count is not clearly falling: slices reopen as neighbours
        push them, and a decline within that noise is no trend."""
        if p.open_slices == 0:
            return 0
        fit = _line_fit([(i, math.log(max(n, 1))) for i, _, n in self.samples])
        if fit is None:
            return None
        if fit.slope >= 0 or -fit.slope < SIGNIFICANT * fit.slope_error:
            return None
        # The fitted count rounds to none below half a slice.
        return max(0, math.ceil((math.log(0.5) - fit.at) / fit.slope - p.iteration))

    def seconds(self, p) -> float | None:
        iterations = self.iterations(p)
        if iterations is None:
            return None
        rate = self.rate(p)
        seconds = iterations / rate
        if p.stage == "coarse":
            # The full stage follows with at least its settle period, at the slower full-resolution rate.
            settle = min(self.settle(p), p.max_iterations - p.iteration - iterations)
            seconds += settle / (rate * p.coarse_share)
        return seconds

    def iterations(self, p) -> int | None:
        """Iterations left in the current stage: the earlier of the two criteria's expected
        stops, no earlier than the settle period's end, no later than the stage's limit."""
        if self.criteria.refine_only and p.stage == "full" and p.coarse_share:
            # It ends after its settle period, whatever growth does; where that began is unknown
            # in a run resumed at full resolution.
            return None if self.stage_start is None else max(self.stage_bounds(p)[0] - p.iteration, 0)
        by_stall = None if self.stall_at is None else math.ceil(self.stall_at) - p.iteration
        found = [n for n in (by_stall, self.open_slice_iterations(p)) if n is not None]
        if not found:
            return None
        settle_end, stage_limit = self.stage_bounds(p)
        return min(max(min(found), settle_end - p.iteration, 0), stage_limit - p.iteration)

    def stage_bounds(self, p) -> tuple[int, int]:
        """(the iteration before which the stage cannot stop, the one at which it stops at the latest)."""
        settle = self.settle(p)
        if p.stage == "coarse":
            return 0, p.max_iterations - settle
        if p.stage == "secondary":
            # The secondary pass (solver.run.secondary) reports its own last iteration as the limit.
            return (self.stage_start or 0) + settle, p.max_iterations
        # The full stage after a coarse one cannot stop within its settle period.
        return (self.stage_start + settle if self.stage_start is not None else 0), p.max_iterations


class _StatusLine:
    """One status line: rewritten in place on a terminal; on a pipe or log, a line every `interval`
    seconds (default LOG_INTERVAL_S; the first at once when `first_at_once`, else only once work
    has lasted that long)."""

    def __init__(self, stream=None, interval: float | None = None, first_at_once: bool = True):
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.interval = LOG_INTERVAL_S if interval is None else interval
        self.last = 0.0 if first_at_once else time.monotonic()
        self.shown = False

    def due(self) -> bool:
        now = time.monotonic()
        if not self.tty and now - self.last < self.interval:
            return False
        self.last = now
        return True

    def show(self, text: str) -> None:
        self.stream.write("\r" + text + "\x1b[K" if self.tty else text + "\n")
        self.stream.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown and self.tty:
            self.stream.write("\n")
            self.stream.flush()


class ProgressLine(_StatusLine):
    """A pack's progress: iteration, growth, closest gap, slices growing, speed, elapsed and time left.
    `criteria` (StopCriteria.of(scene options)) let the time left follow the stop tests."""

    def __init__(self, stream=None, interval: float | None = None, criteria: StopCriteria | None = None):
        super().__init__(stream, interval)
        self.time_left = TimeLeft(criteria)

    def __call__(self, p) -> None:
        left = self.time_left.update(p)  # every record feeds the trends, shown or not
        if not self.due():
            return
        gap = "none yet" if p.closest_gap >= 1e8 else f"{p.closest_gap:.2f}"
        stage = {"coarse": "coarse stage, ", "secondary": "secondary pass, "}.get(p.stage, "")
        # In a coarse stage the full stage's length past its settle period is not known yet.
        bound = "at least" if p.stage == "coarse" else "about"
        timing = f"elapsed {_clock(p.elapsed_s)}" + ("" if left is None else f", {bound} {_clock(left)} left")
        self.show(
            f"{stage}iteration {p.iteration}/{p.max_iterations}  g mean {p.mean_scale:.3f} min {p.min_scale:.3f}  "
            f"closest gap {gap}  growing {p.open_slices}/{p.slice_count} slices  "
            f"{p.iterations_per_second:.0f} it/s  {timing}"
        )


class WorkLine(_StatusLine):
    """`apak render` and `apak check` progress: called as progress(what, done, total) by
    exporters.render.render_packed_stage and exporters.metrics.check_packed_stage."""

    def __init__(self, command: str, stream=None, interval: float | None = None):
        # Short work prints nothing to a log: its first line waits for `interval`.
        super().__init__(stream, interval, first_at_once=False)
        self.command = command
        self.started = time.monotonic()

    def __call__(self, what: str, done: int, total: int) -> None:
        if self.due():
            self.show(f"{self.command}: {what} {done}/{total}  elapsed {_clock(time.monotonic() - self.started)}")
