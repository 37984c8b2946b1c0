"""The tree keeps the alternatives the search found, and a stroke that leaves the body short is a failure.

pull-skillet has two tools with a hook, the skillet (the search's first) and the umbrella (pull-umbrella shows
it pulls the can on its own): its tree holds both Augments, in that order, in one Fallback with memory after
the postconditions (affpddl.bt.model.ppa).  When the first fails in execution the second runs at the next tick,
without re-planning: in the model, in BehaviorTree.CPP, and in PyBullet with the skillet knocked off the table
before the run, from the scene as written and from perturbed starts (tests/perturbation.py).
"""

from __future__ import annotations

import functools
from pathlib import Path

import pytest
from click.testing import CliRunner

from affpddl.bt import model as bt
from affpddl.bt.btcpp import run_in_btcpp
from affpddl.cli import main
from affpddl.frontend import load
from affpddl.planner.expansion import DEFAULT_ALTERNATIVES, Expander
from affpddl.semattach.interface import backend_for
from perturbation import SEEDS, perturbed

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = ROOT / "domains" / "tooluse.pddl"
PROBLEM = ROOT / "problems" / "pull-skillet.pddl"
SKILLET = ("augment", ("fetch", "skillet"))


@functools.lru_cache(maxsize=None)
def planned(seed: int = 0, alternatives: int = DEFAULT_ALTERNATIVES):
    task = perturbed(load(DOMAIN, PROBLEM), seed)
    backend = backend_for(task.domain, task.problem, DOMAIN, PROBLEM, False)
    expander = Expander(task.domain, task.problem, backend, alternatives=alternatives)
    return task, backend, expander, expander.solve()


def _fallbacks(tree: bt.Tree) -> list[bt.Fallback]:
    """The Fallbacks with memory whose children are chains ending in an action (the alternatives)."""
    return [n for n in bt.iter_nodes(tree) if isinstance(n, bt.Fallback) and not n.reactive
            and all(isinstance(c, bt.Sequence) and c.reactive and isinstance(c.children[-1], bt.Action)
                    for c in n.children)]


def test_the_tree_holds_the_second_tool_after_the_first_in_a_fallback_with_memory():
    *_, result = planned()
    assert result.plan == [SKILLET, ("pull", ("can", "near", "fetch"))]
    (alternatives,) = _fallbacks(result.tree)
    tools = [dict(chain.children[-1].ports)["t"] for chain in alternatives.children]
    assert tools == ["skillet", "umbrella"]
    # each chain guarded by its own tool's conditions; the postconditions before them in a ReactiveFallback
    assert [dict(chain.children[-2].ports)["o"] for chain in alternatives.children] == tools
    (parent,) = [n for n in bt.iter_nodes(result.tree) if isinstance(n, bt.Fallback) and alternatives in n.children]
    assert parent.reactive and parent.children[-1] is alternatives
    assert all(not isinstance(c, (bt.Fallback, bt.Action)) for c in parent.children[:-1])
    assert result.fallbacks == [[("augment", ("fetch", "umbrella")), ("pull", ("can", "near", "fetch"))]]


def test_one_alternative_is_the_tree_without_any():
    *_, single = planned(alternatives=1)
    *_, double = planned()
    assert not _fallbacks(single.tree) and single.plan == double.plan and single.fallbacks == []
    assert sum(isinstance(n, bt.Action) for n in bt.iter_nodes(single.tree)) == 3  # augment, pull, pull brought down


def test_when_the_first_tool_fails_the_model_runs_the_second_without_re_planning():
    *_, expander, result = planned()
    for engine in (None, run_in_btcpp):  # the small ticker and BehaviorTree.CPP itself
        status, executed, _, _ = expander.run(result.search_tree, engine, fail=frozenset({SKILLET}))
        assert status == "SUCCESS"
        assert [(a.action.name, a.args) for a in executed] == result.fallbacks[0]


def test_the_emitted_tree_with_alternatives_loads_in_behaviortree_cpp_and_documents_every_leaf():
    import affpddl
    from btstub import load_succeeding

    plan = affpddl.plan(affpddl.load(DOMAIN, PROBLEM))
    load_succeeding(plan.tree)
    umbrella = [n for n in bt.iter_nodes(plan.tree) if isinstance(n, bt.Action) and ("t", "umbrella") in n.ports]
    assert umbrella and {"grasp", "pre_grasp", "tool_in_gripper"} <= {k for k, _ in umbrella[0].ports}


