"""Algorithm 2 as a search, on the thesis's tool-use domain with a symbolic world.

The attachments of domains/tooluse.pddl are answered by tests/symbolic/world.py
(tables standing in for geometry) through the planner's one attachment
interface.  Each scenario pins its tree in tests/golden/symbolic/ and checks
that BehaviorTree.CPP itself, with leaves scripted to follow the predicted
states, runs the plan's actions in order.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from affpddl import exitcodes
from affpddl.bt import btcpp
from affpddl.bt.xml import to_xml
from affpddl.cli import main
from affpddl.frontend import load
from affpddl.planner.expansion import Expander
from affpddl.planner.explain import explain_text
from affpddl.planner.regression import SearchLimit

sys.path.insert(0, str(Path(__file__).parent))
from symbolic.world import World  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = ROOT / "domains" / "tooluse.pddl"
GOLDEN = Path(__file__).parent / "golden" / "symbolic"


def problem_text(goal: str, physobj: list[str], poses: list[str]) -> str:
    bodies = "\n".join(f"    (body {o} :shape (box 0.1 0.1 0.1) :pose (0.6 0 0.8))" for o in physobj)
    regions = "\n".join(f"    (region {p} :shape (box 0.1 0.1 0.1) :pose (1 0 0.8))" for p in poses)
    return (
        f"(define (problem scenario) (:domain tool-use)\n"
        f"  (:objects fetch - robot {' '.join(physobj)} - physobj {' '.join(poses)} - pose)\n"
        f"  (:init (robotHandEmpty fetch))\n  (:goal {goal})\n"
        f"  (:scene (robot fetch :model fetch)\n{bodies}\n{regions}))\n"
    )


def world(**changes) -> World:
    """A can far in a channel, tools on the table within the gripper's reach."""
    base = dict(
        places={"can": "far", "stick": "table", "skillet": "table", "hammer": "table"},
        near={"table", "near"},
        tool_reach={"stick": {"far", "beyond", "near", "table"}, "skillet": {"far", "near", "table"},
                    "hammer": {"far", "mid", "beyond", "near", "table"}},
        hooks={"skillet", "hammer"},
        flat_ends={"stick", "hammer"},
        lines={("far", "beyond"), ("far", "near"), ("near", "beyond")},
        slidable={"can"},
    )
    base.update(changes)
    return World(**base)


def plan(tmp_path, goal, w, physobj=("can", "stick", "skillet"), poses=("far", "near", "beyond"), **limits):
    path = tmp_path / "problem.pddl"
    path.write_text(problem_text(goal, list(physobj), list(poses)))
    task = load(DOMAIN, path)
    expander = Expander(task.domain, task.problem, w.backend(), **limits)
    return expander, expander.solve()


def check_tree(name: str, expander: Expander, result) -> str:
    assert result.found, result.reason
    xml = to_xml(result.tree)
    golden = GOLDEN / f"{name}.xml"
    assert golden.is_file(), f"missing golden file {golden}"
    assert xml == golden.read_text(), f"the tree of {name} differs from {golden}"
    # BehaviorTree.CPP runs the emitted tree; leaves follow the predicted states.
    acts = {}
    for act_name, args in result.plan:
        acts[(act_name, args)] = expander.domain.actions[[a.name for a in expander.domain.actions].index(act_name)]

    def condition_fn(leaf, state):
        pred = expander.domain.predicates[leaf.id.lower()]
        from affpddl.model.model import Atom

        return expander.holds(Atom(pred.name, tuple(v for _, v in leaf.ports)), state)

    def action_fn(leaf, state):
        from affpddl.planner.expansion import Act

        schema = next(a for a in expander.domain.actions if a.name == leaf.id)
        act = Act(schema, tuple(v for _, v in leaf.ports), 0)
        if not all(expander.holds(a, state) != neg for a, neg in expander.preconditions(act)):
            return None
        return expander.apply(act, state)

    outcome = btcpp.run_in_btcpp(result.tree, condition_fn, action_fn, expander.initial, 400)
    assert outcome.status.name == "SUCCESS"
    assert [(leaf.id, tuple(v for _, v in leaf.ports)) for leaf in outcome.executed] == result.plan
    return xml


