"""The checked grasp: can the arm take this tool by this grasp and lift it, as the executor does?  Answered in the
robot model (no simulator), for Augment's candidates and for the executor.

    check_grasp(robot, grasp, what) -> GraspMotion | MotionFailure

The executor moves along a joint-space path to the pre-grasp configuration (`grasp.q_pre`), then along the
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
from .strokeplan import MotionFailure

GRASP_WAYPOINTS = 25
LIFT = 0.15  # m a tool is lifted straight up after the grasp
LIFT_SCALES = (1.0, 0.6, 0.3)
GRASP_LINE, LIFT_MOTION = "grasp line", "lift"


@dataclass(frozen=True)
class GraspMotion:
    """A checked grasp: `grasp_line` the line from the pre-grasp configuration into the grasp pose (None: none,
    the arm moves into `grasp.q` directly), `q_grasp` the configuration it ends in, `lift` the line up from it."""

    grasp_line: Line | None
    q_grasp: np.ndarray
    lift: Line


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
