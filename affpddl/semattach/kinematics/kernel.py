"""The damped-least-squares IK loop of an arm, compiled where it can be: one definition of its rules, two paths.

`dls` runs the loop from one start configuration to one goal.  Its rules (`IKOptions`: damping, tolerances,
iteration limit, stagnation exit, which iterate is answered, how joint limits are enforced) are defined here once;
the two paths follow them step for step:

- the compiled path (`_ik.c`, built by `pip install -e .` as the extension `affpddl.semattach._ik`) on a
  `Chain` packed once from the Pinocchio model: the joints' fixed placements, axes and limits;
- the Python path on Pinocchio itself (the reference): used when the extension is not built, when the model has a
  joint the chain cannot hold (anything but revolute, unbounded revolute and prismatic joints of one degree of
  freedom), when `damping` is 0, and everywhere when the environment variable AFFPDDL_NO_NATIVE is set (to 1 or
  anything but 0 or empty; read at import) or inside `with python_path():`, so that both paths are tested.

They agree to rounding (~1e-15 an iteration; the answers to 1e-9, the verdicts the same: tests/test_kernel.py).
Both are bounded by iterations, never by time: an answer does not depend on the machine's speed.

The loop, per iteration k = 0 .. max_iter-1, at configuration q:
  1. the tool frame's pose (R, p) and the error: e_pos = p_goal - p; the rotation error e_rot is R log3(Rᵀ R_goal)
     ('pose', 'position'), or, for 'axis' / 'zaxis', the rotation turning the frame's x (z) axis onto the goal's,
     its angle `ang` (rotation about that axis is free); ang = |e_rot| otherwise;
  2. f = |e_pos|² + (w_rot·ang)² ('position': |e_pos|²); the best f so far and its iterate are kept;
  3. converged when |e_pos| < tol and ('position' or ang < rot_tol): stop;
  4. stagnation (stall_window > 0): every stall_window iterations, stop when the best f is not below
     stall_ratio times the best f at the previous mark;
  5. the step: J the 6 x nv Jacobian of the frame (world-aligned at its origin), the free axis projected out of its
     angular rows ('axis', 'zaxis'), those rows and e_rot times w_rot ('position': the linear rows alone);
     dv = Jᵀ (J Jᵀ + damping·I)⁻¹ e; q = integrate(q, dv); then the joint limits: 'entries' clips the bounded
     joints' entries of q, 'angles' (only when one is beyond its limits) rebuilds q from its clipped angles.
The answer: the best iterate (keep_best) or the last one evaluated (the converged one when converged).
"""

from __future__ import annotations

import math
import os
import weakref
from contextlib import contextmanager
from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.linalg._umath_linalg import solve1 as _solve  # np.linalg.solve's kernel for one right-hand side

try:  # np.clip's ufunc, without its Python dispatch (the loop clips every iteration)
    from numpy._core.umath import clip as _clip
except ImportError:  # pragma: no cover - numpy < 2
    from numpy.core.umath import clip as _clip

try:
    from affpddl.semattach import _ik
except ImportError:  # not built: the Python path
    _ik = None

__all__ = ["IKOptions", "Answer", "Chain", "Memo", "chain", "dls", "native", "reach_options", "best_options",
           "python_path", "NO_NATIVE_ENV"]

NO_NATIVE_ENV = "AFFPDDL_NO_NATIVE"
MODES = {"pose": 0, "position": 1, "axis": 2, "zaxis": 3}


_use_native = os.environ.get(NO_NATIVE_ENV, "") in ("", "0")  # read once, at import


def native() -> bool:
    """Whether the compiled path is built and not turned off (AFFPDDL_NO_NATIVE at import, or `python_path`)."""
    return _use_native and _ik is not None


@contextmanager
def python_path(on: bool = True):
    """Inside the block, the Python path (on) or the compiled one where built (off), whatever the environment."""
    global _use_native
    saved, _use_native = _use_native, not on
    try:
        yield
    finally:
        _use_native = saved


@dataclass(frozen=True)
class IKOptions:
    """The rules of one DLS loop (see the module docstring for how each is applied)."""

    mode: str = "pose"  # 'pose', 'position', 'axis' (x axis + position), 'zaxis' (z axis + position)
    tol: float = 1e-4  # m, position error
    rot_tol: float = 1e-3  # rad
    max_iter: int = 100
    damping: float = 1e-2
    w_rot: float = 1.0  # m per rad in f and in the step's angular rows
    stall_window: int = 0  # iterations between stagnation checks; 0: no stagnation exit
    stall_ratio: float = 0.98  # the best f must fall below this fraction of its value at the last check
    keep_best: bool = False  # answer the best iterate (else the last one evaluated)
    clip: str = "angles"  # 'angles' or 'entries'

    def __post_init__(self) -> None:
        if self.mode not in MODES or self.clip not in ("angles", "entries"):
            raise ValueError(f"IKOptions: mode {self.mode!r}, clip {self.clip!r}")
        object.__setattr__(self, "_native_args", (  # _ik.dls's arguments after the goal
            MODES[self.mode], float(self.w_rot), float(self.damping), float(self.tol), float(self.rot_tol),
            int(self.max_iter), int(self.stall_window), float(self.stall_ratio), int(self.keep_best),
            int(self.clip == "angles")))