def test_relevance_by_disposition_augment_and_the_parent_brought_down(tmp_path):
    """canReachObj is named by no effect: its eeconfig tuple finds Augment; hasFlatEnd and
    canReachPose depend on the eeconfig too and must hold with the tool; push is brought down."""
    expander, result = plan(tmp_path, "(objectAtPose can beyond)", world())
    assert result.plan == [("augment", ("fetch", "stick")), ("push", ("can", "beyond", "fetch"))]
    augment = [t for t in result.trace if t.kind == "expand" and t.chosen.startswith("(augment")][-1]
    assert augment.condition == "(canReachObj can fetch)"
    assert augment.dependent == ["(hasFlatEnd fetch)", "(canReachPose beyond fetch)"]
    assert augment.brought_down == "(push can beyond fetch)"
    assert "(augment fetch can): (canReachObj can fetch) would still be false after it" in augment.rejected
    xml = check_tree("push-with-tool", expander, result)
    assert '<push name="push*' in xml  # the brought-down push is linked to its upper counterpart


def test_a_pull_needs_a_hook(tmp_path):
    """No push can bring the can nearer (no free line for it); the stick has no hook: the skillet is chosen."""
    w = world(lines={("far", "near")}, flat_ends=set())
    expander, result = plan(tmp_path, "(objectAtPose can near)", w)
    assert result.plan == [("augment", ("fetch", "skillet")), ("pull", ("can", "near", "fetch"))]
    rejected = [r for t in result.trace if t.kind == "expand" for r in t.rejected]
    assert "(augment fetch stick): the dependent (hasHook fetch) would be false after it" in rejected
    check_tree("pull-hook", expander, result)


def test_drop_before_pick(tmp_path):
    """Augment is rejected for the pick itself (robotHandEmpty is a dependent sibling); the can is
    moved with a tool, which must then be dropped before the pick: a conflict, resolved by order."""
    expander, result = plan(tmp_path, "(isHolding can fetch)", world())
    assert result.plan == [
        ("augment", ("fetch", "stick")), ("push", ("can", "near", "fetch")),
        ("drop", ("stick", "fetch")), ("pick-up", ("can", "fetch")),
    ]
    first = next(t for t in result.trace if t.kind == "expand" and t.condition == "(canReachObj can fetch)")
    assert "(augment fetch stick): the dependent (robotHandEmpty fetch) would be false after it" in first.rejected
    assert any(t.kind == "reorder" and t.condition == "(robotHandEmpty fetch)" for t in result.trace)
    check_tree("drop-before-pick", expander, result)


def test_function_relation_grounds_an_intermediate_pose(tmp_path):
    """No straight line from the can to the goal: f_sl's sampler proposes poses joined to the goal
    by a free line; the consequence check keeps those, and the can goes there first."""
    w = world(lines={("far", "mid"), ("mid", "beyond")}, places={"can": "far", "hammer": "table"})
    expander, result = plan(tmp_path, "(objectAtPose can beyond)", w, physobj=("can", "hammer"),
                            poses=("far", "mid", "beyond"))
    assert [a for a, _ in result.plan] == ["augment", "push", "push"]
    assert result.plan[1][1][:2] == ("can", "mid") and result.plan[2][1][:2] == ("can", "beyond")
    grounding = [r for t in result.trace for r in t.relevant if r.startswith("f_sl grounds")]
    assert grounding and "mid" in grounding[0]
    check_tree("intermediate-pose", expander, result)


