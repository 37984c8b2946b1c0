"""The robot model: forward kinematics, Jacobians, inverse kinematics and collision checks (Pinocchio + coal).

A `RobotModel` is built from a URDF (the built-in Fetch in `data/fetch.urdf`, or the user's file).  Every joint
that is not an arm joint is locked at a fixed value (the scene's `:joints`, e.g. the torso height; otherwise 0
clipped to its limits), and the base is placed at the scene's base pose through a free-flyer root joint that is
locked too; `pin.buildReducedModel` removes them all.  What remains is the arm chain.

Configurations `q` are Pinocchio configuration vectors of the reduced model: a continuous joint takes two
entries (cos, sin), so `len(q) == nq != nv`.  Never index q by joint number; use `from_angles`/`to_angles` to go
between q and one angle (or displacement) per arm joint.
"""

from __future__ import annotations

import math
import os
import re
import sys
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np
import pinocchio as pin

from affpddl.diagnostics import did_you_mean
from affpddl.semattach import broadphase, kernel

try:  # coal ships with the pin wheel
    import coal
except ImportError:  # pragma: no cover - older wheels name it hppfcl
    import hppfcl as coal  # type: ignore[no-redef]

DATA = Path(__file__).with_name("data")
FETCH_URDF = DATA / "fetch.urdf"
FETCH_ARM = ("shoulder_pan_joint", "shoulder_lift_joint", "upperarm_roll_joint", "elbow_flex_joint",
             "forearm_roll_joint", "wrist_flex_joint", "wrist_roll_joint")
FETCH_EE = "gripper_link"
FETCH_TIP = "gripper_tip_link"
BUILT_IN = {"fetch": (FETCH_URDF, FETCH_ARM, FETCH_EE)}


_PROLOG = re.compile(rb"<!--.*?-->|<\?.*?\?>|<!(?P<decl>DOCTYPE|ENTITY)\b|<[A-Za-z_:]", re.DOTALL | re.IGNORECASE)


def scan_urdf(path: str | Path) -> None:
    """Refuse a URDF that declares a DTD or entities, before any XML parser sees it.

    Entity declarations are the way to a "billion laughs" file (a few hundred bytes that expand to
    gigabytes); a URDF never needs them.  Only the prolog is read for them (a DOCTYPE must come before
    the root element).  A `DiagnosticError` at FILE:LINE:COL of the declaration (or naming the file,
    when it cannot be read) says what is wrong."""
    from affpddl.diagnostics import Diagnostic, DiagnosticError, Severity, Source, Span

    name = str(path)
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise DiagnosticError([Diagnostic.at_file(name, f"cannot read the URDF file: {exc.strerror}")]) from None
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):  # UTF-16, with its byte order mark
        data = data.decode("utf-16", "replace").encode("utf-8")
    for match in _PROLOG.finditer(data):
        if match.group("decl") is None:
            if match.group().startswith((b"<!--", b"<?")):
                continue
            return  # the root element: no DOCTYPE before it
        before = data[: match.start()].decode("utf-8", "replace")
        line = before.count("\n") + 1
        col = len(before) - (before.rfind("\n") + 1) + 1
        source = Source(name, data.decode("utf-8", "replace"))
        what = match.group("decl").decode().upper()
        raise DiagnosticError([Diagnostic(
            Severity.ERROR, Span(source, line, col, line, col + len(match.group())),
            f"this URDF file has a <!{what} ...> declaration; affpddl reads no DTD or entity declarations in a "
            f"URDF (entities can expand without bound, as in a 'billion laughs' file): remove it",
        )])


class URDFError(ValueError):
    """A URDF that cannot be used: not well-formed, not a <robot>, refused by urdfdom, a mesh it names missing, or
    without the joints and links the scene names.  `RobotModel.from_scene` reports it at the scene's robot entry."""

    def __init__(self, path: str, reason: str) -> None:
        super().__init__(f"{path}: {reason}")
        self.path = path
        self.reason = reason


class _Fd2:
    """Collects what C++ code (urdfdom) writes on file descriptor 2 while the `with` block runs."""

    def __enter__(self) -> "_Fd2":
        try:
            sys.stderr.flush()
        except Exception:  # pragma: no cover - a closed or odd stderr
            pass
        self.text = ""
        self._tmp = tempfile.TemporaryFile()
        self._saved = os.dup(2)
        os.dup2(self._tmp.fileno(), 2)
        return self

    def __exit__(self, *exc) -> None:
        os.dup2(self._saved, 2)
        os.close(self._saved)
        self._tmp.seek(0)
        self.text = self._tmp.read().decode("utf-8", "replace")
        self._tmp.close()