class Answer(NamedTuple):
    q: np.ndarray  # the answered iterate
    error: float  # its position error (m)
    angle: float  # its rotation error (rad; for 'axis'/'zaxis' the angle between the axes)
    iterations: int  # iterates evaluated
    converged: bool


class Chain:
    """A model's joints packed for the compiled path, for one tool frame; `packed` is None when it cannot be."""

    HEAD, STRIDE = 16, 22  # the layout of _ik.c
    KINDS = {"REVOLUTE": 0, "UNBOUNDED": 1, "PRISMATIC": 2}

    def __init__(self, model, frame_id: int) -> None:
        self.packed: np.ndarray | None = self._pack(model, frame_id)
        if self.packed is not None and not self._agrees(model, frame_id):
            self.packed = None  # pragma: no cover - a joint the packing read wrongly: the Python path instead

    @classmethod
    def _pack(cls, model, frame_id: int) -> np.ndarray | None:
        n = model.njoints - 1
        if not 1 <= n <= 32:
            return None
        frame = model.frames[frame_id]
        T = frame.placement
        head = [n, model.nq, model.nv, frame.parentJoint, *T.rotation.ravel(), *T.translation]
        rows = []
        q0 = pin.neutral(model)
        for jid in range(1, model.njoints):
            j = model.joints[jid]
            name = j.shortname()
            if j.nv != 1 or j.nq not in (1, 2):
                return None
            jd = j.createData()
            j.calc(jd, q0)
            S = np.asarray(jd.S, dtype=float).reshape(6)
            lin, ang = S[:3], S[3:]
            if name.startswith(("JointModelR", "JointModelRevolute")) and not lin.any():
                kind, axis = (cls.KINDS["UNBOUNDED"] if j.nq == 2 else cls.KINDS["REVOLUTE"]), ang
                if (j.nq == 2) != ("RUB" in name or "Unbounded" in name):
                    return None
            elif name.startswith(("JointModelP", "JointModelPrismatic")) and not ang.any() and j.nq == 1:
                kind, axis = cls.KINDS["PRISMATIC"], lin
            else:
                return None
            unit = [k for k in range(3) if axis[k] == 1.0 and not np.delete(axis, k).any()]
            aligned = unit[0] if unit and name[-1] in "XYZ" else -1
            P = model.jointPlacements[jid]
            lo, hi = (model.lowerPositionLimit[j.idx_q], model.upperPositionLimit[j.idx_q]) if j.nq == 1 \
                else (-math.inf, math.inf)
            rows.append([kind, model.parents[jid], j.idx_q, j.idx_v, aligned, *axis, *P.rotation.ravel(),
                         *P.translation, lo, hi])
        return np.ascontiguousarray(np.concatenate([head] + rows), dtype=float)

    def _agrees(self, model, frame_id: int, samples: int = 8) -> bool:
        """The packed chain's FK and Jacobian against Pinocchio's at a few configurations."""
        if _ik is None:
            return True
        data = model.createData()
        rng = np.random.default_rng(0)
        for _ in range(samples):
            q = pin.integrate(model, pin.neutral(model), rng.uniform(-math.pi, math.pi, model.nv))
            J = pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL_WORLD_ALIGNED)
            T = data.oMf[frame_id].homogeneous
            if not (np.allclose(self.fk(q), T, atol=1e-9, rtol=0)
                    and np.allclose(self.jacobian(q), J, atol=1e-9, rtol=0)):
                return False
        return True

    def fk(self, q: np.ndarray) -> np.ndarray:
        out = np.empty(16)
        _ik.fk(self.packed, np.ascontiguousarray(q, dtype=float), out)
        return out.reshape(4, 4)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        nv = int(self.packed[2])
        out = np.empty(6 * nv)
        _ik.jacobian(self.packed, np.ascontiguousarray(q, dtype=float), out)
        return out.reshape(6, nv)


# The stagnation exit of the reach loop (RobotModel.ik): every REACH_STALL iterations, stop when the best
# f = |e_pos|² + |e_rot|² fell by less than 1 - REACH_STALL_RATIO since the last check (0: no exit).
REACH_STALL = 10
REACH_STALL_RATIO = 0.98


