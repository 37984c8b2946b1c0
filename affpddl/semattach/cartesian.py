"""Cartesian straight lines of the end effector in the robot model: the one line solver of planner and executor.

    cartesian_line(robot, q_start, end_pose, n, ...) -> Line        the line cut into n waypoints, each solved
                                                                    and checked; `line.ok`, else `line.failure`

The line from the end effector's (or `frame`'s) pose at `q_start` to `end_pose` is cut into `n` waypoints: position
linear, orientation along the geodesic.  Each is solved with `robot.ik` seeded by the previous solution (one start,
so that the path is continuous; once more with a longer budget and no stall exit where convergence is slow near a
singularity or a limit), then checked with `collides(q)` (default `robot.in_collision`; None: not checked), and no
joint may move more than `max_joint_step` rad between consecutive waypoints (continuous joints unwrapped: the
angles stay continuous across ±π).  Joint limits are the IK's own (it clamps to them).  A failure says at which
waypoint, why (`NO_IK`, `COLLISION`, `JUMP`) and against what (the IK error, the colliding pairs, the jump).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import pinocchio as pin

from .kinematics import RobotModel

NO_IK, COLLISION, JUMP = "no-ik", "collision", "jump"


@dataclass(frozen=True)
class LineFailure:
    """Why a line has no solution: at waypoint `waypoint` of `n` (1-based), `kind` (NO_IK, COLLISION, JUMP),
    and what: the IK's reason and error (m), the colliding pairs (robot model names), or the jump (rad)."""

    kind: str
    waypoint: int
    n: int
    reason: str = ""
    error: float = 0.0
    pairs: tuple[tuple[str, str], ...] = ()
    jump: float = 0.0

    def __str__(self) -> str:
        at = f"waypoint {self.waypoint}/{self.n}"
        if self.kind == NO_IK:
            return f"no IK solution at {at} ({self.reason}, error {self.error:.4f} m)"
        if self.kind == COLLISION:
            return f"{at} collides in the robot model: {list(self.pairs[:3])}"
        return f"a joint jumps {self.jump:.2f} rad at {at}"


@dataclass(frozen=True)
class Line:
    """A solved line: `angles` the arm's joint values at each waypoint (robot model order, n + 1 of them, the first
    at the start; continuous joints unwrapped), or `failure` (then `angles` holds the waypoints solved before it)."""

    angles: tuple[np.ndarray, ...]
    failure: LineFailure | None = None
    end_pose: np.ndarray = field(default=None, repr=False)

    @property
    def ok(self) -> bool:
        return self.failure is None

    def configurations(self, robot: RobotModel) -> list[np.ndarray]:
        """The waypoints as model configurations (Pinocchio q)."""
        return [robot.from_angles(a) for a in self.angles]


def start_configuration(robot: RobotModel, q_start) -> tuple[np.ndarray, np.ndarray]:
    """(q, angles) of a start given as a Pinocchio q (nq values) or one value per arm joint (nv values)."""
    q_start = np.asarray(q_start, dtype=float)
    if len(q_start) == robot.nq and robot.nq != robot.nv:
        return q_start, robot.to_angles(q_start)
    if len(q_start) == robot.nv:
        return robot.from_angles(q_start), q_start.copy()
    raise ValueError(f"start_q has {len(q_start)} values; expected nq={robot.nq} or nv={robot.nv}")


def cartesian_line(robot: RobotModel, q_start, end_pose: np.ndarray, n: int = 25, *,
                   max_joint_step: float = 0.35, collides: Callable[[np.ndarray], bool] | None = None,
                   check: bool = True, frame: str | None = None) -> Line:
    """The line from the pose at `q_start` to `end_pose` (module docstring); `check` False: no collision check,
    `collides` None: `robot.in_collision`."""
    q, angles0 = start_configuration(robot, q_start)
    collides = (robot.in_collision if collides is None else collides) if check else None
    cont = ~np.asarray(robot._bounded, dtype=bool)
    T0 = robot.fk(q, frame)
    T1 = np.asarray(end_pose, dtype=float)
    w = pin.log3(T0[:3, :3].T @ T1[:3, :3])
    path = [np.asarray(angles0, dtype=float)]
    q_prev = q
    for i in range(1, n + 1):
        t = i / n
        T = np.eye(4)
        T[:3, :3] = T0[:3, :3] @ pin.exp3(w * t)
        T[:3, 3] = T0[:3, 3] + (T1[:3, 3] - T0[:3, 3]) * t
        res = robot.ik(T, q_prev, starts=1, frame=frame)
        if not res.success:  # slow convergence near a singularity or a limit: longer from the same seed (and
            # no stagnation exit: its iterates are the first call's, so the answers are those without one)
            res = robot.ik(T, q_prev, starts=1, frame=frame, max_iter=500, stall=False)
        if not res.success:
            return Line(tuple(path), LineFailure(NO_IK, i, n, res.reason, float(res.error)), T1)
        if collides is not None and collides(res.q):
            pairs = tuple(getattr(collides, "pairs", robot.colliding_pairs)(res.q))
            return Line(tuple(path), LineFailure(COLLISION, i, n, pairs=pairs), T1)
        a = robot.to_angles(res.q)
        prev = path[-1]
        a[cont] = prev[cont] + (a[cont] - prev[cont] + math.pi) % (2 * math.pi) - math.pi
        jump = float(np.max(np.abs(a - prev)))
        if jump > max_joint_step:
            return Line(tuple(path), LineFailure(JUMP, i, n, jump=jump), T1)
        path.append(a)
        q_prev = res.q
    return Line(tuple(path), None, T1)
