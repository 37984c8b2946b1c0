"""The built-in geometric evaluators, behind the planner's one attachment interface.

`GeometricBackend(scene, base_dir)` implements `evaluate(evaluator, args,
state)` and `sample(evaluator, entity, params, state)` (affpddl.semattach.
interface) for the evaluator names of affpddl.semattach.registry, by real
computations on the scene: the robot model (Pinocchio, robot.py), the world's
collision layer (coal, world.py), the tool shape analysis (shapes/) and the
Augment operator's prototype and grasps (augment.py).

What the evaluators read from the planner's predicted state (the contract
between a domain and these evaluators; domains/tooluse.pddl follows it):

- `(o, pose)`: where body o is: a region's name (its centre, at o's resting
  height and orientation) or a pose this backend sampled (`o@x,y`); absent:
  the scene's initial pose.
- `(r, eeconfig)` with `(t, boundedness) = true`: the robot holds t as a tool
  (affordance inheritance): t is the last link of the chain, every reach check
  uses it.  `(o, boundedness) = true` without eeconfig: o is held (picked up).

The end effector is the gripper or the held tool.  Contact modes: a flat end
pushes (the contact on the object's side facing the robot, pushing away from
the robot base), a hook pulls (the contact behind the object, pulling toward
the robot base); the bare gripper pushes with its fingertips and grasps.
Engage frames are horizontal: x is the direction of motion, rotation about it
is free.  Every answer is memoised by the geometric situation it depends on.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from affpddl.planner.state import CONTEXT, State
from affpddl.semattach.robot import RobotModel, pose_matrix
from affpddl.semattach.shapes.parts import oriented_extents
from affpddl.semattach.world import World

POSE, EECONFIG, BOUNDEDNESS, TRUE = "pose", "eeconfig", "boundedness", "true"
PUSH, PULL, GRASP = "push", "pull", "grasp"
CONTACT = {PUSH: "flat-end", PULL: "hook"}  # the prototype's contact requirement per mode
_EVALUATOR = {"flat-end": "has-flat-end", "hook": "has-hook"}  # the evaluator that asks for each contact
ENGAGE_GAP = 0.015  # m between the contact and the object's surface at the engage pose
CLEARANCE = 0.008  # m: every reach check keeps the arm (and a held tool) this far from everything else
LIFT = 0.005  # m: grasps and tips kept this far above a support surface
FINGERTIP = 0.031  # m from gripper_link to the fingertips along the gripper's x (notes/geometry.md)
ROLLS = (0.0, math.pi / 2, math.pi, -math.pi / 2)
SAMPLES = 6  # candidate values a sampler returns
REBASE_TOL = 1e-3  # m (and rad, roughly): an observed pose this close to the known one is the same
COMFORT = 0.8  # m, horizontal distance from the arm's first joint that the hand reaches in most orientations
HEIGHTS = (0.35, 0.6, 0.85)  # contact heights, as fractions of the body's height
EDGE = 0.02  # m: a pull's contact may be this far beside the body's centre line (taking it by its edge)
PITCHES = (0.0, math.radians(25.0), math.radians(45.0))  # the end effector level, and pointing down at the contact
PROTOTYPE_PITCHES = (1, 2, 0)  # the order in which the prototype tries them (indices into PITCHES)


def _unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 else v


def frame_along(origin, x_axis, roll: float = 0.0) -> np.ndarray:
    """A 4x4 frame at origin whose x is `x_axis`, z as close to world up as possible, then rolled about x."""
    x = _unit(np.asarray(x_axis, dtype=float))
    up = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.95 else np.array([1.0, 0.0, 0.0])
    y = _unit(np.cross(up, x))
    z = np.cross(x, y)
    c, s = math.cos(roll), math.sin(roll)
    y, z = c * y + s * z, -s * y + c * z
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, origin
    return T


@dataclass
class HeldTool:
    """A tool in the gripper: how it is held and the contact regions it offers (gripper_link frame)."""

    name: str
    grasps: dict[str, object] = field(default_factory=dict)  # mode -> augment.Grasp
    contacts: dict[str, list[np.ndarray]] = field(default_factory=dict)  # mode -> contact frames in gripper_link


class GeometricBackend:
    """The built-in evaluators over one scene.  Deterministic; memoised."""

    def __init__(self, scene, base_dir: str | Path | None = None, *, world: World | None = None,
                 robot: RobotModel | None = None, ik_starts: int = 6, focus: tuple[str, ...] = (),
                 relaxed: bool = False) -> None:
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
        self._memo: dict = {}
        # what the shared collision model currently holds (the relaxed view shares it)
        self._shared: dict = {"placed": None, "attached": None}
        self._task_state: State | None = None  # the state the prototype's targets are read in
        # tool -> how it is really held (set by an executor once it has grasped it): tool_in_hand's answer while
        # held, so that the model stays the grasp taken when bodies move and the prototype would change
        self.pinned: dict[str, HeldTool] = {}

    def relaxed_view(self) -> "GeometricBackend":
        """The same scene answered in relaxed mode (sharing the world, the robot and the shape caches)."""
        view = copy.copy(self)  # the world, the robot, its placement, the poses and samples are shared
        view.relaxed = True
        view._memo = {}
        view.notes = []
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
        self._shared["attached"] = None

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
        fn = getattr(self, "_" + evaluator.replace("-", "_"), None)
        if fn is None:
            raise KeyError(f"no built-in evaluator named {evaluator!r}")
        return bool(fn(*args, state))

    def sample(self, evaluator: str, entity: str, params: tuple, state: State) -> list[str]:
        fn = getattr(self, "_sample_" + evaluator.replace("-", "_"), None)
        if fn is None:
            raise KeyError(f"no built-in sampler named {evaluator!r}")
        return fn(entity, tuple(str(p) for p in params), state)

    # --------------------------------------------------------- predicates --
    def _hand_empty(self, robot: str, state: State) -> bool:
        return state.value(robot, BOUNDEDNESS) != TRUE

    def _holding(self, body: str, robot: str, state: State) -> bool:
        return self.is_held(body, state) and state.value(robot, BOUNDEDNESS) == TRUE

    def _object_free(self, body: str, state: State) -> bool:
        if self.is_held(body, state):
            return False
        poses = self.poses(state)
        return not any(self.world.support(other, poses[other], poses) == body
                       for other in self.world.bodies if other != body and not self.is_held(other, state))

    def _object_at_pose(self, body: str, where: str, state: State) -> bool:
        if self.is_held(body, state):
            return False
        position = self.pose_of(body, state)[:3, 3]
        if where in self.sampled:
            return float(np.linalg.norm(position[:2] - self.sampled[where][:2, 3])) < 0.01
        region = self.world.regions.get(where)
        return region is not None and bool(region.contains(position))

    def _is_slidable(self, body: str, state: State) -> bool:
        return not self.is_held(body, state) and self.world.is_slidable(body, self.pose_of(body, state), self.poses(state))

    def _is_rollable(self, body: str, state: State) -> bool:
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

    def _straight_line_exists(self, body: str, where: str, state: State) -> bool:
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

    def _sample_straight_line_poses(self, body: str, params: tuple[str, ...], state: State) -> list[str]:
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

    def _sample_reachable_poses(self, body: str, params: tuple[str, ...], state: State) -> list[str]:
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
                if self._can_reach_object(body, robot, state.with_values({(body, POSE): name})):
                    out.append(name)
            if len(out) >= SAMPLES // 2:
                break
        self._memo[key] = out
        return out

    # -------------------------------------------------------------- reach --
    def radial(self, position) -> np.ndarray:
        """Horizontal unit vector from the robot's base to a position."""
        d = np.asarray(position, dtype=float)[:3] - self.robot.base[:3, 3]
        d[2] = 0.0
        return _unit(d)

    def _solve(self, gripper_targets: list[np.ndarray]) -> np.ndarray | None:
        """A collision-free IK solution for gripper_link at one of the targets (in order), or None."""
        for T in gripper_targets:
            res = self.robot.ik(T, collision_free=True, starts=self.ik_starts)
            if res.success:
                return res.q
        return None

    def motions(self, body: str, state: State, mode: str) -> list[np.ndarray]:
        """Horizontal unit directions in which the body may be moved in this mode: toward every region it has
        a free straight line to, where that is away from the robot's base for a push and toward it for a
        pull; when it has a free line to no region at all, away from the base (push) or toward it (pull)."""
        key = ("motions", body, mode, self._situation(state))
        if key in self._memo:
            return self._memo[key]
        T = self.pose_of(body, state)
        d = self.radial(T[:3, 3])
        out: list[np.ndarray] = []
        lines = 0
        for name in self.world.regions:
            if self._object_at_pose(body, name, state) or not self._straight_line_exists(body, name, state):
                continue
            lines += 1
            u = self.target_pose(body, name, state)[:3, 3] - T[:3, 3]
            u[2] = 0.0
            u = _unit(u)
            if (u @ d > 0) == (mode == PUSH) and all(float(u @ v) < 0.98 for v in out):
                out.append(u)
        if not lines:
            out.append(d if mode == PUSH else -d)
        self._memo[key] = out
        return out

    def contact_point(self, body: str, T: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """Where a contact pushing the body (at pose T) along `direction` touches it, ENGAGE_GAP away."""
        V = np.asarray(self.world.placed_mesh(body, T).vertices)
        along = (V - T[:3, 3]) @ direction
        return T[:3, 3] + direction * (float(along.min()) - ENGAGE_GAP)

    def _middle_contact(self, body: str, T: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """The contact point for a motion along `direction`, at the body's middle height (HEIGHTS[1])."""
        c = self.contact_point(body, T, direction)
        V = np.asarray(self.world.placed_mesh(body, T).vertices)
        c[2] = float(V[:, 2].min() + HEIGHTS[1] * np.ptp(V[:, 2]))
        return c

    def engage_frames(self, body: str, state: State, mode: str,
                      directions: list[np.ndarray] | None = None) -> list[np.ndarray]:
        """Contact frames on the body.  Push or pull along each of `motions`: the contact on the side the
        motion comes from, x the direction of motion, level and pitched down (the hand above the contact),
        at a low, a middle and a high point of the body, rotation about x sampled (ROLLS).  Grasp: the body's
        upper half approached radially or from above."""
        T = self.pose_of(body, state)
        centre = T[:3, 3]
        V = np.asarray(self.world.placed_mesh(body, T).vertices)
        lo, hi = float(V[:, 2].min()), float(V[:, 2].max())
        if mode == GRASP:
            # about the middle of the body's extent, and a quarter of its length to either side along its
            # longest horizontal direction (a long tool's frame may be at one end; any part may be grasped)
            mid = (V.min(axis=0) + V.max(axis=0)) / 2
            flat = V[:, :2] - mid[:2]
            w, vecs = np.linalg.eigh(flat.T @ flat)
            along = np.append(vecs[:, -1], 0.0)
            half = float(np.max(np.abs(flat @ vecs[:, -1])))
            out = []
            for shift in (0.0, 0.5 * half, -0.5 * half):
                c = mid + along * shift
                d = self.radial(c)
                zs = dict.fromkeys((round(float(centre[2]), 4), round(max(float(centre[2]), hi - 0.02), 4)))
                out += [frame_along(np.array([c[0], c[1], z]), d, roll) for z in zs for roll in (0.0, math.pi / 2)]
                out += [frame_along(np.array([c[0], c[1], max(hi - 0.02, lo + FINGERTIP + LIFT + CLEARANCE)]),
                                    (0.0, 0.0, -1.0), roll) for roll in (0.0, math.pi / 2)]
            return out
        heights = tuple(dict.fromkeys(round(lo + f * (hi - lo), 4) for f in HEIGHTS))
        out = []
        for rolls in self._roll_sets(mode, state):
            out += self._stroke_frames(body, state, mode, T, heights, rolls, directions)
        return out

    def _roll_sets(self, mode: str, state: State) -> list[tuple[float, ...]]:
        """The rotations about a stroke's axis to try, in turn: a pull all of ROLLS; a push half of them (the
        gripper is symmetric under a half turn about its push axis: the wrist's roll joint turns it), then,
        for a tool held across the gripper, which is not (the wrist stands on one side of it), or pushing with
        a face tilted from the gripper's axis, the others."""
        if mode != PUSH:
            return [ROLLS]
        return [ROLLS[:2], ROLLS[2:]] if self._held_across(state) or self._held_tilted(state) else [ROLLS[:2]]

    def _held_tilted(self, state: State) -> bool:
        """The held tool pushes with a face whose normal is not along the gripper's x (the back of a bent arm):
        a half turn about the push axis is then no symmetry the wrist's roll gives."""
        tool = self.held_tool(self.robot_name, state)
        held = self.tool_in_hand(tool, state) if tool is not None else None
        grasp = held.grasps.get(PUSH) if held is not None else None
        tip = getattr(grasp, "tip_in_gripper", None)
        return tip is not None and abs(float(tip[0, 0])) < math.cos(math.radians(1.0))

    def _stroke_frames(self, body: str, state: State, mode: str, T: np.ndarray, heights, rolls,
                       directions) -> list[np.ndarray]:
        out = []
        for direction in (self.motions(body, state, mode) if directions is None else directions):
            point = self.contact_point(body, T, direction)
            side = np.array([-direction[1], direction[0], 0.0])
            # a hook may take the body by its edge, so that the shaft passes beside it
            shifts = (0.0,) if mode == PUSH else (0.0, EDGE, -EDGE)
            for pitch in PITCHES:
                x = direction * math.cos(pitch) + np.array([0.0, 0.0, -math.sin(pitch)])
                for shift in shifts:
                    for z in heights:
                        for roll in rolls:
                            c = point + side * shift
                            out.append(frame_along(np.array([c[0], c[1], z]), x, roll))
        return out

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
        contacts = self.end_effector_contacts(robot, state, mode)
        if not contacts:
            return None
        tool = self.held_tool(robot, state)
        key = ("reach", body, mode, tool, self._situation(state))
        if key not in self._memo:
            self._with_tool(tool, state, mode)
            self.place(state, ignore=(body,) if mode == GRASP else ())
            self._memo[key] = self._first_solution(self.engage_frames(body, state, mode), contacts)
        return self._memo[key]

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
        return {mode for mode in (PUSH, PULL) if _EVALUATOR[CONTACT[mode]] in needs}

    def _can_reach_object(self, body: str, robot: str, state: State) -> bool:
        if self._task_state is None and self.held_tool(robot, state) is None:
            self._task_state = state
        if self.is_held(body, state) or body not in self.world.solids:
            return False
        ok = any(self.reach_solution(body, robot, state, mode) is not None for mode in self._stroke_modes(robot, state))
        return ok

    def pose_point(self, where: str) -> np.ndarray | None:
        if where in self.sampled:
            return self.sampled[where][:3, 3]
        if where in self.world.regions:
            return np.asarray(self.world.regions[where].centre, dtype=float)
        return None

    def arrivals(self, point: np.ndarray, state: State, mode: str) -> list[np.ndarray]:
        """Directions in which a body may arrive at a point: from each body with a free straight line to it
        that is not there yet, then from the robot's base (a push) or toward it (a pull)."""
        d = self.radial(point)
        found = []
        for body in (self.focus or self.world.bodies):  # the task's bodies are the ones that move
            if self.is_held(body, state):
                continue
            T = self.pose_of(body, state)
            u = np.asarray(point, dtype=float) - T[:3, 3]
            u[2] = 0.0
            dist = float(np.linalg.norm(u))
            if dist < 0.02:
                continue
            end = T.copy()
            end[:2, 3] = np.asarray(point)[:2]
            u = _unit(u)
            if self.world.sweep_free(body, T, end, self.poses(state)):
                found.append((dist, body, u))
        # the nearest body with a free line arrives there; a push can only bring it away from the robot, a
        # pull only toward it (pose_solution refuses the other); with no such body, the point itself
        return [(b, u) for _, b, u in sorted(found, key=lambda f: f[:2])] + [(None, d if mode == PUSH else -d)]

    def pose_solution(self, where: str, robot: str, state: State, mode: str):
        """(q, contact, frame): the end of a stroke that brings a body to the region's centre (or a sampled
        pose): the nearest body with a free straight line there, placed there, engaged along its arrival;
        with no such body, the contact itself at the point."""
        point = self.pose_point(where)
        contacts = self.end_effector_contacts(robot, state, mode)
        if point is None or not contacts or mode == GRASP:
            return None
        tool = self.held_tool(robot, state)
        key = ("reach-pose", where, mode, tool, self._situation(state))
        if key in self._memo:
            return self._memo[key]
        body, direction = self.arrivals(point, state, mode)[0]
        if body is not None and (float(direction @ self.radial(point)) > 0) != (mode == PUSH):
            self._memo[key] = None  # this mode cannot bring that body here
            return None
        self._with_tool(tool, state, mode)
        if body is not None:
            arrived = state.with_values({(body, POSE): where})
            self.place(arrived)
            frames = self.engage_frames(body, arrived, mode, [direction])
        else:
            self.place(state)
            frames = [frame_along(point, direction * math.cos(pitch) + np.array([0.0, 0.0, -math.sin(pitch)]), roll)
                      for rolls in self._roll_sets(mode, state) for pitch in PITCHES for roll in rolls]
        self._memo[key] = self._first_solution(frames, contacts)
        return self._memo[key]

    def _can_reach_pose(self, where: str, robot: str, state: State) -> bool:
        """The end effector's contact can be at the region's centre (or a sampled pose), in one of its modes."""
        modes = [PUSH] if self.held_tool(robot, state) is None else self._stroke_modes(robot, state)
        return any(self.pose_solution(where, robot, state, mode) is not None for mode in modes)

    # --------------------------------------------------------------- tools --
    def _has_hook(self, robot: str, state: State) -> bool:
        return PULL in self._modes(robot, state)

    def _has_flat_end(self, robot: str, state: State) -> bool:
        if self.held_tool(robot, state) is None:
            return True  # the closed fingertips push
        return PUSH in self._modes(robot, state)

    def _has_sharp_end(self, robot: str, state: State) -> bool:
        tool = self.held_tool(robot, state)
        return tool is not None and self.describe(tool).has_sharp_end

    def describe(self, tool: str):
        """The tool's shape descriptor, from its geometry alone (cached by geometry)."""
        from affpddl.semattach.shapes.predicates import describe_tool

        solid = self.world.solids[tool]
        return describe_tool(solid.mesh)

    # ------------------------------------------------------------ Augment --
    def prototype_targets(self, mode: str) -> list[list[np.ndarray]]:
        """The poses the prototype must reach (the thesis's P), one set per pitch (PITCHES): for each of the
        task's bodies (the goal's), its engage frame for its first motion in this mode, and for each region
        the contact behind the body arriving there; both at the body's middle height."""
        sets: list[list[np.ndarray]] = [[] for _ in PITCHES]
        state = self._task_state
        if state is None:
            return []
        key = ("targets", mode)  # fixed by the task state and the base poses (rebase clears the memo)
        if key in self._memo:
            return self._memo[key]
        for k, pitch in enumerate(PITCHES):
            for body in self.focus:
                if self.is_held(body, state):
                    continue
                T = self.pose_of(body, state)
                motions = self.motions(body, state, mode)
                if not motions:
                    continue  # this mode moves the body nowhere the task wants it
                direction = motions[0]
                c = self._middle_contact(body, T, direction)
                x = direction * math.cos(pitch) + np.array([0.0, 0.0, -math.sin(pitch)])
                sets[k].append(frame_along(c, x))
            for name in self.world.regions:
                point = self.pose_point(name)
                arriving, direction = self.arrivals(point, state, mode)[0]
                if arriving is None or (float(direction @ self.radial(point)) > 0) != (mode == PUSH):
                    continue  # no body of the task can arrive there in this mode
                T = self.pose_of(arriving, state).copy()
                T[:2, 3] = point[:2]
                c = self._middle_contact(arriving, T, direction)
                x = direction * math.cos(pitch) + np.array([0.0, 0.0, -math.sin(pitch)])
                sets[k].append(frame_along(c, x))
        self._memo[key] = [ts for ts in sets if ts]
        return self._memo[key]

    def prototype(self, mode: str):
        """The tool prototype for a mode (Algorithm 1): the least added length over the variants."""
        from affpddl.semattach import augment

        targets = self.prototype_targets(mode)
        key = self._proto_key(mode, targets)
        if not targets:
            return None
        if key in self._memo:
            return self._memo[key]
        self._with_tool(None, None)
        best = None
        for k in PROTOTYPE_PITCHES:  # the least demanding variant: a tool needs to fit one way of reaching
            if k >= len(targets):
                continue
            # the added link must clear the environment (obstacles), not the movable bodies (the thesis:
            # "the collision depth between the augmented tool and the environment")
            proto = augment.prototype(self.robot, targets[k], contact=CONTACT[mode], exclude=self._body_pieces())
            if best is None or (proto.converged, -proto.needed) > (best.converged, -best.needed):
                best = proto
        self._memo[key] = best
        if best is not None:
            self._note(f"tool prototype for {mode}: " + "; ".join(best.reasons))
        return best

    def _proto_key(self, mode: str, targets=None) -> tuple:
        targets = self.prototype_targets(mode) if targets is None else targets
        return ("proto", mode, tuple(tuple(np.round(T, 4).ravel()) for ts in targets for T in ts))

    def _body_pieces(self) -> tuple[str, ...]:
        return tuple(self.robot.geom.geometryObjects[gid].name for body in self.world.bodies
                     for gid, _ in self._pieces[body])

    def _note(self, text: str) -> None:
        if text not in self.notes:
            self.notes.append(text)

    def tool_in_hand(self, tool: str, state: State | None) -> HeldTool | None:
        """How the tool is held for each mode (Augment): the prototype of the mode, the tool judged against it
        from its geometry, and the first use with a reachable grasp of the tool where it lies.  None: no mode."""
        from affpddl.semattach import augment

        if tool in self.pinned and state is not None and self.is_held(tool, state):
            return self.pinned[tool]
        solid = self.world.solids[tool]
        where = self.pose_of(tool, state) if state is not None else self.base_poses[tool]
        key = ("held", tool, tuple(np.round(where, 4).ravel()),
               tuple(self._proto_key(m) for m in (PUSH, PULL)))
        if key in self._memo:
            return self._memo[key]
        held = HeldTool(tool, {}, {})
        uses_of: dict[str, list] = {}  # mode -> the tool's usable ways for it, best first
        needed: dict[str, float] = {}  # mode -> the added length its prototype asks for
        rigid = {"true": True, "false": False}.get(str(solid.properties.get("rigidity", "")).lower())
        extent = max(oriented_extents(solid.mesh))  # memoised by the mesh's geometry
        for mode in (PUSH, PULL):
            proto = self.prototype(mode)
            if proto is None:
                continue
            # cheap screens before any shape analysis: not rigid, or shorter than the lever the prototype needs
            if rigid is False:
                self._note(f"{tool} for {mode}: rejected: not rigid (given), the prototype is rigid")
                continue
            if extent < proto.lever:
                self._note(f"{tool} for {mode}: rejected: too short: {extent:.3f} m long in all, the prototype "
                           f"needs {proto.lever:.3f} m from a grasp to the contact")
                continue
            descriptor = self.describe(tool)
            verdict = augment.judge(descriptor, proto, rigid=rigid, mesh=solid.mesh)
            self._note(f"{tool} for {mode}: " + "; ".join(verdict.reasons))
            if not verdict.accepted:
                continue
            uses_of[mode], needed[mode] = list(verdict.uses), proto.needed
            self._with_tool(None, None)
            if state is not None:
                self.place(state, ignore=(tool,))
            for use in verdict.uses:
                grasps = augment.grasp_poses(descriptor, solid.mesh, use, where, robot=self.robot,
                                             exclude=tuple(f"{tool}#{k}" for k in range(len(solid.pieces))))
                grasp = next((g for g in grasps if g.reachable), None)
                if grasp is not None:
                    held.grasps[mode] = grasp
                    held.contacts[mode] = [augment.tip_frame(grasp)]
                    self._note(f"{tool} for {mode}: grasp at {_fmt(grasp.grasp_point)} ({grasp.approach}), "
                               f"contact {use.contact} at {_fmt(use.point)}, lever {grasp.lever:.3f} m")
                    break
            else:
                self._note(f"{tool} for {mode}: no use has a reachable grasp where it lies")
        self._one_hold(tool, held, uses_of, needed)
        self._memo[key] = held if held.grasps else None
        return self._memo[key]

    def _one_hold(self, tool: str, held: HeldTool, uses_of: dict[str, list], needed: dict[str, float]) -> None:
        """Hold the tool one way for every mode where that hold serves them all: the grasp of the mode whose
        prototype asks the most of a tool (ties: push) is kept for another mode when one of that mode's uses
        admits it (the same hold and axis, the grasp point inside its grasp segment, a lever long enough):
        the tool is not regrasped between strokes, a different part of it makes the contact (the thesis's
        claw pulls, the back of the same hammer's head pushes)."""
        from affpddl.semattach import augment

        if len(held.grasps) < 2:
            return
        first = max(held.grasps, key=lambda m: needed.get(m, 0.0))
        g = held.grasps[first]
        for other in [m for m in held.grasps if m != first]:
            for use in uses_of.get(other, []):
                ax = np.asarray(use.axis, dtype=float)
                if use.hold != g.hold or float(ax @ np.asarray(g.use.axis, dtype=float)) < 1.0 - 1e-6:
                    continue
                t = float(np.asarray(g.grasp_point, dtype=float) @ ax)
                lo, hi = sorted(float(np.asarray(p, dtype=float) @ ax) for p in use.grasp_segment)
                lever = float(np.asarray(use.point, dtype=float) @ ax) - t
                if not lo - 1e-6 <= t <= hi + 1e-6 or lever < use.need - 1e-9:
                    continue
                shared = dataclasses.replace(g, use=use, lever=lever, tip_in_gripper=None)
                shared = dataclasses.replace(shared, tip_in_gripper=augment.tip_frame(shared))
                held.grasps[other], held.contacts[other] = shared, [shared.tip_in_gripper]
                self._note(f"{tool} for {other}: held as for {first} (grasp at {_fmt(g.grasp_point)}), contact "
                           f"{use.contact} at {_fmt(use.point)}, lever {lever:.3f} m")
                break

    def _with_tool(self, tool: str | None, state: State | None, mode: str | None = None) -> None:
        """Attach the held tool's collision geometry to the chain, as held for `mode` (or its first mode)."""
        held = self.tool_in_hand(tool, state) if tool is not None else None
        grasp = None
        if held is not None:
            grasp = held.grasps.get(mode) or next(iter(held.grasps.values()))
        key = (tool, id(grasp))
        if key == self._shared["attached"]:
            return
        self.robot.detach()
        if grasp is not None:
            T = grasp.T_tool_in_gripper
            self.robot.attach([(shape, T @ local) for shape, local in self.world.solids[tool].pieces], name="held")
        self._shared["attached"] = key


def _fmt(p) -> str:
    return "(" + ", ".join(f"{float(v):.3f}" for v in p) + ")"
