"""The built-in geometric evaluators, behind the planner's one attachment interface.

`GeometricBackend(scene, base_dir)` implements `evaluate(evaluator, args,
state)` and `sample(evaluator, entity, params, state)` (affpddl.semattach.
interface) for the evaluator names of affpddl.model.registry, by real
computations on the scene: the robot model (Pinocchio, kinematics/), the world's
collision layer (coal, world.py), the tool shape analysis (shapes/) and the
Augment operator's prototype, judging and grasps (prototype.py, judge.py, grasps.py).
Each evaluator is the public method of its registry name (`can-reach-object`:
`can_reach_object(body, robot, state)`; a relation's sampler `sample_<name>`).

The state it reads is affpddl.semattach.contract's; the reach checks are reach.py's (`Reach`: each stroke's end only
with its whole stroke checked, strokeplan.py), the stroke geometry is motions.py's (`Strokes`), the Augment
operator's queries tooluse.py's (`ToolUse`), what the hand holds hand.py's (`Hand`).  The end effector is the gripper
or the held tool.  Every answer is memoised by the geometric situation it depends on.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np

from affpddl.model.registry import EVALUATORS, PREDICATE, RELATION
from affpddl.model.state import CONTEXT, State
from affpddl.semattach.contract import (BOUNDEDNESS, CONTACT, CONTACT_EVALUATOR, EECONFIG, GRASP, POSE, PULL,
                                        PUSH, TRUE)
from affpddl.semattach.hand import Hand, HeldTool
from affpddl.semattach.kinematics import RobotModel
from affpddl.semattach.motions import CLEARANCE, Strokes
from affpddl.semattach.reach import Reach
from affpddl.semattach.tooluse import ToolUse
from affpddl.semattach.world import World

SAMPLES = 6  # candidate values a sampler returns
REBASE_TOL = 1e-3  # m (and rad, roughly): an observed pose this close to the known one is the same
COMFORT = 0.8  # m, horizontal distance from the arm's first joint that the hand reaches in most orientations


class GeometricBackend(Reach, Strokes, ToolUse):
    """The built-in evaluators over one scene.  Deterministic; memoised."""

    def __init__(self, scene, base_dir: str | Path | None = None, *, world: World | None = None,
                 robot: RobotModel | None = None, ik_starts: int = 6, focus: tuple[str, ...] = (),
                 relaxed: bool = False, tool_collisions: bool = True, physics=None) -> None:
        if scene is None or scene.robot is None:
            raise ValueError("the problem has no :scene with a robot; the geometric evaluators need one")
        self.scene = scene
        self.world = world if world is not None else World.from_scene(scene, base_dir)
        self.robot_name = scene.robot.name
        self.robot = robot if robot is not None else RobotModel.from_scene(scene.robot, base_dir)
        self.robot.set_margin(CLEARANCE)
        self.ik_starts = ik_starts
        # relaxed: kinematics without collisions and straight lines through anything (an optimistic,
        # cheaper answer for a heuristic; never for the plan's own checks)
        self.relaxed = relaxed
        # the bodies the task is about (those its goal names): the targets the bare gripper misses on them are
        # what a tool must reach (the thesis's P); missing a tool lying on the table is not a reason for a tool
        self.focus = tuple(b for b in focus if b in self.world.bodies)
        self._pieces: dict[str, list[tuple[int, np.ndarray]]] = {}
        with self.robot.adding():  # the collision pairs built once, not once per piece
            for name, solid in self.world.solids.items():
                for k, (shape, local) in enumerate(solid.pieces):
                    self.robot.add_obstacle(f"{name}#{k}", shape, solid.pose @ local)
                self._pieces[name] = [(gid, local) for gid, (_, local) in
                                      zip(self.robot.obstacle_ids(name), solid.pieces)]
        self.base_poses = {name: self.world.solids[name].pose for name in self.world.bodies}
        self.sampled: dict[str, np.ndarray] = {}  # sampled pose name -> 4x4
        self.notes: list[str] = []  # decisions worth explaining (prototype, verdicts), in order, once each
        self.motion_failures: list[dict] = []  # the motion checks that failed (strokeplan.MotionFailure.as_dict)
        self.checked_strokes: list = []  # every feasible stroke the reach checks found (strokeplan.StrokeMotion)
        self._memo: dict = {}
        # what the shared collision model currently holds (the relaxed view shares it)
        self._shared: dict = {"placed": None}
        # what the hand holds and its collision model (shared with the relaxed view, as the robot is);
        # tool_collisions False: a diagnostic, the held tool never in the collision model (hand.py)
        self.hand = Hand(self.robot, self.world, collisions=tool_collisions)
        self._task_state: State | None = None  # the state the prototype's targets are read in
        # tool -> how it is really held (set by an executor once it has grasped it): tool_in_hand's answer while
        # held, so that the model stays the grasp taken when bodies move and the prototype would change
        self.pinned: dict[str, HeldTool] = {}
        self._trial: dict[tuple, dict[str, int]] = {}  # a tool's key -> {mode: the candidate being tried}
        self._reports: dict[tuple, object] = {}  # a tool's key -> its ranked candidates (tooluse._Ranked)
        # tool -> {mode: {(check, situation): check(k)}}: what the held tool passed since it was taken (one grasp)
        self._episodes: dict[str, dict] = {}
        # physics: a physcheck.PhysicsCheck that must confirm every stroke the reach checks keep (None: off)
        self.physics = physics

    def relaxed_view(self) -> "GeometricBackend":
        """The same scene answered in relaxed mode (sharing the world, the robot and the shape caches)."""
        view = copy.copy(self)  # the world, the robot, its placement, the poses and samples are shared
        view.relaxed = True
        view._memo = {}
        view.notes = []
        view.motion_failures, view.checked_strokes = [], []
        view._trial, view._reports, view._episodes = {}, {}, {}
        return view

    # ------------------------------------------------------------ the state --
    def rebase(self, poses: dict[str, np.ndarray]) -> None:
        """Take these as the bodies' poses where the state names none (re-planning from an observed
        world, e.g. the simulator's); forgets every memoised answer when something moved."""
        new = {k: np.asarray(v, dtype=float) for k, v in poses.items() if k in self.base_poses}
        if all(np.allclose(self.base_poses[k], T, atol=REBASE_TOL) for k, T in new.items()):
            return  # nothing moved: every memoised answer still holds
        self.base_poses.update(new)
        self._memo.clear()  # the targets the bare gripper missed stay: they are the task's (moved with it)
        self._shared["placed"] = None
        self.hand.refresh()

    def pose_of(self, body: str, state: State) -> np.ndarray:
        """The body's 4x4 pose in the predicted state."""
        initial = self.base_poses[body]
        value = state.value(body, POSE)
        if value is None:
            return initial
        value = str(value)
        if value in self.sampled:
            return self.sampled[value]
        region = self.world.regions.get(value)
        if region is None:
            return initial
        T = initial.copy()
        T[:2, 3] = region.centre[:2]
        return T

    def held_tool(self, robot: str, state: State) -> str | None:
        tool = state.value(robot, EECONFIG)
        if tool is None or state.value(str(tool), BOUNDEDNESS) != TRUE:
            return None
        return str(tool) if str(tool) in self.world.solids else None

    def is_held(self, body: str, state: State) -> bool:
        return state.value(body, BOUNDEDNESS) == TRUE

    def _situation(self, state: State) -> tuple:
        """What geometry depends on: every body's pose value and what is held."""
        return tuple((b, str(state.value(b, POSE)), self.is_held(b, state)) for b in self.world.bodies)

    def place(self, state: State, *, ignore: tuple[str, ...] = ()) -> None:
        """Put the collision model in the state: bodies at their poses; held and ignored ones out of the way."""
        key = (self._situation(state), ignore)
        if key == self._shared["placed"]:
            return
        for body in self.world.bodies:
            pose = self.pose_of(body, state)
            if body in ignore or self.is_held(body, state):
                pose = pose.copy()
                pose[2, 3] -= 100.0  # far below the floor: not an obstacle now
            for gid, local in self._pieces[body]:
                self.robot.set_obstacle_pose(gid, pose @ local)
        self._shared["placed"] = key

    def poses(self, state: State) -> dict[str, np.ndarray]:
        """Every body's pose for the world's queries; a held body is out of the way (with the robot)."""
        out = {}
        for b in self.world.bodies:
            T = self.pose_of(b, state)
            if self.is_held(b, state):
                T = T.copy()
                T[2, 3] -= 100.0
            out[b] = T
        return out

    # ------------------------------------------------------- the interface --
    def evaluate(self, evaluator: str, args: tuple[str, ...], state: State) -> bool:
        """The built-in predicate `evaluator` (a registry name) on args in the state."""
        spec = EVALUATORS.get(evaluator)
        if spec is None or spec.kind != PREDICATE:
            raise KeyError(f"no built-in evaluator named {evaluator!r}")
        if self._episodes:
            self.end_episodes(state)  # a tool seen not held is taken anew next time (tooluse.ToolUse)
        return bool(getattr(self, evaluator.replace("-", "_"))(*args, state))

    def sample(self, evaluator: str, entity: str, params: tuple, state: State) -> list[str]:
        """Candidate values of the built-in relation `evaluator` (a registry name) for entity and params."""
        spec = EVALUATORS.get(evaluator)
        if spec is None or spec.kind != RELATION:
            raise KeyError(f"no built-in sampler named {evaluator!r}")
        return getattr(self, "sample_" + evaluator.replace("-", "_"))(entity, tuple(str(p) for p in params), state)

    # --------------------------------------------------------- predicates --
    def hand_empty(self, robot: str, state: State) -> bool:
        return state.value(robot, BOUNDEDNESS) != TRUE

    def holding(self, body: str, robot: str, state: State) -> bool:
        return self.is_held(body, state) and state.value(robot, BOUNDEDNESS) == TRUE

    def object_free(self, body: str, state: State) -> bool:
        if self.is_held(body, state):
            return False
        poses = self.poses(state)
        return not any(self.world.support(other, poses[other], poses) == body
                       for other in self.world.bodies if other != body and not self.is_held(other, state))

    def object_at_pose(self, body: str, where: str, state: State) -> bool:
        if self.is_held(body, state):
            return False
        return self.position_at(where, self.pose_of(body, state)[:3, 3])

    def position_at(self, where: str, position) -> bool:
        """A body at `position` (world xyz) is at `where`: inside the region, within 0.01 m of a sampled pose."""
        position = np.asarray(position, dtype=float)
        if where in self.sampled:
            return float(np.linalg.norm(position[:2] - self.sampled[where][:2, 3])) < 0.01
        region = self.world.regions.get(where)
        return region is not None and bool(region.contains(position))

    def is_slidable(self, body: str, state: State) -> bool:
        return not self.is_held(body, state) and self.world.is_slidable(body, self.pose_of(body, state), self.poses(state))

    def is_rollable(self, body: str, state: State) -> bool:
        return not self.is_held(body, state) and self.world.is_rollable(body, self.pose_of(body, state))

    def target_pose(self, body: str, where: str, state: State) -> np.ndarray | None:
        if where in self.sampled:
            return self.sampled[where]
        region = self.world.regions.get(where)
        if region is None:
            return None
        T = self.pose_of(body, state).copy()
        T[:2, 3] = region.centre[:2]
        return T

    def straight_line_exists(self, body: str, where: str, state: State) -> bool:
        """The body's straight line to the target is free (`line_free`); for an action run as a stroke that does
        not ask for reach to the target, also that stroke (`_unchecked_stroke`)."""
        if not self.line_free(body, where, state):
            return False
        mode = None if self.relaxed else self._unchecked_stroke(state)
        return mode is None or self.pose_solution(where, self.robot_name, state, mode) is not None

    def line_free(self, body: str, where: str, state: State) -> bool:
        """The body swept along a straight line from its pose to the target meets nothing (relaxed: true)."""
        if self.is_held(body, state):
            return False
        start, end = self.pose_of(body, state), self.target_pose(body, where, state)
        if end is None:
            return False
        if self.relaxed:
            return True
        key = ("line", body, where, self._situation(state))
        if key not in self._memo:
            self._memo[key] = self.world.sweep_free(body, start, end, self.poses(state))
        return self._memo[key]

    @staticmethod
    def _unchecked_stroke(state: State) -> str | None:
        """The stroke mode of an action the planner asks for whose preconditions ask for the end effector's reach
        to the body and a straight line to the target but not for reach to the target (the thesis's poke): the
        executor still runs it as a stroke (bt.contract.motion_of: a pull when it asks for a hook, else a push),
        so its straight line holds only when that stroke is feasible (`pose_solution`: the whole stroke checked,
        strokeplan.check_stroke).  None: any other action, or no action's context (the tree's own condition)."""
        needs = set(str(state.value(CONTEXT, "needs") or "").split(","))
        if "can-reach-object" not in needs or "can-reach-pose" in needs:
            return None
        return PULL if CONTACT_EVALUATOR[CONTACT[PULL]] in needs else PUSH

    # ----------------------------------------------------------- samplers --
    def _name_pose(self, body: str, T: np.ndarray) -> str:
        name = f"{body}@{T[0, 3]:.3f},{T[1, 3]:.3f}"
        self.sampled.setdefault(name, T)
        return name

    def _reach_score(self, current: np.ndarray):
        """A sampler's order (higher first): within the arm's comfortable horizontal reach of its first joint
        (COMFORT) all places count alike, beyond it each metre costs twice a metre of travel from `current`."""
        centre = self.robot._reach_centre[:2]
        here = np.asarray(current, dtype=float)[:2]

        def score(position) -> float:
            p = np.asarray(position, dtype=float)[:2]
            return -2.0 * max(0.0, float(np.linalg.norm(p - centre)) - COMFORT) - float(np.linalg.norm(p - here))

        return score

    def sample_straight_line_poses(self, body: str, params: tuple[str, ...], state: State) -> list[str]:
        """Poses of the body joined to the region by a free straight line, easiest to reach first; before them,
        those one straight stroke away from where the body is (the intermediate pose of a two-stroke route:
        a free line from its pose too, in the direction the action being grounded moves a body — a push away
        from the robot, a pull toward it)."""
        if not params or params[0] not in self.world.regions or self.is_held(body, state):
            return []
        modes = self._context_modes(state)
        sense = 0.0 if len(modes) != 1 else (1.0 if PUSH in modes else -1.0)
        key = ("f_sl", body, params[0], self._situation(state), sense)
        if key not in self._memo:
            poses = self.poses(state)
            score = self._reach_score(poses[body][:3, 3])
            legs = self._one_stroke_poses(body, params[0], poses, score, sense)
            found = self.world.line_poses(body, params[0], poses, n=SAMPLES, reachable=score)
            found = [T for T in found if all(np.linalg.norm(T[:2, 3] - L[:2, 3]) > 0.01 for L in legs)]
            self._memo[key] = [self._name_pose(body, T) for T in (legs + found)[:SAMPLES]]
        return self._memo[key]

    def _one_stroke_poses(self, body: str, region: str, poses: dict, score, sense: float,
                          n: int = SAMPLES // 2) -> list[np.ndarray]:
        """Up to n poses of the body on its support, each joined by free straight lines both to its current
        pose and to the region (highest `score` first): on 16 headings out of its pose (only those away from
        the robot's base for sense +1, toward it for -1), every 0.04 m up to 0.6 m until the line is blocked."""
        current = poses[body]
        target = self.world.line_target(body, region, poses)
        d = self.radial(current[:3, 3])
        cands = []
        for k in range(16):
            u = np.array([math.cos(math.pi * k / 8), math.sin(math.pi * k / 8), 0.0])
            if sense and float(u @ d) * sense <= 1e-9:
                continue
            for step in np.arange(0.04, 0.61, 0.04):
                T = current.copy()
                T[:3, 3] = current[:3, 3] + u * step
                if not self.world.sweep_free(body, current, T, poses):
                    break  # a straight stroke along this heading goes no further
                if self.world.collides(body, T, poses) or self.world.support(body, T, poses) is None:
                    continue
                cands.append((-score(T[:3, 3]), float(step), k, T))
        out: list[np.ndarray] = []
        for _, _, _, T in sorted(cands, key=lambda c: c[:3]):
            if len(out) >= n:
                break
            if self.world.sweep_free(body, T, target, poses):
                out.append(T)
        return out

    def sample_reachable_poses(self, body: str, params: tuple[str, ...], state: State) -> list[str]:
        """Poses of the body, joined to its current pose by a free straight line on its support, at which
        the robot's current end effector reaches it; the nearest first.  Candidates lie on the line toward
        the robot's base and on lines fanned out from it.  None for an action that pushes (the planner's
        context: its preconditions ask for a flat end, not a hook): a push moves a body only away from the
        base, not toward it."""
        if self.is_held(body, state) or self._context_modes(state) == {PUSH}:
            return []
        robot = params[0] if params else self.robot_name
        key = ("reach-poses", body, robot, self._situation(state), self.held_tool(robot, state))
        if key in self._memo:
            return self._memo[key]
        poses = self.poses(state)
        current = poses[body]
        toward = -self.radial(current[:3, 3])
        state = state.with_values({(CONTEXT, "needs"): ""})  # the reach check below: in any of the modes
        out: list[str] = []
        for step in np.arange(0.04, 0.61, 0.04):
            for angle in (0.0, 0.35, -0.35):
                c, s_ = math.cos(angle), math.sin(angle)
                u = np.array([c * toward[0] - s_ * toward[1], s_ * toward[0] + c * toward[1], 0.0])
                T = current.copy()
                T[:3, 3] = current[:3, 3] + u * step
                if self.world.collides(body, T, poses) or self.world.support(body, T, poses) is None \
                        or not self.world.sweep_free(body, current, T, poses):
                    continue
                name = self._name_pose(body, T)
                if self.can_reach_object(body, robot, state.with_values({(body, POSE): name})):
                    out.append(name)
            if len(out) >= SAMPLES // 2:
                break
        self._memo[key] = out
        return out

    def _modes(self, robot: str, state: State) -> list[str]:
        tool = self.held_tool(robot, state)
        if tool is None:  # the bare hand reaches an object when it can grasp it (and so also push it)
            return [GRASP]
        held = self.tool_in_hand(tool, state)
        return [] if held is None else [m for m in (PUSH, PULL) if held.contacts.get(m)]

    def _stroke_modes(self, robot: str, state: State) -> list[str]:
        """The held tool's modes for a reach check: while the planner asks for an action's precondition
        (the state's (CONTEXT, needs)), only the contacts that action asks for (has-hook: pull, has-flat-end:
        push), so that a tool with both does not pass a push's conditions through its hook."""
        modes = self._modes(robot, state)
        if self.held_tool(robot, state) is None:
            return modes  # the bare hand: its own modes (a grasp reaches the body)
        wanted = self._context_modes(state)
        return [mode for mode in modes if mode in wanted] if wanted else modes

    @staticmethod
    def _context_modes(state: State) -> set[str]:
        """The stroke modes the action the planner asks for wants (its preconditions' contacts); empty: any."""
        needs = set(str(state.value(CONTEXT, "needs") or "").split(","))
        return {mode for mode in (PUSH, PULL) if CONTACT_EVALUATOR[CONTACT[mode]] in needs}

    def can_reach_object(self, body: str, robot: str, state: State) -> bool:
        if self._task_state is None and self.held_tool(robot, state) is None:
            self._task_state = state
        if self.is_held(body, state) or body not in self.world.solids:
            return False
        ok = any(self.reach_solution(body, robot, state, mode) is not None for mode in self._stroke_modes(robot, state))
        return ok

    def can_reach_pose(self, where: str, robot: str, state: State) -> bool:
        """The end effector's contact can be at the region's centre (or a sampled pose), in one of its modes."""
        modes = [PUSH] if self.held_tool(robot, state) is None else self._stroke_modes(robot, state)
        return any(self.pose_solution(where, robot, state, mode) is not None for mode in modes)

    # --------------------------------------------------------------- tools --
    def has_hook(self, robot: str, state: State) -> bool:
        return PULL in self._modes(robot, state)

    def has_flat_end(self, robot: str, state: State) -> bool:
        if self.held_tool(robot, state) is None:
            return True  # the closed fingertips push
        return PUSH in self._modes(robot, state)

    def has_sharp_end(self, robot: str, state: State) -> bool:
        tool = self.held_tool(robot, state)
        return tool is not None and self.describe(tool).has_sharp_end

    def _note(self, text: str) -> None:
        if text not in self.notes:
            self.notes.append(text)

    def hold(self, tool: str | None, state: State | None, mode: str | None = None) -> None:
        """Hold the tool in the hand as `tool_in_hand` has it held for `mode` (or its first mode); None: empty."""
        held = self.tool_in_hand(tool, state) if tool is not None else None
        grasp = None
        if held is not None:
            grasp = held.grasps.get(mode) or next(iter(held.grasps.values()))
        self.hand.hold(tool, grasp)
