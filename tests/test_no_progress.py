"""An action the tree comes back to in the world it ran from before is not run again (issue 13: a pick-via-pull
tree of the bundled grid took the tool and dropped it eight times over, while the pick's condition stayed false
and every action succeeded).  It fails instead (its FAILURE: the tree's next alternative, or a re-plan from the
observed world): run again from the same world, the executor would do the same."""

from __future__ import annotations

from pathlib import Path

import affpddl
from affpddl.sim import strokes

ROOT = Path(__file__).resolve().parents[1]


def test_an_action_that_changes_nothing_is_not_run_again_from_the_same_world(monkeypatch):
    """pick-hammer with every stroke a success that moves nothing (the can stays in its channel): the pull's
    tree would take the hammer, pull, drop it and take it again, each from the same world, until its ticks ran
    out; now no action runs twice from one world within a tree, and the run ends with the reason."""
    task = affpddl.load(ROOT / "domains" / "tooluse.pddl", ROOT / "problems" / "pick-hammer.pddl")
    monkeypatch.setattr(strokes.Stroking, "stroke", lambda self, *args: True)
    outcome = affpddl.simulate(task, replans=0)
    assert not outcome.success
    run = outcome.runs[0]
    assert run.executed.count("augment") <= 2 and run.executed.count("pull") <= 2, run.executed
    assert "no progress" in run.failure, run.failure


def test_augment_takes_the_candidate_its_port_names_not_the_first(monkeypatch):
    """The tool where it lies in the observed world may be ranked afresh (it settled a little off the pose it was
    planned at), its kept grasp then the first candidate again; the leaf's tool_in_gripper names the one the plan
    chose (bundled grid, pull-0.thesis-4: a re-plan kept a hammer's second grasp, the executor took the first,
    whose hook no longer reached the can, twice)."""
    from types import SimpleNamespace

    import numpy as np

    from affpddl.semattach.hand import HeldTool
    from affpddl.sim.execute import Executor

    first, second = np.eye(4), np.eye(4)
    first[:3, 3], second[:3, 3] = (0.02, 0.0, -0.039), (0.02, 0.0, -0.060)
    g1, g2 = SimpleNamespace(T_tool_in_gripper=first), SimpleNamespace(T_tool_in_gripper=second)
    held = HeldTool("hammer", {"pull": g1}, {}, {"pull": [g1, g2]})
    port = second.copy()
    port[:3, 3] += 0.001  # the port's numbers are rounded
    fake = SimpleNamespace(port_pose=lambda name: port, motion_of=lambda name: "pull",
                           backend=SimpleNamespace(tool_in_hand=lambda tool, state: held))
    assert Executor._grasp_choice(fake, "hammer", None, "pull") == ("pull", 1)
    far = second.copy()
    far[:3, 3] += 0.2  # no candidate near it: the grasp kept for the motion that follows
    fake.port_pose = lambda name: far
    assert Executor._grasp_choice(fake, "hammer", None, "pull") == ("pull", None)


def test_reach_answers_are_memoised_per_pinned_grasp():
    """The executor pins the grasp it took; a tool put back and taken again by another candidate (after a re-plan)
    is held otherwise, so the reach checks' memo keys (whose situation names no grasp) tell the two holds apart:
    pull-0.thesis-4 answered the second grasp's reach from the first's memo, and failed the same way twice."""
    from types import SimpleNamespace

    import numpy as np

    from affpddl.semattach.hand import HeldTool
    from affpddl.semattach.reach import Reach

    first, second = np.eye(4), np.eye(4)
    second[:3, 3] = (0.0, 0.0, -0.02)
    holds = {"now": HeldTool("hammer", {"pull": SimpleNamespace(T_tool_in_gripper=first)})}
    fake = SimpleNamespace(tool_in_hand=lambda tool, state: holds["now"])
    a = Reach._hold_key(fake, "hammer", None, "pull", None)
    assert Reach._hold_key(fake, "hammer", None, "pull", None) == a
    holds["now"] = HeldTool("hammer", {"pull": SimpleNamespace(T_tool_in_gripper=second)})
    assert Reach._hold_key(fake, "hammer", None, "pull", None) != a
    assert Reach._hold_key(fake, "hammer", None, "pull", 1) == 1  # a candidate being tried is named by its rank
    assert Reach._hold_key(fake, None, None, "push", None) is None  # the bare hand
