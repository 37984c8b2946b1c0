"""What goes wrong during a simulated run ends it with a reason, never with an exception (issue 11's crashes).

Both faults were seen in the bundled evaluation grid, on tool × scene cells no test has; here each is brought
about on a bundled scenario through the public API, by making one motion fail as it did there:

* a re-plan (the first tree failed) that reaches its time limit: the run ends as a limit (`limit`, exit 3 from
  the command line), with the reason -- it used to escape as `SearchLimit`;
* a grasp (of a tool, or a pick-up) whose hand closed on the body but whose lift then failed: the action
  failed with the body attached in the simulator while the state had the hand empty, and the re-plan's grasp
  of it raised `already holding` in the simulator.  The executor now lets go of what the state does not hold.
"""

from __future__ import annotations

from pathlib import Path

import affpddl
from affpddl.sim import strokes, taking

ROOT = Path(__file__).resolve().parents[1]


def _task(name: str):
    return affpddl.load(ROOT / "domains" / "tooluse.pddl", ROOT / "problems" / f"{name}.pddl")


def test_a_replan_that_reaches_its_limit_ends_the_run_as_a_limit(monkeypatch):
    task = _task("push-screwdriver")
    plan = affpddl.plan(task)  # the first plan without a limit: only the re-plan has one
    monkeypatch.setattr(strokes.Stroking, "stroke", lambda self, *args: False)  # the push cannot be carried out
    outcome = affpddl.simulate(task, plan=plan, replans=1, timeout=1e-9)
    assert not outcome.success and outcome.limit
    assert "limit" in outcome.reason
    assert [r.executed for r in outcome.runs] == [["augment"]]
    assert outcome.runs[0].status == "FAILURE"


def test_a_grasp_whose_lift_failed_lets_go_before_the_replan(monkeypatch):
    task = _task("push-screwdriver")
    lift = taking.Taking._lift
    calls = []

    def first_lift_fails(self, pose, *planned):
        calls.append(self.sim.held())
        return False if len(calls) == 1 else lift(self, pose, *planned)

    monkeypatch.setattr(taking.Taking, "_lift", first_lift_fails)
    outcome = affpddl.simulate(task, replans=1)
    assert calls and calls[0] == "screwdriver"  # the hand had closed on the tool when the lift failed
    assert len(outcome.runs) == 2, outcome.reason
    assert outcome.runs[0].executed == [] and "augment" in outcome.runs[0].failure
    assert outcome.runs[1].executed[:1] == ["augment"]  # taken again, from an open hand


def test_a_pick_whose_lift_failed_lets_go_before_the_replan(monkeypatch):
    """The bundled grid's crash itself (a pick-via-pull cell): the hand closed on the can, the lift failed, and
    the re-plan's pick-up attached the can a second time.  pick-hammer, the can's first lift failing."""
    task = _task("pick-hammer")
    lift = taking.Taking._lift
    failed = []

    def first_can_lift_fails(self, pose, *planned):
        if self.sim.held() == "can" and not failed:
            failed.append(True)
            return False
        return lift(self, pose, *planned)

    monkeypatch.setattr(taking.Taking, "_lift", first_can_lift_fails)
    outcome = affpddl.simulate(task, replans=1)
    assert failed, "the can was never lifted"
    assert "pick-up" in outcome.runs[0].failure
    # the can is taken again from an open hand: by the tree's alternative for the goal (Augment with the can,
    # after the pull brought down again) in the same run, or by the re-plan's pick-up
    again = outcome.runs[0].executed[-1] == "augment" if len(outcome.runs) == 1 else \
        "pick-up" in outcome.runs[1].executed
    assert again and outcome.success, (outcome.reason, [r.executed for r in outcome.runs])
