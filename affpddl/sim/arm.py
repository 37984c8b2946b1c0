"""The arm's physical moves in a simulated world: joint commands, joint-space moves, Cartesian lines, blocked.

Control.  The arm is driven by PyBullet's position motors with the URDF's efforts as force limits
(`POSITION_CONTROL`, a velocity constraint whose impulse per step is capped at effort × dt, with the interpolated
path's velocity as feed-forward) and its motions are timed so that no joint exceeds the URDF's velocity limit.
The arm is never teleported while it moves: it is a dynamic multibody whose links push what they touch through
contacts, and what pushes back (a heavy body, a wall) slows or stops it within its efforts.  A body moves only
because something touches it.  `set_arm` is the one kinematic reset (for setting up a state), and the motors then
hold the arm there.

A move is blocked when a robot link penetrates an obstacle it was not allowed to touch (`contacts.robot_hit`
after every step), or when the arm ends away from its goal; `last_failure` then says which.

`ArmMoves` is a mixin of `SimWorld` (affpddl.sim.world), whose state it reads and sets: the robot's id, the arm's
joint indices, efforts, velocity limits and continuous joints (set by affpddl.sim.robot.add_robot), the held body.
`move_linear` calls `self.linear_path` and `self.move_arm`, so that a subclass that watches those sees every move.
"""

from __future__ import annotations

import math
from typing import Callable, Iterable, Sequence

import numpy as np

from affpddl.semattach.cartesian import cartesian_line
from affpddl.sim.contacts import robot_hit
from affpddl.sim.physics import inverse, pb

POSITION_GAIN = 0.3  # PyBullet motor kp (fraction of the position error corrected per step)
VELOCITY_GAIN = 1.0  # kd: the interpolated velocity is fed forward in full
ACCELERATION = 1.5  # rad/s² (m/s²): the joints' acceleration limit for smooth joint-space moves (as Fetch's MoveIt)


