"""The limits of one planner run: `--timeout` as a `Deadline`, and `SearchLimit`, raised when a limit is reached.

    deadline = Deadline(timeout)              # timeout in seconds, or None: no limit
    task = ground(domain, problem, deadline=deadline)
    search = Regression(task, deadline=deadline)
    search.search(task.goals, deadline=deadline, max_expansions=n)

The same deadline is handed to every phase, so the time limit counts from the start of the run
and is honoured in grounding, in the heuristic and mutex precomputation and in the search.  Each
phase calls `deadline.check(phase)` at loop granularity (every few thousand cheap steps, or every
expensive one): a call costs one clock read, and nothing when there is no limit.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

__all__ = ["Deadline", "SearchLimit", "SearchStats", "NO_DEADLINE"]


@dataclass
class SearchStats:
    expanded: int = 0
    generated: int = 0
    pruned_mutex: int = 0
    pruned_duplicate: int = 0
    seconds: float = 0.0


class SearchLimit(Exception):
    """The time or expansion limit ended the run before an answer."""

    def __init__(self, reason: str, stats: SearchStats) -> None:
        super().__init__(reason)
        self.reason = reason
        self.stats = stats


class Deadline:
    """A monotonic end time (None: no limit), and the stats a `SearchLimit` raised on it reports."""

    __slots__ = ("seconds", "end", "stats")

    def __init__(self, seconds: float | None = None, stats: SearchStats | None = None,
                 start: float | None = None) -> None:
        """`seconds` counted from `start` (a `time.monotonic()` reading; default now: a command passes its
        process's start, so that `--timeout` covers the whole run)."""
        self.seconds = seconds
        self.end = (time.monotonic() if start is None else start) + seconds if seconds else None
        self.stats = stats if stats is not None else SearchStats()

    @property
    def limited(self) -> bool:
        return self.end is not None

    def expired(self) -> bool:
        return self.end is not None and time.monotonic() > self.end

    def remaining(self) -> float | None:
        """Seconds left (never below 0), or None without a limit."""
        return None if self.end is None else max(0.0, self.end - time.monotonic())

    def check(self, phase: str) -> None:
        """Raise `SearchLimit` if the time is up; `phase` says what was interrupted ("while grounding")."""
        if self.end is not None and time.monotonic() > self.end:
            raise SearchLimit(f"the time limit ({self.seconds:g} s) was reached {phase}", self.stats)


NO_DEADLINE = Deadline(None)
