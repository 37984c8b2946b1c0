"""Seeded, collision-aware inverse kinematics of the end-effector frame: `Solver`, the IK the Augment operator's
geometry (prototype, grasps) and the geometric backend's reach checks use, each solve one run of the kernel
`kinematics.dls.dls` with this solver's rules (rotation weight 3, the bounded joints clipped, a stall stops it).

    solver(robot, exclude, seed)                     -> Solver    cached per robot geometry, reseeded
    Solver.solve(goal, q, mode)                      -> (q, position error, rotation error)   best effort
    Solver.free_ik(G, seeds, rolls)                  -> (q | None, error, colliding pairs, roll)
    Solver.collides(q) / colliding(q)                   the arm against the scene (excluded obstacles left out)

The solvers are cached per RobotModel (keyed by its geometry names and collision pairs): not thread-safe.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from typing import TYPE_CHECKING, Iterable, Sequence

import numpy as np
import pinocchio as pin

from . import broadphase
from .collisions import PairScreen, SharedCollisions
from .dls import Memo
from .frames import rx, se3

if TYPE_CHECKING:
    from .robot import RobotModel


ROT_SCALE = 0.05  # m per rad: how an orientation residual counts in the thesis's pose error ||X' - X||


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


class Solver:
    """Damped least squares for gripper_link on a private data copy of `robot`, with joint limits, either on a
    full pose ('pose'), on position + approach axis ('axis': rotation about gripper x free) or on position + the
    gripper's z axis ('zaxis': a side hold, rotation about z free). Best effort: an unreachable goal returns the
    closest configuration found (stagnation stops it)."""

    def __init__(self, robot: RobotModel, exclude: Iterable[str] = (), seed: int = 0, w_rot: float = 3.0,
                 damping: float = 1e-2, stats: Stats | None = None, shared: "SharedCollisions | None" = None) -> None:
        self.robot = robot
        m = self.m = robot.model
        self.d = m.createData()
        self.fid = robot.ee_frame
        self.stats = stats if stats is not None else Stats()
        joints = [m.joints[j] for j in range(1, m.njoints)]
        self.memo = Memo()  # no run of dls twice (the model, data and frame are this solver's)
        self.seed, self.drawn = seed, 0  # random(): the robot's random starts of this seed, in turn
        self.w_rot, self.damping = w_rot, damping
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
        sh = shared if shared is not None else SharedCollisions(geom)
        self.geom, self.shared, self.gdata, self.names = geom, sh, sh.gdata, sh.names
        self.off = frozenset(g for n in ex for g in sh.ids.get(n, ()))
        hit = np.isin(sh.pair_ids, sorted(self.off)).any(axis=1) if self.off else np.zeros(len(sh.pair_ids), bool)
        self.pairs = np.flatnonzero(~hit).tolist()
        self._keep: np.ndarray | None = None  # pairs as a mask, for the screened checks
        self.all_pairs = len(self.pairs) == len(geom.collisionPairs)

    # -- configurations
    def random(self) -> np.ndarray:
        self.stats.integrations += 1
        self.drawn += 1
        return self.robot.random_start(self.seed, self.drawn - 1)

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
        """(q, position error, rotation error) of the best configuration reached from q: `dls` with this solver's
        rotation weight and damping, the bounded joints clipped to their limits, stopped by a stall; a run asked
        again answered from the memo."""
        st = self.stats
        st.ik_runs += 1
        r = self.memo.dls(self.m, self.d, self.fid, q, goal.translation, goal.rotation, mode=mode, w_rot=self.w_rot,
                          damping=self.damping, iters=iters, tol=tol, rot_tol=rot_tol, stall=True, limits="entries")
        st.iterations += r.iterations
        return r.q_best, r.pe_best, r.ang_best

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
        """The pairs of `pairs` that can collide at q, its placements just computed (PairScreen, compiled where
        built: broadphase)."""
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
        in a scene of many obstacles or where the broadphase is compiled, only over those whose boxes meet
        (PairScreen), which answers the same."""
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
            gap = min(self.wrist_gap(G @ rx(a)) for a in rolls)
            if gap > tol + rot_tol * self.wrist_off + 1e-6:
                self.stats.screened += 1
                return None, gap, [], 0.0
        goals = [(a, se3(G @ rx(a))) for a in rolls]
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


_MAX_SOLVERS = 32  # per robot geometry (one per excluded set: a scene of many tools asks for one per tool)


def solver(robot: RobotModel, exclude: Iterable[str] = (), seed: int = 0, stats: Stats | None = None) -> Solver:
    """A `Solver` for robot, reused while its geometry (names, collision pairs, and the robot's count of
    geometry changes: an attach and a detach leave the names as they were) is unchanged; reseeded."""
    ex = tuple(sorted(set(exclude)))
    gkey = (getattr(robot, "geometry_version", None), tuple(g.name for g in robot.geom.geometryObjects),
            len(robot.geom.collisionPairs))
    per = _SOLVERS.setdefault(robot, {})
    if per.get("key") != gkey:
        per.clear()
        per.update(key=gkey, shared=SharedCollisions(robot.geom), solvers={})
    solvers = per["solvers"]
    sv = solvers.pop(ex, None)
    if sv is None:
        sv = Solver(robot, ex, seed, shared=per["shared"])
    solvers[ex] = sv  # the most recently used last
    while len(solvers) > _MAX_SOLVERS:
        del solvers[next(iter(solvers))]
    sv.seed, sv.drawn = seed, 0
    sv.stats = stats if stats is not None else Stats()
    return sv
