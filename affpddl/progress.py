"""What a long command is doing, on standard error while it runs — only when standard error is a terminal.

    progress = Progress.for_stderr()
    progress.stage("parsing")
    progress.stage("planning", lambda: f"{expander.stats.expanded} expansions")
    progress.done()

A stage is one line, `affpddl: planning (12 expansions, 3.4 s)`, rewritten in place every quarter second by a
daemon thread that calls the stage's `detail()` (which reads a counter of the work in progress: it must be cheap
and must not change anything), and erased when the next stage starts or by `done()`.  When standard error is
not a terminal (a pipe, a file, a test) nothing is ever written, and no thread is started, so what a command
prints there is exactly its diagnostics.  `process_start()` is the process's own start where the system tells
it (Linux: /proc/self/stat), else this module's import (`STARTED`): the command line's `--timeout` counts from
there, and so does the elapsed time shown.
"""

from __future__ import annotations

import os
import sys
import threading
import time

__all__ = ["Progress", "STARTED", "started", "process_start"]


def _process_start() -> float:
    """The process's start on the `time.monotonic()` clock, or now when the system does not say."""
    now = time.monotonic()
    try:
        with open("/proc/self/stat", "rb") as f:
            fields = f.read().rsplit(b")", 1)[1].split()
        ticks = int(fields[19])  # starttime: field 22, in clock ticks since boot
        age = time.clock_gettime(time.CLOCK_BOOTTIME) - ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError, AttributeError):
        return now
    return now - age if 0.0 <= age < 600.0 else now  # a value beyond that is not to be believed


STARTED = time.monotonic()  # this module's import; `process_start()` asks the system for the process's own


def process_start() -> float:
    """When this process started, on the `time.monotonic()` clock (read once)."""
    global _PROCESS_START
    if _PROCESS_START is None:
        _PROCESS_START = min(_process_start(), STARTED)
    return _PROCESS_START


_PROCESS_START: float | None = None


def started() -> float:
    """When this run started, on the `time.monotonic()` clock."""
    return STARTED


class Progress:
    """Stages of one command, shown on a terminal (see the module's docstring); a no-op when not `enabled`."""

    INTERVAL = 0.25

    def __init__(self, stream=None, enabled: bool = False) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self._lock = threading.Lock()
        self._label = ""
        self._detail = None
        self._shown = 0
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()

    @classmethod
    def for_stderr(cls) -> Progress:
        try:
            tty = sys.stderr.isatty()
        except (AttributeError, ValueError):
            tty = False
        return cls(sys.stderr, enabled=tty and os.environ.get("TERM") != "dumb")

    def stage(self, label: str, detail=None) -> None:
        """Start a stage: `label`, and `detail()` (a short text, or None) redrawn while it lasts."""
        if not self.enabled:
            return
        with self._lock:
            self._label, self._detail = label, detail
            self._draw()
        if self._thread is None:
            self._stop.clear()
            self._thread = threading.Thread(target=self._run, name="affpddl-progress", daemon=True)
            self._thread.start()

    def done(self) -> None:
        """Erase the line and stop redrawing (before the command prints its results)."""
        if not self.enabled:
            return
        self._stop.set()
        if self._thread is not None:
            self._thread.join(1.0)
            self._thread = None
        with self._lock:
            self._label, self._detail = "", None
            self._clear()

    def _run(self) -> None:
        while not self._stop.wait(self.INTERVAL):
            with self._lock:
                if self._label:
                    self._draw()

    def _clear(self) -> None:
        if self._shown:
            self.stream.write("\r" + " " * self._shown + "\r")
            self.stream.flush()
            self._shown = 0

    def _draw(self) -> None:
        try:
            extra = self._detail() if self._detail is not None else None
        except Exception:  # a counter read mid-update: shown next time
            extra = None
        elapsed = time.monotonic() - (_PROCESS_START if _PROCESS_START is not None else STARTED)
        text = f"affpddl: {self._label} ({(extra + ', ') if extra else ''}{elapsed:.1f} s)"
        width = max(self._shown, len(text))
        self.stream.write("\r" + text.ljust(width))
        self.stream.flush()
        self._shown = len(text)