def _urdfdom_errors(text: str) -> str:
    """The messages of urdfdom's 'Error:' lines, without their 'at line N in model.cpp' continuations."""
    found = [line.split(":", 1)[1].strip() for line in text.splitlines() if line.startswith("Error:")]
    return "; ".join(dict.fromkeys(m for m in found if m))


def _load_urdf(urdf: str, package_dirs: Sequence[str]):
    """Pinocchio's model (on a free-flyer root) and collision geometry of a URDF, or a URDFError: the file is
    parsed by Python's XML reader first (`scan_urdf` has refused DTDs and entities), for the position of an XML
    fault; urdfdom's own complaints are collected from stderr and refuse the file even when Pinocchio goes on
    (it drops a collision element it cannot read, leaving a link without collision geometry)."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(urdf).getroot()
    except ET.ParseError as exc:
        line, col = exc.position
        reason = str(exc).split(": line ")[0]
        raise URDFError(urdf, f"not well-formed XML at line {line}, column {col + 1} ({reason})") from None
    except OSError as exc:
        raise URDFError(urdf, f"cannot read it: {exc.strerror}") from None
    if root.tag != "robot":
        raise URDFError(urdf, f"its root element is <{root.tag}>, not <robot>")
    try:
        with _Fd2() as noise:
            full = pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer())
            geom = pin.buildGeomFromUrdf(full, urdf, pin.GeometryType.COLLISION, package_dirs=list(package_dirs))
    except (ValueError, RuntimeError) as exc:  # Pinocchio's answer to a URDF it cannot build
        raise URDFError(urdf, _urdfdom_errors(noise.text) or str(exc)) from None
    complaints = _urdfdom_errors(noise.text)
    if complaints:
        raise URDFError(urdf, f"urdfdom could not read all of it: {complaints}")
    return full, geom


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
        full, geom = _load_urdf(urdf, [str(p) for p in package_dirs])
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
        from affpddl.semattach.world import MAX_COORDINATE, GeometryError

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
        A start that stagnates is given up (kernel.REACH_STALL) unless `stall` is False (a caller that expects slow
        convergence, e.g. near a singularity, and gives it a longer budget).
        """
        target = np.asarray(target, dtype=float)
        if not self.can_possibly_reach(target[:3, 3]):
            return IKResult(None, math.inf, 0, 0, "out of reach")
        fid = self.ee_frame if frame is None else self.model.getFrameId(frame)
        goal = pin.SE3(target[:3, :3], target[:3, 3])
        rng = np.random.default_rng(seed)
        opts = kernel.reach_options(position_only, tol, rot_tol, max_iter, damping, stall)
        total, best_err, reason = 0, math.inf, "no convergence"
        for start in range(starts):
            q = (self._neutral.copy() if q0 is None else np.asarray(q0, dtype=float)) if start == 0 \
                else self.random_configuration(rng)
            ans = kernel.dls(self.model, self.data, fid, q, goal, opts)
            total += ans.iterations
            if ans.converged:
                if not (collision_free and self.in_collision(ans.q)):
                    return IKResult(ans.q, ans.error, total, start + 1)
                reason = "in collision"
            best_err = min(best_err, ans.error)
        return IKResult(None, best_err, total, starts, reason)

    # collisions ------------------------------------------------------------------------------------------------
    @property
    def robot_geometries(self) -> list[str]:
        return [self.geom.geometryObjects[i].name for i in range(self._robot_geoms)]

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
        end-effector frame.  It moves with the arm and is checked against every obstacle (not the arm)."""
        self.detach()
        frame = self.model.frames[self.ee_frame]
        jMf = frame.placement.homogeneous
        for k, (shape, placement) in enumerate(pieces):
            jMg = jMf @ np.asarray(placement, dtype=float)
            obj = pin.GeometryObject(f"{name}#{k}", frame.parentJoint, frame.parentFrame,
                                     pin.SE3(jMg[:3, :3], jMg[:3, 3]), shape)
            self._attached.append(self.geom.addGeometryObject(obj))
        self.geometry_version += 1
        self._rebuild()

    def detach(self) -> None:
        if not self._attached:
            return
        for gid in sorted(self._attached, reverse=True):
            self.geom.removeGeometryObject(self.geom.geometryObjects[gid].name)
        self._attached = []
        self.geometry_version += 1
        self._rebuild()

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
        pin.computeCollisions(self.model, self.data, self.geom, self.gdata, q, False)
        out = []
        for k, cp in enumerate(self.geom.collisionPairs):
            if self.gdata.collisionResults[k].isCollision():
                out.append((self.geom.geometryObjects[cp.first].name, self.geom.geometryObjects[cp.second].name))
        return out


class PairScreen:
    """The collision pairs of a geometry model that can be in collision: those whose two world axis-aligned
    boxes come within the largest security margin plus `SLACK` of each other. A fixed geometry's box holds
    its shape; a moving geometry's is the box, in the world, of the box in its joint's frame that holds every
    geometry on that joint. Shapes whose boxes are farther apart than that are farther apart than that, so
    coal reports no collision for them (it reports one below the pair's margin, + 1e-6): checking only the
    candidates, in the model's pair order, answers every collision query as checking every pair does. Worth
    it in a scene of many obstacles (a table of 200 tools: ~8000 pairs of which a few dozen are near the arm).

    Boxes of geometries on the universe (fixed obstacles) are computed when `candidates` is given a new
    `fixed_key` (RobotModel.placement_version counts their moves); the joints' at every call, from `data`'s
    joint placements (updateGeometryPlacements must have run for the configuration, on that data)."""

    SLACK = 1e-3  # m beyond the margin
    MIN_PAIRS = 1500  # below this many pairs pinocchio's own loop over every pair is as fast

    def __init__(self, geom, margins) -> None:
        objs = geom.geometryObjects
        n = len(objs)
        corners = np.array([[(b >> 2) & 1, (b >> 1) & 1, b & 1] for b in range(8)], dtype=float)
        self.centre = np.zeros((n, 3))  # each geometry's local box: centre and half extents in its frame
        self.half = np.zeros((n, 3))
        per_joint: dict[int, list[np.ndarray]] = {}
        for i, g in enumerate(objs):
            shape = g.geometry
            shape.computeLocalAABB()
            lo, hi = np.asarray(shape.aabb_local.min_, float), np.asarray(shape.aabb_local.max_, float)
            self.centre[i], self.half[i] = (lo + hi) / 2, (hi - lo) / 2
            if g.parentJoint != 0:  # the box's corners in the joint's frame
                P = g.placement
                per_joint.setdefault(int(g.parentJoint), []).append((lo + corners * (hi - lo)) @ P.rotation.T
                                                                    + P.translation)
        self.joints = sorted(per_joint)
        row = {j: k for k, j in enumerate(self.joints)}
        pts = [np.concatenate(per_joint[j]) for j in self.joints]
        self.j_centre = np.array([(p.min(axis=0) + p.max(axis=0)) / 2 for p in pts]).reshape(-1, 3)
        self.j_half = np.array([(p.max(axis=0) - p.min(axis=0)) / 2 for p in pts]).reshape(-1, 3)
        self.fixed = np.array([i for i in range(n) if objs[i].parentJoint == 0], dtype=int)
        joint_of = np.array([int(g.parentJoint) for g in objs], dtype=int)
        pairs = np.array([(cp.first, cp.second) for cp in geom.collisionPairs], dtype=int).reshape(-1, 2)
        a, b = pairs[:, 0], pairs[:, 1]
        # each pair as (a moving member's joint row, the other member): its test is one entry of a joints x
        # geometries table; the other member moving too: its joint's box stands for it (rows after the fixed)
        swap = joint_of[a] == 0
        m_, o_ = np.where(swap, b, a), np.where(swap, a, b)
        self.static = joint_of[m_] == 0  # neither member moves
        self.p_row = np.array([row.get(int(joint_of[i]), 0) for i in m_], dtype=int)
        self.p_col = np.where(joint_of[o_] == 0, np.searchsorted(self.fixed, o_),
                              len(self.fixed) + np.array([row.get(int(joint_of[i]), 0) for i in o_], dtype=int))
        self.p_a, self.p_b = a, b
        # the moving pairs grouped by their table entry (entry -> its pairs, in order): a query gathers the pairs
        # of the few entries that are near instead of testing every pair
        ncol = len(self.fixed) + len(self.joints)
        cell = np.where(self.static, -1, self.p_row * ncol + self.p_col)
        self._order = np.argsort(cell, kind="stable")
        cells = cell[self._order]
        self._start = np.searchsorted(cells, np.arange(len(self.joints) * ncol), "left")
        self._end = np.searchsorted(cells, np.arange(len(self.joints) * ncol), "right")
        self.reach = (float(np.max(margins)) if len(margins) else 0.0) + self.SLACK
        self.lo = np.zeros((len(self.fixed) + len(self.joints), 3))  # fixed geometries, then joints
        self.hi = np.zeros_like(self.lo)
        self.static_near = np.zeros(len(pairs), bool)
        self.fixed_key = None

    @staticmethod
    def _box(R: np.ndarray, t: np.ndarray, centre: np.ndarray, half: np.ndarray):
        c = np.einsum("kij,kj->ki", R, centre) + t
        h = np.einsum("kij,kj->ki", np.abs(R), half)
        return c - h, c + h

    def refresh(self, gdata, fixed_key=None) -> bool:
        """The fixed geometries' boxes and the near static pairs, recomputed (True) unless fixed_key is the last
        one's (not None)."""
        nf = len(self.fixed)
        if fixed_key is None or fixed_key != self.fixed_key:
            if nf:
                oMg = gdata.oMg
                Ms = [oMg[i] for i in self.fixed.tolist()]
                R = np.array([M.rotation for M in Ms])
                t = np.array([M.translation for M in Ms])
                self.lo[:nf], self.hi[:nf] = self._box(R, t, self.centre[self.fixed], self.half[self.fixed])
            if self.static.any():
                a, b = self.p_a[self.static], self.p_b[self.static]
                lo_g, hi_g = self._geom_boxes(gdata, np.union1d(a, b))
                r = self.reach
                self.static_near[self.static] = np.all((lo_g[a] <= hi_g[b] + r) & (lo_g[b] <= hi_g[a] + r), axis=1)
            self.fixed_key = fixed_key
            return True
        return False

    def candidates(self, gdata, fixed_key=None, data=None) -> list[int]:
        """The indices of the pairs that can be in collision, in order."""
        nf = len(self.fixed)
        self.refresh(gdata, fixed_key)
        if self.joints:
            oMi = data.oMi
            Ms = [oMi[j] for j in self.joints]
            R = np.array([M.rotation for M in Ms])
            t = np.array([M.translation for M in Ms])
            self.lo[nf:], self.hi[nf:] = self._box(R, t, self.j_centre, self.j_half)
        r = self.reach
        lo_j, hi_j = self.lo[nf:], self.hi[nf:]
        table = np.all((lo_j[:, None, :] <= self.hi[None, :, :] + r) & (self.lo[None, :, :] <= hi_j[:, None, :] + r),
                       axis=2)  # joints x (fixed geometries, joints)
        cells = np.flatnonzero(table.ravel()).tolist()
        start, end, order = self._start, self._end, self._order
        parts = [order[start[c]:end[c]] for c in cells if end[c] > start[c]]
        if self.static.any():
            parts.append(np.flatnonzero(self.static_near))
        if not parts:
            return []
        return np.sort(np.concatenate(parts)).tolist()

    def _geom_boxes(self, gdata, ids: np.ndarray):
        n = len(self.centre)
        lo, hi = np.zeros((n, 3)), np.zeros((n, 3))
        oMg = gdata.oMg
        Ms = [oMg[i] for i in ids.tolist()]
        R = np.array([M.rotation for M in Ms]).reshape(-1, 3, 3)
        t = np.array([M.translation for M in Ms]).reshape(-1, 3)
        lo[ids], hi[ids] = self._box(R, t, self.centre[ids], self.half[ids])
        return lo, hi


def _tf(m: pin.SE3) -> "coal.Transform3s":
    try:
        return coal.Transform3s(m.rotation, m.translation)
    except AttributeError:  # pragma: no cover
        return coal.Transform3f(m.rotation, m.translation)


def boxes_from_scene(scene) -> Iterable[tuple[str, tuple[float, float, float], np.ndarray]]:
    """(name, size, pose) of the scene's box obstacles."""
    from affpddl.model.scene import Box
    for ob in scene.obstacles.values():
        if isinstance(ob.shape, Box):
            yield ob.name, ob.shape.size, pose_matrix(ob.pose.position, ob.pose.orientation)
