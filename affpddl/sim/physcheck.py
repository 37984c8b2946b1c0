"""The physics check (`--physics-check`): does a checked stroke, run in PyBullet, do what the action's effect says?

    PhysicsCheck(scene, base_dir).check(backend, motion, state) -> PhysicsFailure | None     (None: confirmed)

A stroke the reach checks found (strokeplan.StrokeMotion: its approach, stroke and retreat lines, the bodies'
poses it was checked in, the held tool's T_tool_in_gripper) is rolled out in a fresh PyBullet world of the scene
(affpddl.sim.world.SimWorld: DIRECT mode, its own client, the fixed time step physics.TIME_STEP, so the same
rollout gives the same answer), with the free bodies at the poses the stroke was checked in and the arm set at
the stroke's first configuration (the pre-engage one, else the engage), the held tool placed in the gripper at
T_tool_in_gripper and attached as the executor attaches a grasped tool (`Grasping.attach`: a fixed constraint,
the hand's collisions with it off).  After SETTLE s with the arm held, the lines run as the executor runs them
(affpddl.sim.strokes: the approach at taking.APPROACH_SPEED, the stroke at STROKE_SPEED, the retreat), and
SETTLE_AFTER s of physics follow.  The stroke is confirmed when

- every line ran: no robot link hit an obstacle and the arm reached each line's end (`ArmMoves.move_arm`); a
  line that stops names what the arm and the held tool were pressed on at that moment;
- the body ends where the action's effect puts it, by the goal check's own test (`GeometricBackend.
  position_at`: inside the region, within 0.01 m of a sampled pose); a miss is told as how far short of the
  target centre along the stroke and how far aside;
- no free body tips (its vertical axis turned more than TIP from where it settled) or falls off its support
  (more than FALL lower).

A rejection is a `PhysicsFailure` (a strokeplan.MotionFailure of the motion "physics"), told as "physics: the can
ended 3 cm short of pose-1"; the planner then tries the next stroke, then the next candidate use, as after any
failed motion check (affpddl.semattach.reach).  Rollouts are memoised within a plan by the stroke's geometry: the
same stroke of the same body to the same target (the target's pose within 2 mm, whatever it is named: the tree
names a sampled pose otherwise than the search; its pre-engage, engage and end gripper poses within 2 mm and 1
degree, strokeplan's SAME_POSITION and SAME_ANGLE), in a world the executor takes for the one it was checked in
(strokeplan.checked_in: every body within the same tolerance, the tool held the same way) is rolled out once -- so
that a condition the executor evaluates in the observed world, a hair away from the predicted one, gets the verdict
the plan was made with (a stroke whose outcome is near the target's tolerance would otherwise flip with it).  `rollouts` and `seconds` (CPU) count the work done.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from affpddl.semattach.strokeplan import (PHYSICS, SAME_POSITION, PhysicsFailure, StrokeMotion, checked_in,
                                         near)

SETTLE = 0.2  # s of physics with the arm held before the first line (the bodies come to rest on their supports)
SETTLE_AFTER = 0.5  # s after the last line (as the executor settles after a stroke)
STROKE_SPEED = 0.06  # m/s of the contact along a stroke (affpddl.sim.strokes runs the planned stroke so)
TIP = math.radians(20.0)  # a body whose vertical axis turned more than this has tipped
FALL = 0.05  # m: a body this much lower than where it settled has fallen off its support


@dataclass(frozen=True)
class Rollout:
    """One rollout's outcome: `failure` None when confirmed; where the body ended (`final`, world xyz)."""

    failure: PhysicsFailure | None
    final: tuple[float, float, float] | None


def factory(on: bool):
    """What the commands give `backend_for(..., physics=)` for `--physics-check` `on`: PhysicsCheck, else None."""
    return PhysicsCheck if on else None


