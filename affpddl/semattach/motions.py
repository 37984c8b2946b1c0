"""The motion model: how the arm moves a body and how it moves itself, for the planner's checks and the executor.

    Strokes (mixed into GeometricBackend): which way a stroke may move a body (`motions`), where its contact
    engages it (`engage_frames`, `contact_point`), from which side a body arrives at a point (`arrivals`).
    plan(robot, start, goal) -> Motion | None      a collision-free joint-space motion of the arm (below)
    hub(robot) -> q | None                         the configuration every move to take a tool starts from
    cartesian_line(robot, q, end_pose, n) -> Line  a Cartesian straight line of the end effector (cartesian.py)
    execute(motion, arm, to_angles) -> bool        drive a controller through it

Joint-space paths for the arm: RRT-Connect with shortcutting. `plan_path(robot, start, goal)` returns a list of
configurations from start to goal (Pinocchio q vectors of `robot`) whose straight joint-space segments are
collision-free in the robot's model, or None. A segment is checked at points no point of the moving geometry (the
links and a held tool) travels more than `resolution` metres between (a bound from each joint's lever arm: the chain
beyond it plus the farthest attached geometry), and no joint more than `step` radians: a long tool swings far for a
small joint motion, and a check per 0.05 rad would let its end pass through a can. A held tool is also checked
against the robot's own links (the model's reach checks leave that pair out; a pan swung into the torso would stop
the real arm). It tries the direct segment first. Seeded: the same query gives the same path. (Kuffner & LaValle,
"RRT-Connect: an efficient approach to single-query path planning", ICRA 2000.)
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np
import pinocchio as pin

from affpddl.model.state import State

from .cartesian import Line, LineFailure, cartesian_line  # noqa: F401  (the motion model's lines)
from .contract import GRASP, PUSH
from .kinematics import RobotModel
from .kinematics.frames import cross3

ENGAGE_GAP = 0.015  # m between the contact and the object's surface at the engage pose
CLEARANCE = 0.008  # m: every reach check keeps the arm (and a held tool) this far from everything else
LIFT = 0.005  # m: grasps and tips kept this far above a support surface
FINGERTIP = 0.031  # m from gripper_link to the fingertips along the gripper's x (notes/geometry.md)
ROLLS = (0.0, math.pi / 2, math.pi, -math.pi / 2)
HEIGHTS = (0.35, 0.6, 0.85)  # contact heights, as fractions of the body's height
EDGE = 0.02  # m: a pull's contact may be this far beside the body's centre line (taking it by its edge)
CENTRING_REACH = 0.03  # m: obstacles this near a pushing tool's sides are the gap it is centred in
CENTRING_MAX = 0.012  # m: the most a push's contact is moved aside to centre the tool in a gap


def centring_shift(left: float, right: float) -> float:
    """How far to move a pushing tool along `side` to centre it in the gap it stands in, from its gaps on that
    side (`left`) and the other (`right`, `World.side_gaps`): half their difference, at most CENTRING_MAX;
    0 beside nothing on one side (inf) or off the middle by less than 0.1 mm.  The strokes' engage frames
    (`Strokes._centring`) and the tool prototype's link (prototype.py) are centred by it."""
    if math.isinf(left) or math.isinf(right):
        return 0.0
    shift = float(np.clip((left - right) / 2.0, -CENTRING_MAX, CENTRING_MAX))
    return 0.0 if abs(shift) < 1e-4 else shift


PITCHES = (0.0, math.radians(25.0), math.radians(45.0))  # the end effector level, and pointing down at the contact
# the hub: the gripper pointing down at one of these world points (m), the first with a collision-free IK
HUB_TARGETS = ((0.35, -0.35, 1.15), (0.30, 0.0, 1.20), (0.40, 0.35, 1.15))
HUB_STARTS = 10  # IK starts per hub target
# the RRT's budget and seed for the move from the hub to a grasp's pre-grasp configuration and for a stroke's transit
# to its approach pose: the planner's checks (graspplan.check_path, strokeplan.check_transit) and the executor's
# moves (affpddl.sim.taking, affpddl.sim.strokes) are this one call
PATH_LIMITS = {"iterations": 2500, "seed": 0}
# a stroke's transit to its approach (strokeplan.check_transit): straight segments first (direct, or two through a
# carrying pose CARRY above the goal), then the RRT with this budget and seed per goal (pre-engage, engage)
TRANSIT_LIMITS = {"iterations": 300, "seed": 0}
CARRY = 0.25  # m above a goal's pose: a hub for moves with a large tool in the hand


def _unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 else v