def reach_options(position_only: bool, tol: float, rot_tol: float, max_iter: int, damping: float,
                  stall: bool = True) -> IKOptions:
    """RobotModel.ik's loop: the last iterate answered (the converged one), limits by clipped angles, the
    stagnation exit of REACH_STALL (none when not `stall`)."""
    return _reach_options(position_only, tol, rot_tol, max_iter, damping, REACH_STALL if stall else 0)


@lru_cache(maxsize=256)
def _reach_options(position_only: bool, tol: float, rot_tol: float, max_iter: int, damping: float,
                   stall: int) -> IKOptions:
    return IKOptions("position" if position_only else "pose", tol, rot_tol, max_iter, damping,
                     stall_window=stall, stall_ratio=REACH_STALL_RATIO, keep_best=False, clip="angles")


@lru_cache(maxsize=256)
def best_options(mode: str, max_iter: int, tol: float, rot_tol: float, damping: float, w_rot: float) -> IKOptions:
    """The Augment solver's loop (augment._Solver.solve): the best iterate answered, the bounded entries clipped,
    stagnation (< 2 % progress in 10 iterations) ends it."""
    return IKOptions(mode, tol, rot_tol, max_iter, damping, w_rot, stall_window=10, stall_ratio=0.98,
                     keep_best=True, clip="entries")


_CHAINS: "weakref.WeakKeyDictionary[object, dict[int, Chain]]" = weakref.WeakKeyDictionary()


_LAST: list = [None, -1, None]  # (model, frame id, Chain) of the last lookup: most calls are for the same arm


def chain(model, frame_id: int) -> Chain:
    """The packed chain of a Pinocchio model for a tool frame (computed once per model and frame)."""
    if _LAST[0] is model and _LAST[1] == frame_id:
        return _LAST[2]
    per = _CHAINS.setdefault(model, {})
    if frame_id not in per:
        per[frame_id] = Chain(model, frame_id)
    _LAST[:] = [model, frame_id, per[frame_id]]
    return per[frame_id]


class _Limits:
    """The bounded joints of a model (one configuration entry each) and their limits, for the Python path."""

    def __init__(self, model) -> None:
        joints = [model.joints[i] for i in range(1, model.njoints)]
        self.bidx = np.array([j.idx_q for j in joints if j.nq == 1], dtype=int)
        self.bounded_v = np.array([j.nq == 1 for j in joints])
        self.lo = model.lowerPositionLimit[self.bidx].copy()
        self.hi = model.upperPositionLimit[self.bidx].copy()
        self.neutral = pin.neutral(model)


_LIMITS: "weakref.WeakKeyDictionary[object, _Limits]" = weakref.WeakKeyDictionary()


def dls(model, data, frame_id: int, q: np.ndarray, goal: pin.SE3, opts: IKOptions) -> Answer:
    """The DLS loop (module docstring) from q to goal for the model's frame `frame_id`; `data` is the Pinocchio data
    the Python path works on (the compiled path leaves it alone).  q is not modified."""
    if _ik is not None and opts.damping > 0 and native():
        ch = chain(model, frame_id)
        if ch.packed is not None:
            qn = np.array(q, dtype=float)
            it, pe, ang, ok = _ik.dls(ch.packed, qn, goal.homogeneous, *opts._native_args)
            return Answer(qn, pe, ang, it, ok == 1)
    return _python_dls(model, data, frame_id, q, goal, opts)


class Memo:
    """The answers of `dls` for one model, data and frame, by goal, start and options: a solve asked again (the
    Augment prototype asks up to a fifth of its solves twice) is answered from here, with a copy of its q.
    Holds at most `limit` answers (then starts over)."""

    def __init__(self, limit: int = 20000) -> None:
        self.limit = limit
        self.answers: dict = {}
        self.hits = 0

    def dls(self, model, data, frame_id: int, q: np.ndarray, goal: pin.SE3, opts: IKOptions) -> Answer:
        key = (goal.homogeneous.tobytes(), np.asarray(q, dtype=float).tobytes(), opts, native())
        ans = self.answers.get(key)
        if ans is None:
            if len(self.answers) >= self.limit:
                self.answers.clear()
            ans = dls(model, data, frame_id, q, goal, opts)
            self.answers[key] = ans = Answer(np.array(ans.q, dtype=float), ans.error, ans.angle, ans.iterations,
                                             ans.converged)
        else:
            self.hits += 1
        return Answer(ans.q.copy(), ans.error, ans.angle, ans.iterations, ans.converged)


