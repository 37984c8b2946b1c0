"""Planning by regression: plans are valid, trees tick in plan order, limits and failures."""

from __future__ import annotations

import json

from pathlib import Path

import pytest
from click.testing import CliRunner

from affpddl import exitcodes
from affpddl.bt import btcpp
from affpddl.cli import main
from affpddl.frontend import load
from affpddl.planner.output import render_plan
from affpddl.planner.plan import SearchLimit, plan_task
from affpddl.planner.tree import build_tree, tick_order
from affpddl.validate import read_plan, validate

BLOCKS = """(define (domain bw) (:requirements :strips)
  (:predicates (on ?x ?y) (ontable ?x) (clear ?x) (handempty) (holding ?x))
  (:action pick-up :parameters (?x) :precondition (and (clear ?x) (ontable ?x) (handempty))
    :effect (and (not (ontable ?x)) (not (clear ?x)) (not (handempty)) (holding ?x)))
  (:action put-down :parameters (?x) :precondition (holding ?x)
    :effect (and (not (holding ?x)) (clear ?x) (handempty) (ontable ?x)))
  (:action stack :parameters (?x ?y) :precondition (and (holding ?x) (clear ?y))
    :effect (and (not (holding ?x)) (not (clear ?y)) (clear ?x) (handempty) (on ?x ?y)))
  (:action unstack :parameters (?x ?y) :precondition (and (on ?x ?y) (clear ?x) (handempty))
    :effect (and (holding ?x) (clear ?y) (not (clear ?x)) (not (handempty)) (not (on ?x ?y)))))"""

SUSSMAN = """(define (problem sussman) (:domain bw) (:objects a b c)
  (:init (on c a) (ontable a) (ontable b) (clear c) (clear b) (handempty))
  (:goal (and (on a b) (on b c))))"""


@pytest.fixture
def files(tmp_path):
    def write(domain: str, problem: str) -> tuple[str, str]:
        d, p = tmp_path / "domain.pddl", tmp_path / "problem.pddl"
        d.write_text(domain)
        p.write_text(problem)
        return str(d), str(p)

    return write


def test_sussman_anomaly(files):
    d, p = files(BLOCKS, SUSSMAN)
    task = load(d, p)
    result = plan_task(task.domain, task.problem)
    assert result.found
    check = validate(task.domain, task.problem, result.actions)
    assert check.ok, check.message
    assert result.actions == [
        ("unstack", ("c", "a")), ("put-down", ("c",)), ("pick-up", ("b",)), ("stack", ("b", "c")),
        ("pick-up", ("a",)), ("stack", ("a", "b")),
    ]


def test_tree_ticks_the_plan_in_order_in_python_and_in_btcpp(files):
    d, p = files(BLOCKS, SUSSMAN)
    task = load(d, p)
    result = plan_task(task.domain, task.problem)
    goal = frozenset(result.steps[-1].after)
    plan_tree = build_tree(task.domain, result.task, result.steps, goal)
    status, executed = tick_order(plan_tree, result.task)
    assert status == "SUCCESS"
    assert [(a.schema, a.args) for a in executed] == result.actions

    # The real BehaviorTree.CPP, with leaves scripted to follow the predicted states.
    from affpddl.planner.task import atom_of, is_negative

    def condition_fn(leaf, state):
        return atom_of(plan_tree.conditions[(leaf.id, leaf.ports)]) in state

    def action_fn(leaf, state):
        action = plan_tree.actions[(leaf.id, leaf.ports)]
        new = set(state)
        for e in action.effects:
            if is_negative(e.literal):
                new.discard(atom_of(e.literal))
        for e in action.effects:
            if not is_negative(e.literal):
                new.add(atom_of(e.literal))
        return frozenset(new)

    outcome = btcpp.run_in_btcpp(plan_tree.tree, condition_fn, action_fn, frozenset(result.task.init), 100)
    assert outcome.status.name == "SUCCESS"
    assert [(leaf.id, dict(leaf.ports)) for leaf in outcome.executed] == [
        (name, dict(zip(("x", "y"), args))) for name, args in result.actions
    ]