def frame_along(origin, x_axis, roll: float = 0.0) -> np.ndarray:
    """A 4x4 frame at origin whose x is `x_axis`, z as close to world up as possible, then rolled about x."""
    x = _unit(np.asarray(x_axis, dtype=float))
    up = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.95 else np.array([1.0, 0.0, 0.0])
    y = _unit(cross3(up, x))  # np.cross's products and differences, without its ~20 µs of overhead
    z = cross3(x, y)
    c, s = math.cos(roll), math.sin(roll)
    y, z = c * y + s * z, -s * y + c * z
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, origin
    return T


class Strokes:
    """The stroke geometry of `GeometricBackend` (a mixin: it reads the backend's world, poses, state and memo)."""

    def radial(self, position) -> np.ndarray:
        """Horizontal unit vector from the robot's base to a position."""
        d = np.asarray(position, dtype=float)[:3] - self.robot.base[:3, 3]
        d[2] = 0.0
        return _unit(d)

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
            if self.object_at_pose(body, name, state) or not self.line_free(body, name, state):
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
        at a low, a middle and a high point of the body, rotation about x sampled (ROLLS); a push with a held
        tool moved aside to centre the tool in the gap it stands in (`_centring`).  Grasp: the body's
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
        centre = self._centring(body, state, mode)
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
                            F = frame_along(np.array([c[0], c[1], z]), x, roll)
                            out.append(F if centre is None else centre(F, side))
        return out

    def _centring(self, body: str, state: State, mode: str):
        """For a push with a held tool: F, side -> F moved along `side` so that the tool, as held, is centred
        in the gap it stands in at F (a slot: the obstacles within CENTRING_REACH of it on either side,
        `World.side_gaps`), by at most CENTRING_MAX (the contact stays on the body's face); F itself where
        it stands beside nothing on one side or the other.  Every reach check keeps CLEARANCE around the tool:
        a tool 9 mm a side in a slot, off its middle by 2 mm because the body is, would fail them all.  The
        tool's pose at F is that of the first of its contacts.  None: not a push, or the bare hand."""
        tool, grasp = self.hand.tool, self.hand.grasp
        if mode != PUSH or tool is None or grasp is None or not self.hand.collisions:
            return None
        contacts = self.end_effector_contacts(self.robot_name, state, mode)
        if not contacts:
            return None
        held = np.linalg.inv(contacts[0]) @ np.asarray(grasp.T_tool_in_gripper, dtype=float)
        poses = self.poses(state)

        def centred(F: np.ndarray, side: np.ndarray) -> np.ndarray:
            shift = centring_shift(*self.world.side_gaps(tool, F @ held, side, poses, ignore=(body,),
                                                         reach=CENTRING_REACH))
            if shift == 0.0:
                return F
            out = F.copy()
            out[:3, 3] += side * shift
            return out

        return centred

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


@dataclass(frozen=True)
class Motion:
    """A joint-space motion of the arm that the model has checked: configurations of the robot model from the start
    to the goal, each straight segment between two consecutive ones collision-free in the robot's collision model
    at the time it was planned (what the hand held then included, and a held tool against the robot's own links)."""

    path: tuple[np.ndarray, ...]

    @property
    def start(self) -> np.ndarray:
        return self.path[0]

    @property
    def goal(self) -> np.ndarray:
        return self.path[-1]

    def then(self, other: "Motion") -> "Motion":
        """This motion followed by `other` (which starts where this one ends)."""
        return Motion(self.path + other.path[1:])


class Arm(Protocol):
    """A controller of the arm, real or simulated: moves through joint angles (its own joint order), True when
    it got there."""

    def move_arm(self, waypoints: list[np.ndarray], *args, **kwargs) -> bool: ...


def plan(robot: RobotModel, start: np.ndarray, goal: np.ndarray, **limits) -> Motion | None:
    """A Motion from start to goal (`plan_path`: the direct segment, else RRT-Connect and shortcuts; `limits` are
    its step, resolution, extend, iterations and seed), or None when none was found."""
    path = plan_path(robot, start, goal, **limits)
    return None if path is None else Motion(tuple(path))


def hub(robot: RobotModel) -> np.ndarray | None:
    """A raised, collision-free configuration over the robot's side of the table (the gripper pointing down at
    the first of HUB_TARGETS it reaches without collision, in the model as placed, the hand as it holds): where the
    arm rests, and where every move to take a tool starts, in the planner's checks and in the executor alike.
    Deterministic (seeded IK).  None: no target has one."""
    for target in HUB_TARGETS:
        res = robot.ik(frame_along(np.array(target), (0.0, 0.0, -1.0)), collision_free=True, starts=HUB_STARTS)
        if res.success:
            return res.q
    return None


