"""The `apak` command line in a subprocess: finding it, running it, reading its progress.

Nothing here imports bpy. `apak pack` writes its progress line on stderr (apak.progress.ProgressLine),
notes and errors as `apak: ...` lines, and its summary on stdout. On a pipe the progress line comes
only every few seconds; on a terminal it is rewritten at every progress record (ten iterations
apart), so on POSIX the process runs on a pseudo-terminal, stdout and stderr both, and each
carriage return or newline ends a line. Elsewhere (Windows) a pipe takes both. Cancelling sends
SIGTERM, which the solver's run loop takes as Ctrl-C: it writes its checkpoint and `apak pack`
exits with status 130 (on Windows `send_signal` ends the process and leaves no checkpoint).
"""

from __future__ import annotations

import codecs
import os
import queue
import re
import shutil
import signal
import subprocess
import threading
from dataclasses import dataclass

EXIT_INTERRUPTED = 130  # apak.cli.EXIT_INTERRUPTED
_CLEAR_LINE = "\x1b[K"  # ProgressLine's erase-to-end on a terminal

_PROGRESS = re.compile(
    r"(?P<stage>coarse stage, |secondary pass, )?iteration (?P<iteration>\d+)/(?P<max>\d+)\s+"
    r"g mean (?P<growth>[\d.]+).*?elapsed \d+:\d\d:\d\d"
    r"(?:, (?P<bound>about|at least) (?P<left>\d+:\d\d:\d\d) left)?"
)
_SUMMARY = re.compile(r": \d+ elements, \d+ iterations, stopped by .*?, (?P<seconds>[\d.]+) s on \S+$")


class ApakNotFound(Exception):
    """No runnable apak: one line saying where it was looked for."""


def find_apak(preference: str) -> str:
    """The apak executable: the add-on preference, else $APAK, else `apak` on PATH; each may be a
    path or a command name. Read afresh at each pack, so a changed preference or variable counts."""
    for value, where in ((preference.strip(), "the add-on preference"), (os.environ.get("APAK", "").strip(), "APAK")):
        if not value:
            continue
        found = shutil.which(os.path.expanduser(value))
        if found is None:
            raise ApakNotFound(f"apak executable {value!r} (from {where}) does not exist or is not executable")
        return found
    found = shutil.which("apak")
    if found is None:
        raise ApakNotFound(
            "apak not found: set the AnimationPak add-on preference 'apak executable', the APAK "
            "environment variable, or put apak on PATH"
        )
    return found


def _seconds(clock: str) -> int:
    h, m, s = (int(part) for part in clock.split(":"))
    return 3600 * h + 60 * m + s


@dataclass(frozen=True)
class PackProgress:
    """One progress line of `apak pack`."""

    iteration: int
    max_iterations: int
    growth: float  # mean slice scale g
    left_s: int | None  # None while apak cannot estimate it
    left_bound: str  # "about", or "at least" during a coarse stage (the full stage's length is not known yet)
    stage: str  # "", "coarse stage" or "secondary pass"

    def text(self) -> str:
        left = "time left unknown" if self.left_s is None else f"{self.left_bound} {_clock(self.left_s)} left"
        stage = f"{self.stage}, " if self.stage else ""
        return f"{stage}iteration {self.iteration}/{self.max_iterations}, growth {self.growth:.3f}, {left}"


def _clock(seconds: int) -> str:
    return f"{seconds // 60}:{seconds % 60:02d}"


def parse_progress(line: str) -> PackProgress | None:
    m = _PROGRESS.search(line)
    if m is None:
        return None
    return PackProgress(
        iteration=int(m["iteration"]),
        max_iterations=int(m["max"]),
        growth=float(m["growth"]),
        left_s=None if m["left"] is None else _seconds(m["left"]),
        left_bound=m["bound"] or "about",
        stage=(m["stage"] or "").rstrip(", "),
    )


def parse_pack_seconds(line: str) -> float | None:
    """The solver's wall time from `apak pack`'s closing line on stdout."""
    m = _SUMMARY.search(line)
    return None if m is None else float(m["seconds"])


class ApakRun:
    """One apak command running in the background; `poll()` from the main thread reads what it said."""

    def __init__(self, argv: list[str]):
        self.argv = argv
        self.lines: list[str] = []
        self.progress: PackProgress | None = None
        self.cancelled = False
        self._queue: queue.Queue[str] = queue.Queue()
        if os.name == "posix":
            import pty

            terminal, child_end = pty.openpty()
            try:
                self.process = subprocess.Popen(argv, stdout=child_end, stderr=child_end, stdin=subprocess.DEVNULL)
            except BaseException:
                os.close(terminal)
                raise
            finally:
                os.close(child_end)  # the child holds its own copy: the terminal reads EOF when it exits
            chunks = self._terminal_chunks(terminal)
        else:
            self.process = subprocess.Popen(
                argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL
            )
            chunks = iter(lambda: self.process.stdout.read1(4096), b"")
        self._reader = threading.Thread(target=self._read, args=(chunks,), daemon=True)
        self._reader.start()

    @staticmethod
    def _terminal_chunks(terminal: int):
        try:
            while True:
                try:
                    chunk = os.read(terminal, 4096)
                except OSError:  # EIO: every copy of the child's end is closed
                    return
                if not chunk:
                    return
                yield chunk
        finally:
            os.close(terminal)

    def _read(self, chunks) -> None:
        decoder, pending = codecs.getincrementaldecoder("utf-8")(errors="replace"), ""
        for chunk in chunks:
            pending += decoder.decode(chunk)  # a character split between chunks is kept whole
            *lines, pending = re.split(r"[\r\n]", pending)
            for line in lines:
                line = line.replace(_CLEAR_LINE, "")
                if line.strip():
                    self._queue.put(line)
        if pending.strip():
            self._queue.put(pending.replace(_CLEAR_LINE, ""))

    def poll(self) -> int | None:
        """Take in the lines said since the last call; the exit status once the output is all read."""
        status = self.process.poll()
        if status is not None:
            # Its output ends with it: wait for the reader to take in the rest (bounded, should a
            # process it started still hold the terminal open).
            self._reader.join(timeout=10.0)
        while True:
            try:
                line = self._queue.get_nowait()
            except queue.Empty:
                break
            self.lines.append(line)
            self.progress = parse_progress(line) or self.progress
        return status

    def cancel(self) -> None:
        """Ask apak to stop, once: the run loop restores the default handler as it leaves, so a
        second SIGTERM would end the process while it writes its checkpoint."""
        if not self.cancelled and self.process.poll() is None:
            self.cancelled = True
            self.process.send_signal(signal.SIGTERM)

    def error(self) -> str:
        """apak's own one-line error, or the last thing it said."""
        for line in reversed(self.lines):
            if line.startswith("apak: error: "):
                return line[len("apak: error: ") :]
        said = [line for line in self.lines if line.strip()]
        return said[-1] if said else f"exit status {self.process.returncode}"

    def pack_seconds(self) -> float | None:
        for line in reversed(self.lines):
            found = parse_pack_seconds(line)
            if found is not None:
                return found
        return None
