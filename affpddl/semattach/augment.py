"""The Augment operator's geometry (thesis §5.1): a tool prototype (Algorithm 1), judging a tool against it
(§5.1.2) and grasping it (§5.1.3).

    prototype(robot, targets, contact=...)      -> Prototype   Δl, width, directions, the hardest target, reasons
    judge(descriptor, proto, rigid=..., mesh=)  -> Verdict     accepted?, reasons, the ways to hold it (Use)
    grasp_poses(descriptor, mesh, use, pose)    -> [Grasp]     T_tool_in_gripper, grasp point, lever, pick pose
                                                               (end-on or side, as the Use's hold)
    tip_frame(grasp)                            -> 4x4         the contact-point frame in gripper_link coordinates

Conventions (fixed with the lead; every 4x4 is a homogeneous transform, metres):

* **Tip.** The bare gripper's tip is the frame ``gripper_tip_link``, ``tip_offset`` = 0.031 m beyond
  ``gripper_link`` along the gripper's +x, the approach axis.
* **Engage target.** A world frame at the contact point whose x axis is the direction in which the end effector
  must push there (push: the motion direction; pull: toward the robot). Rotation about that x is free.
* **Tool.** A link held one of two ways (``Use.hold`` / ``Grasp.hold``), the grasp point a point on the tool's
  axis, the contact end forward, roll about the axis free:
  - *end-on*: the axis along gripper +x, the grasp point at gripper_link's origin; the part behind it must stay
    ``palm_margin`` = 7 mm clear of the palm, whose face is ``palm`` = 0.032 m behind gripper_link: at most
    0.025 m of tool behind the grasp. The cross-section under the finger pads (x from -0.030 to +0.032 m about
    gripper_link) must fit the 0.10 m opening along the finger (y) axis.
  - *side* (the power grasp of a stick): the axis (grasp -> contact) along gripper +z, across the approach axis x
    and the finger axis y; the grasp point at gripper_link + ``depth``·x, depth in [0, ``side_depth`` = 0.025 m]
    (0 where it can be: toward the fingertips when the palm or a table asks for it). Anywhere along the tool
    where the slab under the pads (±0.014 m along the axis) fits the opening about the axis and, within the
    palm's height (±0.048 m along the axis), the tool reaches at most 0.025 m + depth from its axis toward the
    palm. The rest of the tool behind the grasp may be any length. (The hold with the axis along -z is this one
    turned by π about x, which the wrist's continuous roll joint makes the same.)
* **Prototype link.** Δl (``length``) is added beyond the tip, so a tool must offer a *lever* (grasp point →
  contact point, measured along the tool axis) of at least ``tip_offset + Δl`` (``Prototype.lever``).
  For a push (``contact`` "flat-end" / "sharp-end") the approach axis is the target's +x; for a pull
  ("hook") it is the target's -x: the tool reaches past the contact and its hook pulls back toward the robot.
  The virtual link is realised as IK of gripper_link on the target shifted back by ``tip_offset + Δl`` along the
  approach axis (the same as an extra frame Δl beyond the tip: the real arm's kinematics, limits and collisions).
  A side hold puts the wrist beside the tool instead of behind it, so it needs a longer lever to reach as far:
  ``Prototype.side_lever`` (the same loop with gripper z along the approach axis), and judge asks side holds for
  ``side_need`` = max(lever, side_lever).
* **Tool frame.** The frame the tool's mesh (and its ToolDescriptor) is expressed in. ``tool_pose`` is that
  frame's world pose. ``Grasp.T_tool_in_gripper`` is the tool frame in gripper_link coordinates:

      T_world_tool = T_world_gripper_link @ grasp.T_tool_in_gripper
      T_world_gripper_link = T_world_tool @ inv(grasp.T_tool_in_gripper)      (the pick pose)

* **Contact frame.** ``tip_frame(grasp)`` is the contact point's frame in gripper_link coordinates, x = the
  direction that contact pushes (a flat end: its outward face normal; a hook: back along the tool toward the
  grasp). The gripper pose that puts the contact at an engage target T is ``T @ inv(tip_frame(grasp))``
  (times any rotation about T's x on the left of the inverse, i.e. ``T @ Rx(a) @ inv(tip)``).

Algorithm 1 as implemented (see `prototype` for the details and the extension for an arm that collides):
lines 3-10 rank the targets by the bare gripper's collision-free IK error; lines 12-18 add length,
``Δl ← Δl + γ·err`` with a collision-agnostic IK at Δl (read: the link *is* Δl; the pseudo-code's
``l ← l + l_a`` would add the running total again, and line 28 reports l_a); lines 20-27 shrink the width,
``w ← w - γ·err`` with err = IK error + the link's collision depth against the scene. The hook's lateral offset
is not part of Δ (as in the thesis, Δ = (Δl, w, 0)): a pull's link runs straight to the contact, through the
target (which `exclude` leaves out).

Measured consequences (Fetch, torso 0.2, the channel scene of tests/scenes/channel.pddl):

* A horizontal gripper at the can's centre height (0.811 m) over the 0.75 m table is collision-free almost
  nowhere (1 of 30 random IK starts near gripper_link x = 0.8; none from 0.84 to 1.10): the upper arm and elbow
  meet the table. At 0.84 m it is free from x ≈ 0.64 to 0.96, and rolled 90° (palm 0.0815 m across) up to
  x ≈ 1.08, inside the 0.10 m channel. ``clear_length`` records what that costs.
* A tool held end-on and lying fully on the table cannot be picked up: the palm reaches 0.041 m below the tool's
  axis (into the table) unless the tool's rear end overhangs the table's edge. A side grasp from above can (the
  fingers close horizontally across it; a tool whose axis is less than 0.032 m above the table is held up to
  0.025 m toward the fingertips so that the pads clear the table).
* The side hold costs reach: at 0.84 m gripper_link reaches x ≈ 1.09 end-on, ≈ 0.79 with the tool across the
  gripper and its x pointing down (0.73 turned sideways): ``side_lever`` ≈ lever + 0.29–0.34 m for the
  prototypes of the tests (channel push at x = 1.247: 0.44 m against 0.15 m; pull at 1.30: 0.51 m against
  0.18 m). The 0.25 m screwdriver therefore cannot push into the channel held across the gripper, and a tool
  lying on the table that only a side grasp can pick must offer that lever; the furled umbrella (0.81 m to
  its crook) does, held part way along (0.53 m).

The IK solvers are cached per RobotModel (keyed by its geometry names and collision pairs): not thread-safe.
"""

from __future__ import annotations

import math
import time
import weakref
from dataclasses import dataclass, field, replace
from typing import Callable, Iterable, Sequence

import numpy as np
import pinocchio as pin

from . import broadphase, kernel
from .robot import PairScreen, RobotModel, coal
from .shapes.predicates import Region, ToolDescriptor

__all__ = [
    "GripperSpec", "FETCH_GRIPPER", "gripper_spec", "Farthest", "Prototype", "prototype", "Use", "Verdict", "judge",
    "Grasp", "grasp_poses", "tip_frame", "bare_tip", "CONTACTS", "Stats",
]

# contact kind -> sign of the approach axis relative to the engage target's x
CONTACTS = {"flat-end": +1, "sharp-end": +1, "hook": -1}
ROT_SCALE = 0.05  # m per rad: how an orientation residual counts in the thesis's pose error ||X' - X||


# ==================================================================================================== gripper
@dataclass(frozen=True)
class GripperSpec:
    """The end effector's dimensions, in gripper_link coordinates (x forward, y the finger axis)."""

    tip_offset: float = 0.031  # gripper_link -> tip frame along +x
    palm: float = 0.032  # palm face behind gripper_link (along -x)
    palm_margin: float = 0.007  # clearance kept between the tool's rear end and the palm face
    opening: float = 0.10  # finger opening along y
    pad_back: float = 0.030  # finger pads span x in [-pad_back, pad_front] about gripper_link
    pad_front: float = 0.032
    pad_height: float = 0.0283  # finger pad extent along z
    pad_thickness: float = 0.014  # finger pad extent along y (outward from its contact face)
    width: float = 0.128  # palm extent along y (the prototype's starting width)
    height: float = 0.0815  # palm extent along z (the prototype's height, never changed)
    side_depth: float = 0.025  # side grasp: how far toward the fingertips (+x) the tool's axis may sit

    @property
    def behind_max(self) -> float:
        """How much tool may lie behind the grasp point (end-on), or toward the palm from the axis (side)."""
        return self.palm - self.palm_margin

    @property
    def side_reach_max(self) -> float:
        """Side grasp: how far the tool may reach from its axis toward the palm, with the axis at its deepest."""
        return self.behind_max + self.side_depth


FETCH_GRIPPER = GripperSpec()


def gripper_spec(robot: RobotModel, tip_frame: str = "gripper_tip_link", **overrides) -> GripperSpec:
    """The Fetch numbers, with tip offset, width and height measured on `robot`'s model (the end-effector link's
    geometries: for the Fetch the palm, 0.128 × 0.0815 m, and the finger pads)."""
    m = robot.model
    fe = m.frames[robot.ee_frame]
    kw = {}
    if m.existFrame(tip_frame):
        ft = m.frames[m.getFrameId(tip_frame)]
        if ft.parentJoint == fe.parentJoint:
            kw["tip_offset"] = float((fe.placement.inverse() * ft.placement).translation[0])
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    objs = list(robot.geom.geometryObjects)
    own = [g for g in objs if getattr(g, "parentFrame", None) == robot.ee_frame]  # the end effector's own link
    for g in own or objs:
        if g.parentJoint != fe.parentJoint:
            continue
        shape = g.geometry
        shape.computeLocalAABB()
        a, b = np.asarray(shape.aabb_local.min_), np.asarray(shape.aabb_local.max_)
        M = (fe.placement.inverse() * g.placement).homogeneous
        corners = np.array([[x, y, z, 1.0] for x in (a[0], b[0]) for y in (a[1], b[1]) for z in (a[2], b[2])])
        c = (M @ corners.T).T[:, :3]
        if c[:, 0].max() < -0.2:
            continue
        lo, hi = np.minimum(lo, c.min(axis=0)), np.maximum(hi, c.max(axis=0))
    if np.all(np.isfinite(lo)):
        kw["width"], kw["height"] = float(hi[1] - lo[1]), float(hi[2] - lo[2])
    kw.update(overrides)
    return replace(FETCH_GRIPPER, **kw)


# ==================================================================================================== IK core
@dataclass
class Stats:
    """What a call cost: DLS iterations, collision checks, coal distance calls, IK runs, seconds."""

    iterations: int = 0
    collisions: int = 0  # collision checks that stop at the first contact
    full_collisions: int = 0  # passes over every pair (to name the colliding ones)
    integrations: int = 0  # configuration updates outside the DLS loop (seeds, rolls)
    fk: int = 0  # forward kinematics outside the DLS loop
    distances: int = 0
    ik_runs: int = 0
    screened: int = 0  # length steps decided by the reach sphere, without IK
    seconds: float = 0.0


def _cross(a, b) -> np.ndarray:  # np.cross costs ~20 µs on 3-vectors
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _tx(x: float) -> np.ndarray:
    T = np.eye(4)
    T[0, 3] = x
    return T


def _rx(a: float) -> np.ndarray:
    T = np.eye(4)
    c, s = math.cos(a), math.sin(a)
    T[1:3, 1:3] = [[c, -s], [s, c]]
    return T


def _rz(a: float) -> np.ndarray:
    T = np.eye(4)
    c, s = math.cos(a), math.sin(a)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


