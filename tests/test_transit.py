"""A stroke's transit to its approach pose is one checked motion of planner and executor (issue 13, item 1): the
reach checks keep a stroke only when the joint-space path from where the arm is when the stroke begins (the end of
the grasp's lift with the tool held, the hub with the bare hand: strokeplan.transit_start) to its pre-engage
configuration (or its engage) exists in the robot model with the tool held, and the executor runs that path,
waypoint for waypoint, when the world is the one the planner predicted."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import affpddl
from affpddl.model.state import State
from affpddl.planner.expansion import Act, Expander
from affpddl.semattach.kinematics import pose_matrix
from affpddl.semattach.motions import frame_along, hub
from affpddl.semattach.strokeplan import TRANSIT, MotionFailure, check_engage, check_transit, transit_start

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = ROOT / "domains" / "tooluse.pddl"



def test_a_transit_is_seeded_and_one_into_a_block_is_refused_naming_it(fetch):
    """check_transit from the hub: a free goal has a path (the same one each time, straight or the RRT's) that
    begins at the start and ends at the goal; with a block where the gripper is at the goal it is refused as the
    transit to the approach pose, naming the block."""
    start = hub(fetch)
    assert start is not None
    res = fetch.ik(frame_along(np.array((0.75, 0.15, 0.9)), (1.0, 0.0, 0.0)), collision_free=True)
    assert res.success
    for rrt in (False, True):
        motion = check_transit(fetch, start, res.q, "push of can to region", rrt)
        again = check_transit(fetch, start, res.q, "push of can to region", rrt)
        assert not isinstance(motion, MotionFailure), motion
        assert np.allclose(motion.start, start) and np.allclose(motion.goal, res.q)
        assert len(again.path) == len(motion.path) and all(np.allclose(a, b) for a, b in zip(again.path, motion.path))
    fetch.add_box("block", (0.1, 0.1, 0.1), pose_matrix((0.75, 0.15, 0.9)))
    failure = check_transit(fetch, start, res.q, "push of can to region", True)
    assert isinstance(failure, MotionFailure) and failure.motion == TRANSIT and "block" in failure.detail
    assert str(failure).startswith("the transit to the approach pose of the push of can to region failed")


@pytest.fixture()
def screwdriver():
    """push-screwdriver planned (each test its own: the executor leaves its backend holding what it took)."""
    task = affpddl.load(DOMAIN, ROOT / "problems" / "push-screwdriver.pddl")
    plan = affpddl.plan(task)
    assert plan.result.found, plan.result.reason
    return task, plan


def test_the_executor_runs_the_transit_the_planner_checked(screwdriver):
    """push-screwdriver: the stroke the planner kept has a transit from the end of the grasp's lift (the tool
    held) to its first configuration, and the executor, in physics, runs exactly that path (no transit of its
    own) and succeeds."""
    from affpddl.sim.execute import Executor
    from affpddl.sim.world import SimWorld

    task, plan = screwdriver
    backend = plan.backend.builtin
    kept = [m for m in backend.checked_strokes if m.body == "can"]
    assert kept and all(m.transit is not None for m in kept)
    with SimWorld.from_scene(task.problem.scene, ROOT / "problems") as sim:
        executor = Executor(task.domain, task.problem, backend, sim)
        result = executor.execute(replans=0, first=plan.result)
    assert result.success, result.reason
    ran = [angles for kind, angles in executor.ran if kind == TRANSIT]
    assert len(ran) == 1, "the executor ran no checked transit (or more than one)"
    planned = [m.transit for m in backend.checked_strokes
               if m.transit is not None and len(m.transit.path) == len(ran[0])]
    assert any(np.allclose(np.asarray([backend.robot.to_angles(q) for q in t.path]), np.asarray(ran[0]), atol=1e-9)
               for t in planned), "the executed transit is not one the planner checked"
    # it began where the grasp's lift ended, as the planner predicted (the arm within AT_START of it)
    lift_end = [angles for kind, angles in executor.ran if kind == "lift"][-1][-1]
    assert np.max(np.abs(np.asarray(ran[0][0]) - np.asarray(lift_end))) < 0.02


def test_a_stroke_whose_transit_is_blocked_is_rejected_naming_that_motion(screwdriver, monkeypatch):
    """The stroke the planner kept, checked again from a start where the arm stands in the barrier (the boards
    of the slot): refused as the transit to the approach pose, naming the board it meets; from the planner's own
    start (the end of the lift) it passes again."""
    import affpddl.semattach.strokeplan as strokeplan

    task, plan = screwdriver
    backend = plan.backend.builtin
    motion = next(m for m in backend.checked_strokes if m.body == "can")
    tool = next(args[1] for name, args in plan.result.plan if name == "augment")
    # the planner's state once the tool is held (the plan's augment applied), where its checks saw the stroke
    name, args = next((name, args) for name, args in plan.result.plan if name == "augment")
    action = next(a for a in task.domain.actions if a.name == name)
    state = Expander(task.domain, task.problem, backend).apply(Act(action, args, 0),
                                                               State(frozenset(task.problem.init)))
    assert backend.held_tool(backend.robot_name, state) == tool
    held = backend.tool_in_hand(tool, state)
    grasp = next(g for gs in held.candidates.values() for g in gs
                 if np.allclose(g.T_tool_in_gripper, motion.held, atol=1e-9))  # held as the stroke was checked
    backend.hand.hold(tool, grasp)

    def check():
        return check_engage(backend, motion.body, motion.target, state, motion.mode, motion.q_engage, motion.C,
                            motion.F, motion.d)

    again = check()
    assert not isinstance(again, MotionFailure), again
    assert again.transit is not None and np.allclose(again.transit.start, transit_start(backend))
    board = next(b for b in backend.world.solids if b.startswith("board"))
    inside = np.asarray(backend.world.solids[board].pose, dtype=float)[:3, 3]
    res = backend.robot.ik(frame_along(inside, (1.0, 0.0, 0.0)), starts=10)  # the gripper in the board
    assert res.success
    monkeypatch.setattr(strokeplan, "transit_start", lambda _: res.q)
    failure = check()
    assert isinstance(failure, MotionFailure), "a stroke whose transit is blocked was kept"
    assert failure.motion == TRANSIT and board in failure.detail, failure
    assert str(failure).startswith(f"the transit to the approach pose of the {motion.mode} of can")