class ArmMoves:
    """The arm's measured state, its kinematic reset, and its physical moves (module docstring)."""

    # ------------------------------------------------------------------------------------------------ joints --
    def arm_angles(self) -> np.ndarray:
        """The measured arm joint values, in `arm_joints` order."""
        states = pb.getJointStates(self.robot, self._arm_idx, physicsClientId=self.client)
        return np.array([s[0] for s in states])

    def arm_velocities(self) -> np.ndarray:
        states = pb.getJointStates(self.robot, self._arm_idx, physicsClientId=self.client)
        return np.array([s[1] for s in states])

    def set_arm(self, q_angles: Sequence[float]) -> None:
        """Kinematic reset of the arm (one value per arm joint, `arm_joints` order), at rest; the motors then hold
        it there.  A held body is carried along (its pose relative to the gripper kept)."""
        q = np.asarray(q_angles, dtype=float)
        if q.shape != (len(self._arm_idx),):
            raise ValueError(f"expected {len(self._arm_idx)} arm joint values, got {q.shape}")
        rel = None
        if self._attached is not None:
            rel = inverse(self.gripper_pose()) @ self.body_pose(self._attached[0])
        for j, v in zip(self._arm_idx, q):
            pb.resetJointState(self.robot, j, float(v), 0.0, physicsClientId=self.client)
        self._command(q, np.zeros_like(q))
        if rel is not None:
            self.set_body_pose(self._attached[0], self.gripper_pose() @ rel)

    def _command(self, q: np.ndarray, v: np.ndarray) -> None:
        self._target = np.array(q, dtype=float)
        n = len(self._arm_idx)
        pb.setJointMotorControlArray(self.robot, self._arm_idx, pb.POSITION_CONTROL,
                                     targetPositions=[float(x) for x in q], targetVelocities=[float(x) for x in v],
                                     forces=[float(x) for x in self._effort], positionGains=[POSITION_GAIN] * n,
                                     velocityGains=[VELOCITY_GAIN] * n, physicsClientId=self.client)


    # ------------------------------------------------------------------------------------------------- moves --
    def move_arm(self, waypoints: Sequence[Sequence[float]], steps_per_segment: int = 60, *,
                 allowed: Iterable[str] = (), hold: float = 0.5, tolerance: float = 0.01,
                 smooth: bool = True) -> bool:
        """Drive the arm through joint-space waypoints (one value per arm joint each), with physics.

        Each segment (from the measured configuration to the first waypoint, then between waypoints) takes at
        least `steps_per_segment` physics steps, more if a joint would exceed its velocity limit or, `smooth`,
        the acceleration limit `ACCELERATION`.  `smooth` (joint-space moves between distant waypoints): each
        segment goes from rest to rest along a minimum-jerk profile, so that a heavy tool in the hand is not
        jerked at full speed into a stop (the position motors would then overshoot and swing).  Not `smooth`
        (a dense path, as a Cartesian line): linear interpolation at constant velocity.  After the last waypoint
        the arm gets up to `hold` seconds to settle at it.
        Returns False and stops (holding the arm where it is) when a robot link penetrates an obstacle not named
        in `allowed`, or when the arm ends more than `tolerance` rad (or m) from the last waypoint (something
        blocked it); `last_failure` says which.  Touching bodies is what the arm is for and never fails.
        """
        self.last_failure = None
        allowed = tuple(allowed)
        current = self.arm_angles()
        dt = self.time_step
        for w in waypoints:
            goal = np.asarray(w, dtype=float)
            if goal.shape != current.shape:
                raise ValueError(f"a waypoint has {goal.shape} values, expected {current.shape}")
            delta = goal - current
            need = float(np.max(np.abs(delta) / self._velocity)) / dt if len(delta) else 0.0
            if smooth and len(delta):  # minimum jerk: peak velocity 1.875 D/T, peak acceleration 5.774 D/T²
                need = max(1.875 * need, math.sqrt(5.774 * float(np.max(np.abs(delta))) / ACCELERATION) / dt)
            n = max(int(steps_per_segment), int(math.ceil(need - 1e-9)), 1)
            T = n * dt
            for k in range(1, n + 1):
                if smooth:
                    t = k / n
                    s_, ds = t ** 3 * (10 - 15 * t + 6 * t * t), 30 * t * t * (1 - t) ** 2 / T
                    self._command(current + delta * s_, delta * ds)
                else:
                    self._command(current + delta * (k / n), delta / T)
                if not self._step_clear(allowed):
                    return False
            current = goal
        self._command(current, np.zeros_like(current))
        for _ in range(int(round(hold / self.time_step))):
            err = float(np.max(np.abs(self.arm_angles() - current)))
            if err < 1e-3 and float(np.max(np.abs(self.arm_velocities()))) < 1e-2:
                break
            if not self._step_clear(allowed):
                return False
        err = float(np.max(np.abs(self.arm_angles() - current)))
        if err > tolerance:
            self.last_failure = f"the arm stopped {err:.3f} from its goal (blocked)"
            return False
        return True

    def _step_clear(self, allowed) -> bool:
        """One physics step; False (the arm stopped, `last_failure` set) when a link hit a forbidden obstacle."""
        self.step()
        hit = robot_hit(self, allowed)
        if hit is None:
            return True
        self._stop()
        self.last_failure = f"{hit.link_a} hit {hit.b} at t={self.time:.3f} s"
        return False

    def _stop(self) -> None:
        self._command(self.arm_angles(), np.zeros(len(self._arm_idx)))

    def move_linear(self, robot_model, start_q, end_pose: np.ndarray, n: int = 30, *, speed: float = 0.1,
                    allowed: Iterable[str] = (), max_joint_step: float = 0.35, frame: str | None = None,
                    check_model_collisions: bool = True, collides: Callable | None = None) -> bool:
        """A Cartesian straight line of the end effector (or `frame`) from its pose at `start_q` to `end_pose`.

        `start_q` is a configuration of `robot_model` (its Pinocchio q, nq values), or one value per arm joint
        (nv values), or None for the arm's present configuration.  The line is cut into `n` waypoints (position
        linear, orientation along the geodesic); each is solved with robot_model.ik seeded by the previous
        solution (one start, so the path is continuous; continuous joints unwrapped), and checked against the
        model's own obstacles with robot_model.in_collision (`check_model_collisions`; `collides(q)` instead when
        given), all before anything moves (`linear_path`, affpddl.semattach.cartesian).  Then, if the arm is not at `start_q`, it is first
        brought there in joint space, and the waypoints are executed with `move_arm` at `speed` m/s.  False when
        a waypoint has no IK solution or collides in the model, or a joint would jump more than `max_joint_step`
        between waypoints (nothing has moved then), or `move_arm` fails; `last_failure` says which."""
        path = self.linear_path(robot_model, start_q, end_pose, n, max_joint_step=max_joint_step, frame=frame,
                                check_model_collisions=check_model_collisions, collides=collides)
        if path is None:
            return False
        T0 = robot_model.fk(robot_model.from_angles(np.asarray(path[0])[self._to_model(robot_model)]), frame)
        length = float(np.linalg.norm(np.asarray(end_pose, dtype=float)[:3, 3] - T0[:3, 3]))
        steps = max(1, int(math.ceil(length / n / speed / self.time_step)))
        waypoints = path[1:]
        here = self.arm_angles()
        start = path[0]
        if float(np.max(np.abs(here - start))) > 1e-3:
            waypoints = [start] + waypoints
        return self.move_arm(waypoints, steps, allowed=allowed, smooth=False)

    def _to_model(self, robot_model) -> list[int]:
        return [self.arm_joints.index(j) for j in robot_model.arm_joints]

    def linear_path(self, robot_model, start_q, end_pose: np.ndarray, n: int = 30, *, max_joint_step: float = 0.35,
                    frame: str | None = None, check_model_collisions: bool = True,
                    collides: Callable | None = None) -> list[np.ndarray] | None:
        """The joint-space waypoints (simulator order, n + 1 of them, the first at `start_q`) of `move_linear`'s
        line, computed and checked in the model without moving anything (`motions.cartesian_line`, the model's one
        line solver); None (`last_failure` says why) when the line has no continuous, collision-free solution."""
        self.last_failure = None
        line = cartesian_line(robot_model, self._model_start(robot_model, start_q), end_pose, n,
                              max_joint_step=max_joint_step, collides=collides, check=check_model_collisions,
                              frame=frame)
        if not line.ok:
            self.last_failure = str(line.failure)
            return None
        return self.to_sim_angles(robot_model, line.angles)

    def _model_start(self, robot_model, start_q) -> np.ndarray:
        """A line's start for the model: `start_q` (nq or nv values), or the arm's measured angles in model order."""
        if set(robot_model.arm_joints) != set(self.arm_joints):
            raise ValueError(f"the robot model's arm {tuple(robot_model.arm_joints)} is not the simulated arm "
                             f"{self.arm_joints}")
        return self.arm_angles()[self._to_model(robot_model)] if start_q is None else start_q

    def to_sim_angles(self, robot_model, angles) -> list[np.ndarray]:
        """Joint values in the robot model's order (one array per waypoint) in the simulator's arm order."""
        to_sim = [tuple(robot_model.arm_joints).index(j) for j in self.arm_joints]
        return [np.asarray(a)[to_sim] for a in angles]