_FLIP = np.diag([-1.0, -1.0, 1.0, 1.0])  # Rz(pi): x -> -x
# gripper_link of a side hold in the frame of its "tip" pose: the gripper's z along that frame's x (the approach
# axis), its x along the frame's -z (for an engage target with z up: the approach axis x pointing down)
_SIDE = np.array([[0.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [-1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


class _Solver:
    """Damped least squares for gripper_link on a private data copy of `robot`, with joint limits, either on a
    full pose ('pose'), on position + approach axis ('axis': rotation about gripper x free) or on position + the
    gripper's z axis ('zaxis': a side hold, rotation about z free). Best effort: an unreachable goal returns the
    closest configuration found (stagnation stops it)."""

    def __init__(self, robot: RobotModel, exclude: Iterable[str] = (), seed: int = 0, w_rot: float = 3.0,
                 damping: float = 1e-2, stats: Stats | None = None, shared: "_Collisions | None" = None) -> None:
        self.robot = robot
        m = self.m = robot.model
        self.d = m.createData()
        self.fid = robot.ee_frame
        self.stats = stats if stats is not None else Stats()
        joints = [m.joints[j] for j in range(1, m.njoints)]
        self.bidx = np.array([j.idx_q for j in joints if j.nq == 1], dtype=int)
        self.blo = m.lowerPositionLimit[self.bidx].copy()
        self.bhi = m.upperPositionLimit[self.bidx].copy()
        self.rng = np.random.default_rng(seed)
        self.w_rot, self.damping = w_rot, damping
        self.I6 = damping * np.eye(6)
        self.memo = kernel.Memo()  # no solve twice (the model and frame are this solver's)
        # rolling the gripper about its x: the last joint, when it is a continuous joint about the ee's x
        self.roll_v, self.roll_sign = None, 1.0
        last = joints[-1]
        if last.nq == 2:
            fe = m.frames[self.fid]
            if fe.parentJoint == m.njoints - 1:
                axis = fe.placement.rotation.T @ np.array([1.0, 0.0, 0.0])  # joint x in the ee frame
                if abs(abs(axis[0]) - 1.0) < 1e-9:
                    self.roll_v, self.roll_sign = last.idx_v, float(np.sign(axis[0]))
        # reach sphere of gripper_link about the first joint (a lower bound on the residual outside it)
        pin.forwardKinematics(m, self.d, pin.neutral(m))
        self.centre = self.d.oMi[1].translation.copy()
        fr = m.frames[self.fid]
        L = float(np.linalg.norm(fr.placement.translation))
        jid = fr.parentJoint
        while jid > 1:
            L += float(np.linalg.norm(m.jointPlacements[jid].translation))
            jid = m.parents[jid]
        self.radius = L
        # the joint gripper_link hangs from: where a full pose puts its origin (gripper_link's pose minus
        # `wrist_c`, in gripper_link's frame), and how far from the first joint the chain can carry it
        iMf = fr.placement
        self.wrist_c = iMf.rotation.T @ iMf.translation
        self.wrist_off = float(np.linalg.norm(iMf.translation))
        self.wrist_reach = L - self.wrist_off
        # collision pairs, without those that involve an excluded obstacle (the collision data is shared by the
        # solvers of one robot geometry: `off`, the excluded geometries, is applied to it before each check)
        ex = set(exclude)
        geom = robot.geom
        sh = shared if shared is not None else _Collisions(geom)
        self.geom, self.shared, self.gdata, self.names = geom, sh, sh.gdata, sh.names
        self.off = frozenset(g for n in ex for g in sh.ids.get(n, ()))
        hit = np.isin(sh.pair_ids, sorted(self.off)).any(axis=1) if self.off else np.zeros(len(sh.pair_ids), bool)
        self.pairs = np.flatnonzero(~hit).tolist()
        self._keep: np.ndarray | None = None  # pairs as a mask, for the screened checks
        self.all_pairs = len(self.pairs) == len(geom.collisionPairs)

    # -- configurations
    def random(self) -> np.ndarray:
        self.stats.integrations += 1
        return self.robot.random_configuration(self.rng)

    def rolled(self, q: np.ndarray, a: float) -> np.ndarray:
        if self.roll_v is None or a == 0.0:
            return q.copy()
        self.stats.integrations += 1
        v = np.zeros(self.m.nv)
        v[self.roll_v] = a * self.roll_sign
        return pin.integrate(self.m, q, v)

    # -- IK
    def solve(self, goal: pin.SE3, q: np.ndarray, mode: str = "axis", iters: int = 300, tol: float = 1e-4,
              rot_tol: float = 1e-3) -> tuple[np.ndarray, float, float]:
        """(q, position error, rotation error) of the best configuration reached from q (kernel.dls: the best
        iterate; stagnation, < 2 % progress in 10 iterations, ends the run)."""
        st = self.stats
        st.ik_runs += 1
        ans = self.memo.dls(self.m, self.d, self.fid, q, goal, kernel.best_options(mode, iters, tol, rot_tol,
                                                                                   self.damping, self.w_rot))
        st.iterations += ans.iterations
        return ans.q, ans.error, ans.angle

    def best_of(self, goal: pin.SE3, seeds: Sequence[np.ndarray], mode: str = "axis", **kw):
        best = None
        for q0 in seeds:
            r = self.solve(goal, q0, mode, **kw)
            if best is None or r[1] + ROT_SCALE * r[2] < best[1] + ROT_SCALE * best[2]:
                best = r
        return best

    def seeds(self, q0: np.ndarray | None, rolls: int, starts: int) -> list[np.ndarray]:
        """q0 (or the neutral configuration) rolled to `rolls` angles about the approach axis, then `starts`
        random configurations."""
        base = self.robot.neutral() if q0 is None else q0
        out = [self.rolled(base, 2 * math.pi * k / rolls) for k in range(rolls)]
        out += [self.random() for _ in range(starts)]
        return out

    # -- collisions of the arm (excluded obstacles left out)
    def _near(self, q: np.ndarray) -> list[int]:
        """The pairs of `pairs` that can collide at q, its placements just computed (robot.PairScreen)."""
        near = broadphase.candidates(self.shared.screen(), self.m, self.fid, q, self.gdata,
                                     getattr(self.robot, "placement_version", None), self.d)
        if self.all_pairs:
            return near
        keep = self._keep
        if keep is None:
            keep = self._keep = np.zeros(len(self.shared.pair_ids), bool)
            keep[self.pairs] = True
        return [k for k in near if keep[k]]

    def collides(self, q: np.ndarray) -> bool:
        """Whether any pair of `pairs` collides at q: pinocchio's loop over the active pairs (those of the
        excluded geometries made inactive), the same checks in the same order as one computeCollision each;
        in a scene of many obstacles, only over those whose boxes meet (robot.PairScreen), which answers the
        same."""
        self.stats.collisions += 1
        if len(self.shared.pair_ids) >= PairScreen.MIN_PAIRS or broadphase.available(self.m, self.fid):
            pin.updateGeometryPlacements(self.m, self.d, self.geom, self.gdata, q)
            for k in self._near(q):
                if pin.computeCollision(self.geom, self.gdata, k):
                    return True
            return False
        sh = self.shared
        if sh.off != self.off:
            for g in sh.off - self.off:
                sh.gdata.setGeometryCollisionStatus(self.geom, g, True)
            for g in self.off:
                sh.gdata.setGeometryCollisionStatus(self.geom, g, False)
            sh.off = self.off
        return bool(pin.computeCollisions(self.m, self.d, self.geom, self.gdata, q, True))

    def colliding(self, q: np.ndarray) -> list[str]:
        self.stats.full_collisions += 1
        pin.updateGeometryPlacements(self.m, self.d, self.geom, self.gdata, q)
        out = []
        screened = len(self.shared.pair_ids) >= PairScreen.MIN_PAIRS or broadphase.available(self.m, self.fid)
        for k in (self._near(q) if screened else self.pairs):
            if pin.computeCollision(self.geom, self.gdata, k):
                cp = self.geom.collisionPairs[k]
                out.append(f"{self.names[cp.first]}–{self.names[cp.second]}")
        return out

    def free_ik(self, G: np.ndarray, seeds: Sequence[np.ndarray], rolls: Sequence[float] = (0.0,),
                tol: float = 1e-3, rot_tol: float = 2e-3, give_up: float = 0.05, iters: int = 100,
                screen: bool = False):
        """Collision-free IK of gripper_link on the full pose G @ Rx(a), for a in `rolls` (rotation about the
        approach axis, which the palm's collisions depend on): (q or None, best error, colliding pairs of a
        reached solution, the roll found). Each seed is tried at every roll (turned to it by the wrist's roll joint
        when the arm has one)."""
        best_err, pairs = math.inf, []
        if screen:  # a pose whose wrist lies beyond the arm's reach cannot be solved: no IK (the error: a bound)
            gap = min(self.wrist_gap(G @ _rx(a)) for a in rolls)
            if gap > tol + rot_tol * self.wrist_off + 1e-6:
                self.stats.screened += 1
                return None, gap, [], 0.0
        goals = [(a, _se3(G @ _rx(a))) for a in rolls]
        for n, q0 in enumerate(seeds):
            if n >= 3 and best_err > give_up:  # far out of reach: more seeds will not bring it in
                break
            r0 = self.roll_of(q0, G) if self.roll_v is not None else 0.0
            for a, g in goals:
                q, pe, re = self.solve(g, self.rolled(q0, a - r0), "pose", iters=iters, tol=tol * 0.1,
                                       rot_tol=rot_tol * 0.5)
                if pe < tol and re < rot_tol:
                    if not self.collides(q):
                        return q, 0.0, [], a
                    if not pairs:
                        pairs = self.colliding(q)
                    best_err = 0.0
                else:
                    best_err = min(best_err, pe + ROT_SCALE * re)
        return None, best_err, pairs, 0.0

    def roll_of(self, q: np.ndarray, G: np.ndarray) -> float:
        """The roll of gripper_link at q about G's x axis, relative to G (its y against G's y)."""
        self.stats.fk += 1
        pin.forwardKinematics(self.m, self.d, q)
        y = pin.updateFramePlacement(self.m, self.d, self.fid).rotation[:, 1]
        return float(math.atan2(y @ G[:3, 2], y @ G[:3, 1]))

    def wrist_gap(self, G: np.ndarray) -> float:
        """How far beyond the arm's reach the full pose G puts the joint gripper_link hangs from (its origin is
        fixed by G; the chain from the first joint reaches at most `wrist_reach` from it). A solution within
        tol and rot_tol of G moves that point by at most tol + rot_tol·wrist_off: a larger gap has none."""
        p = G[:3, 3] - G[:3, :3] @ self.wrist_c
        return float(np.linalg.norm(p - self.centre)) - self.wrist_reach

    def screen(self, goal: pin.SE3) -> float:
        """A lower bound on the position residual: the distance of the goal outside the reach sphere."""
        return max(0.0, float(np.linalg.norm(goal.translation - self.centre)) - self.radius)


_SOLVERS: "weakref.WeakKeyDictionary[RobotModel, dict]" = weakref.WeakKeyDictionary()


class _Collisions:
    """What the solvers of one robot geometry share: one GeometryData (building one for a scene of many obstacles
    costs more than most of the solves it serves), the geometry ids by name, the pairs' geometry ids, and the
    geometries whose pairs are inactive in it now."""

    def __init__(self, geom) -> None:
        self.gdata = pin.GeometryData(geom)
        self.names = [g.name for g in geom.geometryObjects]
        self.ids: dict[str, list[int]] = {}
        for gid, name in enumerate(self.names):
            self.ids.setdefault(name, []).append(gid)
        self.pair_ids = np.array([(cp.first, cp.second) for cp in geom.collisionPairs], dtype=int).reshape(-1, 2)
        self.off: frozenset = frozenset()
        self.geom = geom
        self._screen: PairScreen | None = None

    def screen(self) -> PairScreen:
        if self._screen is None:
            self._screen = PairScreen(self.geom, [r.security_margin for r in self.gdata.collisionRequests])
        return self._screen


_MAX_SOLVERS = 32  # per robot geometry (one per excluded set: a scene of many tools asks for one per tool)


def _solver(robot: RobotModel, exclude: Iterable[str] = (), seed: int = 0, stats: Stats | None = None) -> _Solver:
    """A `_Solver` for robot, reused while its geometry (names, collision pairs, and the robot's count of
    geometry changes: an attach and a detach leave the names as they were) is unchanged; reseeded."""
    ex = tuple(sorted(set(exclude)))
    gkey = (getattr(robot, "geometry_version", None), tuple(g.name for g in robot.geom.geometryObjects),
            len(robot.geom.collisionPairs))
    per = _SOLVERS.setdefault(robot, {})
    if per.get("key") != gkey:
        per.clear()
        per.update(key=gkey, shared=_Collisions(robot.geom), solvers={})
    solvers = per["solvers"]
    sv = solvers.pop(ex, None)
    if sv is None:
        sv = _Solver(robot, ex, seed, shared=per["shared"])
    solvers[ex] = sv  # the most recently used last
    while len(solvers) > _MAX_SOLVERS:
        del solvers[next(iter(solvers))]
    sv.rng = np.random.default_rng(seed)
    sv.stats = stats if stats is not None else Stats()
    return sv


def _se3(T: np.ndarray) -> pin.SE3:
    return pin.SE3(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]))


def _tf(T: np.ndarray):
    try:
        return coal.Transform3s(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]))
    except AttributeError:  # pragma: no cover
        return coal.Transform3f(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]))


