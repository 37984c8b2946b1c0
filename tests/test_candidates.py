"""Candidates ranked and retried (issue 13, item 3): every (use, reachable grasp) of a tool is a candidate for
its stroke mode, in the judge's rank order; the reach and stroke checks try them in turn, each held by its own
grasp, and the one that passes is the one Augment's pick, the stroke and the executor use.  `explain --format
json` lists every candidate with its verdict and the failed check."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import affpddl
from affpddl.cli import main

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_ends import SLOT, _push_proto, stick  # noqa: E402

DOMAIN = Path(__file__).resolve().parents[1] / "domains" / "tooluse.pddl"


def l_hook_shape(opening: float, L: float = 0.40, w: float = 0.02, arm: float = 0.09) -> str:
    """A scene compound: a square handle along +x, an arm at its far end at `opening` degrees to it."""
    t = math.radians(opening)
    dx, dy = -math.cos(t), math.sin(t)
    cx, cy = L - w / 2 + dx * arm / 2, dy * arm / 2
    return (f"(compound (part (box {L} {w} {w}) :pose ({L / 2} 0 0)) "
            f"(part (box {arm} {w} {w}) :pose ({cx:.4f} {cy:.4f} 0 0 0 {math.atan2(dy, dx):.4f})))")


def slot_problem(tmp_path: Path, opening: float) -> Path:
    """The push-through-slot layout (problems/push-screwdriver.pddl's) with an L-hook lying on the stand, its
    handle overhanging toward the robot."""
    problem = tmp_path / f"p{opening}.pddl"
    problem.write_text(SLOT.format(n=int(opening), shape=l_hook_shape(opening), x=0.42, z=0.87))
    return problem


@pytest.mark.parametrize("opening", [60, 120])
def test_a_side_hold_that_fails_the_reach_gives_way_to_an_end_on_use(tmp_path, opening):
    """The first-ranked candidate, a side hold from above, reaches the can but, in the first state the planner
    asks (the tool just taken, the can where it stands), not the region beyond the slot; a later end-on use
    of the same tool does both, is kept, and the plan, its tree and the hand all use it (before, the side
    hold stayed the only one ever tried)."""
    plan = affpddl.plan(affpddl.load(DOMAIN, slot_problem(tmp_path, opening)))
    assert [name for name, _ in plan.result.plan] == ["augment", "push"], plan.result.plan
    backend = plan.backend.builtin
    held = backend.tool_in_hand("b2", None)
    ranked = held.candidates["push"]
    assert ranked[0].hold == "side" and len(ranked) >= 2
    kept = held.grasps["push"]
    assert kept is not ranked[0] and kept in ranked and kept.hold == "end-on"
    # the report: the side hold failed a reach, the end-on use is kept
    report = [e for e in backend.candidate_report() if e["tool"] == "b2" and e["mode"] == "push"]
    first = next(e for e in report if e.get("rank") == 1)
    assert first["verdict"] == "failed" and first["failed"].startswith("the reach to ")
    assert [e["rank"] for e in report if e["verdict"] == "kept"] == [ranked.index(kept) + 1]
    # Augment's pick and the push agree on the contact: the kept grasp's
    augment = plan.geometry.actions[("augment", ("fetch", "b2"))]
    push = plan.geometry.actions[("push", ("b1", "r1", "fetch"))]
    assert np.allclose(augment["tool_in_gripper"], kept.T_tool_in_gripper)
    assert np.allclose(augment["contact_in_gripper"], push["contact_in_gripper"], atol=1e-9)


def test_explain_json_lists_every_candidate_with_its_verdict_and_failed_check(tmp_path):
    res = CliRunner().invoke(main, ["explain", str(DOMAIN), str(slot_problem(tmp_path, 120)), "--format", "json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)
    mine = [e for e in data["candidates"] if e["tool"] == "b2" and e["mode"] == "push"]
    verdicts = {e["verdict"] for e in mine}
    assert {"rejected", "failed", "kept"} <= verdicts, mine
    assert all(e["failed"] for e in mine if e["verdict"] in ("rejected", "failed"))
    assert not any(e["failed"] for e in mine if e["verdict"] in ("kept", "candidate"))
    ranks = [e["rank"] for e in mine if "rank" in e]
    assert ranks == list(range(1, len(ranks) + 1))  # in rank order
    assert sum(e["verdict"] == "kept" for e in mine) == 1


def test_the_judge_returns_the_rejected_uses_with_their_failed_check():
    from affpddl.semattach.judge import judge
    from affpddl.semattach.shapes import describe_tool
    from affpddl.semattach.shapes.parts import union_primitives

    mesh = union_primitives(stick(0.12, 0.01))
    v = judge(describe_tool(mesh), _push_proto(), rigid=True, mesh=mesh)
    assert not v.accepted
    assert v.rejected and all(": " in r for r in v.rejected)
    assert any("too short" in r for r in v.rejected), v.rejected
