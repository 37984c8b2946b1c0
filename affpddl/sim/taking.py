"""The executor's arm and hand leaves: moves of the arm in the world, reaching, taking a body or a tool, letting go.

Every move is planned in the planner's robot model (the backend's, with what the hand holds) and carried out in
the simulated world (affpddl.sim.world.SimWorld) with physics: joint-space paths of the motion model
(`motions.plan` / `motions.execute`: straight segments, a carrying pose CARRY above, RRT-Connect; to a grasp,
the path the planner checked from the hub, motions.hub), Cartesian lines
(`SimWorld.linear_path` / `move_linear`, the model's one line solver) for approaches, lifts by LIFT and put-downs.
A grasp takes the tool as planned, along the grasp line and the lift Augment checked (`GeometricBackend.
grasp_motion`, affpddl.semattach.graspplan), and pins it in the backend (`GeometricBackend.pinned`) while it is held; a tool let go is first put back
where it was taken from, PUT_DOWN above its support (affpddl.sim.execute's docstring says why).

`Taking` is a mixin of `Executor` (affpddl.sim.execute), whose state it uses: the domain, problem, backend and
robot model, the world `sim`, the joint orders `to_sim` / `to_model`, the grasps taken.
"""

from __future__ import annotations

import math

import numpy as np

from affpddl.model.state import State
from affpddl.semattach.contract import GRASP
from affpddl.semattach.hand import HeldTool
from affpddl.semattach.motions import CARRY, PATH_LIMITS, Collisions, Motion, execute, plan
from affpddl.semattach.graspplan import LIFT, PRE_GRASP_PATH
from affpddl.semattach.grasps import tip_frame
from affpddl.semattach.strokeplan import APPROACHES, RETREAT

RRT_TRIES = 3  # approach candidates given to the RRT when none is joined by straight segments
RRT_ITERATIONS = 300  # per approach candidate (a feasible one is found in a few dozen)
APPROACH_SPEED = 0.08  # m/s of the gripper on an approach line
PUT_DOWN = 0.01  # m above where it was taken from that a tool is let go
AT_START = 0.02  # rad: the arm this near a checked path's start (every joint) runs that path from where it is