# ==================================================================================================== scene
Scene = Sequence[tuple[str, object, np.ndarray]]


def _robot_obstacles(robot: RobotModel) -> list[tuple[str, object, np.ndarray]]:
    """The robot's fixed obstacles (geometry added after the robot's own, on the universe; not a held tool)."""
    n = len(robot.robot_geometries)
    return [(g.name, g.geometry, g.placement.homogeneous) for g in list(robot.geom.geometryObjects)[n:]
            if g.parentJoint == 0]


class _LinkScene:
    """The scene the added link is checked against: coal shapes at world poses, or a callable
    ``f(shape, pose_4x4) -> signed distance`` (negative: penetration)."""

    def __init__(self, robot: RobotModel, scene, exclude: Iterable[str], stats: Stats) -> None:
        ex = set(exclude)
        self.fn = scene if callable(scene) else None
        items = [] if self.fn else (_robot_obstacles(robot) if scene is None else list(scene))
        self.items = [(n, s, _tf(np.asarray(T, float))) for n, s, T in items if n not in ex]
        self.stats = stats
        self.req = coal.DistanceRequest()
        self.res = coal.DistanceResult()

    def depth(self, shape, T: np.ndarray, clearance: float) -> tuple[float, list[tuple[str, float]]]:
        """Sum over the scene of max(0, clearance - signed distance), and the bodies that contribute."""
        if self.fn is not None:
            self.stats.distances += 1
            dist = float(self.fn(shape, T))
            return max(0.0, clearance - dist), ([("scene", dist)] if dist < clearance else [])
        tf = _tf(T)
        total, hits = 0.0, []
        for name, s, tfo in self.items:
            self.stats.distances += 1
            self.res.clear()  # a DistanceResult keeps the minimum over calls (and returns it)
            dist = coal.distance(shape, tf, s, tfo, self.req, self.res)
            if dist < clearance:
                total += clearance - dist
                hits.append((name, dist))
        return total, hits


def _link(kind: str, width: float, height: float, length: float, tip_offset: float):
    """The added link as a coal shape and its placement in gripper_link coordinates: it spans x in
    [tip_offset, tip_offset + length] (a capsule's far cap ends at the contact point)."""
    if kind == "box":
        shape = coal.Box(float(length), float(width), float(height))
        return shape, _tx(tip_offset + length / 2)
    if kind != "capsule":
        raise ValueError(f"link must be 'capsule' or 'box', not {kind!r}")
    r = width / 2
    lz = max(length - r, 0.0)
    M = np.eye(4)
    M[:3, :3] = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]  # capsule z along gripper x
    M[0, 3] = tip_offset + (length - r) / 2 if length >= r else tip_offset + length - r
    return coal.Capsule(float(r), float(lz)), M


# ==================================================================================================== prototype
@dataclass(frozen=True)
class Farthest:
    index: int  # into the targets
    target: np.ndarray  # the engage target (4x4)
    error: float  # the bare gripper's collision-free IK error there (m; 0 when only collisions block it)
    blocked: bool  # reachable by the bare gripper, but only in collision


@dataclass(frozen=True)
class Prototype:
    length: float  # Δl beyond the tip (Algorithm 1, lines 12-18: collision-agnostic IK)
    width: float  # the widest added link with a collision-free reach (lines 20-27)
    height: float  # the link's height (along gripper z; the gripper's, never changed)
    directions: tuple[int, int, int]  # (d_l, d_w, d_h): +1 at least, -1 at most, 0 not relevant
    contact: str  # "flat-end" (push), "hook" (pull), "sharp-end"
    farthest: Farthest
    reasons: tuple[str, ...]
    converged: bool
    clear_length: float  # Δl with which the arm itself is collision-free at the farthest target (>= length)
    tip_offset: float
    link: str  # "capsule" (width = diameter, roll-free) or "box" (width along gripper y, height along z)
    roll: float  # gripper roll about the approach axis of the kept solution (rad, relative to the target)
    q: np.ndarray | None  # arm configuration at the farthest target with the prototype
    errors: tuple[float, ...]  # per target: the bare gripper's collision-free IK error (line 6)
    reached: tuple[bool, ...]  # per target: reached by the prototype (collision-agnostic) — the thesis hopes so
    gripper: GripperSpec
    rigid: bool = True  # annotated, not imagined (thesis: "Other Properties")
    stats: Stats = field(default_factory=Stats, compare=False)
    # the side hold (tool across the gripper, its axis along gripper z): the shortest grasp -> contact distance
    # with which gripper_link, turned so, reaches the hardest target collision-free (>= lever; inf: it does
    # not; None: not computed, judge then uses `lever`)
    side_lever: float | None = None
    side_q: np.ndarray | None = None  # the arm configuration found for it

    @property
    def needed(self) -> float:
        """The added length a tool must provide: max(length, clear_length)."""
        return max(self.length, self.clear_length)

    @property
    def lever(self) -> float:
        """The shortest grasp -> contact distance (along the tool axis) a tool must offer."""
        return self.tip_offset + self.needed if self.directions[0] > 0 else self.tip_offset

    @property
    def side_need(self) -> float:
        """The shortest lever a side hold must offer: max(lever, side_lever)."""
        return self.lever if self.side_lever is None else max(self.lever, self.side_lever)

    def explain(self) -> str:
        return "\n".join(self.reasons)


def _fmt(p) -> str:
    return "(" + ", ".join(f"{x:.2f}" for x in p) + ")"