class PhysicsCheck:
    """Rolls out checked strokes in PyBullet worlds of one scene (module docstring)."""

    def __init__(self, scene, base_dir: str | Path | None = None) -> None:
        self.scene = scene
        self.base_dir = None if base_dir is None else Path(base_dir)
        self._memo: dict[tuple, list[tuple[StrokeMotion, np.ndarray, Rollout]]] = {}
        self.rollouts = 0  # rollouts run (memoised ones not counted)
        self.seconds = 0.0  # CPU seconds spent in them

    def check(self, backend, motion: StrokeMotion, state) -> PhysicsFailure | None:
        """None when physics confirms the stroke in `state`, else why not (memoised by the stroke's geometry)."""
        return self.rollout(backend, motion, state).failure

    def rollout(self, backend, motion: StrokeMotion, state) -> Rollout:
        key = (motion.body, motion.mode, str(backend.held_tool(backend.robot_name, state)))
        goal = np.asarray(backend.target_pose(motion.body, motion.target, state), dtype=float)[:3, 3]
        for seen, where, out in self._memo.get(key, ()):
            if float(np.linalg.norm(where - goal)) <= SAME_POSITION and _same_stroke(backend.robot, seen, motion):
                return out
        t0 = time.process_time()
        try:
            out = self._run(backend, motion, state)
        finally:
            self.rollouts += 1
            self.seconds += time.process_time() - t0
        self._memo.setdefault(key, []).append((motion, goal, out))
        return out

    # ------------------------------------------------------------------------------------------- the rollout --
    def _run(self, backend, motion: StrokeMotion, state) -> Rollout:
        from affpddl.sim.world import SimWorld  # the simulator is imported only when a check runs

        robot = backend.robot
        what = f"{motion.mode} of {motion.body} to {motion.target}"
        tool = backend.held_tool(backend.robot_name, state)
        with SimWorld.from_scene(self.scene, self.base_dir) as sim:
            for body, T in motion.poses.items():
                if body in sim.bodies:
                    sim.set_body_pose(body, T)
            first = motion.pre if motion.pre is not None else motion.q_engage
            sim.set_arm(sim.to_sim_angles(robot, [robot.to_angles(first)])[0])
            if tool is not None and motion.held is not None and tool in sim.bodies:
                sim.set_body_pose(tool, sim.gripper_pose() @ motion.held)
                sim.attach(tool)
            free = [b for b in motion.poses if b in sim.bodies]
            sim.settle(SETTLE)
            settled = {b: sim.body_pose(b) for b in free}
            if motion.approach is not None:
                blocked = self._line(sim, robot, motion.approach.angles, _approach_speed(), tool)
                if blocked is not None:
                    return Rollout(PhysicsFailure(PHYSICS, what, f"the approach was stopped: {blocked}"), None)
            blocked = self._line(sim, robot, motion.stroke.angles, STROKE_SPEED, tool)
            if blocked is not None:
                return Rollout(PhysicsFailure(PHYSICS, what, f"the stroke was stopped: {blocked}"),
                               tuple(float(v) for v in sim.body_pose(motion.body)[:3, 3]))
            if motion.retreat is not None:
                self._line(sim, robot, motion.retreat.angles, _approach_speed(), tool)  # as the executor: unchecked
            sim.settle(SETTLE_AFTER)
            final = {b: sim.body_pose(b) for b in free}
        position = final[motion.body][:3, 3]
        where = tuple(float(v) for v in position)
        for b in free:
            tilt = _tilt(settled[b], final[b])
            if tilt > TIP:
                return Rollout(PhysicsFailure(PHYSICS, what, f"the {b} tipped over ({math.degrees(tilt):.0f}°)"),
                               where)
            if float(settled[b][2, 3] - final[b][2, 3]) > FALL:
                return Rollout(PhysicsFailure(PHYSICS, what, f"the {b} fell off its support"), where)
        if not backend.position_at(motion.target, position):
            return Rollout(PhysicsFailure(PHYSICS, what, _miss(backend, motion, state, position)), where)
        return Rollout(None, where)

    @staticmethod
    def _line(sim, robot, angles, speed: float, tool: str | None) -> str | None:
        """Run a checked line's waypoints (model angles) at `speed` m/s of the gripper, from where the arm is, as
        the executor runs a planned line; None when it ran, else what stopped it."""
        path = sim.to_sim_angles(robot, angles)
        ends = [robot.fk(robot.from_angles(angles[0])), robot.fk(robot.from_angles(angles[-1]))]
        length = float(np.linalg.norm(ends[1][:3, 3] - ends[0][:3, 3]))
        steps = max(1, math.ceil(length / max(len(path) - 1, 1) / speed / sim.time_step))
        waypoints = path[1:]
        if float(np.max(np.abs(sim.arm_angles() - path[0]))) > 1e-3:
            waypoints = [path[0]] + waypoints
        if sim.move_arm(waypoints, steps, smooth=False):
            return None
        short = float(np.linalg.norm(sim.gripper_pose()[:3, 3] - ends[1][:3, 3]))
        return f"{_pressed_on(sim, tool) or sim.last_failure}, {short * 100:.0f} cm before its end"