def _python_dls(model, data, fid: int, q: np.ndarray, goal: pin.SE3, o: IKOptions) -> Answer:
    """The reference path, on Pinocchio.  Where the loops it replaces differed in how they computed the same
    quantity, each variant keeps its calls (keep_best: joint Jacobians, then the frame's; otherwise
    computeFrameJacobian and |e_rot| by a dot product), so that its answers are theirs to the bit."""
    lim = _LIMITS.get(model)
    if lim is None:
        lim = _LIMITS[model] = _Limits(model)
    p_goal, R_goal = goal.translation, goal.rotation
    col = 2 if o.mode == "zaxis" else 0  # the constrained axis of the frame
    perp = 0 if col == 2 else 2
    g0, g1, g2 = (float(x) for x in R_goal[:, col])
    axis, position = o.mode in ("axis", "zaxis"), o.mode == "position"
    w, tol, rot_tol = o.w_rot, o.tol, o.rot_tol
    D = o.damping * np.eye(3 if position else 6)
    positive = o.damping > 0
    bidx, blo, bhi, by_angles = lim.bidx, lim.lo, lim.hi, o.clip == "angles"
    best_f, best = math.inf, (q, math.inf, math.inf)
    mark_f, mark_it = math.inf, 0
    e = np.empty(6)
    pe = ang = math.inf
    frame_jacobian, joint_jacobians, update_frame, get_jacobian = pin.computeFrameJacobian, \
        pin.computeJointJacobians, pin.updateFramePlacement, pin.getFrameJacobian
    LWA, log3, integrate, oMf, sqrt = pin.LOCAL_WORLD_ALIGNED, pin.log3, pin.integrate, data.oMf, math.sqrt
    iterations, converged = 0, False
    for it in range(o.max_iter):
        iterations += 1
        if o.keep_best:
            joint_jacobians(model, data, q)
            M = update_frame(model, data, fid)
        else:
            J = frame_jacobian(model, data, q, fid, LWA)
            M = oMf[fid]
        R = M.rotation
        ep = p_goal - M.translation
        if axis:
            a0, a1, a2 = R[0, col], R[1, col], R[2, col]
            c0, c1, c2 = a1 * g2 - a2 * g1, a2 * g0 - a0 * g2, a0 * g1 - a1 * g0  # a x a_goal
            sn = sqrt(c0 * c0 + c1 * c1 + c2 * c2)
            ang = math.atan2(sn, a0 * g0 + a1 * g1 + a2 * g2)
            if sn > 1e-12:
                k_ = ang / sn
                e[3], e[4], e[5] = c0 * k_, c1 * k_, c2 * k_
            else:  # aligned (nothing to do) or opposite (turn about a perpendicular axis)
                e[3:] = 0.0 if ang < 1.0 else R[:, perp] * ang
        elif o.keep_best:
            e[3:] = R @ log3(R.T @ R_goal)
            ang = sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5])
        else:
            e_rot = R @ log3(R.T @ R_goal)
            ang = sqrt(e_rot.dot(e_rot))
            e[3:] = e_rot
        e[:3] = ep
        pe = sqrt(ep @ ep) if o.keep_best else sqrt(ep.dot(ep))
        f = pe * pe if position else pe * pe + (w * ang) ** 2
        if f < best_f:
            best_f, best = f, (q, pe, ang)
        if pe < tol and (position or ang < rot_tol):
            converged = True
            break
        if o.stall_window > 0 and it - mark_it >= o.stall_window:
            if best_f > o.stall_ratio * mark_f:
                break
            mark_f, mark_it = best_f, it
        if o.keep_best:
            J = get_jacobian(model, data, fid, LWA)
        if axis:  # rotation about the current constrained axis is free: project it out
            Jr = J[3:]
            a = R[:, col]
            Jr -= a[:, None] * (a @ Jr)
        if position:
            J, rhs = J[:3], e[:3]
        else:
            if w != 1.0:
                J[3:] *= w
                e[3:] *= w
            rhs = e
        A = J @ J.T + D  # positive definite when damped: np.linalg.solve's kernel, without its checks
        dv = J.T @ (_solve(A, rhs, signature="dd->d") if positive else np.linalg.solve(A, rhs))
        q = integrate(model, q, dv)
        if not by_angles:
            q[bidx] = _clip(q[bidx], blo, bhi)
        else:
            qb = q[bidx]  # the bounded joints' values are their angles (the difference from neutral is q - 0)
            if (qb < blo).any() or (qb > bhi).any():
                a_ = pin.difference(model, lim.neutral, q)
                a_[lim.bounded_v] = np.clip(a_[lim.bounded_v], blo, bhi)
                q = pin.integrate(model, lim.neutral, a_)
    if o.keep_best:
        q_, pe_, ang_ = best
        return Answer(q_, pe_, ang_, iterations, converged)
    return Answer(q, pe, ang, iterations, converged)