def prototype(robot: RobotModel, targets: Sequence[np.ndarray], *, contact: str = "flat-end",
              width0: float | None = None, height0: float | None = None,
              collision: Scene | Callable | None = None, exclude: Iterable[str] = (), link: str = "capsule",
              gamma: float = 0.25, tol: float = 1e-3, rot_tol: float = 2e-3, clearance: float = 0.002,
              rolls: int = 4, starts: int = 6, max_iter: int = 200, arm_clearance: bool = True,
              clear_step: float = 0.02, clear_tol: float = 0.005, max_length: float = 1.5,
              tip_frame: str = "gripper_tip_link", seed: int = 0, side: bool = True) -> Prototype:
    """Algorithm 1: the minimal augmentation Δ = (Δl, w, 0) of the end effector that reaches the hardest target.

    targets: engage targets (4x4 world frames; see the module's conventions). contact: "flat-end" / "sharp-end"
    (push: approach along the target's +x) or "hook" (pull: approach along its -x).

    The scene: the arm is checked against `robot`'s obstacles (RobotModel.add_obstacle) and itself; the added
    link against `collision` — None: the robot's obstacles; a sequence of (name, coal shape, 4x4 world pose); or
    a callable (shape, 4x4) -> signed distance. Names in `exclude` (the target body, whatever the caller added for
    it) are left out of both. The link is a `link` ("capsule": diameter = width, the roll does not matter; "box":
    width along the gripper's y, the gripper's height along z, rolls sampled) from the tip to the contact point;
    its collision depth is sum(max(0, clearance - distance)) over the scene, so a converged width keeps
    ≈ `clearance` from every obstacle.

    1. Lines 3-10: collision-free IK of the bare tip on every target; error = position residual (+ 0.05 m/rad
       of orientation residual) of the best configuration; the largest is the farthest target. A target the
       bare tip reaches only in collision counts as farthest after every unreachable one.
    2. Lines 12-18: Δl ← Δl + γ·err until err ≤ tol, err from a collision-agnostic IK (position + approach axis,
       roll free, warm-started; outside the reach sphere its distance to the sphere stands in for it).
    3. Extension: Algorithm 1 assumes the arm itself collision-free at that Δl. When the arm collides at every IK
       solution there (e.g. a palm wider than the channel the target lies in) and `arm_clearance`, Δl is raised
       (a scan in steps of `clear_step`, then bisection to `clear_tol`) until a collision-free solution exists:
       ``clear_length`` (the collision-free window can be narrow: at a can's height over a table the Fetch's
       upper arm meets the table for most horizontal reaches). Without it the width loop cannot converge, and
       the result says so.
    4. Lines 20-27: w ← w - γ·(IK error + collision depth of the link) until err ≤ tol, from the gripper's width.
    5. Extension (`side`): the same length loop and arm clearance for a *side hold* — gripper_link at the
       hardest target shifted back by L along the approach axis, its z (not its x) along that axis, rotation
       about it free — from the end-on lever up: ``side_lever``. The wrist then stands beside the tool instead
       of behind it, so the side hold needs a longer lever (Fetch, torso 0.2, at 0.84 m: gripper_link reaches
       x ≈ 1.09 end-on but ≈ 0.79 turned so, 0.30 m less). judge asks side holds for ``side_need``.

    Iterations are guarded by `max_iter`; a loop that does not converge leaves converged=False and a reason.
    """
    t_start = time.perf_counter()
    if contact not in CONTACTS:
        raise ValueError(f"contact must be one of {', '.join(CONTACTS)}, not {contact!r}")
    if not targets:
        raise ValueError("no targets")
    stats = Stats()
    sv = _solver(robot, exclude, seed, stats)
    spec = gripper_spec(robot, tip_frame)
    t0 = spec.tip_offset
    w0 = float(spec.width if width0 is None else width0)
    h0 = float(spec.height if height0 is None else height0)
    sc = _LinkScene(robot, collision, exclude, stats)
    flip = np.eye(4) if CONTACTS[contact] > 0 else _FLIP
    tips = [np.asarray(T, dtype=float) @ flip for T in targets]  # tip poses: x = approach axis

    def goal_T(k: int, dl: float) -> np.ndarray:  # gripper_link on target k with Δl, roll 0
        return tips[k] @ _tx(-(t0 + dl))

    def goal(k: int, dl: float) -> pin.SE3:
        return _se3(goal_T(k, dl))

    roll_set = [math.pi * k / max(1, rolls) for k in range(max(1, rolls))]  # the palm is symmetric under pi

    reasons: list[str] = []
    converged = True
    # ---- lines 3-10: the farthest target
    errors, blocked, sols = [], [], []
    for k in range(len(tips)):
        g = goal(k, 0.0)
        q, pe, re = sv.best_of(g, sv.seeds(None, 2, 2), tol=tol * 0.1, rot_tol=rot_tol * 0.5)
        if pe < tol and re < rot_tol:  # reachable: is it reachable collision-free?
            G = goal_T(k, 0.0)
            qf, _, _, _ = sv.free_ik(G, [q] + sv.seeds(None, 0, starts), [sv.roll_of(q, G)] + roll_set, tol,
                                     rot_tol)
            errors.append(0.0)
            blocked.append(qf is None)
            sols.append(qf if qf is not None else q)
        else:
            errors.append(pe + ROT_SCALE * re)
            blocked.append(False)
            sols.append(q)
    # the largest error first; among targets blocked only by collisions (error 0), the farthest from the arm
    order = sorted(range(len(tips)), key=lambda k: (errors[k], blocked[k],
                                                    float(np.linalg.norm(np.asarray(targets[k])[:3, 3] - sv.centre))),
                   reverse=True)
    kf = order[0]
    err_max = errors[kf]
    far = Farthest(kf, np.asarray(targets[kf], float), float(err_max), bool(blocked[kf]))
    pf = np.asarray(targets[kf])[:3, 3]
    need = err_max > tol or blocked[kf]
    if not need:
        reasons.append(f"every target is reached collision-free by the bare gripper (hardest: target {kf} at "
                       f"{_fmt(pf)}): no augmentation needed")
        return Prototype(0.0, w0, h0, (0, 0, 0), contact, far, tuple(reasons), True, 0.0, t0, link, 0.0,
                         sols[kf], tuple(errors), tuple(True for _ in tips), spec, True,
                         replace(stats, seconds=time.perf_counter() - t_start), None, None)
    how = "only in collision" if blocked[kf] and err_max <= tol else f"misses it by {err_max:.3f} m"
    reasons.append(f"hardest target: {kf} at {_fmt(pf)} — the bare gripper {how}")

    # ---- lines 12-18: length (collision-agnostic)
    dl, err, d_l = 0.0, err_max, 0
    q = sols[kf] if sols[kf] is not None else robot.neutral()
    it, warm, grew, len_ok = 0, False, 0, True
    while err > tol / 2:  # half the reach tolerance: the full-pose checks below then reach it with margin
        if it >= max_iter or dl > max_length or grew >= 5:
            converged = False
            why = (f"in {max_iter} iterations" if it >= max_iter else
                   f"below {max_length:.2f} m" if dl > max_length else "(the error grows with Δl)")
            reasons.append(f"Δl did not converge {why}: Δl = {dl:.3f} m, error {err:.4f} m")
            len_ok = False
            break
        it += 1
        g = goal(kf, dl)
        lb = sv.screen(g)
        prev_err = err
        if lb > tol:  # outside the reach sphere: its distance bounds the residual from below
            stats.screened += 1
            err = lb
        else:
            seeds = [q] if warm else sv.seeds(q, rolls, starts)
            q, pe, re = sv.best_of(g, seeds, tol=tol * 0.1, rot_tol=rot_tol * 0.5)
            err = 0.0 if (pe < tol / 2 and re < rot_tol / 2) else pe + ROT_SCALE * re
            warm = True
        grew = grew + 1 if err > prev_err + 1e-6 else 0
        dl += gamma * err  # line 17
        d_l = +1
    length = dl
    if d_l:
        reasons.append(f"Δl = {length:.2f} m to reach {_fmt(pf)} ({it} iterations, γ = {gamma})")

    # ---- extension: keep the arm itself clear of the scene
    def free_at(dl_: float, hint):
        G = goal_T(kf, dl_)
        seeds = ([hint] if hint is not None else []) + [q] + sv.seeds(None, 0, starts)
        return sv.free_ik(G, seeds, [sv.roll_of(q, G)] + roll_set, tol, rot_tol)  # q's own roll first

    clear, roll = length, 0.0
    q_free, e_ik, pairs, roll = free_at(length, None)
    if q_free is None and arm_clearance and e_ik <= tol:
        first_pairs = pairs
        lo_, hi_, q_hi, hint, out_of_reach = length, None, None, None, 0
        while lo_ + clear_step <= max_length:  # a linear scan: the collision-free window can be narrow
            cand = lo_ + clear_step
            qc, ec, _, ac = free_at(cand, hint)
            if qc is not None:
                hi_, q_hi, roll = cand, qc, ac
                break
            out_of_reach = out_of_reach + 1 if ec > tol else 0
            if out_of_reach >= 2:  # twice not even reached (too close to the robot now): more will not help
                break
            lo_ = cand
        if hi_ is None:
            converged = False
            reasons.append(f"the arm collides ({', '.join(first_pairs[:3])}) at every Δl from {length:.2f} m "
                           f"to {lo_:.2f} m")
        else:
            while hi_ - lo_ > clear_tol:
                mid = (lo_ + hi_) / 2
                qc, _, _, ac = free_at(mid, q_hi)
                if qc is not None:
                    hi_, q_hi, roll = mid, qc, ac
                else:
                    lo_ = mid
            clear, q_free, e_ik = hi_, q_hi, 0.0
            reasons.append(f"the arm itself collides at Δl = {length:.2f} m ({', '.join(first_pairs[:3])}): "
                           f"Δl raised to {clear:.2f} m to keep it clear (an extension of Algorithm 1)")
    elif q_free is None:
        why = f"collides: {', '.join(pairs[:3])}" if e_ik <= tol else f"misses the target by {e_ik:.3f} m"
        reasons.append(f"no collision-free arm configuration at Δl = {length:.2f} m (the arm {why})")
    dl_final = max(length, clear)
    if dl_final > 0:
        d_l = +1

    # ---- lines 20-27: width
    def width_loop(roll_T: np.ndarray):
        wa, err_w, n, hits = w0, math.inf, 0, []
        ok = True
        while err_w > tol:
            if n >= max_iter:
                return wa, False, hits, f"the width did not converge in {max_iter} iterations"
            n += 1
            shape, M = _link(link, wa, h0, dl_final, t0)
            Tg = tips[kf] @ roll_T @ _tx(-(t0 + dl_final))
            cd, hits_n = sc.depth(shape, Tg @ M, clearance) if dl_final > 0 else (0.0, [])
            hits = hits_n or hits
            err_w = 0.0 + cd  # line 24: the IK error is 0 here (a collision-free arm solution exists)
            wa -= gamma * err_w  # line 25
            if wa <= 1e-3:
                what = ", ".join(sorted({h for h, _ in hits})) or "the target"
                return max(wa, 0.0), False, hits, f"the added link collides with {what} whatever its width"
        return wa, ok, hits, ""

    if q_free is None:
        converged = False
        w, hits = w0, []
        reasons.append("the width loop cannot converge: no collision-free IK at the farthest target")
    elif link == "capsule":
        w, ok, hits, why = width_loop(np.eye(4))
        if not ok:
            converged = False
            reasons.append(why)
    else:
        best = None
        for a in roll_set:
            qk, _, _, _ = sv.free_ik(goal_T(kf, dl_final), [q_free] + sv.seeds(None, 0, 2), [a], tol, rot_tol)
            if qk is None:
                continue
            wk, ok, hk, why = width_loop(_rx(a))
            if best is None or (ok, wk) > (best[1], best[0]):
                best = (wk, ok, hk, why, a, qk)
        if best is None:
            converged = False
            w, hits = w0, []
            reasons.append("no roll of the box link has a collision-free arm configuration")
        else:
            w, ok, hits, why, roll, q_free = best
            if not ok:
                converged = False
                reasons.append(why)
    # the width is a requirement (d_w = -1) only where the scene narrows the link; in the open it is not
    d_w = -1 if hits else 0
    if hits:
        names = ", ".join(sorted({h for h, _ in hits}))
        reasons.append(f"width ≤ {w:.3f} m: the link along Δl = {dl_final:.2f} m must clear {names} "
                       f"(from the gripper's {w0:.3f} m)")
    else:
        reasons.append(f"width ≤ {w:.3f} m (the gripper's): nothing near the link")

    # ---- extension: the side hold's lever
    side_lever, side_q = None, None
    if side and len_ok:
        side_lever, side_q, why = _side_reach(sv, tips[kf], t0 + dl_final, q_free if q_free is not None else q,
                                              tol=tol, rot_tol=rot_tol, gamma=gamma, max_iter=max_iter,
                                              max_lever=t0 + max_length, clear_step=clear_step,
                                              clear_tol=clear_tol, starts=starts, arm_clearance=arm_clearance,
                                              stats=stats)
        reasons.append(why)
    elif side:
        side_lever = math.inf
        reasons.append("side hold: not computed (the end-on length did not converge)")

    # ---- the other targets with this prototype (the thesis hopes the easier ones follow)
    reached = []
    for k in range(len(tips)):
        if k == kf:
            reached.append(len_ok)
            continue
        g = goal(k, dl_final)
        if sv.screen(g) > 0:
            reached.append(False)
        else:
            _, pe, re = sv.best_of(g, sv.seeds(q_free if q_free is not None else q, 2, 2),
                                   tol=tol * 0.1, rot_tol=rot_tol * 0.5)
            reached.append(pe < tol and re < rot_tol)
        if not reached[-1]:
            p = np.asarray(targets[k])[:3, 3]
            reasons.append(f"target {k} at {_fmt(p)} is not reached with Δl = {dl_final:.2f} m "
                           f"(only the hardest one is aimed at)")
    return Prototype(float(length), float(w), h0, (d_l, d_w, 0), contact, far, tuple(reasons), converged,
                     float(clear), t0, link, float(roll), q_free, tuple(float(e) for e in errors), tuple(reached),
                     spec, True, replace(stats, seconds=time.perf_counter() - t_start),
                     None if side_lever is None else float(side_lever), side_q)


_SIDE_ANGLES = (0.0, math.pi / 4, -math.pi / 4, math.pi / 2, -math.pi / 2, 3 * math.pi / 4, -3 * math.pi / 4, math.pi)


def _side_reach(sv: _Solver, tip: np.ndarray, L0: float, q0: np.ndarray, *, tol: float, rot_tol: float,
                gamma: float, max_iter: int, max_lever: float, clear_step: float, clear_tol: float, starts: int,
                arm_clearance: bool, stats: Stats) -> tuple[float, np.ndarray | None, str]:
    """The side hold's lever at the hardest target (`tip`: the engage target with x along the approach axis):
    Algorithm 1's length loop from L0 (the end-on lever) with the gripper's z along the approach axis, then its
    arm-clearance extension over rotations about that axis. (lever or inf, configuration, reason)."""

    def goal_T(L: float, a: float = 0.0) -> np.ndarray:
        return tip @ _tx(-L) @ _SIDE @ _rz(a)

    L, q, it, warm, grew, err = L0, q0, 0, False, 0, math.inf
    while True:
        g = _se3(goal_T(L))
        prev = err
        lb = sv.screen(g)
        if lb > tol:
            stats.screened += 1
            err = lb
        else:
            seeds = [q] if warm else sv.seeds(q, 2, starts)
            q, pe, re = sv.best_of(g, seeds, "zaxis", tol=tol * 0.1, rot_tol=rot_tol * 0.5)
            err = 0.0 if (pe < tol / 2 and re < rot_tol / 2) else pe + ROT_SCALE * re
            warm = True
        if err <= tol / 2:
            break
        grew = grew + 1 if err > prev + 1e-6 else 0
        if it >= max_iter or L > max_lever or grew >= 5:
            return math.inf, None, (f"side hold: the lever did not converge (L = {L:.3f} m, error {err:.4f} m): "
                                    f"no side hold reaches the hardest target")
        L += gamma * err
        it += 1
    L_reach = L

    def free_at(L_: float, hint):
        G0 = goal_T(L_)
        sv.stats.fk += 1
        pin.forwardKinematics(sv.m, sv.d, q)
        xq = pin.updateFramePlacement(sv.m, sv.d, sv.fid).rotation[:, 0]
        a_q = math.atan2(float(xq @ G0[:3, 1]), float(xq @ G0[:3, 0]))  # q's own rotation about the axis first
        seeds = ([hint] if hint is not None else []) + [q] + sv.seeds(None, 0, 2)
        best, pairs = math.inf, []
        for a in (a_q,) + _SIDE_ANGLES:
            qf, e, pp, _ = sv.free_ik(G0 @ _rz(a), seeds, (0.0,), tol, rot_tol)
            if qf is not None:
                return qf, 0.0, [], a
            best, pairs = min(best, e), pairs or pp
        return None, best, pairs, 0.0

    q_free, e_ik, pairs, _ = free_at(L, None)
    extra = f"{L - L0:+.2f} m on the end-on lever {L0:.2f} m" + (
        ": the wrist stands beside the tool, not behind it" if L > L0 + 1e-3 else "")
    if q_free is not None:
        return L, q_free, f"side hold (tool across the gripper): lever ≥ {L:.2f} m ({extra}; {it} iterations)"
    if not (arm_clearance and e_ik <= tol):
        why = f"collides: {', '.join(pairs[:3])}" if e_ik <= tol else f"misses the target by {e_ik:.3f} m"
        return math.inf, None, f"side hold: no collision-free arm configuration at lever {L:.2f} m (the arm {why})"
    lo_, hi_, q_hi, out = L, None, None, 0
    while lo_ + clear_step <= max_lever:
        cand = lo_ + clear_step
        qc, ec, _, _ = free_at(cand, q_hi)
        if qc is not None:
            hi_, q_hi = cand, qc
            break
        out = out + 1 if ec > tol else 0
        if out >= 2:
            break
        lo_ = cand
    if hi_ is None:
        return math.inf, None, (f"side hold: the arm collides ({', '.join(pairs[:3])}) at every lever from "
                                f"{L:.2f} m to {lo_:.2f} m")
    while hi_ - lo_ > clear_tol:
        mid = (lo_ + hi_) / 2
        qc, _, _, _ = free_at(mid, q_hi)
        if qc is not None:
            hi_, q_hi = mid, qc
        else:
            lo_ = mid
    extra = f"{hi_ - L0:+.2f} m on the end-on lever {L0:.2f} m"
    return hi_, q_hi, (f"side hold (tool across the gripper): lever ≥ {hi_:.2f} m ({extra}; reached at "
                       f"{L_reach:.2f} m, raised to keep the arm clear of {', '.join(pairs[:3])})")