def test_plan_takes_the_number_of_alternatives_and_documents_its_default():
    runner = CliRunner()
    help_text = runner.invoke(main, ["plan", "--help"]).output
    assert "--alternatives" in help_text and f"default: {DEFAULT_ALTERNATIVES}" in help_text
    bad = runner.invoke(main, ["plan", str(DOMAIN), str(PROBLEM), "--alternatives", "0"])
    assert bad.exit_code == 2


def _knock_off_the_table(sim, body: str) -> None:
    """`body` moved off the table, to the floor beyond the robot's reach."""
    T = sim.body_pose(body).copy()
    T[0, 3], T[1, 3], T[2, 3] = -1.5, 1.5, 0.2
    sim.set_body_pose(body, T)
    sim.settle(0.5)


@pytest.mark.parametrize("seed", SEEDS)
def test_the_skillet_knocked_away_the_tree_falls_back_to_the_umbrella_without_re_planning(seed, monkeypatch):
    """The tree planned with both tools; the skillet knocked off the table before the run: its chain fails
    (canReachObj skillet is read off the simulated world), the next chain takes the umbrella and pulls the can
    into the region, in the first and only tree (no Expander is made during the run)."""
    from affpddl.sim.execute import Executor
    from affpddl.sim.world import SimWorld

    task, backend, _, result = planned(seed)
    with SimWorld.from_scene(task.problem.scene, PROBLEM.parent) as sim:
        executor = Executor(task.domain, task.problem, backend.builtin, sim)
        _knock_off_the_table(sim, "skillet")
        made = []
        original = Expander.__init__
        monkeypatch.setattr(Expander, "__init__", lambda self, *a, **k: (made.append(1), original(self, *a, **k)))
        outcome = executor.execute(replans=1, first=result)
        can, held = sim.body_pose("can"), sim.held()
    assert outcome.success, outcome.reason
    assert not made and len(outcome.runs) == 1, "re-planned"
    assert outcome.runs[0].executed == ["augment", "pull"] and held == "umbrella"
    near = task.problem.scene.regions["near"]
    assert all(abs(can[k, 3] - near.pose.position[k]) <= near.shape.size[k] / 2 for k in (0, 1))


def test_a_stroke_that_leaves_the_can_short_is_a_failure_never_a_success(monkeypatch):
    """push-screwdriver with every stroke undone by the world (the can put back where the stroke found it, as
    if it had slid back): the can stays outside the region, and the push is FAILURE -- the tree fails and the
    run is not a success."""
    from affpddl.sim import strokes
    from affpddl.sim.execute import Executor
    from affpddl.sim.world import SimWorld

    problem = ROOT / "problems" / "push-screwdriver.pddl"
    task = load(DOMAIN, problem)
    backend = backend_for(task.domain, task.problem, DOMAIN, problem, False)
    result = Expander(task.domain, task.problem, backend).solve()
    original = strokes.Stroking._stroke_once
    done = []

    def slid_back(self, body, target, state, mode):
        before = self.sim.body_pose(body).copy()
        ok = original(self, body, target, state, mode)
        done.append(ok)
        self.sim.set_body_pose(body, before)
        self.sim.settle(0.2)
        return ok

    monkeypatch.setattr(strokes.Stroking, "_stroke_once", slid_back)
    with SimWorld.from_scene(task.problem.scene, problem.parent) as sim:
        outcome = Executor(task.domain, task.problem, backend.builtin, sim).execute(replans=0, first=result)
    # the first stroke was carried out and left the can outside; the next, from there, ran or could not run:
    # either way the push is FAILURE (before, a later stroke that could not run made it a success)
    assert done and done[0], "the first stroke was carried out"
    assert outcome.runs[0].status == "FAILURE" and outcome.runs[0].executed == ["augment"]
    assert not outcome.success and outcome.reason.startswith("push")
    assert dict(outcome.goals) == {"(objectAtPose can beyond)": False}
