"""A held tool is used with the grasp it was taken with (issue 13, items 1 and 3): while the tool stays in the hand
every use of it -- a pull, then a push -- is judged held one way, the grasp Augment's `tool_in_gripper` names;
a plan whose second use needs another grasp is not accepted as if the tool were held both ways, and explain names
the conflict.  The executor pins that one grasp for every mode (`Taking._pin`), not the candidates a re-ranked
observed world keeps first."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from click.testing import CliRunner

import affpddl
from affpddl.api import NoPlan
from affpddl.bt import contract
from affpddl.cli import main

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = ROOT / "domains" / "tooluse.pddl"
SKILLET = ROOT / "tests" / "scenes" / "skillet-around.pddl"


def _uses_after_augment(plan) -> list[tuple[str, str, np.ndarray, np.ndarray]]:
    """(tool, mode, the augment's tool_in_gripper, the stroke's contact_in_gripper) of every stroke run while a
    tool taken by augment is held, in the plan's run order."""
    domain = plan.task.domain
    actions = {a.name: a for a in domain.actions}
    out, held = [], None
    for (name, args), ports in plan.geometry.steps:
        motion = contract.motion_of(domain, actions[name])
        if motion == contract.TOOL:
            held = (next(a for a in args if a in plan.backend.builtin.world.solids), ports["tool_in_gripper"])
        elif motion == contract.RELEASE:
            held = None
        elif motion in (contract.PUSH, contract.PULL) and held is not None:
            out.append((held[0], motion, held[1], ports["contact_in_gripper"]))
    return out


def _one_grasp(plan) -> None:
    """Every stroke of a held tool has the contact of the tool held by the augment's grasp: a candidate of the
    stroke's mode with that tool-in-gripper transform whose contact frame is the stroke's."""
    backend = plan.backend.builtin
    for tool, mode, T, C in _uses_after_augment(plan):
        candidates = backend.tool_in_hand(tool, None).candidates.get(mode, [])
        same = [g for g in candidates if np.allclose(g.T_tool_in_gripper, T, atol=1e-6)]
        assert same, f"the {mode} of {tool} has no candidate held by the grasp augment took"
        assert any(np.allclose(g.tip_in_gripper, C, atol=1e-6) for g in same), \
            f"the {mode} of {tool} uses a contact of another grasp than the one augment took"


def test_a_pull_and_a_push_with_one_tool_are_judged_with_one_grasp():
    """The skillet's hook pulls the can out of the channel held near the pan's far end (the pull's only
    candidate), its flat end pushes held next to it (the push's): no grasp serves both.  Before, the plan pulled
    with one grasp and pushed with the other, and the executor, holding the pull's grasp, failed the push's
    conditions.  Now either no plan is accepted and explain names the conflict, or every use is the grasp
    taken."""
    task = affpddl.load(DOMAIN, SKILLET)
    try:
        plan = affpddl.plan(task)
    except NoPlan:
        result = CliRunner().invoke(main, ["explain", "--format", "json", str(DOMAIN), str(SKILLET)])
        assert result.exit_code == 1, result.output
        report = json.loads(result.stdout)
        failed = [c for c in report["candidates"] if c["tool"] == "obj-2" and c["verdict"] == "failed"]
        assert any("one grasp serves not both uses" in c["failed"] for c in failed), failed
        assert any("one grasp serves not both uses" in n for n in report["geometry"])
        return
    _one_grasp(plan)


def test_the_hammer_pulls_and_pushes_held_one_way():
    """pull-then-push: the hammer's claw pulls and the back of its head pushes, held one way (thesis §5); the
    push's contact is the same grasp's."""
    plan = affpddl.plan(affpddl.load(DOMAIN, ROOT / "problems" / "pull-then-push.pddl"))
    uses = _uses_after_augment(plan)
    assert {mode for _, mode, _, _ in uses} == {"pull", "push"}, uses
    _one_grasp(plan)


def test_the_grasp_taken_is_pinned_for_every_mode_it_serves_not_the_first_candidates():
    """In the observed world the tool is ranked afresh and each mode's kept candidate is the first again; Augment
    takes the candidate its port names (here the pull's second, hold B), and the model of the tool in the hand
    must be hold B for the push too (the push's second candidate), not the push's first (hold A), which is not
    what the hand holds.  Before, the pinned tool had only the pull: the push's conditions then failed."""
    from types import SimpleNamespace

    from affpddl.semattach.hand import HeldTool
    from affpddl.semattach.tooluse import ToolUse, _Ranked
    from affpddl.sim.taking import Taking

    def grasp(dz: float, tip: float):
        T, C = np.eye(4), np.eye(4)
        T[2, 3], C[0, 3] = dz, tip
        return SimpleNamespace(T_tool_in_gripper=T, tip_in_gripper=C)

    pull_a, pull_b, push_a, push_b = grasp(0.0, 0.1), grasp(0.05, 0.2), grasp(0.0, 0.3), grasp(0.05, 0.4)
    ranked = _Ranked(("held", "hammer"), candidates={"pull": [pull_a, pull_b], "push": [push_a, push_b]})

    class Backend(ToolUse):
        relaxed = False

        def __init__(self) -> None:
            self.pinned, self.hand = {}, SimpleNamespace(refresh=lambda: None)

        def _ranked(self, tool, state):
            return ranked

    backend = Backend()
    held = HeldTool("hammer", {"pull": pull_b, "push": push_a}, {}, dict(ranked.candidates))
    Taking._pin(SimpleNamespace(backend=backend), "hammer", held, pull_b, None)
    pinned = backend.pinned["hammer"]
    assert pinned.grasps == {"pull": pull_b, "push": push_b}
    assert np.allclose(pinned.contacts["push"][0], push_b.tip_in_gripper)