# ==================================================================================================== judging
@dataclass(frozen=True)
class Use:
    """One way to hold a tool for the prototype's contact (tool-frame coordinates, metres).

    hold "end-on": the tool's axis along the gripper's +x (it extends straight out of the fingers), the grasp
    point within ``behind_max`` of the rear end. hold "side": the tool across the gripper, its axis along the
    gripper's +z (grasp -> contact), the grasp point anywhere on the segment, the rest of the tool behind it any
    length."""

    contact: str  # "flat-end", "sharp-end", "hook"
    sign: int  # the end of the descriptor's axis the contact is at (+1 / -1)
    region: Region  # the descriptor's contact region (an end face or a hook part)
    point: tuple[float, float, float]  # the contact point
    direction: tuple[float, float, float]  # the direction the contact pushes (end: face normal; hook: -axis)
    axis: tuple[float, float, float]  # unit tool axis from the grasp toward the contact end (end-on: gripper +x)
    # the grasp region: the segment of the axis the grasp point may take, (longest lever, shortest lever). End-on:
    # from the rear end's face to at most behind_max (0.025 m) ahead of it, and no further than the prototype's
    # lever allows; side: every point where the section fits the fingers and clears the palm and the lever is at
    # least the prototype's side_need
    grasp_segment: tuple[tuple[float, float, float], tuple[float, float, float]]
    levers: tuple[float, float]  # (longest, shortest) lever over the grasp segment
    across: float  # the tool's diameter about its axis between the fingertips and the contact (longest lever)
    # the tool's extent under the finger pads along the finger axis: end-on, along the section's thinnest
    # direction; side, the opening the fingers need about the axis (2 max |y|) at the shortest lever
    grip: float
    reasons: tuple[str, ...]
    hold: str = "end-on"  # "end-on" | "side"
    need: float = 0.0  # the shortest lever the prototype asks of this hold (lever; side: side_need)

    @property
    def lever(self) -> float:
        return self.levers[0]


@dataclass(frozen=True)
class Verdict:
    accepted: bool
    reasons: tuple[str, ...]
    uses: list[Use]

    def explain(self) -> str:
        return "\n".join(self.reasons)


class _Geometry:
    """Mesh queries along a tool axis: extremes, sections and radial extents (exact on the mesh: a convex
    function on a triangle ∩ slab peaks at a vertex or on the slab's planes)."""

    def __init__(self, mesh, axis: np.ndarray) -> None:
        self.mesh = mesh
        self.V = np.asarray(mesh.vertices, dtype=float)
        self.d = axis / np.linalg.norm(axis)
        self.s = self.V @ self.d
        self.lo, self.hi = float(self.s.min()), float(self.s.max())
        e1 = _cross(self.d, [1.0, 0, 0] if abs(self.d[0]) < 0.9 else [0, 1.0, 0])
        self.e1 = e1 / np.linalg.norm(e1)
        self.e2 = _cross(self.d, self.e1)
        self._sec: dict = {}

    def section(self, s: float) -> np.ndarray:
        """3D points of the mesh's section at axis coordinate s (clamped 0.5 mm inside the tool)."""
        s = float(np.clip(s, self.lo + 5e-4, self.hi - 5e-4))
        key = round(s, 6)
        if key not in self._sec:
            import trimesh
            segs = trimesh.intersections.mesh_plane(self.mesh, self.d, self.d * s)
            self._sec[key] = np.asarray(segs, dtype=float).reshape(-1, 3)
        return self._sec[key]

    def lateral(self, P: np.ndarray, c: np.ndarray) -> np.ndarray:
        v = P - c
        return v - np.outer(v @ self.d, self.d)

    def centre(self, s: float) -> np.ndarray:
        P = self.section(s)
        if len(P) == 0:
            return self.d * s
        L = np.stack([P @ self.e1, P @ self.e2], axis=1)
        mid = (L.min(axis=0) + L.max(axis=0)) / 2
        return self.d * s + mid[0] * self.e1 + mid[1] * self.e2

    def widths(self, s: float, c: np.ndarray, dirs: int = 36):
        """(thinnest extent, its lateral direction, largest extent) of the section at s."""
        P = self.section(s)
        if len(P) == 0:
            return 0.0, self.e1, 0.0
        lat = self.lateral(P, c)
        th = np.linspace(0, math.pi, dirs, endpoint=False)
        U = np.cos(th)[:, None] * self.e1 + np.sin(th)[:, None] * self.e2
        pr = lat @ U.T
        ext = pr.max(axis=0) - pr.min(axis=0)
        k = int(np.argmin(ext))
        return float(ext[k]), U[k], float(ext.max())

    def extent_along(self, s: float, c: np.ndarray, u: np.ndarray) -> float:
        P = self.section(s)
        if len(P) == 0:
            return 0.0
        pr = self.lateral(P, c) @ u
        return float(pr.max() - pr.min())

    def axis_point(self) -> np.ndarray:
        """A point of the tool's axis line: the median of the section centres at 9 stations along the length
        (robust to a head or hook at an end: most stations cut the shaft)."""
        if not hasattr(self, "_axis_pt"):
            C = np.array([self.centre(self.lo + f * (self.hi - self.lo)) for f in np.linspace(0.1, 0.9, 9)])
            lat = np.median(np.stack([C @ self.e1, C @ self.e2], axis=1), axis=0)
            self._axis_pt = lat[0] * self.e1 + lat[1] * self.e2
        return self._axis_pt

    def cut(self, s: float) -> np.ndarray:
        """The points where the mesh's edges cross the plane at axis coordinate s (the section's vertices)."""
        if not hasattr(self, "_E"):
            E = np.asarray(self.mesh.edges_unique, dtype=int)
            self._E, self._ea, self._eb = E, self.s[E[:, 0]], self.s[E[:, 1]]
            self._emin, self._emax = np.minimum(self._ea, self._eb), np.maximum(self._ea, self._eb)
        m = (self._emin < s) & (self._emax > s)
        if not m.any():
            return np.zeros((0, 3))
        E, a, b = self._E[m], self._ea[m], self._eb[m]
        t = (s - a) / (b - a)
        P0, P1 = self.V[E[:, 0]], self.V[E[:, 1]]
        return P0 + t[:, None] * (P1 - P0)

    def slab(self, s0: float, s1: float) -> np.ndarray:
        """Points whose convex hull is the mesh's surface within s in [s0, s1]: the vertices inside and the two
        boundary sections (exact for a maximum of any convex function, e.g. a projection, over the slab)."""
        s0, s1 = min(s0, s1), max(s0, s1)
        inside = self.V[(self.s >= s0) & (self.s <= s1)]
        return np.concatenate([inside, self.cut(s0), self.cut(s1)], axis=0)

    def radial_max(self, c: np.ndarray, s0: float, s1: float) -> float:
        """Largest distance from the axis line through c over the slab s in [s0, s1]."""
        s0, s1 = min(s0, s1), max(s0, s1)
        inside = self.V[(self.s >= s0) & (self.s <= s1)]
        pts = [inside, self.section(s0), self.section(s1)]
        P = np.concatenate([p for p in pts if len(p)], axis=0) if any(len(p) for p in pts) else np.zeros((0, 3))
        if len(P) == 0:
            return 0.0
        return float(2 * np.max(np.linalg.norm(self.lateral(P, c), axis=1)))


_GEOMS: dict = {}
_GEOMS_SIZE = 256  # as many as the shape analyses kept (shapes.parts)


def _geometry(mesh, axis) -> _Geometry:
    from .shapes.parts import mesh_key
    key = (mesh_key(mesh), tuple(np.round(axis, 9)))
    g = _GEOMS.pop(key, None)
    if g is None:
        g = _Geometry(mesh, np.asarray(axis, float))
    _GEOMS[key] = g  # least recently used first: a scene of many tools keeps every tool's sections
    while len(_GEOMS) > _GEOMS_SIZE:
        del _GEOMS[next(iter(_GEOMS))]
    return g