def test_alternatives_are_retried(tmp_path):
    """f_sl offers mid1 and mid2 for the last push; nothing leads to mid1 (its branch fails deeper
    down and the search backtracks), mid2 is reached through mid3."""
    reach = {"far", "mid1", "mid2", "mid3", "beyond", "near", "table"}
    w = world(lines={("mid1", "beyond"), ("mid2", "beyond"), ("mid3", "mid2"), ("far", "mid3")},
              places={"can": "far", "hammer": "table"}, tool_reach={"hammer": reach})
    expander, result = plan(tmp_path, "(objectAtPose can beyond)", w, physobj=("can", "hammer"),
                            poses=("far", "mid1", "mid2", "mid3", "beyond"))
    assert [args[1] for name, args in result.plan if name == "push"] == ["mid3", "mid2", "beyond"]
    assert any(t.kind == "exhausted" and t.condition == "(straightLineExists can mid1)" for t in result.trace)
    check_tree("alternatives", expander, result)


def test_unsolvable_reports_why(tmp_path):
    w = world(tool_reach={}, hooks=set(), flat_ends=set())
    _, result = plan(tmp_path, "(objectAtPose can beyond)", w)
    assert not result.found
    assert result.reason.startswith("(")
    assert "could not be achieved" in result.reason


def test_limit(tmp_path):
    with pytest.raises(SearchLimit):
        plan(tmp_path, "(isHolding can fetch)", world(), max_expansions=1)


def test_explain_reads_like_the_thesis(tmp_path):
    _, result = plan(tmp_path, "(objectAtPose can beyond)", world())
    text = explain_text(result)
    assert text.startswith("1. (objectAtPose can beyond) fails in the predicted state.\n")
    assert "Its RelationTuples: (can pose equality beyond)." in text
    assert "Dependent siblings, satisfied together as postconditions: (hasFlatEnd fetch), (canReachPose beyond fetch)." in text
    assert "(push can beyond fetch) depends on how (augment fetch stick) turns out: it is brought down after it." in text


def test_cli_plans_with_python_attachments_only_when_allowed(tmp_path):
    """The same domain bound to Python evaluators: refused without --allow-code, planned with it."""
    module = tmp_path / "symbolic_tooluse.py"
    module.write_text(
        f"import sys\nsys.path.insert(0, {str(Path(__file__).parent)!r})\n"
        "from test_expansion import world\n"
        "_b = world().backend()\n"
        + "".join(
            f"def {name.replace('-', '_')}(args, state):\n    return _b.evaluate({name!r}, args, state)\n"
            for name in _b_names()
        )
        + "def straight_line_poses(entity, params, state):\n    return _b.sample('straight-line-poses', entity, params, state)\n"
        + "def reachable_poses(entity, params, state):\n    return _b.sample('reachable-poses', entity, params, state)\n"
    )
    text = DOMAIN.read_text()
    head, _, rest = text.partition("(:attachments")
    section, _, tail = rest.partition("\n\n")
    section = re.sub(r"\((\w+) ([a-z-]+)\)", lambda m: f'({m.group(1)} "python:symbolic_tooluse:{m.group(2).replace("-", "_")}")', section)
    text = head + "(:attachments" + section + "\n\n" + tail
    domain = tmp_path / "tooluse.pddl"
    domain.write_text(text)
    problem = tmp_path / "problem.pddl"
    problem.write_text(problem_text("(objectAtPose can beyond)", ["can", "stick", "skillet"], ["far", "near", "beyond"])
                       .replace("(:scene", "(:scenery-unused").split("(:scenery-unused")[0] + ")\n")
    runner = CliRunner()
    refused = runner.invoke(main, ["plan", str(domain), str(problem)])
    assert refused.exit_code == exitcodes.BAD_INPUT
    assert "run with --allow-code" in refused.stderr
    planned = runner.invoke(main, ["plan", str(domain), str(problem), "--allow-code", "--format", "plan"])
    assert planned.exit_code == 0, planned.output
    assert planned.stdout == "(augment fetch stick)\n(push can beyond fetch)\n; cost = 2 (unit cost)\n"
    explained = runner.invoke(main, ["explain", str(domain), str(problem), "--allow-code"])
    assert explained.exit_code == 0 and "Chosen: (augment fetch stick)." in explained.stdout
    limited = runner.invoke(main, ["plan", str(domain), str(problem), "--allow-code", "--max-expansions", "1"])
    assert limited.exit_code == exitcodes.LIMIT
    # with no tool to augment with, explain still prints the reasoning (why no plan), and exits 1
    hopeless = tmp_path / "hopeless.pddl"
    hopeless.write_text(problem_text("(objectAtPose can beyond)", ["can"], ["far", "near", "beyond"])
                        .replace("(:scene", "(:scenery-unused").split("(:scenery-unused")[0] + ")\n")
    why = runner.invoke(main, ["explain", str(domain), str(hopeless), "--allow-code"])
    assert why.exit_code == exitcodes.NO_PLAN
    assert why.stdout.startswith("1. (objectAtPose can beyond) fails in the predicted state.\n")
    assert "\nNo plan: (objectAtPose can beyond) could not be achieved." in why.stdout
    assert "no plan exists" in why.stderr


