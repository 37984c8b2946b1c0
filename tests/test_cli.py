"""The command line contract: summaries, diagnostics on stderr, exit codes."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from affpddl import exitcodes
from affpddl.cli import main

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = str(ROOT / "domains" / "tooluse.pddl")
PROBLEM = str(ROOT / "problems" / "push-screwdriver.pddl")


def run(*args: str):
    return CliRunner().invoke(main, list(args))


def test_check_prints_a_one_line_summary():
    result = run("check", DOMAIN, PROBLEM)
    assert result.exit_code == exitcodes.OK, result.output
    assert result.stdout.splitlines() == [
        "ok: domain tool-use: 3 types, 11 predicates, 6 actions, 23 RelationTuples, 11 properties; "
        "problem push-screwdriver: 7 objects, 1 initial fact, 5 scene bodies, 6 obstacles, 1 region, a robot"
    ]
    assert result.stderr == ""


def test_check_of_a_domain_alone():
    result = run("check", DOMAIN)
    assert result.exit_code == 0
    assert result.stdout.startswith("ok: domain tool-use:")


def test_errors_go_to_stderr_with_a_caret_and_exit_2(tmp_path):
    bad = tmp_path / "bad.pddl"
    bad.write_text("(define (domain d)\n  (:predicates (clear ?x))\n  (:action a :parameters (?x) :effect (claer ?x)))\n")
    result = run("check", str(bad))
    assert result.exit_code == exitcodes.BAD_INPUT
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert lines[0] == f"{bad}:3:40: error: undeclared predicate 'claer'; did you mean 'clear'?"
    assert lines[1] == "      (:action a :parameters (?x) :effect (claer ?x)))"
    assert lines[2] == "                                           ^~~~~"


def test_several_errors_are_counted(tmp_path):
    bad = tmp_path / "bad.pddl"
    bad.write_text("(define (domain d) (:predicates (p)) (:action a :parameters () :precondition (q) :effect (r)))")
    result = run("check", str(bad))
    assert result.exit_code == 2
    assert result.stderr.count(": error: ") == 2
    assert result.stderr.splitlines()[-1] == "2 errors"


def test_warnings_do_not_fail_the_check(tmp_path):
    domain = tmp_path / "d.pddl"
    domain.write_text("(define (domain d) (:predicates (p ?x)) (:action a :parameters (?x) :precondition (not (p ?x)) :effect (p ?x)))")
    result = run("check", str(domain))
    assert result.exit_code == 0
    assert "warning: requirement :negative-preconditions is used but not declared" in result.stderr


def test_missing_file():
    result = run("check", "no/such/domain.pddl")
    assert result.exit_code == 2
    assert result.stderr.splitlines()[0] == "no/such/domain.pddl: error: cannot read file: No such file or directory"


def test_problem_and_domain_syntax_errors_are_both_reported(tmp_path):
    domain = tmp_path / "d.pddl"
    problem = tmp_path / "p.pddl"
    domain.write_text("(define (domain d) (:predicates (p))")
    problem.write_text("(define (problem x) (:domain d) (:goal (p))")
    result = run("check", str(domain), str(problem))
    assert result.exit_code == 2
    heads = [line for line in result.stderr.splitlines() if ": error: " in line]
    assert len(heads) == 2 and heads[0].startswith(str(domain)) and heads[1].startswith(str(problem))


def test_bad_usage_is_exit_2():
    assert run("check").exit_code == 2
    assert run("frobnicate").exit_code == 2


def test_help_teaches_the_usage():
    result = run("--help")
    assert result.exit_code == 0
    for word in ("check", "export", "Exit codes", "70"):
        assert word in result.output
    check_help = run("check", "--help").output
    assert "FILE:LINE:COL" in check_help and "affpddl check domains/tooluse.pddl" in check_help


def test_internal_error_is_exit_70_without_traceback_unless_debug(monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr("affpddl.cli.load", broken)
    result = run("check", DOMAIN)
    assert result.exit_code == exitcodes.INTERNAL
    assert "internal error: RuntimeError: boom" in result.stderr
    assert "Traceback" not in result.stderr
    result = run("--debug", "check", DOMAIN)
    assert result.exit_code == exitcodes.INTERNAL
    assert "Traceback" in result.stderr


def test_console_script_and_module_entry_point():
    result = subprocess.run([sys.executable, "-m", "affpddl", "check", DOMAIN], capture_output=True, text=True)
    assert result.returncode == 0 and result.stdout.startswith("ok: ")


@pytest.mark.parametrize("flag", ["--version"])
def test_version(flag):
    result = run(flag)
    assert result.exit_code == 0 and "affpddl" in result.output


def test_evaluators_lists_the_registry():
    from affpddl.model.registry import EVALUATORS

    result = run("evaluators")
    assert result.exit_code == 0
    listed = [line.split()[0] for line in result.stdout.splitlines() if line and not line.startswith("robot model")]
    assert listed == list(EVALUATORS)
    assert "robot model fetch:" in result.stdout