def _side_uses(geo: "_Geometry | None", descriptor: ToolDescriptor, sign: int, region: Region, pt: np.ndarray,
               push: np.ndarray, label: str, kind: str, need: float, proto: Prototype, gs: GripperSpec,
               check_w: bool, step: float = 0.005, rolls: int = 36) -> tuple[list[Use], list[str]]:
    """The side holds of one contact region (see `judge`): (uses, blockers)."""
    d = np.asarray(descriptor.axis, float)
    d = d / np.linalg.norm(d)
    ax = sign * d
    ph = gs.pad_height / 2
    hh = gs.height / 2 + gs.palm_margin
    lim = gs.side_reach_max
    t_c = float(np.asarray(pt, float) @ ax)
    box = proto.link == "box"
    pre = f"{label}: side grasp"
    if geo is None:  # the shaft's section everywhere: width × thickness about the axis
        w, t = descriptor.width, (descriptor.thickness if descriptor.thickness > 0 else descriptor.width)
        t_rear = float(np.asarray((descriptor.ends[1] if sign > 0 else descriptor.ends[0]).tip) @ ax)
        c = np.asarray((descriptor.ends[1] if sign > 0 else descriptor.ends[0]).region.centre, float)
        c = c - float(c @ ax) * ax
        t_lo, t_hi = t_rear + ph, t_c - ph
        th = np.linspace(0, 2 * math.pi, rolls, endpoint=False)  # y at angle th from the width's direction
        grip1 = np.abs(np.cos(th)) * w + np.abs(np.sin(th)) * t
        back1 = (np.abs(np.sin(th)) * w + np.abs(np.cos(th)) * t) / 2
        ts = (np.unique(np.clip([t_lo, t_c - need, t_hi], t_lo, t_hi)) if t_hi > t_lo else np.zeros(0))
        grips, backs = np.tile(grip1, (len(ts), 1)), np.tile(back1, (len(ts), 1))
        across_at = lambda t_: descriptor.envelope  # noqa: E731
        dims_at = lambda t_: (t, descriptor.envelope)  # noqa: E731
    else:
        c = geo.axis_point()
        t_rear = geo.lo if sign > 0 else -geo.hi
        t_front = geo.hi if sign > 0 else -geo.lo
        t_lo, t_hi = t_rear + ph, min(t_front, t_c) - ph
        n = int(math.ceil((t_hi - t_lo) / step)) + 1 if t_hi > t_lo else 0
        ts = np.linspace(t_lo, t_hi, n) if n > 1 else np.array([t_lo] * n)
        t_need = t_c - need
        if n > 1 and t_lo < t_need < t_hi:  # the lever limit as a station of its own: the run ends exactly there
            ts = np.sort(np.append(ts, t_need))
        e1 = geo.e1
        e2 = _cross(ax, e1)
        th = np.linspace(0, 2 * math.pi, rolls, endpoint=False)
        Y = np.cos(th)[:, None] * e1 + np.sin(th)[:, None] * e2  # finger axes
        X = np.cross(Y, ax)  # approach axes (x = y × z, z = ax)
        grips, backs = np.zeros((len(ts), rolls)), np.zeros((len(ts), rolls))
        for k, t in enumerate(ts):
            P = geo.lateral(geo.slab(sign * (t - ph), sign * (t + ph)), c)
            Q = geo.lateral(geo.slab(sign * (t - hh), sign * (t + hh)), c)
            grips[k] = 2 * np.max(np.abs(P @ Y.T), axis=0) if len(P) else 0.0
            backs[k] = np.max(-(Q @ X.T), axis=0) if len(Q) else 0.0
        ahead_hook = 1e-3 if kind == "hook" else 0.0

        def across_at(t_):
            a0, a1 = t_ + gs.tip_offset, t_c - ahead_hook
            return geo.radial_max(c, sign * min(a0, a1), sign * a1)

        def dims_at(t_):
            a0, a1 = min(t_ + gs.tip_offset, t_c - ahead_hook), t_c - ahead_hook
            t_min = t_max = 0.0
            for x in np.append(np.arange(math.ceil(a0 / 0.01) * 0.01, a1, 0.01), [a0, a1]):
                tn, _, tx = geo.widths(sign * x, c)
                t_min, t_max = max(t_min, tn), max(t_max, tx)
            return t_min, t_max
    if len(ts) == 0:
        return [], [f"{pre}: too short to hold across ({max(t_c - t_rear, 0.0):.3f} m behind the contact)"]
    fit = (grips <= gs.opening + 1e-6) & (backs <= lim + 1e-6) & (grips > 0)
    fits = fit.any(axis=1)
    levers = t_c - ts
    long_enough = levers >= need - 1e-9
    wide_ok = np.ones(len(ts), bool)
    across = np.zeros(len(ts))
    for k in range(len(ts)):
        if not (fits[k] and long_enough[k]):
            continue
        across[k] = across_at(ts[k])
        if check_w:
            if box:
                a, b = sorted((proto.width, proto.height))
                tn, tx = dims_at(ts[k])
                wide_ok[k] = tn <= a + 1e-9 and tx <= b + 1e-9
            else:  # the thinnest extent must fit (a flat tool may pass edge-on; see judge)
                wide_ok[k] = dims_at(ts[k])[0] <= proto.width + 1e-9
    ok = fits & long_enough & wide_ok
    blockers: list[str] = []
    uses: list[Use] = []
    rear_name = "-axis" if sign > 0 else "+axis"
    span = f"{levers.min():.2f}–{levers.max():.2f} m from the contact"
    if not fits.any():
        # the station where the tool comes nearest to fitting, and which condition fails there
        v = np.where(grips > 0, np.maximum(grips / gs.opening, backs / lim), np.inf).min(axis=1)
        if not np.isfinite(v).any():
            return uses, [f"{pre}: nothing to grasp under the pads ({span})"]
        k = int(np.argmin(v))
        g, b = grips[k], backs[k]
        lim_s = (f"at most {lim:.3f} m: the palm face {gs.palm:.3f} m behind the grasp centre, "
                 f"{gs.palm_margin * 1000:.0f} mm margin, the axis up to {gs.side_depth * 1000:.0f} mm toward the "
                 f"fingertips")
        if g.min() > gs.opening + 1e-6:
            blockers.append(f"{pre}: the section {g.min():.3f} m wide under the pads does not fit the "
                            f"{gs.opening:.3f} m opening (nowhere {span})")
        elif b.min() > lim + 1e-6:
            blockers.append(f"{pre}: however it is turned the tool reaches {b.min():.3f} m from its axis toward the "
                            f"palm ({lim_s}; nowhere {span})")
        else:
            jg = int(np.argmin(g))
            clear = b <= lim + 1e-6
            g_clear = float(np.min(g[clear]))
            blockers.append(f"{pre}: with the fingers across its {g[jg]:.3f} m thickness the tool reaches "
                            f"{b[jg]:.3f} m toward the palm ({lim_s}); turned to clear the palm, the section "
                            f"{g_clear:.3f} m wide under the pads does not fit the {gs.opening:.3f} m opening "
                            f"(nowhere {span})")
        if levers.max() < need - 1e-9:
            blockers.append(f"{pre}: also too short: {levers.max():.3f} m beyond a grasp, a side hold needs "
                            f"{need:.3f} m")
        return uses, blockers
    if not (fits & long_enough).any():
        why = (f" (the prototype's lever {proto.lever:.2f} m; with the tool across the gripper its wrist stands "
               f"beside the tool, not behind it)" if need > proto.lever + 1e-6 else "")
        blockers.append(f"{pre}: too short: {levers[fits].max():.3f} m from the contact to the farthest grasp "
                        f"point, a side hold needs {need:.3f} m{why}")
        return uses, blockers
    if not ok.any():
        k = int(np.argmin(np.where(fits & long_enough, across, np.inf)))
        if box:
            tn, tx = dims_at(ts[k])
            a, b = sorted((proto.width, proto.height))
            blockers.append(f"{pre}: too thick: {tn:.3f} × {tx:.3f} m across, the prototype allows at most "
                            f"{a:.3f} × {b:.3f} m")
        else:
            blockers.append(f"{pre}: too thick: {dims_at(ts[k])[0]:.3f} m at its thinnest ({across[k]:.3f} m "
                            f"across), the prototype allows at most {proto.width:.3f} m")
        return uses, blockers
    # contiguous runs of admissible stations: one use each
    runs, k = [], 0
    while k < len(ts):
        if ok[k]:
            j = k
            while j + 1 < len(ts) and ok[j + 1]:
                j += 1
            runs.append((k, j))
            k = j + 1
        else:
            k += 1
    for a, b in runs:
        t_a, t_b = float(ts[a]), float(ts[b])  # longest, shortest lever
        lever_l, lever_s = t_c - t_a, t_c - t_b
        grip = float(np.min(grips[b][fit[b]]))
        acr = float(max(across[a:b + 1]))
        p_l, p_s = c + t_a * ax, c + t_b * ax
        # the width checked above: both box dimensions, or the thinnest extent (a flat tool passes edge-on)
        fit_r = f"{acr:.3f} m across"
        if check_w and box:
            tn, tx = (max(dims_at(ts[j])[i] for j in range(a, b + 1)) for i in (0, 1))
            fit_r = f"{tn:.3f} × {tx:.3f} m across ≤ {min(proto.width, proto.height):.3f} × " \
                    f"{max(proto.width, proto.height):.3f} m"
        elif check_w:
            thin = max(dims_at(ts[j])[0] for j in range(a, b + 1))
            fit_r = f"{thin:.3f} m at its thinnest ({acr:.3f} m across) ≤ {proto.width:.3f} m"
        line_r = (f"usable: {label} forward, side grasp {t_a - t_rear:.3f}–{t_b - t_rear:.3f} m from the "
                  f"{rear_name} end, lever {lever_l:.3f}–{lever_s:.3f} m ≥ {need:.3f} m, {fit_r}, "
                  f"grip {grip * 1000:.0f} mm")
        uses.append(Use(kind, int(sign), region, tuple(float(x) for x in pt), tuple(float(x) for x in push),
                        tuple(float(x) for x in ax), (tuple(float(x) for x in p_l), tuple(float(x) for x in p_s)),
                        (float(lever_l), float(lever_s)), acr, grip, (line_r,), "side", float(need)))
    return uses, blockers