def execute(motion: Motion, arm: Arm, to_angles: Callable[[np.ndarray], np.ndarray], **kwargs) -> bool:
    """Drive `arm` through the motion's configurations after its start, each turned into the controller's joint
    angles by `to_angles`; `kwargs` go to its move_arm.  Whether the arm got there."""
    return arm.move_arm([to_angles(q) for q in motion.path[1:]], **kwargs)


TOOL_ROBOT_MARGIN = 0.004  # m kept between a held tool and the robot's own links (not the hand holding it)


class Collisions:
    """`robot.in_collision` on a copy of its geometry with, in addition, every pair of a held (attached) piece
    and a robot geometry that is not on the end effector's joint (the hand) and apart at `start`.  The copy has
    the obstacles where they were placed when it was made: make it after placing them.

    Answered without copying the model while it is unchanged: the robot's own check (its broadphase) for the
    robot's pairs, then the held pieces' pairs with the links in a small model of the moving geometry alone
    (memoised per robot geometry and start).  Once the obstacles have moved (or the geometry or margin changed),
    the copy is made as it would have been, with the obstacles where they were at the start, and used from then
    on: the answers are the copy's.  (It is meant for the geometry it was made with: once a tool is attached or an
    obstacle added, the copy is of the geometry then.)"""

    def __init__(self, robot: RobotModel, start: np.ndarray) -> None:
        self.robot = robot
        attached = robot.attached_ids
        self.geom = None
        if not attached:
            return
        self.start = np.array(start, dtype=float)
        self._key = (robot.geometry_version, robot.margin, robot.placement_version)
        objs = robot.geom.geometryObjects
        self._placed = [(gid, objs[gid].placement.homogeneous.copy()) for gid in range(len(objs))
                        if objs[gid].parentJoint == 0]
        self.tool = _tool_pairs(robot, self.start)
        self.geom = True  # a tool is held
        self._full = None  # the copy, made on first need (`_copy`)

    def _current(self) -> bool:
        """The robot's model is still the one this was made on, the obstacles where they were."""
        robot = self.robot
        if self._key == (robot.geometry_version, robot.margin, robot.placement_version):
            return True
        if self._key[:2] != (robot.geometry_version, robot.margin):
            return False
        objs = robot.geom.geometryObjects
        if all(np.array_equal(objs[gid].placement.homogeneous, T) for gid, T in self._placed):
            self._key = (robot.geometry_version, robot.margin, robot.placement_version)
            return True
        return False

    def _copy(self):
        """The robot's geometry copied with the held pieces' pairs added (those apart at the start), the obstacles
        at their placements when this was made: (geom, gdata, data)."""
        if self._full is None:
            robot = self.robot
            geom = robot.geom.copy()
            objs = geom.geometryObjects
            for gid, T in self._placed:
                objs[gid].placement = pin.SE3(T[:3, :3], T[:3, 3])
            hand = robot.model.frames[robot.ee_frame].parentJoint
            attached = robot.attached_ids
            extra = [(a, b) for a in attached for b in range(len(robot.robot_geometries))
                     if objs[b].parentJoint != hand]
            base = len(geom.collisionPairs)
            for a, b in extra:
                geom.addCollisionPair(pin.CollisionPair(a, b))
            gdata = pin.GeometryData(geom)
            for k in range(len(geom.collisionPairs)):
                gdata.collisionRequests[k].security_margin = robot.gdata.collisionRequests[k].security_margin \
                    if k < base else TOOL_ROBOT_MARGIN
            data = robot.model.createData()
            pin.computeCollisions(robot.model, data, geom, gdata, self.start, False)
            apart = [k for k in range(base, len(geom.collisionPairs)) if not gdata.collisionResults[k].isCollision()]
            if len(apart) < len(extra):  # touching at the start (by design, or since the grasp): not a pair to check
                pairs = list(geom.collisionPairs)
                geom.removeAllCollisionPairs()
                for k in list(range(base)) + apart:
                    geom.addCollisionPair(pairs[k])
                gdata = pin.GeometryData(geom)
                for k in range(len(geom.collisionPairs)):
                    gdata.collisionRequests[k].security_margin = robot.gdata.collisionRequests[k].security_margin \
                        if k < base else TOOL_ROBOT_MARGIN
            self._full = geom, gdata, data
        return self._full

    def __call__(self, q: np.ndarray) -> bool:
        if self.geom is None:
            return self.robot.in_collision(q)
        if self._current():
            return self.robot.in_collision(q) or self.tool(q)
        geom, gdata, data = self._copy()
        return bool(pin.computeCollisions(self.robot.model, data, geom, gdata, q, True))

    def pairs(self, q: np.ndarray) -> list[tuple[str, str]]:
        """The colliding pairs at q (geometry names), the held tool's pairs with the robot's links included."""
        if self.geom is None:
            return self.robot.colliding_pairs(q)
        if self._current():
            return self.robot.colliding_pairs(q) + self.tool.pairs(q)
        geom, gdata, data = self._copy()
        pin.computeCollisions(self.robot.model, data, geom, gdata, q, False)
        objs = geom.geometryObjects
        return [(objs[cp.first].name, objs[cp.second].name) for k, cp in enumerate(geom.collisionPairs)
                if gdata.collisionResults[k].isCollision()]


