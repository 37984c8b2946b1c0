"""Messages a user needs, each reproduced through the command line: the exact exit code, the message, and
nothing else on stderr.

(The misspelt supertype and the malformed number are cases of tests/errors/; `check --geometry` has its own
tests in tests/test_scenecheck.py.)
"""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from affpddl import exitcodes
from affpddl.cli import main

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = ROOT / "domains" / "tooluse.pddl"
PUSH = ROOT / "problems" / "push-screwdriver.pddl"
REGION = "(region beyond :shape (box 0.08 0.10 0.12) :pose (1.14 0 0.811))"


@pytest.fixture(scope="module")
def far_region(tmp_path_factory) -> str:
    """The push scene with its goal region at x = 3.0: beyond any tool's reach."""
    text = PUSH.read_text()
    assert text.count(REGION) == 1
    path = tmp_path_factory.mktemp("far") / "far.pddl"
    path.write_text(text.replace(REGION, REGION.replace("(1.14 0 0.811)", "(3.0 0 0.811)")))
    return str(path)


def test_a_no_plan_message_keeps_every_candidates_reason(far_region):
    """push and pull were tried (each fails below, at reaching the can), poke was rejected outright: the
    message names all three, not only the last rejection."""
    result = CliRunner().invoke(main, ["plan", str(DOMAIN), far_region])
    assert result.exit_code == exitcodes.NO_PLAN, result.output
    assert result.stdout == ""
    (line,) = result.stderr.splitlines()
    assert line.startswith("affpddl: no plan exists: (objectAtPose can beyond) could not be achieved. tried: ")
    for candidate in ("(push can beyond fetch): (canReachObj can fetch) could not be achieved (",
                      "(pull can beyond fetch): (canReachObj can fetch) could not be achieved (",
                      "rejected: (poke can beyond fetch): its precondition (isRollable can) is false"):
        assert candidate in line, line


def test_explain_says_why_there_is_no_plan_once(far_region):
    result = CliRunner().invoke(main, ["explain", str(DOMAIN), far_region])
    assert result.exit_code == exitcodes.NO_PLAN, result.output
    sentence = "(objectAtPose can beyond) could not be achieved. tried: "
    assert (result.stdout + result.stderr).count(sentence) == 1
    assert f"\nNo plan: {sentence}" in result.stdout
    assert result.stderr == "affpddl: no plan exists (the reason is the explanation's last step)\n"


@pytest.mark.parametrize("args, bad", [
    (["-o", "x.jpg"], "x.jpg"),
    (["-o", "x.png", "--tree", "t.pdf"], "t.pdf"),
    (["-o", "x", "--tree", "t.svg"], "x"),
])
def test_render_refuses_a_file_it_cannot_write(tmp_path, args, bad):
    """Refused before anything is planned or written: exit 2, the file named, nothing written."""
    args = [a if not a.startswith(("x", "t.")) else str(tmp_path / a) for a in args]
    result = CliRunner().invoke(main, ["render", str(DOMAIN), str(PUSH), *args])
    assert result.exit_code == exitcodes.BAD_INPUT, result.output
    assert "Traceback" not in result.output
    assert f"{tmp_path / bad}" in result.stderr and "cannot write" in result.stderr, result.stderr
    assert list(tmp_path.iterdir()) == []


def test_simulate_refuses_a_gif_file_it_cannot_write(tmp_path):
    result = CliRunner().invoke(main, ["simulate", str(DOMAIN), str(PUSH), "--gif", str(tmp_path / "run.mp4")])
    assert result.exit_code == exitcodes.BAD_INPUT, result.output
    assert "run.mp4" in result.stderr and "cannot write" in result.stderr, result.stderr
    assert list(tmp_path.iterdir()) == []