def judge(descriptor: ToolDescriptor, proto: Prototype, *, rigid: bool | None, mesh=None,
          gripper: GripperSpec | None = None, holds: Sequence[str] = ("end-on", "side"),
          lever_margin: float = 0.02) -> Verdict:
    """Boolean checks of a tool against the prototype (§5.1.2), from geometry and the given `rigid` only.

    For every region of the prototype's contact kind (flat ends for "flat-end", sharp ends for "sharp-end",
    hooks for "hook"), with that region forward, two holds are checked (`holds`):

    * **end-on** (axis along the gripper's +x): the grasp point lies on the axis within `behind_max` (0.025 m) of
      the rear end (the palm); the lever, grasp -> contact along the axis, must be at least ``proto.lever`` (tip
      offset + Δl); under the finger pads the section's thinnest extent must fit the opening.
    * **side** (axis along the gripper's +z, the power grasp of a stick): the grasp point anywhere on the axis
      where (a) the slab under the pads (``pad_height`` along the axis) fits the opening along the finger axis,
      centred on the axis, (b) within the palm's height (± height/2 + palm_margin along the axis) the tool
      reaches at most ``behind_max`` toward the palm from its axis — ``side_reach_max`` when the axis sits up to
      ``side_depth`` toward the fingertips — for one roll about the axis that also satisfies (a), and (c) the
      lever is at least ``proto.side_need`` (>= proto.lever: the wrist stands beside a side-held tool, see
      `prototype`). Checked at stations every 5 mm along the axis; each contiguous run of admissible stations
      is one side Use, its grasp_segment from the longest to the shortest lever.

    For both, between the fingertips (grasp + tip offset) and the contact (a hook: its inner face) the tool's
    diameter about the axis must be at most the prototype's width (a box link: thinnest ≤ the smaller of
    width/height, widest ≤ the larger).

    Order of the uses: first those whose longest lever clears their hold's need by `lever_margin`, then by the
    lever they would be held at — need + margin, clamped to the use's levers — shortest first: a compact hold is
    easier to wield (less tool to swing past obstacles, less moment on the wrist) and leaves the arm room at
    the end of a pull, where the hand comes back toward the body; then end-on before side (the hold Algorithm 1
    measured), then the deeper hook (the one reaching furthest beyond the shaft holds a body best), then the
    +axis end first.

    `mesh` (the tool frame's mesh the descriptor came from) makes sections, the hook's inner face and the
    diameters exact; without it the shaft's thickness stands for the grip, the envelope for the diameter, the
    shaft (width × thickness) for every side-grasp section and the hook part's centre for its contact.
    rigid=None: not checked (noted in the reasons).
    """
    gs = gripper or proto.gripper
    reasons: list[str] = []
    blockers: list[str] = []
    if rigid is False:
        blockers.append("not rigid: the prototype is rigid")
    elif rigid is None:
        reasons.append("rigidity not given: not checked")
    d = np.asarray(descriptor.axis, float)
    d /= np.linalg.norm(d)
    geo = _geometry(mesh, d) if mesh is not None else None
    if geo is not None:
        s_hi, s_lo = geo.hi, geo.lo
    else:
        s_hi = float(np.asarray(descriptor.ends[0].tip) @ d)
        s_lo = float(np.asarray(descriptor.ends[1].tip) @ d)
    need = proto.lever
    check_w = proto.directions[1] < 0

    cands = []  # (sign, region, contact point, push direction, kind-specific note)
    depth_of: dict[int, float] = {}  # a hook region (by id) -> how far it reaches beyond the shaft
    kind = proto.contact
    if kind in ("flat-end", "sharp-end"):
        attr = "flat" if kind == "flat-end" else "sharp"
        for e in descriptor.ends:
            if getattr(e, attr):
                cands.append((e.sign, e.region, np.asarray(e.region.centre, float),
                              np.asarray(e.region.direction, float), f"{attr} end at {'+' if e.sign > 0 else '-'}axis"))
        if not cands:
            blockers.append(f"no {attr} end: " + "; ".join(e.reason for e in descriptor.ends))
    elif kind == "hook":
        for h in descriptor.hooks:
            sd = h.sign * d
            u = np.asarray(h.region.direction, float)
            pt = np.asarray(h.region.centre, float)
            if geo is not None:
                c_rear = geo.axis_point()
                # the shaft's surface along u, a quarter of the length from the end opposite the hook (the middle
                # may already be inside a wide hook part, such as a skillet's pan)
                rear_q = s_lo + 0.25 * (s_hi - s_lo) if h.sign > 0 else s_hi - 0.25 * (s_hi - s_lo)
                mid = geo.section(rear_q)
                shaft_u = float(np.max(geo.lateral(mid, c_rear) @ u)) if len(mid) else 0.0
                lat = geo.lateral(geo.V, c_rear) @ u
                off = shaft_u + 0.5 * h.reach
                sel = geo.V[lat >= off]
                if len(sel):
                    # the hook's face toward the grasp: the least axial coordinate of the surface beyond `off`,
                    # over its vertices and the points where its edges cross lat = off (a slanted flat face,
                    # such as a claw yawed back from its neck, has no vertex there: its corners alone put the
                    # contact up to its slant too far out, and the face itself into the body)
                    E = np.asarray(geo.mesh.edges_unique, dtype=int)
                    la, lb = lat[E[:, 0]], lat[E[:, 1]]
                    cross = (np.minimum(la, lb) < off) & (np.maximum(la, lb) > off)
                    t_ = (off - la[cross]) / (lb[cross] - la[cross])
                    P0, P1 = geo.V[E[cross, 0]], geo.V[E[cross, 1]]
                    cut = P0 + t_[:, None] * (P1 - P0)
                    s_in = float(np.min(np.concatenate([sel @ sd, cut @ sd])))  # the hook's face toward the grasp
                    base = c_rear + (s_in - float(c_rear @ sd)) * sd
                    pt = base + off * u
            depth_of[id(h.region)] = float(h.reach)
            cands.append((h.sign, h.region, pt, -sd, f"hook at {'+' if h.sign > 0 else '-'}axis "
                                                   f"({h.reach * 1000:.0f} mm)"))
        if not cands:
            blockers.append("no hook")
    else:
        blockers.append(f"unknown contact kind {kind!r}")

    uses: list[Use] = []
    need_s = proto.side_need
    for sign, region, pt, push, label in cands:
        if "side" in holds:
            su, sb = _side_uses(geo, descriptor, sign, region, pt, push, label, kind, need_s, proto, gs, check_w)
        else:
            su, sb = [], []
        if "end-on" not in holds:
            uses.extend(su)
            blockers.extend(sb)
            continue
        ax = sign * d  # grasp -> contact
        s_c = float(pt @ ax)  # contact along the use axis
        rear = (s_lo if sign > 0 else s_hi) * sign  # rear end along ax (its minimum)
        full = s_c - rear  # lever with the grasp point at the rear end
        why: list[str] = []
        if full < need - 1e-9:
            why.append(f"too short: {full:.2f} m beyond a grasp, the prototype needs {need:.2f} m "
                       f"(Δl {proto.needed:.2f} m + {proto.tip_offset:.3f} m fingertip offset)")
        b_hi = min(gs.behind_max, max(full - need, 0.0))  # grasp points: b in [0, b_hi] ahead of the rear end
        if geo is not None:
            line = geo.axis_point()
            # under the pads (x in [-pad_back, pad_front] about any grasp point of the segment), measured along
            # the section's thinnest direction, which the fingers close along
            reach_pads = min(b_hi + gs.pad_front, full)
            _, u_thin, _ = geo.widths(sign * (rear + reach_pads * 0.5), line)
            grip = max(geo.extent_along(sign * (rear + x), line, u_thin) for x in np.linspace(0.0, reach_pads, 6))
            ahead1 = s_c - (1e-3 if kind == "hook" else 0.0)  # a hook: up to its inner face
            ahead0 = min(rear + gs.tip_offset, ahead1)
            across = geo.radial_max(line, sign * ahead0, sign * ahead1)
            t_max, t_min = 0.0, 0.0
            for x in np.linspace(ahead0, ahead1, 8):
                tn, _, tx = geo.widths(sign * x, line)
                t_min, t_max = max(t_min, tn), max(t_max, tx)
            box_dims = (t_min, t_max)
            p_lo = line + (rear - float(line @ ax)) * ax
        else:
            grip = min(descriptor.width, descriptor.thickness) if descriptor.thickness > 0 else descriptor.width
            across = math.hypot(descriptor.width, descriptor.thickness) if kind == "hook" else descriptor.envelope
            box_dims = (descriptor.thickness, descriptor.envelope)
            rear_end = descriptor.ends[1] if sign > 0 else descriptor.ends[0]
            p_lo = np.asarray(rear_end.region.centre, float)
            note = "no mesh: the shaft's cross-section assumed under the fingers, the envelope for the diameter"
            if note not in reasons:
                reasons.append(note)
        if grip > gs.opening + 1e-9:
            why.append(f"too thick to grasp: {grip:.3f} m across under the fingers, the gripper opens "
                       f"{gs.opening:.2f} m")
        if grip <= 0.0:
            why.append("nothing to grasp at the rear end")
        if check_w:
            if proto.link == "box":
                a, b = sorted((proto.width, proto.height))
                if box_dims[0] > a + 1e-9 or box_dims[1] > b + 1e-9:
                    why.append(f"too thick: {box_dims[0]:.3f} × {box_dims[1]:.3f} m across, the prototype allows "
                               f"at most {a:.3f} × {b:.3f} m")
            elif box_dims[0] > proto.width + 1e-9:
                # the prototype's width is one dimension (thesis: the height is not altered): a flat tool may be
                # turned to pass edge-on, so its thinnest extent is what must fit; the reach checks with the tool
                # in the hand decide whether it fits the other way too
                why.append(f"too thick: {box_dims[0]:.3f} m at its thinnest ({across:.3f} m across), the prototype "
                           f"allows at most {proto.width:.3f} m")
        if why:
            blockers.extend(f"{label}: {w}" for w in why)
            uses.extend(su)
            blockers.extend(sb)
            continue
        p_long = p_lo
        p_short = p_lo + b_hi * ax
        rear_name = "-axis" if sign > 0 else "+axis"
        # the width checked above: both box dimensions, or the thinnest extent (a flat tool passes edge-on)
        fit_r = f"{across:.3f} m across"
        if check_w and proto.link == "box":
            fit_r = f"{box_dims[0]:.3f} × {box_dims[1]:.3f} m across ≤ {min(proto.width, proto.height):.3f} × " \
                    f"{max(proto.width, proto.height):.3f} m"
        elif check_w:
            fit_r = f"{box_dims[0]:.3f} m at its thinnest ({across:.3f} m across) ≤ {proto.width:.3f} m"
        line_r = (f"usable: {label} forward, grasp {0:.0f}–{b_hi * 1000:.0f} mm from the {rear_name} end, "
                  f"lever {full:.3f}–{full - b_hi:.3f} m ≥ {need:.3f} m, {fit_r}, grip {grip * 1000:.0f} mm")
        seg = (tuple(float(x) for x in p_long), tuple(float(x) for x in p_short))
        uses.append(Use(kind, int(sign), region, tuple(float(x) for x in pt), tuple(float(x) for x in push),
                        tuple(float(x) for x in ax), seg, (float(full), float(full - b_hi)), float(across),
                        float(grip), (line_r,), "end-on", float(need)))
        uses.extend(su)
        blockers.extend(sb)

    def order(u: Use):
        held = min(max(u.need + lever_margin, u.levers[1]), u.levers[0])
        return (0 if u.levers[0] >= u.need + lever_margin - 1e-9 else 1, round(held, 6),
                0 if u.hold == "end-on" else 1, -round(depth_of.get(id(u.region), 0.0), 3), -u.sign,
                -round(u.levers[0], 6))

    uses.sort(key=order)
    rigid_ok = rigid is not False
    accepted = bool(uses) and rigid_ok
    for u in uses:
        reasons.extend(u.reasons)
    if not rigid_ok:
        reasons.insert(0, "rejected: not rigid: the prototype is rigid")
        reasons.extend(b for b in blockers if not b.startswith("not rigid"))
    elif accepted:
        n_side = sum(u.hold == "side" for u in uses)
        reasons.insert(0, f"accepted: {len(uses)} way(s) to hold it for a {kind} contact "
                          f"({len(uses) - n_side} end-on, {n_side} side)")
        reasons.extend(f"(not usable) {b}" for b in blockers)
    else:
        first = blockers[0] if blockers else "no usable region"
        reasons.insert(0, f"rejected: {first}")
        reasons.extend(blockers[1:])
    return Verdict(accepted, tuple(reasons), uses if accepted else [])


# ==================================================================================================== grasps
@dataclass(frozen=True)
class Grasp:
    use: Use
    T_tool_in_gripper: np.ndarray  # the tool frame in gripper_link coordinates (T_world_tool = T_world_gl @ this)
    grasp_point: tuple[float, float, float]  # tool frame, on the axis; at gripper_link's origin (+ depth along x)
    lever: float  # grasp point -> contact point along the tool axis
    roll: float  # finger axis about the tool axis, from the thinnest direction of the section (rad)
    grip: float  # the tool's extent along the finger axis under the pads
    pick: np.ndarray  # gripper_link world pose that holds the tool lying at tool_pose
    pre_pick: np.ndarray | None  # the approach start (0.10 m away), None when no approach is feasible
    # "above" (descend along world -z), "axial" (end-on: slide along the tool axis) or "lateral" (side: move
    # along the gripper's x, across the tool's axis, from the side); "" unknown
    approach: str
    q: np.ndarray | None = None  # collision-free IK at `pick` (robot given)
    q_pre: np.ndarray | None = None  # at `pre_pick`
    reason: str = ""
    tip_in_gripper: np.ndarray | None = None  # the use's contact frame in gripper_link coordinates (tip_frame)
    hold: str = "end-on"  # the use's hold: "end-on" (tool axis along gripper +x) or "side" (along gripper +z)
    depth: float = 0.0  # side: the grasp point (on the tool axis) sits at gripper_link + depth along its +x

    @property
    def reachable(self) -> bool:
        return self.q is not None and self.q_pre is not None

    @property
    def T_gripper_in_tool(self) -> np.ndarray:
        return np.linalg.inv(self.T_tool_in_gripper)