class _ToolPairs:
    """The pairs of the held pieces with the robot's links off the hand that are apart at a start, in a model of
    the robot's geometry and the held pieces alone (no obstacles): `self(q)` whether any of them collides at q."""

    def __init__(self, robot: RobotModel, start: np.ndarray) -> None:
        objs = robot.geom.geometryObjects
        n = len(robot.robot_geometries)
        hand = robot.model.frames[robot.ee_frame].parentJoint
        geom = pin.GeometryModel()
        for gid in list(range(n)) + robot.attached_ids:
            o = objs[gid]
            geom.addGeometryObject(pin.GeometryObject(o.name, o.parentJoint, o.parentFrame, o.placement, o.geometry))
        held = range(n, n + len(robot.attached_ids))
        extra = [(a, b) for a in held for b in range(n) if objs[b].parentJoint != hand]
        for a, b in extra:
            geom.addCollisionPair(pin.CollisionPair(a, b))
        self.model, self.data = robot.model, robot.model.createData()
        gdata = self._gdata(geom)
        pin.computeCollisions(self.model, self.data, geom, gdata, start, False)
        apart = [k for k in range(len(extra)) if not gdata.collisionResults[k].isCollision()]
        if len(apart) < len(extra):
            geom.removeAllCollisionPairs()
            for k in apart:
                geom.addCollisionPair(pin.CollisionPair(*extra[k]))
            gdata = self._gdata(geom)
        self.geom, self.gdata = geom, gdata
        objs = geom.geometryObjects
        self.names = [(objs[cp.first].name, objs[cp.second].name) for cp in geom.collisionPairs]

    @staticmethod
    def _gdata(geom):
        gdata = pin.GeometryData(geom)
        for k in range(len(geom.collisionPairs)):
            gdata.collisionRequests[k].security_margin = TOOL_ROBOT_MARGIN
        return gdata

    def __call__(self, q: np.ndarray) -> bool:
        if not self.names:
            return False
        return bool(pin.computeCollisions(self.model, self.data, self.geom, self.gdata, q, True))

    def pairs(self, q: np.ndarray) -> list[tuple[str, str]]:
        if not self.names:
            return []
        pin.computeCollisions(self.model, self.data, self.geom, self.gdata, q, False)
        results = self.gdata.collisionResults
        return [self.names[k] for k in range(len(self.names)) if results[k].isCollision()]


_TOOL_PAIRS: "weakref.WeakKeyDictionary[RobotModel, dict]" = weakref.WeakKeyDictionary()


def _tool_pairs(robot: RobotModel, start: np.ndarray) -> _ToolPairs:
    """The robot's _ToolPairs for its geometry now and this start, memoised (a plan checks many strokes from the
    same start with the same held tool)."""
    per = _TOOL_PAIRS.setdefault(robot, {})
    key = (robot.geometry_version, start.tobytes())
    if key not in per:
        if len(per) > 64:
            per.clear()
        per[key] = _ToolPairs(robot, start)
    return per[key]


def blocked_at(robot: RobotModel, start: np.ndarray, goal: np.ndarray, collides, step: float = 0.05) -> list:
    """The colliding pairs (`collides.pairs`) at the first configuration that collides on the straight joint-space
    segment from start to goal (q vectors), checked every `step` radians of the joint that moves most: what
    stands in the way of the direct motion, for a failure's message.  []: nothing does at that spacing."""
    a, b = robot.to_angles(start), robot.to_angles(goal)
    n = max(1, int(np.ceil(float(np.max(np.abs(b - a))) / step)))
    for k in range(n + 1):
        q = robot.from_angles(a + (b - a) * (k / n))
        if collides(q):
            return collides.pairs(q)
    return []


