"""The built-in geometric evaluators on constructed scenes with known answers (issue 4).

Each scene is a problem text for domains/tooluse.pddl with the Fetch at the origin, a table whose top is at
0.75 m, and a few bodies; the answers follow from the geometry (the Fetch's reach at can height is about 1.1 m
from its base, the gripper's palm is 0.128 m wide, a wall blocks a line).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from affpddl.frontend import load
from affpddl.model.state import State
from affpddl.semattach.backend import GeometricBackend

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = ROOT / "domains" / "tooluse.pddl"
CAN = "(body can :shape (cylinder 0.033 0.122) :pose ({x} {y} 0.811) :mass 0.3 :properties ((rigidity true)))"
HOOK = ("(body hook :shape (compound (part (box 0.60 0.02 0.02) :pose (0.30 0 0)) (part (box 0.02 0.08 0.02) "
        ":pose (0.59 0.05 0))) :pose (0.45 0.30 0.76) :mass 0.2 :properties ((rigidity true)))")


def scene(tmp_path, *entries, objects="can - physobj", regions="", goal="(robotHandEmpty fetch)") -> tuple:
    text = f"""(define (problem t) (:domain tool-use)
  (:objects fetch - robot {objects} {regions})
  (:init (robotHandEmpty fetch))
  (:goal {goal})
  (:scene
    (robot fetch :model fetch :base (0 0 0) :joints ((torso_lift_joint 0.2)))
    (obstacle table :shape (box 1.2 1.2 0.75) :pose (1.0 0 0.375))
    {' '.join(entries)}))"""
    path = tmp_path / "p.pddl"
    path.write_text(text)
    task = load(DOMAIN, path)
    assert not [d for d in task.diagnostics if d.is_error]
    backend = GeometricBackend(task.problem.scene, tmp_path, focus=("can",))
    return backend, State(frozenset(task.problem.init))


def holding(state: State, tool: str) -> State:
    return state.with_values({("fetch", "eeconfig"): tool, (tool, "boundedness"): "true",
                              ("fetch", "boundedness"): "true"})


def test_a_can_within_reach_and_one_beyond_it(tmp_path, monkeypatch):
    near, s = scene(tmp_path, CAN.format(x=0.85, y=0.0))
    assert near.evaluate("can-reach-object", ("can", "fetch"), s)
    far, s = scene(tmp_path, CAN.format(x=1.50, y=0.0))
    calls = []
    original = far.robot.ik
    monkeypatch.setattr(far.robot, "ik", lambda *a, **k: calls.append(1) or original(*a, **k))
    assert not far.evaluate("can-reach-object", ("can", "fetch"), s)
    assert calls == []  # the distance screen answered: no IK was run for a target outside the reach sphere


def test_a_straight_line_free_and_blocked_by_a_wall(tmp_path):
    region = "(region goal :shape (box 0.10 0.10 0.12) :pose (0.80 -0.25 0.811))"
    free, s = scene(tmp_path, CAN.format(x=0.80, y=0.25), region, regions="goal - pose")
    assert free.evaluate("straight-line-exists", ("can", "goal"), s)
    wall = "(obstacle wall :shape (box 0.30 0.01 0.10) :pose (0.80 0 0.80))"
    blocked, s = scene(tmp_path, CAN.format(x=0.80, y=0.25), region, wall, regions="goal - pose")
    assert not blocked.evaluate("straight-line-exists", ("can", "goal"), s)
    # the f_sl sampler offers poses from which the line is free, the same ones every time
    poses = blocked.sample("straight-line-poses", "can", ("goal",), s)
    assert poses and poses == blocked.sample("straight-line-poses", "can", ("goal",), s)
    for name in poses:
        T = blocked.sampled[name]
        end = blocked.target_pose("can", "goal", s)
        assert blocked.world.sweep_free("can", T, end, blocked.poses(s))
        assert not blocked.world.collides("can", T, blocked.poses(s))
    # relaxed mode ignores collisions: the blocked line exists there
    assert blocked.relaxed_view().evaluate("straight-line-exists", ("can", "goal"), s)


def test_a_tool_held_and_not_held(tmp_path):
    b, s = scene(tmp_path, CAN.format(x=1.30, y=0.0), HOOK, objects="can hook - physobj")
    assert b.evaluate("hand-empty", ("fetch",), s)
    assert b.evaluate("object-free", ("hook",), s)
    assert not b.evaluate("has-hook", ("fetch",), s)  # the bare gripper has no hook
    assert b.evaluate("has-flat-end", ("fetch",), s)  # its closed fingertips push
    h = holding(s, "hook")
    assert not b.evaluate("hand-empty", ("fetch",), h)
    assert not b.evaluate("object-free", ("hook",), h)
    assert b.evaluate("holding", ("hook", "fetch"), h)
    assert not b.evaluate("can-reach-object", ("hook", "fetch"), h)  # a held body is not reached for


def test_slidable_and_rollable_from_the_geometry(tmp_path):
    lying = "(body roll :shape (cylinder 0.03 0.20) :pose (0.70 0.30 0.78 0 1.5708 0) :mass 0.2)"
    b, s = scene(tmp_path, CAN.format(x=0.80, y=0.0), lying, objects="can roll - physobj")
    assert b.evaluate("is-slidable", ("can",), s) and not b.evaluate("is-rollable", ("can",), s)
    assert b.evaluate("is-rollable", ("roll",), s) and not b.evaluate("is-slidable", ("roll",), s)


def test_object_at_pose_is_containment_in_the_region(tmp_path):
    region = "(region goal :shape (box 0.10 0.10 0.12) :pose (0.80 0 0.811))"
    inside, s = scene(tmp_path, CAN.format(x=0.82, y=0.02), region, regions="goal - pose")
    assert inside.evaluate("object-at-pose", ("can", "goal"), s)
    outside, s = scene(tmp_path, CAN.format(x=0.95, y=0.0), region, regions="goal - pose")
    assert not outside.evaluate("object-at-pose", ("can", "goal"), s)
    # a state that says the can was moved to the region puts it there
    assert outside.evaluate("object-at-pose", ("can", "goal"), s.with_values({("can", "pose"): "goal"}))


def test_a_can_behind_a_slot_needs_collisions_to_be_out_of_reach(tmp_path):
    slot = ("(obstacle board-left :shape (box 0.01 0.225 0.25) :pose (0.74 0.1375 0.875)) "
            "(obstacle board-right :shape (box 0.01 0.225 0.25) :pose (0.74 -0.1375 0.875))")
    b, s = scene(tmp_path, CAN.format(x=0.87, y=0.0), slot)
    assert not b.evaluate("can-reach-object", ("can", "fetch"), s)  # the palm cannot pass the 0.05 m slot
    assert b.relaxed_view().evaluate("can-reach-object", ("can", "fetch"), s)  # kinematically it is in reach


def test_the_held_tool_is_the_last_link_of_the_chain(tmp_path):
    """After Augment every reach check uses the tool: a can beyond the gripper's reach is reached with a
    long hook held, and the tool's geometry is in the collision model."""
    near = "(region near :shape (box 0.12 0.12 0.12) :pose (0.80 0 0.811))"
    b, s = scene(tmp_path, CAN.format(x=1.15, y=0.0), HOOK, near, objects="can hook - physobj",
                 regions="near - pose", goal="(objectAtPose can near)")
    assert not b.evaluate("can-reach-object", ("can", "fetch"), s)
    h = holding(s, "hook")
    assert b.evaluate("has-hook", ("fetch",), h)
    assert b.evaluate("can-reach-object", ("can", "fetch"), h)
    names = [g.name for g in b.robot.geom.geometryObjects]
    assert any(n.startswith("held#") for n in names)
    assert any("hook for pull: grasp at" in n for n in b.notes)


@pytest.mark.parametrize("x", [0.9, 1.0])
def test_answers_are_memoised_and_deterministic(tmp_path, x):
    b, s = scene(tmp_path, CAN.format(x=x, y=0.0))
    first = b.evaluate("can-reach-object", ("can", "fetch"), s)
    b2, s2 = scene(tmp_path, CAN.format(x=x, y=0.0))
    assert b2.evaluate("can-reach-object", ("can", "fetch"), s2) == first
    sol1 = b.reach_solution("can", "fetch", s, "grasp")
    sol2 = b2.reach_solution("can", "fetch", s2, "grasp")
    assert (sol1 is None) == (sol2 is None)
    if sol1 is not None:
        assert np.allclose(sol1[0], sol2[0])