def _frame(o: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    x = x / np.linalg.norm(x)
    y = y - (y @ x) * x
    y /= np.linalg.norm(y)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, _cross(x, y), o
    return T


def grasp_poses(descriptor: ToolDescriptor, mesh, use: Use, tool_pose: np.ndarray, *, n: int = 12,
                rolls: int = 8, offsets: int = 3, robot: RobotModel | None = None,
                gripper: GripperSpec | None = None, approach_distance: float = 0.10, starts: int = 6,
                exclude: Iterable[str] = (), seed: int = 0, stats: Stats | None = None,
                lever_margin: float = 0.02) -> list[Grasp]:
    """Grasps for `use` of the tool whose mesh (tool frame) lies at the world pose `tool_pose`, for the use's hold.

    End-on (use.hold "end-on"): `offsets` grasp points over the use's grasp segment × `rolls` finger axes about
    the tool axis (those where the tool's extent along the finger axis under the pads fits the opening). Each gives
    T_tool_in_gripper (gripper_link: origin at the grasp point, x along use.axis toward the contact end, y the
    finger axis) and the pick pose ``tool_pose @ inv(T_tool_in_gripper)``. Approaches: "above" (pre-pick 0.10 m
    higher; fingers must close horizontally) and "axial" (pre-pick 0.10 m back along the tool axis). Order:
    reachable first, then the longest lever, then the finger axis nearest the thinnest direction, then "above"
    before "axial".

    Side (use.hold "side"): `offsets` grasp points from the lever ``use.need + lever_margin`` (clamped to the
    use's levers) to the longest lever × `rolls` approach axes about the tool axis, the first pointing down in
    the world (the natural pick of a lying tool: from above, the fingers closing horizontally across it); those
    where the section under the pads fits the opening and the tool clears the palm. gripper_link: z along
    use.axis, x the approach axis, y = z × x the finger axis; the grasp point (on the tool axis) at
    gripper_link + depth·x, depth from the least that clears the palm up to ``side_depth`` (0.025 m): with a
    robot, a pick pose in collision is tried again deeper (at 0.02 m, then 0.025 m) — a tool lying on a table
    with its axis less than 0.032 m above it (the pads' reach beyond gripper_link) is held toward the fingertips.
    Approaches: "above" (pre-pick 0.10 m higher, when the approach axis points within 60° of down and the
    finger axis is within 30° of horizontal) and "lateral" (pre-pick 0.10 m back along the gripper's x). Order:
    reachable first, then the lever nearest need + margin, then "above" before "lateral", the shallowest depth,
    the finger axis nearest the section's thinnest direction.

    With `robot`, each pick and pre-pick pose gets a collision-free IK (full pose; the robot's obstacles minus
    `exclude`, which must leave out the tool itself); only the endpoints of the approach are checked. At most
    `n` are returned.
    """
    if use.hold == "side":
        return _side_grasps(descriptor, mesh, use, tool_pose, n=n, rolls=rolls, offsets=offsets, robot=robot,
                            gripper=gripper, approach_distance=approach_distance, starts=starts, exclude=exclude,
                            seed=seed, stats=stats, lever_margin=lever_margin)
    gs = gripper or FETCH_GRIPPER
    tool_pose = np.asarray(tool_pose, float)
    ax = np.asarray(use.axis, float)
    geo = _geometry(mesh, np.asarray(descriptor.axis, float))
    p_long, p_short = (np.asarray(p, float) for p in use.grasp_segment)
    span = float(np.linalg.norm(p_short - p_long))
    bs = np.linspace(0.0, span, max(1, offsets)) if span > 1e-6 else np.array([0.0])
    sv = None
    if robot is not None:
        sv = _solver(robot, exclude, seed, stats)
    up = np.array([0.0, 0.0, 1.0])
    T_contact = _contact_frame(np.asarray(use.point, float), np.asarray(use.direction, float))
    out: list[tuple[tuple, Grasp]] = []
    sign = use.sign
    for b in bs:
        g = p_long + b * ax
        c = geo.axis_point()
        g = c + (float(g @ ax) - float(c @ ax)) * ax  # on the tool's axis line
        # section under the pads: from the rear end (or grasp - pad_back) to grasp + pad_front
        pad = [float(g @ ax) + x for x in np.linspace(-min(gs.pad_back, b), gs.pad_front, 5)]
        _, u_thin, _ = geo.widths(float(np.mean(pad)) * sign, c)
        lever = float(np.asarray(use.point) @ ax - g @ ax)
        for k in range(max(1, rolls)):
            phi = 2 * math.pi * k / max(1, rolls)
            y = math.cos(phi) * u_thin + math.sin(phi) * _cross(ax, u_thin)
            grip = max(geo.extent_along(s * sign, c, y) for s in pad)
            if grip > gs.opening or grip <= 0:
                continue
            T_gt = _frame(g, ax, y)  # gripper_link in tool frame
            T_tg = np.linalg.inv(T_gt)
            pick = tool_pose @ T_gt
            yw = pick[:3, 1]
            approaches = []
            if abs(yw @ up) < 0.5:
                pre = pick.copy()
                pre[:3, 3] += approach_distance * up
                approaches.append(("above", pre))
            approaches.append(("axial", pick @ _tx(-approach_distance)))
            dev = min(abs(math.remainder(phi, math.pi)), math.pi)
            q = q_pre = None
            chosen, pre_pose, reason = "", None, ""
            if sv is not None:
                q, err, pairs, _ = sv.free_ik(pick, sv.seeds(None, 1, starts), screen=True)
                if q is None:
                    reason = (f"pick pose in collision ({', '.join(pairs[:3])})" if pairs
                              else f"pick pose out of reach (by {err:.3f} m)")
                else:
                    chosen, pre_pose, q_pre, reason = _approach(sv, q, approaches)
            else:
                chosen, pre_pose = approaches[0]
            grasp = Grasp(use, T_tg, tuple(float(v) for v in g), lever, float(phi), float(grip), pick, pre_pose,
                          chosen, q, q_pre, reason, T_tg @ T_contact)
            rank = (0 if (sv is None or grasp.reachable) else 1, -round(lever, 6), round(dev, 6),
                    0 if chosen == "above" else 1)
            out.append((rank, grasp))
    out.sort(key=lambda t: t[0])
    return [g for _, g in out[:n]]


class _Fingers:
    """The finger pads at a given opening, checked against the robot's obstacles (the robot model's fingers are
    fixed closed at ±0.015 m: a side grasp's pads stand further out, at ±(grip/2 + pad thickness), and open to
    ±(opening/2 + pad thickness) for the approach)."""

    def __init__(self, robot: RobotModel, exclude: Iterable[str], gs: GripperSpec) -> None:
        ex = set(exclude)
        self.items = [(nm, sh, _tf(np.asarray(T, float))) for nm, sh, T in _robot_obstacles(robot) if nm not in ex]
        self.gs = gs
        self.pad = coal.Box(float(gs.pad_back + gs.pad_front), float(gs.pad_thickness), float(gs.pad_height))
        self.req = coal.CollisionRequest()
        self.res = coal.CollisionResult()

    def hits(self, pose: np.ndarray, half_gap: float) -> list[str]:
        gs, out = self.gs, []
        for side in (1.0, -1.0):
            M = np.eye(4)
            M[0, 3] = (gs.pad_front - gs.pad_back) / 2
            M[1, 3] = side * (half_gap + gs.pad_thickness / 2)
            tf = _tf(pose @ M)
            for nm, sh, tfo in self.items:
                self.res.clear()
                if coal.collide(self.pad, tf, sh, tfo, self.req, self.res) and nm not in out:
                    out.append(nm)
        return out


def _side_grasps(descriptor: ToolDescriptor, mesh, use: Use, tool_pose: np.ndarray, *, n: int, rolls: int,
                 offsets: int, robot: RobotModel | None, gripper: GripperSpec | None, approach_distance: float,
                 starts: int, exclude: Iterable[str], seed: int, stats: Stats | None,
                 lever_margin: float) -> list[Grasp]:
    """Side grasps (see `grasp_poses`)."""
    gs = gripper or FETCH_GRIPPER
    tool_pose = np.asarray(tool_pose, float)
    ax = np.asarray(use.axis, float)
    ax = ax / np.linalg.norm(ax)
    sign = use.sign
    d = np.asarray(descriptor.axis, float)
    geo = _geometry(mesh, d) if mesh is not None else None
    p_long = np.asarray(use.grasp_segment[0], float)
    c = geo.axis_point() if geo is not None else p_long - float(p_long @ ax) * ax
    t_c = float(np.asarray(use.point, float) @ ax)
    l_long, l_short = use.levers
    need = use.need if use.need > 0 else l_short
    pref = min(max(need + lever_margin, l_short), l_long)
    levers = np.linspace(pref, l_long, max(1, offsets)) if l_long - pref > 1e-6 else np.array([pref])
    ph, hh, bm, dmax = gs.pad_height / 2, gs.height / 2 + gs.palm_margin, gs.behind_max, gs.side_depth
    up = np.array([0.0, 0.0, 1.0])
    down_t = tool_pose[:3, :3].T @ -up  # world down in the tool frame
    x0 = down_t - float(down_t @ ax) * ax
    if np.linalg.norm(x0) < 0.1:  # the tool stands upright: start from any direction across it
        x0 = _cross(ax, [1.0, 0, 0] if abs(ax[0]) < 0.9 else [0, 1.0, 0])
    x0 = x0 / np.linalg.norm(x0)
    x1 = _cross(ax, x0)
    sv = _solver(robot, exclude, seed, stats) if robot is not None else None
    fingers = _Fingers(robot, exclude, gs) if robot is not None else None
    T_contact = _contact_frame(np.asarray(use.point, float), np.asarray(use.direction, float))
    out: list[tuple[tuple, Grasp]] = []
    for L in levers:
        t = t_c - float(L)
        g = c + t * ax
        if geo is not None:
            P = geo.lateral(geo.slab(sign * (t - ph), sign * (t + ph)), c)
            Q = geo.lateral(geo.slab(sign * (t - hh), sign * (t + hh)), c)
            _, u_thin, _ = geo.widths(sign * t, c)
        else:  # no mesh: the shaft's section taken as a square of its width (the descriptor gives no directions)
            w = descriptor.width / 2
            e1 = _cross(ax, [1.0, 0, 0] if abs(ax[0]) < 0.9 else [0, 1.0, 0])
            e1 /= np.linalg.norm(e1)
            e2 = _cross(ax, e1)
            P = Q = np.array([a * e1 + b * e2 for a in (-w, w) for b in (-w, w)])
            u_thin = e1
        u_perp = _cross(ax, u_thin)
        for k in range(max(1, rolls)):
            th = 2 * math.pi * k / max(1, rolls)
            x = math.cos(th) * x0 + math.sin(th) * x1
            y = _cross(ax, x)  # y = z × x with z = ax
            grip = float(2 * np.max(np.abs(P @ y))) if len(P) else 0.0
            back = float(np.max(-(Q @ x))) if len(Q) else 0.0
            d_min = max(0.0, back - bm)
            if grip > gs.opening + 1e-6 or grip <= 0.0 or d_min > dmax + 1e-6:
                continue
            phi = math.atan2(float(y @ u_perp), float(y @ u_thin))
            dev = min(abs(math.remainder(phi, math.pi)), math.pi)
            depths = [d_min] + [dd for dd in (0.02, dmax) if dd > d_min + 1e-6]
            for depth in depths:
                T_gt = _frame(g - depth * x, x, y)  # gripper_link in the tool frame (z = ax)
                T_tg = np.linalg.inv(T_gt)
                pick = tool_pose @ T_gt
                xw, yw = pick[:3, 0], pick[:3, 1]
                approaches = []
                if -(xw @ up) > 0.5 and abs(yw @ up) < 0.5:
                    pre = pick.copy()
                    pre[:3, 3] += approach_distance * up
                    approaches.append(("above", pre))
                approaches.append(("lateral", pick @ _tx(-approach_distance)))
                q = q_pre = None
                chosen, pre_pose, reason, pairs = "", None, "", []
                if sv is None:
                    chosen, pre_pose = approaches[0]
                    break
                hit = fingers.hits(pick, grip / 2) or fingers.hits(pick, gs.opening / 2)
                if hit:  # closed on the tool, or open just before closing
                    reason = f"finger pads in collision at the pick ({', '.join(hit[:3])})"
                    continue  # deeper toward the fingertips may clear it (a tool lying on a table)
                approaches = [(nm, pre) for nm, pre in approaches if not fingers.hits(pre, gs.opening / 2)]
                if not approaches:
                    reason = "finger pads in collision at every pre-pick pose"
                    break
                q, err, pairs, _ = sv.free_ik(pick, sv.seeds(None, 1, starts), screen=True)
                if q is None:
                    reason = (f"pick pose in collision ({', '.join(pairs[:3])})" if pairs
                              else f"pick pose out of reach (by {err:.3f} m)")
                    if pairs:
                        continue  # deeper toward the fingertips may clear it (a tool lying on a table)
                    break
                chosen, pre_pose, q_pre, reason = _approach(sv, q, approaches)
                break
            grasp = Grasp(use, T_tg, tuple(float(v) for v in g), float(L), float(phi), grip, pick, pre_pose, chosen,
                          q, q_pre, reason, T_tg @ T_contact, "side", float(depth))
            rank = (0 if (sv is None or grasp.reachable) else 1, round(abs(float(L) - pref), 6),
                    0 if chosen == "above" else 1, round(depth, 6), round(dev, 6), k)
            out.append((rank, grasp))
    out.sort(key=lambda r: r[0])
    return [g for _, g in out[:n]]


def _approach(sv: "_Solver", q: np.ndarray, approaches):
    """The first approach (name, pre-pick pose) with a collision-free IK near q: (name, pose, q_pre, reason);
    ("", None, None, why) when none has one."""
    reason = ""
    for name, pre in approaches:
        qp, _, pp, _ = sv.free_ik(pre, [q] + sv.seeds(None, 0, 2), screen=True)
        if qp is not None:
            return name, pre, qp, ""
        reason = f"no collision-free approach ({', '.join(pp[:3]) or 'out of reach'})"
    return "", None, None, reason


def _contact_frame(p: np.ndarray, x: np.ndarray) -> np.ndarray:
    """A frame at p with x along `x` (y, z: any fixed completion; rotation about x is free)."""
    ref = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    return _frame(p, x, _cross(ref, x))


def tip_frame(grasp: Grasp, contact: Use | Region | None = None) -> np.ndarray:
    """The contact-point frame in gripper_link coordinates (x = the direction the contact pushes). IK for
    "contact point at engage target T" is IK of gripper_link to ``T @ inv(tip_frame(grasp))``.

    contact: the Use (default: the grasp's) or a descriptor Region; a Region's direction is its push direction
    when it lies along the tool axis (an end face), else (a hook) the push is back along the axis."""
    if contact is None and grasp.tip_in_gripper is not None:
        return grasp.tip_in_gripper.copy()
    use = grasp.use
    if contact is None or isinstance(contact, Use):
        u = contact or use
        p, x = np.asarray(u.point, float), np.asarray(u.direction, float)
    else:
        p = np.asarray(contact.centre, float)
        dirn = np.asarray(contact.direction, float)
        ax = np.asarray(use.axis, float)
        x = dirn if abs(dirn @ ax) > 0.7 else -ax
    return grasp.T_tool_in_gripper @ _contact_frame(p, x)


def bare_tip(robot: RobotModel, tip_frame: str = "gripper_tip_link") -> np.ndarray:
    """The bare gripper's tip frame in gripper_link coordinates (x = its approach/push direction)."""
    return _tx(gripper_spec(robot, tip_frame).tip_offset)