def test_cli_plan_formats_are_byte_stable(files):
    d, p = files(BLOCKS, SUSSMAN)
    runner = CliRunner()
    for fmt in ("bt", "plan", "json"):
        first = runner.invoke(main, ["plan", d, p, "--format", fmt])
        second = runner.invoke(main, ["plan", d, p, "--format", fmt])
        assert first.exit_code == 0, first.output
        if fmt == "json":  # byte-stable but for the times it reports
            one, two = json.loads(first.stdout), json.loads(second.stdout)
            assert set(one["stats"]["times"]) == {"parse", "geometry", "search"}
            assert all(isinstance(v, float) and v >= 0 for v in one["stats"]["times"].values())
            assert one["stats"]["expansions"] == one["search"]["expanded"] > 0
            del one["stats"]["times"], two["stats"]["times"]
            assert one == two
            continue
        assert first.stdout == second.stdout
    plan_text = runner.invoke(main, ["plan", d, p, "--format", "plan"]).stdout
    assert plan_text.splitlines()[-1] == "; cost = 6 (unit cost)"
    task = load(d, p)
    assert validate(task.domain, task.problem, read_plan(plan_text)).ok
    xml = runner.invoke(main, ["plan", d, p]).stdout
    assert xml.startswith('<?xml version="1.0" encoding="UTF-8"?>\n<root BTCPP_format="4" main_tree_to_execute="MainTree">')


def test_unsolvable_task_exits_1_with_the_reason(files):
    d, p = files(BLOCKS, SUSSMAN.replace("(on b c)", "(on b b)").replace("(on c a)", "(on c a) (on b b)").replace(
        "(:goal (and (on a b) (on b b)))", "(:goal (and (on a b) (holding a) (handempty)))"))
    result = CliRunner().invoke(main, ["plan", d, p])
    assert result.exit_code == exitcodes.NO_PLAN
    assert result.stderr.startswith("affpddl: no plan exists: ")


def test_unreachable_goal_names_the_literal(files):
    d, p = files(BLOCKS.replace("(holding ?x))\n  (:action", "(holding ?x) (glued ?x))\n  (:action", 1),
                 SUSSMAN.replace("(on b c)", "(glued b)"))
    result = CliRunner().invoke(main, ["plan", d, p])
    assert result.exit_code == exitcodes.NO_PLAN
    assert "no action sequence can make (glued b) true" in result.stderr


def test_goal_unreachable_even_relaxed_names_the_literal(files):
    d, p = files(
        BLOCKS.replace("(holding ?x))\n  (:action", "(holding ?x) (glued ?x) (glue))\n  (:action", 1).replace(
            ":effect (and (not (holding ?x)) (not (clear ?y))", ":effect (and (not (holding ?x)) (when (glue) (glued ?x)) (not (clear ?y))"
        ).replace("(:requirements :strips)", "(:requirements :strips :conditional-effects)"),
        SUSSMAN.replace("(on b c)", "(glued b)"),
    )
    result = CliRunner().invoke(main, ["plan", d, p])
    assert result.exit_code == exitcodes.NO_PLAN
    assert "no action sequence can make (glued b) true, even ignoring what actions delete" in result.stderr


def test_limit_exits_3(files):
    d, p = files(BLOCKS, SUSSMAN)
    result = CliRunner().invoke(main, ["plan", d, p, "--max-expansions", "1"])
    assert result.exit_code == exitcodes.LIMIT
    assert "the expansion limit (1) was reached" in result.stderr


def test_goal_true_initially_gives_an_empty_plan(files):
    d, p = files(BLOCKS, SUSSMAN.replace("(:goal (and (on a b) (on b c)))", "(:goal (on c a))"))
    result = CliRunner().invoke(main, ["plan", d, p, "--format", "plan"])
    assert result.exit_code == 0
    assert result.stdout == "; cost = 0 (unit cost)\n"


def test_ipc_sweep_plans_are_valid(ipc_domain):
    """The first problems of every corpus domain: every plan found is checked by the
    independent validator (coverage is measured by bench/classical.py, not here)."""
    name, domain_file, problems = ipc_domain
    for problem_file in problems[:2]:
        task = load(domain_file, problem_file)
        try:
            result = plan_task(task.domain, task.problem, timeout=5)
        except SearchLimit:
            continue
        assert result.found, f"{name}/{Path(problem_file).name}: {result.reason}"  # every corpus task is solvable
        text = render_plan(task.domain, task.problem, result, "plan")
        check = validate(task.domain, task.problem, read_plan(text))
        assert check.ok, f"{name}/{Path(problem_file).name}: {check.message}"


def test_explain_a_plain_domain_shows_the_regression(files):
    d, p = files(BLOCKS, SUSSMAN)
    result = CliRunner().invoke(main, ["explain", d, p])
    assert result.exit_code == 0
    lines = result.stdout.splitlines()
    assert lines[1] == "1. (stack a b) achieves (on a b)."
    assert lines[-1].startswith("The last subgoal holds in the initial state; the plan has 6 actions")
