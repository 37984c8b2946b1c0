"""The robot model: forward kinematics, Jacobians, inverse kinematics and collision checks (Pinocchio + coal).

A `RobotModel` is built from a URDF (the built-in Fetch in `semattach/data/fetch.urdf`, or the user's file).  Every
joint that is not an arm joint is locked at a fixed value (the scene's `:joints`, e.g. the torso height; otherwise 0
clipped to its limits), and the base is placed at the scene's base pose through a free-flyer root joint that is
locked too; `pin.buildReducedModel` removes them all.  What remains is the arm chain.

Configurations `q` are Pinocchio configuration vectors of the reduced model: a continuous joint takes two
entries (cos, sin), so `len(q) == nq != nv`.  Never index q by joint number; use `from_angles`/`to_angles` to go
between q and one angle (or displacement) per arm joint.
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np
import pinocchio as pin

from affpddl.diagnostics import did_you_mean
from affpddl.model.urdf import scan_urdf

from . import broadphase
from .collisions import PairScreen, coal
from .dls import dls
from .urdf import URDFError, load_urdf

DATA = Path(__file__).resolve().parents[1] / "data"
FETCH_URDF = DATA / "fetch.urdf"
FETCH_ARM = ("shoulder_pan_joint", "shoulder_lift_joint", "upperarm_roll_joint", "elbow_flex_joint",
             "forearm_roll_joint", "wrist_flex_joint", "wrist_roll_joint")
FETCH_EE = "gripper_link"
FETCH_TIP = "gripper_tip_link"
BUILT_IN = {"fetch": (FETCH_URDF, FETCH_ARM, FETCH_EE)}


def pose_matrix(position: Sequence[float] = (0.0, 0.0, 0.0),
                orientation: Sequence[float] = (1.0, 0.0, 0.0, 0.0)) -> np.ndarray:
    """4x4 from a position and a quaternion (w x y z), as affpddl.model.scene.Pose stores them."""
    w, x, y, z = orientation
    T = np.eye(4)
    T[:3, :3] = pin.Quaternion(w, x, y, z).normalized().matrix()
    T[:3, 3] = position
    return T


@dataclass(frozen=True)
class IKResult:
    q: np.ndarray | None  # the solution (a configuration vector), None when not solved
    error: float  # final position error (m), inf when screened out
    iterations: int
    starts: int
    reason: str = ""  # why it failed: 'out of reach', 'no convergence', 'in collision'

    @property
    def success(self) -> bool:
        return self.q is not None


class RobotModel:
    """A robot arm on a fixed base in a scene of obstacles."""

    def __init__(self, urdf: str | Path, arm: Sequence[str], end_effector: str,
                 fixed: dict[str, float] | None = None, base: np.ndarray | None = None,
                 package_dirs: Sequence[str | Path] = (), self_collision: bool = True) -> None:
        urdf = str(urdf)
        scan_urdf(urdf)  # no DTD, no entities: nothing for an XML parser to expand
        full, geom = load_urdf(urdf, [str(p) for p in package_dirs])
        fixed = dict(fixed or {})
        names = list(full.names)
        unknown = [j for j in list(arm) + list(fixed) if j not in names]
        if unknown:
            raise URDFError(urdf, f"no joint named {', '.join(unknown)}{did_you_mean(unknown[0], names[2:])}")
        if not full.existFrame(end_effector):
            raise URDFError(urdf, f"no link or frame named {end_effector}"
                                  f"{did_you_mean(end_effector, [f.name for f in full.frames])}")
        q_ref = pin.neutral(full)
        base = np.eye(4) if base is None else np.asarray(base, dtype=float)
        q_ref[:7] = pin.SE3ToXYZQUAT(pin.SE3(base[:3, :3], base[:3, 3]))
        locked = []
        for jid in range(1, full.njoints):
            name = names[jid]
            if name in arm:
                continue
            locked.append(jid)
            if name in fixed:
                j = full.joints[jid]
                if j.nq != 1:
                    raise URDFError(urdf, f"joint {name} cannot be fixed at one value")
                lo, hi = full.lowerPositionLimit[j.idx_q], full.upperPositionLimit[j.idx_q]
                value = float(fixed[name])
                if not lo - 1e-9 <= value <= hi + 1e-9:
                    raise URDFError(urdf, f"{name} = {value} is outside its limits [{lo:g}, {hi:g}]")
                q_ref[j.idx_q] = value
            elif jid > 1 and full.joints[jid].nq == 1:  # 0 clipped to the limits
                j = full.joints[jid]
                q_ref[j.idx_q] = np.clip(0.0, full.lowerPositionLimit[j.idx_q], full.upperPositionLimit[j.idx_q])
        self.model, self.geom = pin.buildReducedModel(full, geom, locked, q_ref)
        self.data = self.model.createData()
        self.arm_joints: tuple[str, ...] = tuple(self.model.names[1:])
        if set(self.arm_joints) != set(arm):
            raise URDFError(urdf, f"the arm {list(arm)} is not a set of movable joints")
        self.end_effector = end_effector
        self.ee_frame = self.model.getFrameId(end_effector)
        self.base = base
        self._robot_geoms = self.geom.ngeoms
        self._obstacles: list[int] = []
        self._attached: list[int] = []
        self._deferred = False  # inside `adding`: the collision pairs are rebuilt once, at its end
        self.geometry_version = 0  # counts the changes of the geometry objects (added, removed)
        self.placement_version = 0  # counts the moves of fixed obstacles (set_obstacle_pose)
        self._screen: tuple | None = None  # (key, PairScreen) for in_collision in scenes of many obstacles
        self.margin = 0.0
        self._self_pairs: list[tuple[int, int]] = []
        self._drawn: dict[int, tuple[np.random.Generator, list[np.ndarray]]] = {}  # ik's random starts, per seed
        joints = [self.model.joints[i] for i in range(1, self.model.njoints)]
        self._bounded = [j.nq == 1 for j in joints]
        self.lower = np.array([self.model.lowerPositionLimit[j.idx_q] if b else -math.pi
                               for j, b in zip(joints, self._bounded)])
        self.upper = np.array([self.model.upperPositionLimit[j.idx_q] if b else math.pi
                               for j, b in zip(joints, self._bounded)])
        self._bounded_v = np.array(self._bounded)  # per velocity index: the joints with one q entry
        self._bounded_q = np.array([j.idx_q for j in joints if j.nq == 1], dtype=int)
        self._neutral = self.neutral()
        self._reach_centre, self._reach = self._reach_sphere()
        if self_collision:
            self._self_pairs = self._default_self_pairs()
        self._rebuild()

    # construction ----------------------------------------------------------------------------------------------
    @classmethod
    def from_scene(cls, robot, base_dir: str | Path | None = None, **kwargs) -> "RobotModel":
        """From an affpddl.model.scene.Robot: a built-in model name or a URDF with :arm and :end-effector.

        A URDF that cannot be used (a URDFError) and a base pose that is not finite or beyond
        `world.MAX_COORDINATE` are a `world.GeometryError` at the robot's scene entry."""
        from affpddl.semattach.solids import MAX_COORDINATE, GeometryError

        values = (*robot.base.position, *robot.base.orientation)
        if not all(math.isfinite(float(v)) for v in values) or max(map(abs, robot.base.position)) > MAX_COORDINATE:
            raise GeometryError(f"the base pose of robot '{robot.name}' must be finite and within "
                                f"{MAX_COORDINATE:g} m of the origin, not {values}", robot.span)
        base = pose_matrix(robot.base.position, robot.base.orientation)
        fixed = dict(robot.joints)
        if robot.model is not None:
            if robot.model not in BUILT_IN:
                raise ValueError(f"unknown robot model {robot.model!r}; built in: {', '.join(BUILT_IN)}")
            urdf, arm, ee = BUILT_IN[robot.model]
            what = f"robot '{robot.name}' (the built-in model {robot.model})"
        else:
            urdf = Path(robot.urdf)
            if base_dir is not None and not urdf.is_absolute():
                urdf = Path(base_dir) / urdf
            kwargs.setdefault("package_dirs", [urdf.parent])
            arm, ee = robot.arm, robot.end_effector
            what = f"robot '{robot.name}': URDF file '{urdf}'"
        try:
            return cls(urdf, arm, ee, fixed=fixed, base=base, **kwargs)
        except URDFError as exc:
            raise GeometryError(f"{what}: {exc.reason}", robot.span) from None

    @classmethod
    def fetch(cls, torso: float = 0.0, base: np.ndarray | None = None, **kwargs) -> "RobotModel":
        return cls(FETCH_URDF, FETCH_ARM, FETCH_EE, fixed={"torso_lift_joint": torso}, base=base, **kwargs)

    # configurations --------------------------------------------------------------------------------------------
    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    def from_angles(self, angles: Sequence[float]) -> np.ndarray:
        """q from one value per arm joint (angles for revolute/continuous joints)."""
        return pin.integrate(self.model, pin.neutral(self.model), np.asarray(angles, dtype=float))

    def to_angles(self, q: np.ndarray) -> np.ndarray:
        return pin.difference(self.model, pin.neutral(self.model), q)

    def within_limits(self, q: np.ndarray, tol: float = 1e-9) -> bool:
        a = self.to_angles(q)
        b = np.array(self._bounded)
        return bool(np.all(a[b] >= self.lower[b] - tol) and np.all(a[b] <= self.upper[b] + tol))

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        return self.from_angles(rng.uniform(self.lower, self.upper))

    def random_start(self, seed: int, k: int) -> np.ndarray:
        """The (k+1)-th random configuration of a generator seeded by `seed` (`random_configuration` drawn k+1
        times), memoised: every `ik` with that seed draws the same ones, in the same order."""
        if seed not in self._drawn:
            self._drawn[seed] = (np.random.default_rng(seed), [])
        rng, drawn = self._drawn[seed]
        while len(drawn) <= k:
            drawn.append(self.random_configuration(rng))
        return drawn[k].copy()

    def neutral(self) -> np.ndarray:
        return self.from_angles(np.clip(np.zeros(self.nv), self.lower, self.upper))

    # kinematics ------------------------------------------------------------------------------------------------
    def fk(self, q: np.ndarray, frame: str | None = None) -> np.ndarray:
        """4x4 world pose of the end effector (or of `frame`)."""
        fid = self.ee_frame if frame is None else self.model.getFrameId(frame)
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, fid).homogeneous

    def jacobian(self, q: np.ndarray, frame: str | None = None) -> np.ndarray:
        """6 x nv Jacobian of the end effector in the world-aligned frame at its origin (linear; angular)."""
        fid = self.ee_frame if frame is None else self.model.getFrameId(frame)
        return pin.computeFrameJacobian(self.model, self.data, q, fid, pin.LOCAL_WORLD_ALIGNED)

    def _reach_sphere(self) -> tuple[np.ndarray, float]:
        """A sphere about the first arm joint that holds every reachable end-effector position."""
        pin.forwardKinematics(self.model, self.data, pin.neutral(self.model))
        centre = self.data.oMi[1].translation.copy()
        frame = self.model.frames[self.ee_frame]
        length = float(np.linalg.norm(frame.placement.translation))
        jid = frame.parentJoint
        while jid > 1:
            length += float(np.linalg.norm(self.model.jointPlacements[jid].translation))
            jid = self.model.parents[jid]
        return centre, length

    def can_possibly_reach(self, position: Sequence[float]) -> bool:
        return float(np.linalg.norm(np.asarray(position) - self._reach_centre)) <= self._reach + 1e-9

    def ik(self, target: np.ndarray, q0: np.ndarray | None = None, *, position_only: bool = False,
           tol: float = 1e-4, rot_tol: float = 1e-3, max_iter: int = 100, starts: int = 10, seed: int = 0,
           damping: float = 1e-2, collision_free: bool = False, frame: str | None = None,
           stall: bool = True) -> IKResult:
        """Damped-least-squares IK to a 4x4 target, joint limits enforced; q0 first, then seeded random starts.

        The target is screened first: a position outside the arm's reach sphere is rejected without iterating.
        A start that stagnates is given up (dls's stall exit) unless `stall` is False (a caller that expects slow
        convergence, e.g. near a singularity, and gives it a longer budget).
        """
        target = np.asarray(target, dtype=float)
        if not self.can_possibly_reach(target[:3, 3]):
            return IKResult(None, math.inf, 0, 0, "out of reach")
        fid = self.ee_frame if frame is None else self.model.getFrameId(frame)
        goal = pin.SE3(target[:3, :3], target[:3, 3])
        mode = "position" if position_only else "pose"
        total, best_err, reason = 0, math.inf, "no convergence"
        for start in range(starts):
            q = (self._neutral.copy() if q0 is None else np.asarray(q0, dtype=float)) if start == 0 \
                else self.random_start(seed, start - 1)
            r = dls(self.model, self.data, fid, q, goal.translation, goal.rotation, mode=mode, damping=damping,
                    iters=max_iter, tol=tol, rot_tol=rot_tol, stall=stall, limits="angles", jacobian="frame")
            total += r.iterations
            if r.converged:
                if not (collision_free and self.in_collision(r.q)):
                    return IKResult(r.q, r.pe, total, start + 1)
                reason = "in collision"
            best_err = min(best_err, r.pe)
        return IKResult(None, best_err, total, starts, reason)

    # collisions ------------------------------------------------------------------------------------------------
    @property
    def robot_geometries(self) -> list[str]:
        return [self.geom.geometryObjects[i].name for i in range(self._robot_geoms)]

    def fixed_obstacles(self) -> list[tuple[str, object, np.ndarray]]:
        """(name, coal shape, 4x4 world pose) of the fixed obstacles: the geometry added after the robot's own,
        on the universe (not a held tool)."""
        n = self._robot_geoms
        return [(g.name, g.geometry, g.placement.homogeneous) for g in list(self.geom.geometryObjects)[n:]
                if g.parentJoint == 0]

    def add_obstacle(self, name: str, shape, pose: np.ndarray) -> None:
        """A fixed obstacle: a coal shape (coal.Box(*size) etc.) at a 4x4 world pose."""
        pose = np.asarray(pose, dtype=float)
        obj = pin.GeometryObject(name, 0, pin.SE3(pose[:3, :3], pose[:3, 3]), shape)
        self._obstacles.append(self.geom.addGeometryObject(obj))
        self.geometry_version += 1
        if not self._deferred:
            self._rebuild()

    @contextmanager
    def adding(self):
        """Add many obstacles at once: the collision pairs are built once, on leaving the block (the same pairs,
        in the same order, as adding them one by one, which rebuilds every pair for each obstacle)."""
        outer = self._deferred
        self._deferred = True
        try:
            yield self
        finally:
            self._deferred = outer
            if not outer:
                self._rebuild()

    def add_box(self, name: str, size: Sequence[float], pose: np.ndarray) -> None:
        self.add_obstacle(name, coal.Box(*map(float, size)), pose)

    def clear_obstacles(self) -> None:
        for gid in sorted(self._obstacles, reverse=True):
            self.geom.removeGeometryObject(self.geom.geometryObjects[gid].name)
        self._obstacles = []
        self.geometry_version += 1
        self._rebuild()

    def obstacle_ids(self, name: str) -> list[int]:
        """Geometry ids of the obstacles called `name` or `name#k` (the pieces of one solid)."""
        objs = self.geom.geometryObjects
        return [gid for gid in self._obstacles if objs[gid].name == name or objs[gid].name.startswith(name + "#")]

    def set_obstacle_pose(self, gid: int, pose: np.ndarray) -> None:
        """Move a fixed obstacle (a body of the scene at another predicted pose)."""
        pose = np.asarray(pose, dtype=float)
        self.geom.geometryObjects[gid].placement = pin.SE3(pose[:3, :3], pose[:3, 3])
        self.placement_version += 1

    def attach(self, pieces: Sequence[tuple[object, np.ndarray]], name: str = "tool") -> None:
        """Attach rigid geometry to the end effector (a held tool): coal shapes at 4x4 placements in the
        end-effector frame.  It moves with the arm and is checked against every obstacle (not the arm).  What was
        attached before is replaced (the collision model rebuilt once)."""
        self._remove_attached()
        frame = self.model.frames[self.ee_frame]
        jMf = frame.placement.homogeneous
        for k, (shape, placement) in enumerate(pieces):
            jMg = jMf @ np.asarray(placement, dtype=float)
            obj = pin.GeometryObject(f"{name}#{k}", frame.parentJoint, frame.parentFrame,
                                     pin.SE3(jMg[:3, :3], jMg[:3, 3]), shape)
            self._attached.append(self.geom.addGeometryObject(obj))
        self.geometry_version += 1
        self._rebuild()

    @property
    def attached_ids(self) -> list[int]:
        """Geometry ids of the attached pieces (a held tool), in the order attached."""
        return list(self._attached)

    def detach(self) -> None:
        if not self._attached:
            return
        self._remove_attached()
        self.geometry_version += 1
        self._rebuild()

    def _remove_attached(self) -> None:
        for gid in sorted(self._attached, reverse=True):
            self.geom.removeGeometryObject(self.geom.geometryObjects[gid].name)
        self._attached = []

    def _moving(self, gid: int) -> bool:
        return self.geom.geometryObjects[gid].parentJoint != 0

    def _rebuild(self) -> None:
        self.geom.removeAllCollisionPairs()
        for gid in list(range(self._robot_geoms)) + self._attached:
            if not self._moving(gid):  # base and locked links cannot meet a fixed obstacle by moving
                continue
            for oid in self._obstacles:
                self.geom.addCollisionPair(pin.CollisionPair(gid, oid))
        for a, b in self._self_pairs:
            self.geom.addCollisionPair(pin.CollisionPair(a, b))
        self.gdata = pin.GeometryData(self.geom)
        self._apply_margin()

    def set_margin(self, margin: float) -> None:
        """Count as a collision any pair of the robot with an obstacle closer than `margin` (m): a safety
        distance for motion that a real, imperfectly tracking arm needs.  0 (the default) is contact."""
        self.margin = float(margin)
        self._apply_margin()

    def _apply_margin(self) -> None:
        n_self = len(self._self_pairs)
        reqs = self.gdata.collisionRequests
        for k in range(len(self.geom.collisionPairs) - n_self):
            reqs[k].security_margin = self.margin

    def _default_self_pairs(self) -> list[tuple[int, int]]:
        """Robot geometry pairs on joints at least three apart in the chain (fixed parts count as joint 0)
        that are apart in the neutral configuration (the simplified shapes of neighbours overlap by design)."""
        depth = {0: 0}
        for jid in range(1, self.model.njoints):
            depth[jid] = depth[self.model.parents[jid]] + 1
        objs = self.geom.geometryObjects
        cand = []
        for a in range(self._robot_geoms):
            for b in range(a + 1, self._robot_geoms):
                ja, jb = objs[a].parentJoint, objs[b].parentJoint
                if ja == jb or abs(depth[ja] - depth[jb]) < 3:
                    continue
                cand.append((a, b))
        q = self.neutral()
        keep = []
        gd = pin.GeometryData(self.geom)
        pin.updateGeometryPlacements(self.model, self.data, self.geom, gd, q)
        for a, b in cand:
            req = coal.CollisionRequest()
            res = coal.CollisionResult()
            if not coal.collide(objs[a].geometry, _tf(gd.oMg[a]), objs[b].geometry, _tf(gd.oMg[b]), req, res):
                keep.append((a, b))
        return keep

    def _update(self, q: np.ndarray) -> None:
        pin.updateGeometryPlacements(self.model, self.data, self.geom, self.gdata, q)

    def in_collision(self, q: np.ndarray, self_collision: bool = True) -> bool:
        """Whether the robot at q touches an obstacle (or itself)."""
        if self_collision or not self._self_pairs:
            if len(self.geom.collisionPairs) < PairScreen.MIN_PAIRS and not broadphase.available(self.model,
                                                                                                self.ee_frame):
                return bool(pin.computeCollisions(self.model, self.data, self.geom, self.gdata, q, True))
            self._update(q)  # many obstacles or compiled: only the pairs whose boxes meet are checked (PairScreen)
            for k in broadphase.candidates(self.pair_screen(), self.model, self.ee_frame, q, self.gdata,
                                           self.placement_version, self.data):
                if pin.computeCollision(self.geom, self.gdata, k):
                    return True
            return False
        self._update(q)
        n = len(self._self_pairs)
        for k in range(len(self.geom.collisionPairs) - n):
            if pin.computeCollision(self.geom, self.gdata, k):
                return True
        return False

    def pair_screen(self) -> "PairScreen":
        """The PairScreen of the current collision model (its pairs, their margins)."""
        key = (self.geometry_version, len(self.geom.collisionPairs), self.margin, id(self.gdata))
        if self._screen is None or self._screen[0] != key:
            margins = [r.security_margin for r in self.gdata.collisionRequests]
            self._screen = (key, PairScreen(self.geom, margins))
        return self._screen[1]

    def colliding_pairs(self, q: np.ndarray) -> list[tuple[str, str]]:
        """The pairs (geometry names) in collision at q, in the model's order (only the broadphase's candidates
        are checked where `in_collision` screens them: the same pairs)."""
        if len(self.geom.collisionPairs) < PairScreen.MIN_PAIRS and not broadphase.available(self.model,
                                                                                            self.ee_frame):
            pin.computeCollisions(self.model, self.data, self.geom, self.gdata, q, False)
            hits = [k for k in range(len(self.geom.collisionPairs)) if self.gdata.collisionResults[k].isCollision()]
        else:
            self._update(q)
            hits = [k for k in broadphase.candidates(self.pair_screen(), self.model, self.ee_frame, q, self.gdata,
                                                     self.placement_version, self.data)
                    if pin.computeCollision(self.geom, self.gdata, k)]
        pairs, objs = self.geom.collisionPairs, self.geom.geometryObjects
        return [(objs[pairs[k].first].name, objs[pairs[k].second].name) for k in hits]


def boxes_from_scene(scene) -> Iterable[tuple[str, tuple[float, float, float], np.ndarray]]:
    """(name, size, pose) of the scene's box obstacles."""
    from affpddl.model.scene import Box
    for ob in scene.obstacles.values():
        if isinstance(ob.shape, Box):
            yield ob.name, ob.shape.size, pose_matrix(ob.pose.position, ob.pose.orientation)
def _tf(m: pin.SE3) -> "coal.Transform3s":
    try:
        return coal.Transform3s(m.rotation, m.translation)
    except AttributeError:  # pragma: no cover
        return coal.Transform3f(m.rotation, m.translation)


