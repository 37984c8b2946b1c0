"""Progress on a terminal, and `--timeout` over the whole run (affpddl.progress, cli._within).

Progress lines are drawn only on a terminal (here a stream that says it is one) and erased before the results;
on a pipe nothing is written.  The time limit counts from the process's start: a run whose start is long past
ends before the scene's geometry is built; a geometric phase that never checks the clock is interrupted by the
alarm, also after code that swallows the interruption once.
"""

from __future__ import annotations

import io
import signal
import time

import pytest
from click.testing import CliRunner

from affpddl import cli, exitcodes
from affpddl.progress import STARTED, Progress

FILES = ["domains/tooluse.pddl", "problems/push-screwdriver.pddl"]


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_stages_are_drawn_on_a_terminal_and_erased():
    out = Terminal()
    progress = Progress(out, enabled=True)
    count = [0]
    progress.stage("planning", lambda: f"{count[0]} expansions")
    count[0] = 7
    time.sleep(3 * Progress.INTERVAL)
    progress.stage("simulating", lambda: "1.5 s simulated")
    progress.done()
    text = out.getvalue()
    assert "affpddl: planning (0 expansions, " in text and "affpddl: planning (7 expansions, " in text
    assert "affpddl: simulating (1.5 s simulated, " in text
    last = text.rsplit("\r", 2)
    assert last[-1] == "" and last[-2].strip() == ""  # the line is blank at the end


def test_nothing_is_written_when_not_a_terminal():
    out = io.StringIO()
    progress = Progress(out, enabled=False)
    progress.stage("planning", lambda: "1 expansion")
    progress.done()
    assert out.getvalue() == "" and progress._thread is None
    assert Progress.for_stderr().enabled is False  # pytest's captured stderr is no terminal
    assert STARTED <= time.monotonic()


def plan(*extra: str):
    return CliRunner().invoke(cli.main, ["plan", *FILES, "--format", "plan", *extra])


def test_the_limit_counts_from_the_start_of_the_run(monkeypatch):
    monkeypatch.setattr(cli, "started", lambda: time.monotonic() - 100.0)  # as if start-up had taken 100 s
    result = plan("--timeout", "50")
    assert result.exit_code == exitcodes.LIMIT, result.output
    assert result.stderr == ("affpddl: no plan yet: the time limit (50 s) was reached before the scene's geometry "
                             "was built after 0 expansions\n")


def test_a_phase_that_never_checks_the_clock_is_interrupted(monkeypatch):
    import affpddl.semattach.interface as interface

    calls = {"swallowed": 0, "returned": False}

    def stuck(*args, **kwargs):
        end = time.monotonic() + 60
        while time.monotonic() < end:
            try:
                time.sleep(0.01)
            except BaseException:  # as trimesh's optional imports do: the alarm must come again
                if calls["swallowed"]:
                    raise
                calls["swallowed"] += 1
        calls["returned"] = True
        raise AssertionError("not interrupted")

    monkeypatch.setattr(interface, "backend_for", stuck)
    previous = signal.getsignal(signal.SIGALRM)
    monkeypatch.setattr(cli, "started", time.monotonic)
    result = plan("--timeout", "0.3")
    assert result.exit_code == exitcodes.LIMIT, result.output
    assert result.stderr == "affpddl: no plan yet: the time limit (0.3 s) was reached after 0 expansions\n"
    assert calls == {"swallowed": 1, "returned": False}
    assert signal.getsignal(signal.SIGALRM) == previous  # restored
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)  # disarmed