def _b_names() -> list[str]:
    return sorted(world().backend().predicates)


SHAPES = """(define (domain shapes)
  (:requirements :strips :typing :semantics)
  (:types thing)
  (:properties (configuration :dynamic) (shape :subtype-of configuration) (hook :subtype-of shape))
  (:predicates (hooked ?x - thing) :semantics ((?x hook existence))
               (soft ?x - thing) (warm ?x - thing))
  (:attachments (hooked "python:unused:hooked"))
  (:action reconfigure :parameters (?x - thing) :semantics ((?x configuration unknown)))
  (:action reshape :parameters (?x - thing) :precondition (warm ?x) :semantics ((?x shape unknown)))
  (:action bend :parameters (?x - thing) :precondition (soft ?x) :semantics ((?x hook unknown)))
  (:action heat :parameters (?x - thing) :effect (warm ?x)))"""


def test_subtype_relevance_most_specific_first(tmp_path):
    """hooked depends on the hook; bend changes the hook itself, reshape its supertype shape,
    reconfigure the configuration above it.  bend comes first but the wire cannot be softened;
    reshape, after heating, does it."""
    (tmp_path / "d.pddl").write_text(SHAPES)
    (tmp_path / "p.pddl").write_text(
        "(define (problem wire) (:domain shapes) (:objects wire - thing) (:init) (:goal (hooked wire)))")
    task = load(tmp_path / "d.pddl", tmp_path / "p.pddl")
    from affpddl.semattach.interface import FunctionBackend

    # The wire is hooked once its shape (or the hook itself) has been changed; reconfiguring is not enough.
    backend = FunctionBackend({"python:unused:hooked": lambda args, s: s.value(args[0], "hook") is not None
                               or s.value(args[0], "shape") is not None})
    expander = Expander(task.domain, task.problem, backend)
    result = expander.solve()
    assert result.plan == [("heat", ("wire",)), ("reshape", ("wire",))]
    first = next(t for t in result.trace if t.kind == "expand")
    assert [r.split(":")[0] for r in first.relevant] == ["(reshape wire)"]
    assert "(bend wire): its precondition (soft wire) is false and no action can change it" in first.rejected
    assert "(reconfigure wire): (hooked wire) would still be false after it" in first.rejected
    xml = to_xml(result.tree)
    assert xml == (GOLDEN / "subtype-relevance.xml").read_text()


def test_trees_are_byte_identical_across_processes(tmp_path):
    """The same input gives the same bytes, whatever the process's string-hash seed."""
    import os
    import subprocess

    outputs = set()
    for seed in ("0", "1", "12345"):
        env = dict(os.environ, PYTHONHASHSEED=seed)
        run = subprocess.run(
            [sys.executable, "-m", "affpddl", "plan", str(ROOT / "domains" / "blocks.pddl"), str(ROOT / "problems" / "sussman.pddl")],
            capture_output=True, text=True, env=env, check=True,
        )
        outputs.add(run.stdout)
    assert len(outputs) == 1
