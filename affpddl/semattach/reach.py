"""The reach checks of `GeometricBackend`: where the end effector (the bare gripper or the held tool) meets a body
and where a stroke that brings a body to a target ends, each answer a collision-free configuration of the robot
model; the one at a stroke's end only when the whole stroke is feasible (strokeplan.check_stroke: the engage, the
stroke line, the approach and the retreat the executor runs).

    reach_solution(body, robot, state, mode) -> (q, C, F) | None     the end effector at the body
    pose_solution(where, robot, state, mode) -> (q, C, F) | None     a stroke's end with the body arrived there
    stroke_motion(body, target, state, mode) -> StrokeMotion | None  that stroke's checked motions
    grasp_motion(tool, grasp) -> GraspMotion | None                  taking a tool by a grasp and lifting it
    grasp_path(tool, grasp, state) -> Motion | None                  the path from the hub to its pre-grasp
    transit(start, goal, state, what, rrt) -> Motion | MotionFailure a stroke's path to its approach
    hub() -> q | None                                                where the arm rests (motions.hub)

C is the contact frame in gripper_link, F the engage frame in the world (the contact on it).  The held tool's
candidates (tooluse.ToolUse) are tried in turn (`_over_candidates`): a candidate whose motions fail gives way to the
next.  `Reach` is mixed into GeometricBackend (backend.py), whose robot, world, state, hand and memo it reads.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from affpddl.model.state import State

from .contract import GRASP, POSE, PUSH
from .kinematics import pose_matrix
from .motions import FINGERTIP, PITCHES, Motion, frame_along, hub
from .graspplan import GraspMotion, check_grasp, check_path
from .strokeplan import (MotionFailure, PhysicsFailure, StrokeMotion, check_engage, check_stroke, check_transit,
                         checked_in, held_start, horizontal, other_engages)

ALIGNED = math.cos(math.radians(20.0))  # a stroke whose direction is farther than this from the body's way is not tried
PHYSICS_TRIES = 3  # strokes of one end rolled out by the physics check (when on) before the end is given up


class Reach:
    """The reach checks of `GeometricBackend` (module docstring)."""

    _last_motion_failure: MotionFailure | None = None  # the failure the last candidate's check kept, if any
    _hub: tuple | None = None  # (the hub configuration or None,), computed once per scene (`hub`)

    def _held_across(self, state: State) -> bool:
        """The robot holds a tool for pushing across its gripper (a side hold)."""
        tool = self.held_tool(self.robot_name, state)
        held = self.tool_in_hand(tool, state) if tool is not None else None
        grasp = held.grasps.get(PUSH) if held is not None else None
        return grasp is not None and getattr(grasp, "hold", "") == "side"

    def gripper_contacts(self, mode: str) -> list[np.ndarray]:
        """The bare gripper's contact frames in gripper_link: fingertips push along x; a grasp centres it."""
        if mode == PUSH:
            return [pose_matrix((FINGERTIP, 0.0, 0.0))]
        if mode == GRASP:
            return [np.eye(4)]
        return []  # the bare gripper has no hook

    def end_effector_contacts(self, robot: str, state: State, mode: str) -> list[np.ndarray]:
        tool = self.held_tool(robot, state)
        if tool is None:
            return self.gripper_contacts(mode)
        held = self.tool_in_hand(tool, state)
        return [] if held is None else held.contacts.get(mode, [])

    def _first_solution(self, frames: list[np.ndarray], contacts: list[np.ndarray]):
        """(q, contact, frame) of the first collision-free IK solution putting a contact on a frame."""
        for C in contacts:
            inv = np.linalg.inv(C)
            for F in frames:
                G = F @ inv
                if not self.robot.can_possibly_reach(G[:3, 3]):
                    continue  # the cheap screen: outside the arm's reach sphere
                res = self.robot.ik(G, collision_free=not self.relaxed, starts=self.ik_starts)
                if res.success:
                    return res.q, C, F
        return None

    def reach_solution(self, body: str, robot: str, state: State, mode: str):
        """(q, contact frame in gripper_link, engage frame) for the end effector at the body, or None."""
        return self._over_candidates(robot, state, mode, "reach to " + body,
                                     lambda k: self._reach_one(body, robot, state, mode, k))

    def _over_candidates(self, robot: str, state: State, mode: str, check: str, one):
        """`one(k)` for the held tool's candidates (tooluse.ToolUse.candidate_order: the one kept first, then
        in rank order), each held by its own grasp.  The tool is held one way while it stays in the hand: a
        candidate counts only when, held by its grasp, it also passes every check the tool passed since it was
        taken (`ToolUse.episode_checks`, any mode, each with the candidate of its mode held by the same grasp,
        `ToolUse.held_as`).  The answer of the first such candidate that also passes every check it passed
        before (`ToolUse.checks_of`), which is then kept for the mode (and the other modes' candidates held so);
        when none does, the first such, kept with this check as the only one so far.  None: none passes; when
        one passes this check but not held as the tool already is for another check, the conflict is noted
        for explain (one grasp serves not both uses: the tool must be put down and taken again)."""
        tool = self.held_tool(robot, state)
        order = self.candidate_order(tool, state, mode)
        if order == [None]:  # one candidate (its checks recorded, as any kept one's) or nothing to choose
            choose = tool is not None and not self.relaxed and not (tool in self.pinned and self.is_held(tool, state))
            ranked = self._ranked(tool, state) if choose else None
            if ranked is None or not ranked.candidates.get(mode):
                return one(None)
        earlier = self.checks_of(tool, state, mode)
        episode = self.episode_checks(tool) if not self.relaxed else {}
        key = (check, self._situation(state))
        failed, alone, clash = [], None, None
        for k in order:  # k None: the only candidate, held as it is (its memo keys as before), index 0
            i = 0 if k is None else k
            self._last_motion_failure = None
            with self.trying_candidate(tool, state, mode, k):
                out = one(k)
            if out is None:
                why = self._last_motion_failure
                failed.append((i, check if why is None else f"{check} ({why.motion} of the {why.what}: {why.detail})"))
                continue
            if self.relaxed:
                return out
            held, why = self._held_one_way(tool, state, mode, i, episode, key)
            if held is None:
                clash = clash or (i, why, list(failed))
                failed.append((i, why))
                continue
            if alone is None:
                alone = (i, out, held)
            missed = None
            for name, fn in earlier:
                with self.trying_candidate(tool, state, mode, k):
                    if fn(k) is None:
                        missed = name
                        break
            if missed is None:
                self._keep_held(tool, state, mode, i, failed, (check, one), held, key)
                return out
            failed.append((i, missed))
        if alone is None:
            if clash is not None:
                self.conflict(tool, state, mode, clash[0], clash[2], clash[1])
            return None
        self._keep_held(tool, state, mode, alone[0], failed, (check, one), alone[2], key, afresh=True)
        return alone[1]

    def _keep_held(self, tool: str, state: State, mode: str, k: int, failed: list, check: tuple, held: dict,
                   key: tuple, *, afresh: bool = False) -> None:
        """Keep candidate k for the mode (`ToolUse.keep_candidate`), the other modes' candidates held as it is
        (`held`: mode -> candidate), and record the check for the time the tool stays held."""
        self.keep_candidate(tool, state, mode, k, failed, check, afresh=afresh)
        for m, j in held.items():
            if m != mode:
                self.keep_with(tool, state, m, j)
        self.record_episode(tool, mode, key, check[1])

    def _held_one_way(self, tool: str, state: State, mode: str, k: int, episode: dict,
                      key: tuple) -> tuple[dict | None, str]:
        """({mode: its candidate held as candidate k of `mode` is}, "") when held so the tool passes every check
        of `episode` (mode -> [((name, situation), check(j))]; this check, `key`, left out); else (None, why)."""
        grasp = self.candidate_grasp(tool, state, mode, k)
        held: dict[str, int] = {}
        for m, checks in episode.items():
            checks = [(name, fn) for name, fn in checks if (m, name) != (mode, key)]
            if not checks:
                continue
            j = self.held_as(tool, state, grasp, m)
            kept = self.kept_grasp(tool, state, m)
            by = "" if kept is None else f" by the grasp at {_fmt(kept.grasp_point)}"
            if j is None:
                return None, (f"one grasp serves not both uses: held so, the tool has no {m} use, and since it was "
                              f"taken it is held for a {m} ({checks[0][0][0]}){by}")
            jk = None if len(self.candidate_order(tool, state, m)) == 1 else j  # the only one: as it was asked
            for (name, _), fn in checks:
                with self.trying_candidate(tool, state, m, jk):
                    if fn(jk) is None:
                        return None, (f"one grasp serves not both uses: held so, the {m}'s {name} fails, and since "
                                      f"it was taken it is held for that {m}{by}")
            held[m] = j
        return held, ""

    def _hold_key(self, tool: str | None, state: State, mode: str, k: int | None):
        """How the tool is held, for a memo key: candidate k, or with none chosen (a pinned hold, one candidate)
        the held grasp's tool-in-gripper transform: the executor pins the grasp it took, and a tool taken again
        by another candidate is not the one an answer was memoised for (the situation names no grasp)."""
        if k is not None or tool is None:
            return k
        held = self.tool_in_hand(tool, state)
        grasp = None if held is None else held.grasps.get(mode) or next(iter(held.grasps.values()), None)
        return None if grasp is None else np.round(np.asarray(grasp.T_tool_in_gripper, dtype=float), 6).tobytes()

    def _reach_one(self, body: str, robot: str, state: State, mode: str, k: int | None):
        contacts = self.end_effector_contacts(robot, state, mode)
        if not contacts:
            return None
        tool = self.held_tool(robot, state)
        key = ("reach", body, mode, tool, self._hold_key(tool, state, mode, k), self._situation(state))
        if key not in self._memo:
            self.hold(tool, state, mode)
            self.place(state, ignore=(body,) if mode == GRASP else ())
            self._memo[key] = self._first_solution(self.engage_frames(body, state, mode), contacts)
        return self._memo[key]


    def pose_point(self, where: str) -> np.ndarray | None:
        if where in self.sampled:
            return self.sampled[where][:3, 3]
        if where in self.world.regions:
            return np.asarray(self.world.regions[where].centre, dtype=float)
        return None

    def pose_solution(self, where: str, robot: str, state: State, mode: str):
        """(q, contact, frame): the end of a stroke that brings a body to the region's centre (or a sampled
        pose): the nearest body with a free straight line there, placed there, engaged along its arrival;
        with no such body, the contact itself at the point."""
        return self._over_candidates(robot, state, mode, "reach to " + where,
                                     lambda k: self._pose_one(where, robot, state, mode, k))

    def _pose_one(self, where: str, robot: str, state: State, mode: str, k: int | None):
        point = self.pose_point(where)
        contacts = self.end_effector_contacts(robot, state, mode)
        if point is None or not contacts or mode == GRASP:
            return None
        tool = self.held_tool(robot, state)
        key = ("reach-pose", where, mode, tool, self._hold_key(tool, state, mode, k), self._situation(state))
        if key in self._memo:
            return self._memo[key]
        body, direction = self.arrivals(point, state, mode)[0]
        if body is not None and (float(direction @ self.radial(point)) > 0) != (mode == PUSH):
            self._memo[key] = None  # this mode cannot bring that body here
            return None
        self.hold(tool, state, mode)
        if body is not None:
            arrived = state.with_values({(body, POSE): where})
            self.place(arrived)
            frames = self.engage_frames(body, arrived, mode, [direction])
        else:
            self.place(state)
            frames = [frame_along(point, direction * math.cos(pitch) + np.array([0.0, 0.0, -math.sin(pitch)]), roll)
                      for rolls in self._roll_sets(mode, state) for pitch in PITCHES for roll in rolls]
        if body is None or self.relaxed:
            self._memo[key] = self._first_solution(frames, contacts)
        else:
            self._memo[key] = self._checked_end(body, where, state, arrived, mode, frames, contacts, key, k)
        return self._memo[key]

    def _checked_end(self, body: str, where: str, state: State, arrived: State, mode: str, frames, contacts,
                     key: tuple, k: int | None):
        """The first end (q, contact, frame) among the solutions at `frames` (the arrived state placed) when a
        stroke bringing the body there from its pose in `state` is feasible, the strokes tried in the executor's
        order: the one ending as that solution does (strokeplan.check_stroke), the engage of the body's own
        reach check (candidate k) where it moves the body the target's way, then the body's other engage frames
        (strokeplan.other_engages).  The first feasible StrokeMotion is kept under ("stroke",) + key for
        `stroke_motion`.  None: no solution, or no stroke is feasible (the first failure kept for explain:
        `motion_failures`)."""
        end = next(iter(self._solutions(frames, contacts, arrived)), None)
        if end is None:
            return None
        failure, rolled = None, 0
        for motion in self._strokes_to(body, where, state, mode, end, k):
            if not isinstance(motion, StrokeMotion):
                failure = failure or motion
                continue
            rejected = None if self.physics is None else self.physics.check(self, motion, state)
            if rejected is None:
                self._kept_stroke(key, motion)
                return end
            # physics defeated this stroke: the next one, up to PHYSICS_TRIES rolled out (the physics check)
            failure, rolled = (failure if isinstance(failure, PhysicsFailure) else rejected), rolled + 1
            if rolled >= PHYSICS_TRIES:
                break
        self._motion_failed(failure)
        return None

    def _strokes_to(self, body: str, where: str, state: State, mode: str, end, k: int | None):
        """The strokes `_checked_end` tries, lazily, each a StrokeMotion or a MotionFailure (None: not tried):
        the one ending as `end`, then (once that failed or physics rejected it) the engage of the body's own reach
        check, then the body's other engage frames, only their feasible strokes."""
        yield check_stroke(self, body, where, state, mode, end)
        yield self._reach_engage(body, where, state, mode, k)
        # the executor's other strokes: IK seeded where the arm is when the stroke begins (strokeplan.held_start)
        seed = held_start(self) if self.hand.grasp is not None else None
        for C, F, d in other_engages(self, body, where, state, mode):
            motion = check_engage(self, body, where, state, mode, seed, C, F, d, starts=self.ik_starts)
            if isinstance(motion, StrokeMotion):
                yield motion

    def _reach_engage(self, body: str, where: str, state: State, mode: str, k: int | None):
        """The stroke from the engage of the body's own reach check (candidate k), when its motion takes the body
        within ALIGNED of the target's way; else None."""
        sol = self._reach_one(body, self.robot_name, state, mode, k)
        if sol is None:
            return None
        q, C, F = sol
        u = self.target_pose(body, where, state)[:3, 3] - self.pose_of(body, state)[:3, 3]
        u[2] = 0.0
        if float(np.linalg.norm(u)) < 1e-6 or float(horizontal(F) @ (u / np.linalg.norm(u))) < ALIGNED:
            return None
        return check_engage(self, body, where, state, mode, q, C, F, horizontal(F))

    def _solutions(self, frames: list[np.ndarray], contacts: list[np.ndarray], state: State):
        """(q, contact, frame) of every collision-free IK solution putting a contact on a frame, in
        `_first_solution`'s order, the state placed before each."""
        for C in contacts:
            inv = np.linalg.inv(C)
            for F in frames:
                G = F @ inv
                if not self.robot.can_possibly_reach(G[:3, 3]):
                    continue
                self.place(state)
                res = self.robot.ik(G, collision_free=True, starts=self.ik_starts)
                if res.success:
                    yield res.q, C, F

    def stroke_motion(self, body: str, target: str, state: State, mode: str) -> StrokeMotion | None:
        """The checked stroke of `body` to `target` in `state` (strokeplan.StrokeMotion) the reach check of the
        target found for the held tool (its kept candidate), or None: none (another body arrives there, or no
        stroke passes).  A stroke checked before in the same world (strokeplan.checked_in: the bodies within 2 mm
        and 1 degree of where it saw them, the tool held the same way) is that stroke, waypoint for waypoint;
        otherwise it is computed for this state (memoised by its geometry)."""
        self.hold(self.held_tool(self.robot_name, state), state, mode)
        grasp = self.hand.grasp
        held = None if grasp is None else np.asarray(grasp.T_tool_in_gripper, dtype=float)
        poses = {b: self.pose_of(b, state) for b in self.world.bodies if not self.is_held(b, state)}
        for motion in self.checked_strokes:
            if (motion.body, motion.target, motion.mode) == (body, target, mode) and checked_in(motion, poses, held):
                return motion
        end = self.pose_solution(target, self.robot_name, state, mode)
        if end is None or self.arrivals(self.pose_point(target), state, mode)[0][0] != body:
            return None
        tool = self.held_tool(self.robot_name, state)
        for k in self.candidate_order(tool, state, mode):
            motion = self._memo.get(("stroke", "reach-pose", target, mode, tool, self._hold_key(tool, state, mode, k),
                                     self._situation(state)))
            if motion is not None:
                return motion
        return None

    def grasp_motion(self, tool: str, grasp) -> GraspMotion | None:
        """The checked motions of taking `tool` by `grasp` where it lies (graspplan.check_grasp): the grasp line
        and the lift, or None when they cannot be carried out (the failure kept for explain)."""
        key = ("grasp-motion", tool, np.round(grasp.pick, 6).tobytes(),
               None if grasp.q_pre is None else np.round(grasp.q_pre, 9).tobytes())
        if key not in self._memo:
            motion = check_grasp(self.robot, grasp, f"grasp of {tool}")
            if isinstance(motion, MotionFailure):
                self._memo[key + ("failure",)] = motion
                self._motion_failed(motion)
                motion = None
            self._memo[key] = motion
        return self._memo[key]

    def hub(self) -> np.ndarray | None:
        """Where the arm rests and every move to take a tool starts (motions.hub), in the scene as given (every
        body at its initial pose, nothing held); computed once: the executor starts there, and a re-plan from an
        observed world keeps it."""
        if self._hub is None:
            self.hold(None, None)
            self.place(State(frozenset()))
            self._hub = (hub(self.robot),)
        return self._hub[0]

    def grasp_path(self, tool: str, grasp, state: State) -> Motion | None:
        """The checked path (graspplan.check_path) from the hub to the grasp's pre-grasp configuration, in
        `state` with the hand empty and the tool out of the way (the model is left so), or None when there is
        none (the failure kept for explain, `grasp_failure`).  Memoised by the other bodies' poses: the
        executor, in the world the planner predicted, runs the same path."""
        poses = self.poses(state)  # the world by its geometry: the same bodies where they were, the same path
        key = ("grasp-path", tool, None if grasp.q_pre is None else np.round(grasp.q_pre, 9).tobytes(),
               tuple((b, np.round(T, 6).tobytes()) for b, T in sorted(poses.items()) if b != tool))
        if key not in self._memo:
            start = self.hub()
            self.hold(None, None)
            self.place(state, ignore=(tool,))
            motion = check_path(self.robot, start, grasp, f"grasp of {tool}") if start is not None else \
                MotionFailure("path to the pre-grasp", f"grasp of {tool}", "no collision-free hub configuration")
            if isinstance(motion, MotionFailure):
                self._memo[self._failure_key(tool, grasp)] = motion
                self._motion_failed(motion)
                motion = None
            self._memo[key] = motion
        self.hold(None, None)
        self.place(state, ignore=(tool,))
        return self._memo[key]

    def transit(self, start: np.ndarray, goal: np.ndarray, state: State, what: str, rrt: bool):
        """The checked transit of a stroke (strokeplan.check_transit) from `start` to `goal` in `state` (every body
        in place), the hand holding what it holds now: a Motion or a MotionFailure; the model is left so.
        Memoised by the configurations, how the tool is held and the other bodies' poses: the executor, in the
        world the planner predicted, runs the same path."""
        grasp = self.hand.grasp
        held = None if grasp is None else np.round(np.asarray(grasp.T_tool_in_gripper, dtype=float), 6).tobytes()
        poses = self.poses(state)
        key = ("transit", rrt, np.round(start, 9).tobytes(), np.round(goal, 9).tobytes(), self.hand.tool, held,
               tuple((b, np.round(T, 6).tobytes()) for b, T in sorted(poses.items()) if not self.is_held(b, state)))
        self.place(state)
        if key not in self._memo:
            self._memo[key] = check_transit(self.robot, start, goal, what, rrt)
        out = self._memo[key]
        return dataclasses.replace(out, what=what) if isinstance(out, MotionFailure) else out

    def _failure_key(self, tool: str, grasp) -> tuple:
        return ("grasp-motion", tool, np.round(grasp.pick, 6).tobytes(),
                None if grasp.q_pre is None else np.round(grasp.q_pre, 9).tobytes(), "failure")

    def grasp_failure(self, tool: str, grasp) -> MotionFailure | None:
        """Why `grasp_motion` refused the grasp (None: it did not)."""
        key = ("grasp-motion", tool, np.round(grasp.pick, 6).tobytes(),
               None if grasp.q_pre is None else np.round(grasp.q_pre, 9).tobytes(), "failure")
        return self._memo.get(key)

    def _kept_stroke(self, key: tuple, motion: StrokeMotion) -> None:
        self._memo[("stroke",) + key] = motion
        self.checked_strokes.append(motion)

    def _motion_failed(self, failure: MotionFailure) -> None:
        """Keep a motion check's failure for explain: a note, and its record (`motion_failures`)."""
        self._last_motion_failure = failure
        record = failure.as_dict()
        if record not in self.motion_failures:
            self.motion_failures.append(record)
        self._note(str(failure))


def _fmt(p) -> str:
    return "(" + ", ".join(f"{float(v):.3f}" for v in p) + ")"
