"""The checked grasp: can the arm take this tool by this grasp and lift it, as the executor does?  Answered in the
robot model (no simulator), for Augment's candidates and for the executor.

    check_path(robot, start, grasp, what) -> Motion | MotionFailure    the path to the pre-grasp configuration
    check_grasp(robot, grasp, what) -> GraspMotion | MotionFailure

The executor moves along a joint-space path to the pre-grasp configuration (`grasp.q_pre`): the one `check_path`
plans from the hub (motions.hub, where the arm rests; motions.plan with PATH_LIMITS, seeded, so that the planner's
check and the executor's move are the same path, waypoint for waypoint), in the robot model with the hand empty
and the tool out of the way; a grasp with no such path is PRE_GRASP_PATH's failure, naming the colliding pairs when
the pre-grasp configuration itself is not free.  Then it moves along the
Cartesian line into the grasp pose (`grasp.pick`), GRASP_WAYPOINTS waypoints, unchecked for collisions (the open
hand passes around the part it closes on; the model's fingers are fixed closed); where that line has no continuous
IK it moves into the grasp's configuration `grasp.q` directly.  Having closed the hand it lifts the tool straight
up by LIFT, or by 0.6 or 0.3 of it where the arm's reach ends below that (unchecked too: the tool leaves its
support).  A grasp whose lift has no line at all cannot be carried out: MotionFailure("lift", ...), the waypoint
and the IK error of the shortest lift's line.  Configurations are robot-model q vectors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .cartesian import Line, cartesian_line
from .motions import PATH_LIMITS, Collisions, Motion, plan
from .strokeplan import MotionFailure

GRASP_WAYPOINTS = 25
LIFT = 0.15  # m a tool is lifted straight up after the grasp
LIFT_SCALES = (1.0, 0.6, 0.3)
GRASP_LINE, LIFT_MOTION, PRE_GRASP_PATH = "grasp line", "lift", "path to the pre-grasp"


@dataclass(frozen=True)
class GraspMotion:
    """A checked grasp: `grasp_line` the line from the pre-grasp configuration into the grasp pose (None: none,
    the arm moves into `grasp.q` directly), `q_grasp` the configuration it ends in, `lift` the line up from it."""

    grasp_line: Line | None
    q_grasp: np.ndarray
    lift: Line


def check_path(robot, start: np.ndarray, grasp, what: str) -> Motion | MotionFailure:
    """The joint-space path from `start` (the hub) to the grasp's pre-grasp configuration, in the robot model as
    placed (the tool out of the way, nothing held); `what` names the grasp in a failure."""
    q_pre = grasp.q_pre
    if q_pre is None:
        return MotionFailure(PRE_GRASP_PATH, what, "no pre-grasp configuration")
    collides = Collisions(robot, start)
    if collides(start):
        pairs = ", ".join(f"{a}–{b}" for a, b in collides.pairs(start)[:3])
        return MotionFailure(PRE_GRASP_PATH, what, f"the start configuration collides ({pairs})")
    if collides(q_pre):
        pairs = ", ".join(f"{a}–{b}" for a, b in collides.pairs(q_pre)[:3])
        return MotionFailure(PRE_GRASP_PATH, what, f"the pre-grasp configuration collides ({pairs})")
    motion = plan(robot, start, q_pre, **PATH_LIMITS)
    if motion is None:
        return MotionFailure(PRE_GRASP_PATH, what, f"no collision-free path from the hub found in "
                                                    f"{PATH_LIMITS['iterations']} RRT-Connect iterations")
    return motion


def check_grasp(robot, grasp, what: str) -> GraspMotion | MotionFailure:
    """The grasp's motions (module docstring); `what` names the grasp in a failure (e.g. "grasp of hook")."""
    line = None
    if grasp.q_pre is not None:
        line = cartesian_line(robot, grasp.q_pre, grasp.pick, GRASP_WAYPOINTS, check=False)
        line = line if line.ok else None
    q = robot.from_angles(line.angles[-1]) if line is not None else grasp.q
    if q is None:
        return MotionFailure(GRASP_LINE, what, "no configuration at the grasp pose")
    last = None
    for scale in LIFT_SCALES:
        up = np.asarray(grasp.pick, dtype=float).copy()
        up[2, 3] += LIFT * scale
        lift = cartesian_line(robot, q, up, GRASP_WAYPOINTS, check=False)
        if lift.ok:
            return GraspMotion(line, q, lift)
        last = lift
    return MotionFailure(LIFT_MOTION, what, str(last.failure), last.failure)