class Taking:
    """The arm's moves and the leaves that take and release bodies and tools (module docstring)."""

    # ------------------------------------------------------------ the arm --
    def angles(self, q) -> np.ndarray:
        """Model configuration -> simulator joint angles (sim order)."""
        return np.asarray(self.robot.to_angles(q))[self.to_sim]

    def q_now(self) -> np.ndarray:
        return self.robot.from_angles(np.asarray(self.sim.arm_angles())[self.to_model])

    def _home(self) -> np.ndarray:
        """Where the arm starts: the planner's hub (motions.hub, `GeometricBackend.hub`), from which it checked
        the path to every grasp."""
        q = self.backend.hub()
        if q is None:
            raise RuntimeError("no collision-free home configuration for the arm")
        return q

    def go(self, q, allowed=()) -> bool:
        """Move to q along a collision-free joint-space path of the model (RRT-Connect), with physics."""
        motion = plan(self.robot, self.q_now(), q)
        if motion is None:
            self.sim.last_failure = "no collision-free path for the arm"
            return False
        return execute(motion, self.sim, self.angles, allowed=allowed)

    def line(self, pose: np.ndarray, *, check: bool = True, allowed=(), speed: float = 0.08) -> bool:
        """A Cartesian line of the gripper to pose, checked in the model (with a held tool against the robot
        too) unless not `check`."""
        return self.sim.move_linear(self.robot, None, pose, n=25, speed=speed, allowed=allowed,
                                    check_model_collisions=check, collides=Collisions(self.robot, self.q_now()))


    # -------------------------------------------------------- taking, letting go --
    def grasp_tool(self, tool: str, state: State, following: str | None) -> bool:
        held = self.backend.tool_in_hand(tool, state)
        if held is None:  # judged again where it lies now (it settled or was moved): no grasp's motions pass
            self.sim.last_failure = f"no grasp of {tool} where it lies now has motions that pass"
            return False
        mode = following if following in held.grasps else next(iter(held.grasps))
        g = held.grasps[mode]
        self.backend.hand.empty()
        self.backend.place(state, ignore=(tool,))
        if not self._to_pre_grasp(tool, g, state):
            return False
        self.sim.reach_around(tool)  # the open fingers pass around the part they close on
        # the grasp's checked motions (graspplan.py): its line into the grasp pose, else its configuration
        # directly; then its lift
        planned = self.backend.grasp_motion(tool, g)
        path = None
        if planned is not None and planned.grasp_line is not None:
            path = self.sim.to_sim_angles(self.robot, planned.grasp_line.angles)
            self.ran.append(("grasp line", planned.grasp_line.angles))
        elif planned is None:
            path = self.sim.linear_path(self.robot, None, g.pick, n=25, check_model_collisions=False)
        if path is not None:
            moved = self._glide(path, float(np.linalg.norm(g.pick[:3, 3] - self.sim.gripper_pose()[:3, 3])))
        else:  # no continuous IK along the line (a limit on the way): the grasp's own configuration, directly
            moved = g.q is not None and self.sim.move_arm([self.angles(g.q)])
        if not moved:
            self.sim.withdraw()
            return False
        self.sim.attach(tool)
        self.mode = mode
        self.grasps[tool] = g
        self._pin(tool, held, g, state)
        return self._lift(g.pick, planned)

    def _to_pre_grasp(self, tool: str, g, state: State) -> bool:
        """Move to the grasp's pre-grasp configuration along the path the planner checked from the hub
        (`GeometricBackend.grasp_path`: the same waypoints, recomputed only when the observed world differs from
        the predicted one); from elsewhere (a re-plan after a failed action), back to the hub first; with no
        such path, any collision-free path from here."""
        path = self.backend.grasp_path(tool, g, state)
        if path is None:
            return self.go(g.q_pre)
        if float(np.max(np.abs(self.q_now_angles() - self.robot.to_angles(path.start)))) > AT_START:
            back = self._path_from_here(path.start)
            if back is None:
                return self.go(g.q_pre)
            path = back.then(path)
        self.ran.append((PRE_GRASP_PATH, [self.robot.to_angles(q) for q in path.path]))
        return execute(path, self.sim, self.angles)

    def _path_from_here(self, q) -> Motion | None:
        """A collision-free path from where the arm is to q (PATH_LIMITS); when there is none and the arm stands
        in collision in the model (stopped against an obstacle, within the model's clearance), it first moves
        straight up out of it (`_lift`), then plans again."""
        motion = plan(self.robot, self.q_now(), q, **PATH_LIMITS)
        if motion is None and Collisions(self.robot, self.q_now())(self.q_now()):
            self._lift(self.sim.gripper_pose())
            motion = plan(self.robot, self.q_now(), q, **PATH_LIMITS)
        return motion

    def q_now_angles(self) -> np.ndarray:
        """The arm's measured joint values in the robot model's order."""
        return np.asarray(self.sim.arm_angles())[self.to_model]

    def _glide(self, path, length: float) -> bool:
        """Move along a Cartesian line's checked waypoints (`SimWorld.linear_path`) at APPROACH_SPEED, the
        line `length` m long: from rest to rest at constant speed, for approaches, lifts and retreats."""
        steps = max(1, math.ceil(length / (len(path) - 1) / APPROACH_SPEED / self.sim.time_step))
        return self.sim.move_arm(path[1:], steps, smooth=False)

    def _pin(self, tool: str, held: HeldTool, g, state: State) -> None:
        """From now on the backend's model of the tool in the hand is the grasp taken: its modes held the same
        way (the same tool-in-gripper transform), with their contacts.  Left to itself the backend would judge
        the tool again whenever a body moved (the prototype's targets move with it) and might hold it otherwise
        in the model than it is held in the hand.  The other modes use the same grasp (`ToolUse.held_as`), not
        the candidates kept for them: in an observed world the tool is ranked afresh, its kept candidates the
        first again."""
        grasps = {}
        for mode in held.candidates:  # every mode the tool held so serves: its candidate of that grasp, any rank
            k = self.backend.held_as(tool, state, g, mode)
            if k is not None:
                grasps[mode] = self.backend.candidate_grasp(tool, state, mode, k)
        self.backend.pinned[tool] = HeldTool(tool, grasps, {m: [tip_frame(v)] for m, v in grasps.items()})
        self.backend.hand.refresh()  # attach the pinned grasp's geometry on the next check

    def _lift(self, pose: np.ndarray, planned=None) -> bool:
        """Straight up from pose: along the grasp's checked lift (`planned`, graspplan.py) when the arm is where
        it begins; otherwise by LIFT, or less where the arm's reach ends below that."""
        if planned is not None and float(np.max(np.abs(self.q_now_angles() - planned.lift.angles[0]))) < 0.01:
            self.ran.append(("lift", planned.lift.angles))
            lift = self.sim.to_sim_angles(self.robot, planned.lift.angles)
            return self._glide(lift, float(self.robot.fk(self.robot.from_angles(planned.lift.angles[-1]))[2, 3]
                                           - self.robot.fk(planned.q_grasp)[2, 3]))
        for h in (LIFT, 0.6 * LIFT, 0.3 * LIFT):
            lift = pose.copy()
            lift[2, 3] += h
            path = self.sim.linear_path(self.robot, None, lift, n=25, check_model_collisions=False)
            if path is not None:
                return self._glide(path, h)
        return False

    def pick(self, body: str, state: State) -> bool:
        sol = self.backend.reach_solution(body, self.backend.robot_name, state, GRASP)
        if sol is None:
            return False
        q, C, F = sol
        G = F @ np.linalg.inv(C)
        self.backend.place(state, ignore=(body,))
        if not self.approach(G, q, [-G[:3, 0], np.array([0.0, 0.0, 1.0])], state, ignore=(body,), take=body):
            self.sim.withdraw()
            return False
        self.sim.attach(body)
        return self._lift(G)

    def approach(self, G: np.ndarray, q, offsets, state: State, ignore=(), take: str | None = None) -> bool:
        """Move to a collision-free pose an APPROACHES distance away from G along one of `offsets` from which
        the straight line into G is collision-free, then along that line; when no such pose can be reached (a
        large tool at the edge of the arm's reach has no room to back off), along a collision-free joint-space
        path into G's configuration q itself.  Paths are first sought as straight joint-space segments (with a
        carrying pose above), for every candidate in order, then with the RRT (at most RRT_TRIES candidates, the
        pre-poses farthest off G first).
        `take`: a body to grasp at G; the open hand passes around it on the last move in (`reach_around`)."""
        self.backend.place(state, ignore=ignore)
        here = self.q_now()
        candidates = []  # (configuration to reach, its pose, the checked line from it into G or None)
        for distance in APPROACHES:
            for v in offsets:
                pre = G.copy()
                pre[:3, 3] += distance * np.asarray(v, dtype=float) / np.linalg.norm(v)
                res = self.robot.ik(pre, q, collision_free=True)
                line = None if not res.success else \
                    self.sim.linear_path(self.robot, res.q, G, n=25, collides=Collisions(self.robot, here))
                if line is not None:  # else no pose there, or no collision-free straight line from it into G
                    candidates.append((res.q, pre, line))
        if not Collisions(self.robot, here)(q):
            candidates.append((q, G, None))
        if not candidates:
            self.sim.last_failure = "no collision-free approach pose"
            return False
        return self._approach_through(candidates, G, state, take)

    def _approach_through(self, candidates, G: np.ndarray, state: State, take: str | None = None) -> bool:
        """`approach`'s moves over its candidates (configuration, pose, the checked line from it into G in the
        simulator's joint order, or None: the configuration is G's)."""
        for rrt in (False, True):
            # the RRT first toward the pre-poses farthest off G: in freer space, it joins them more easily
            order = candidates if not rrt else sorted(
                candidates, key=lambda c: -float(np.linalg.norm(c[1][:3, 3] - G[:3, 3])))
            for k, (target, pose, line) in enumerate(order):
                if rrt and k >= RRT_TRIES:
                    break
                motion = self._path_to(target, pose, rrt)
                if motion is None:
                    continue
                if line is None:  # the motion goes into G itself
                    if take is not None:
                        self.sim.reach_around(take)
                    return execute(motion, self.sim, self.angles)
                if not execute(motion, self.sim, self.angles):
                    return False
                if take is not None:
                    self.sim.reach_around(take)
                return self._glide(line, float(np.linalg.norm(G[:3, 3] - pose[:3, 3])))  # the line checked there
        self.sim.last_failure = "no collision-free path to an approach pose"
        return False

    def _path_to(self, q, pose: np.ndarray, rrt: bool = True) -> Motion | None:
        """A collision-free joint-space motion from here to q (the arm at `pose`): unless `rrt`, a straight
        segment, or two through a carrying pose CARRY above it; with `rrt`, RRT-Connect (RRT_ITERATIONS)."""
        if rrt:
            return plan(self.robot, self.q_now(), q, iterations=RRT_ITERATIONS)
        motion = plan(self.robot, self.q_now(), q, iterations=0)
        if motion is None:
            above = pose.copy()
            above[2, 3] += CARRY
            up = self.robot.ik(above, q, collision_free=True)
            first = plan(self.robot, self.q_now(), up.q, iterations=0) if up.success else None
            second = plan(self.robot, up.q, q, iterations=0) if first is not None else None
            motion = first.then(second) if second is not None else None
        return motion

    def release(self, body: str, state: State) -> bool:
        """Let go of the body: a tool is first put back where it was taken from (`_put_back`), where the
        planner's model has it once released (it knows no other pose for it), unless something lies there now;
        then the hand opens and withdraws."""
        put = body in self.grasps and self._put_back(body, self.grasps[body], state)
        self.grasps.pop(body, None)
        self.sim.detach()
        self.backend.pinned.pop(body, None)
        self.sim.settle(0.5)
        if put:
            self._lift(self.sim.gripper_pose())
            return True
        back = self.sim.gripper_pose().copy()
        back[:3, 3] -= back[:3, 0] * RETREAT
        back[2, 3] += 0.05
        self.line(back, check=False)
        return True

    def _put_back(self, tool: str, g, state: State) -> bool:
        """Carry the held tool to above the pose it was grasped at (a collision-free path with the tool) and
        lower it there to PUT_DOWN above its support; False (nothing moved, or the arm stopped) when that pose
        is taken by another body or cannot be reached."""
        self.backend.place(state)
        if self.backend.world.collides(tool, self.backend.base_poses[tool], self.backend.poses(state)):
            return False
        self.backend.hold(tool, state)
        above = g.pick.copy()
        above[2, 3] += LIFT
        res = self.robot.ik(above, g.q_pre if g.q_pre is not None else self.q_now(), collision_free=True)
        if not res.success or not self.go(res.q):
            return False
        down = g.pick.copy()
        down[2, 3] += PUT_DOWN
        path = self.sim.linear_path(self.robot, None, down, n=25, check_model_collisions=False)
        if path is None:
            return False
        return self._glide(path, LIFT - PUT_DOWN)