def lever_arms(robot: RobotModel) -> np.ndarray:
    """For each arm joint, a bound on the distance from its axis of any point of the geometry it moves (the
    links after it and whatever is attached to the end effector), whatever the configuration: the lengths of
    the chain between them plus the geometry's offset and bounding radius (metres per radian)."""
    model, geom = robot.model, robot.geom
    link = [0.0] + [float(np.linalg.norm(model.jointPlacements[j].translation)) for j in range(1, model.njoints)]
    out = np.zeros(model.njoints - 1)
    for g in geom.geometryObjects:
        p = g.parentJoint
        if p == 0:
            continue
        shape = g.geometry
        shape.computeLocalAABB()
        centre = g.placement.rotation @ np.asarray(shape.aabb_center) + g.placement.translation
        reach = float(np.linalg.norm(centre)) + float(shape.aabb_radius)
        for j in range(1, p + 1):  # a chain: joint j moves geometry on every joint p >= j
            out[j - 1] = max(out[j - 1], sum(link[j + 1:p + 1]) + reach)
    return out


def _segment_free(robot: RobotModel, a: np.ndarray, b: np.ndarray, step: float,
                  resolution: float | None = None, levers: np.ndarray | None = None, collides=None) -> bool:
    collides = robot.in_collision if collides is None else collides
    d = np.abs(b - a)
    n = float(np.max(d)) / step
    if resolution is not None and levers is not None:
        n = max(n, float(levers @ d) / resolution)
    n = max(1, int(np.ceil(n)))
    for k in _bisection(n):  # the end, then midpoints: a blocked segment is found after few checks
        if collides(robot.from_angles(a + (b - a) * (k / n))):
            return False
    return True


def _bisection(n: int) -> list[int]:
    """1..n in the order n, n/2, n/4, 3n/4, ... (every point once)."""
    out, queue, head = [n], [(0, n)], 0
    while head < len(queue):
        a, b = queue[head]
        head += 1
        if b - a >= 2:
            m = (a + b) // 2
            out.append(m)
            queue += [(a, m), (m, b)]
    return out


def plan_path(robot: RobotModel, start: np.ndarray, goal: np.ndarray, *, step: float = 0.05,
              resolution: float = 0.02, extend: float = 0.4, iterations: int = 2500,
              seed: int = 0) -> list[np.ndarray] | None:
    a0, b0 = robot.to_angles(start), robot.to_angles(goal)
    levers = lever_arms(robot)
    collides = Collisions(robot, start)

    def free(a, b) -> bool:
        return _segment_free(robot, a, b, step, resolution, levers, collides)

    lo, hi = robot.lower, robot.upper
    if collides(robot.from_angles(b0)):
        return None
    if free(a0, b0):
        return [robot.from_angles(a0), robot.from_angles(b0)]
    rng = np.random.default_rng(seed)
    trees = [([a0], [-1]), ([b0], [-1])]

    def nearest(tree, x):
        nodes = np.asarray(tree[0])
        return int(np.argmin(np.max(np.abs(nodes - x), axis=1)))

    def grow(tree, x) -> tuple[int, bool]:
        """Extend the tree toward x by at most `extend`; (index of the new node or -1, reached x)."""
        i = nearest(tree, x)
        base = tree[0][i]
        d = x - base
        dist = float(np.max(np.abs(d)))
        reached = dist <= extend
        new = x if reached else base + d * (extend / dist)
        if not free(base, new):
            return -1, False
        tree[0].append(new)
        tree[1].append(i)
        return len(tree[0]) - 1, reached

    def path_to(tree, i):
        out = []
        while i != -1:
            out.append(tree[0][i])
            i = tree[1][i]
        return out

    for it in range(iterations):
        x = rng.uniform(lo, hi)
        t_a, t_b = trees[it % 2], trees[(it + 1) % 2]
        i, _ = grow(t_a, x)
        if i < 0:
            continue
        target = t_a[0][i]
        while True:  # connect the other tree to the new node
            j, reached = grow(t_b, target)
            if j < 0:
                break
            if reached:
                pa, pb = path_to(t_a, i), path_to(t_b, j)
                path = (pa[::-1] + pb) if it % 2 == 0 else (pb[::-1] + pa)
                return [robot.from_angles(q) for q in _shortcut(free, path, rng)]
    return None


def _shortcut(free, path: list[np.ndarray], rng, rounds: int = 60) -> list[np.ndarray]:
    path = list(path)
    for _ in range(rounds):
        if len(path) <= 2:
            break
        i, j = sorted(rng.choice(len(path), 2, replace=False))
        if j - i < 2:
            continue
        if free(path[i], path[j]):
            path = path[: i + 1] + path[j:]
    return path