def _same_stroke(robot, a: StrokeMotion, b: StrokeMotion) -> bool:
    """The same stroke (its pre-engage, engage and end gripper poses near) in a world checked_in takes for the same
    (module docstring)."""
    if (a.pre is None) != (b.pre is None) or not checked_in(a, b.poses, b.held):
        return False
    if not (near(a.G, b.G) and near(a.end, b.end)):
        return False
    return a.pre is None or near(robot.fk(a.pre), robot.fk(b.pre))


def _approach_speed() -> float:
    """The executor's speed on an approach or a retreat line (affpddl.sim.taking.APPROACH_SPEED)."""
    from affpddl.sim.taking import APPROACH_SPEED as speed

    return speed


def _pressed_on(sim, tool: str | None) -> str:
    """What the arm and the held tool are pressed on now: "the arm was blocked by X" (the robot's own contacts
    with an obstacle or a body other than the tool), else "the held T was blocked by X"; "" when neither touches."""
    from affpddl.sim.contacts import contacts

    def others(name: str, exclude: set[str]) -> list[str]:
        found = []
        for c in contacts(sim, name):
            other = c.b if c.a == name else c.a
            if other not in exclude and other != "floor" and other not in found:
                found.append(other)
        return found

    skip = {tool} if tool is not None else set()
    arm = others(sim.robot_name, skip | {sim.robot_name})
    if arm:
        return f"the arm was blocked by {', '.join(arm)}"
    if tool is not None:
        jam = others(tool, {tool, sim.robot_name})
        if jam:
            return f"the held {tool} was blocked by {', '.join(jam)}"
    return ""


def _tilt(before: np.ndarray, after: np.ndarray) -> float:
    """The angle between a body's vertical axis (its frame's z) before and after."""
    c = float(np.clip(before[:3, 2] @ after[:3, 2], -1.0, 1.0))
    return math.acos(c)


def _miss(backend, motion: StrokeMotion, state, position: np.ndarray) -> str:
    """Where the body ended against the target's centre: "the can ended 3 cm short of pose-1[, 2 cm aside]"."""
    goal = backend.target_pose(motion.body, motion.target, state)[:3, 3]
    d = np.asarray(motion.d, dtype=float)
    delta = goal - np.asarray(position, dtype=float)
    delta[2] = 0.0
    along = float(delta @ d)
    aside = float(np.linalg.norm(delta - along * d))
    way = f"{abs(along) * 100:.0f} cm {'short of' if along >= 0 else 'beyond'} {motion.target}"
    if aside >= 0.005:
        way += f", {aside * 100:.0f} cm aside"
    return f"the {motion.body} ended {way}"
