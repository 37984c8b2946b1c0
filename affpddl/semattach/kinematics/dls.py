"""The damped-least-squares iteration, the kernel of every inverse kinematics in affpddl (`RobotModel.ik`, and
`Solver.solve` behind the Augment operator, the reach checks and the motions).

    dls(model, data, frame, q, p_goal, R_goal, mode=..., ...)  -> DLS   the best q and its errors; the last q
    Memo().dls(...)                                            -> DLS   the same, a run asked again answered once

One function over Pinocchio's model and data and numpy arrays, every rule that differs between its callers a
parameter, two paths that follow the rules step for step: the compiled loop (`_ik.c` on the arm's packed chain,
chain.py) where it is built and the model's joints can be packed, and the Python loop on Pinocchio (the reference)
otherwise: when the extension is not built, when `damping` is 0, when the environment variable AFFPDDL_NO_NATIVE is
set (to anything but 0 or empty; read at import) and inside `with python_path():`.  They agree to rounding (the
answers to 1e-9, the verdicts the same: tests/test_kernel.py); both are bounded by iterations, never by time.
"""

from __future__ import annotations

import math
import os
import weakref
from contextlib import contextmanager
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.linalg._umath_linalg import solve1 as _solve  # the kernel of np.linalg.solve (one rhs)

from .chain import _ik, chain

try:  # np.clip's ufunc, without its Python dispatch (the loop clips every iteration)
    from numpy._core.umath import clip as _clip
except ImportError:  # pragma: no cover - numpy < 2
    from numpy.core.umath import clip as _clip

__all__ = ["DLS", "Memo", "NO_NATIVE_ENV", "STALL_RATIO", "STALL_WINDOW", "dls", "native", "python_path"]

NO_NATIVE_ENV = "AFFPDDL_NO_NATIVE"
STALL_WINDOW, STALL_RATIO = 10, 0.98  # the stagnation exit: < 2 % progress of the best error in 10 iterations
_MODES = {"pose": 0, "position": 1, "axis": 2, "zaxis": 3}
_LIMITS = {None: 0, "entries": 1, "angles": 2}

_use_native = os.environ.get(NO_NATIVE_ENV, "") in ("", "0")  # read once, at import (not on every solve)


def native() -> bool:
    """Whether the compiled loop is built and not turned off (AFFPDDL_NO_NATIVE at import, or `python_path`)."""
    return _use_native and _ik is not None


@contextmanager
def python_path(on: bool = True):
    """Inside the block, the Python loop (on) or the compiled one where built (off), whatever the environment."""
    global _use_native
    saved, _use_native = _use_native, not on
    try:
        yield
    finally:
        _use_native = saved


class DLS(NamedTuple):
    """What one `dls` run reached: the best configuration (least ``pe² + (w_rot·ang)²``) and its errors, the last
    configuration evaluated (the converged one when `converged`) and its errors, and the iterations run."""

    q_best: np.ndarray
    pe_best: float
    ang_best: float
    q: np.ndarray
    pe: float
    ang: float
    converged: bool
    iterations: int


def dls(model, data, frame: int, q: np.ndarray, p_goal: np.ndarray, R_goal: np.ndarray, *, mode: str = "pose",
        w_rot: float = 1.0, damping: float = 1e-2, iters: int = 100, tol: float = 1e-4, rot_tol: float = 1e-3,
        stall: bool = False, limits: str | None = None, jacobian: str = "joints") -> DLS:
    """Damped least squares of `frame` from q toward the world pose (p_goal, R_goal): the kernel of every IK.

    Each iteration evaluates the error at q — position ``p_goal - p``; rotation, by `mode`: 'pose' the whole
    rotation (``R log3(Rᵀ R_goal)``), 'axis' / 'zaxis' only the frame's x / z axis onto the goal's (rotation about
    it free: the Jacobian's rotation rows lose that component), 'position' none — stops when the position error
    is below `tol` and the rotation error below `rot_tol`, and otherwise steps ``dv = Jᵀ (J Jᵀ + damping·I)⁻¹ e``
    (rotation rows and error weighted by `w_rot`), ``q ← integrate(q, dv)``, then the model's joint limits (those
    of the joints with one configuration entry) by `limits`: "entries" clips those entries of q, "angles" (only
    when one is beyond its limits) rebuilds q from its angles (the difference from the neutral configuration)
    clipped, None applies none.  `stall`: also stop when the best ``pe² + (w_rot·ang)²`` is not below STALL_RATIO
    times its value STALL_WINDOW iterations before (checked every STALL_WINDOW iterations).  `jacobian`, on the
    Python path: "joints" (computeJointJacobians, then the frame's) or "frame" (computeFrameJacobian: the frame's
    support only); the two agree to rounding (~1e-16), each caller keeps the one its answers were measured with.
    The frame's placement is read from `data` after the Jacobian (both routines leave it there); the compiled
    loop leaves `data` alone.  q is not modified.  A damped system is positive definite: it is solved by
    np.linalg.solve's own LAPACK kernel without its checks (a Cholesky factorisation in C); undamped (the Python
    loop), a singular system raises as np.linalg.solve does."""
    if damping > 0 and _use_native and _ik is not None:
        ch = chain(model, frame)
        if ch.packed is not None:
            qn, qb = np.array(q, dtype=float), np.empty(len(q))
            goal = np.empty((4, 4))
            goal[:3, :3], goal[:3, 3], goal[3] = R_goal, p_goal, (0.0, 0.0, 0.0, 1.0)
            n, pe, ang, ok, pe_b, ang_b = _ik.dls(ch.packed, qn, qb, goal, _MODES[mode], w_rot, damping, tol, rot_tol,
                                                  iters, STALL_WINDOW if stall else 0, STALL_RATIO, _LIMITS[limits])
            return DLS(qb, pe_b, ang_b, qn, pe, ang, ok == 1, n)
    return _python(model, data, frame, q, p_goal, R_goal, mode, w_rot, damping, iters, tol, rot_tol, stall, limits,
                   jacobian)


class _Limits:
    """A model's joints with one configuration entry (their indices into q and into the velocity) and limits."""

    def __init__(self, model) -> None:
        joints = [model.joints[i] for i in range(1, model.njoints)]
        self.bidx = np.array([j.idx_q for j in joints if j.nq == 1], dtype=int)
        self.bounded_v = np.array([j.nq == 1 for j in joints])
        self.lo = model.lowerPositionLimit[self.bidx].copy()
        self.hi = model.upperPositionLimit[self.bidx].copy()
        self.neutral = pin.neutral(model)


_LIMITS_OF: "weakref.WeakKeyDictionary[object, _Limits]" = weakref.WeakKeyDictionary()


def _python(model, data, frame: int, q: np.ndarray, p_goal: np.ndarray, R_goal: np.ndarray, mode: str, w_rot: float,
            damping: float, iters: int, tol: float, rot_tol: float, stall: bool, limits: str | None,
            jacobian: str) -> DLS:
    """The Python loop on Pinocchio: `dls`'s reference path."""
    if limits not in _LIMITS or mode not in _MODES:
        raise ValueError(f"dls: mode {mode!r}, limits {limits!r}")
    col = 2 if mode == "zaxis" else 0  # the constrained axis of the frame
    perp = 0 if col == 2 else 2
    axis = mode in ("axis", "zaxis")
    position = mode == "position"
    g0, g1, g2 = (float(x) for x in R_goal[:, col])
    w = w_rot
    weighted = w != 1.0  # a weight of 1 changes nothing: no multiplications
    if limits is not None:
        lim = _LIMITS_OF.get(model)
        if lim is None:
            lim = _LIMITS_OF[model] = _Limits(model)
        bidx, blo, bhi, entries = lim.bidx, lim.lo, lim.hi, limits == "entries"
    D = damping * np.eye(3 if position else 6)
    positive = damping > 0
    best_f, best = math.inf, (q, math.inf, math.inf)
    mark_f, mark_it = math.inf, 0  # the best f 10 iterations ago
    e = np.empty(6)
    frame_jac = jacobian == "frame"
    computeJ, jointJ, place, getJ = (pin.computeFrameJacobian, pin.computeJointJacobians, pin.updateFramePlacement,
                                     pin.getFrameJacobian)
    LWA, log3, integrate, sqrt = pin.LOCAL_WORLD_ALIGNED, pin.log3, pin.integrate, math.sqrt
    oMf = data.oMf
    pe = ang = math.inf
    n, converged = 0, False
    for it in range(iters):
        n += 1
        if frame_jac:
            J = computeJ(model, data, q, frame, LWA)
            M = oMf[frame]
        else:
            jointJ(model, data, q)
            M = place(model, data, frame)
        R = M.rotation
        ep = p_goal - M.translation
        if position:
            ang = 0.0
        elif axis:
            a0, a1, a2 = R[0, col], R[1, col], R[2, col]
            c0, c1, c2 = a1 * g2 - a2 * g1, a2 * g0 - a0 * g2, a0 * g1 - a1 * g0  # a x a_goal
            sn = sqrt(c0 * c0 + c1 * c1 + c2 * c2)
            ang = math.atan2(sn, a0 * g0 + a1 * g1 + a2 * g2)
            if sn > 1e-12:
                k_ = ang / sn
                e[3], e[4], e[5] = c0 * k_, c1 * k_, c2 * k_
            else:  # aligned (nothing to do) or opposite (turn about a perpendicular axis)
                e[3:] = 0.0 if ang < 1.0 else R[:, perp] * ang
        else:
            e[3:] = R @ log3(R.T @ R_goal)
            ang = sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5])
        e[:3] = ep
        pe = sqrt(ep @ ep)
        f = pe * pe + (w * ang) ** 2
        if f < best_f:
            best_f, best = f, (q, pe, ang)
        if pe < tol and ang < rot_tol:
            converged = True
            break
        if stall and it - mark_it >= STALL_WINDOW:
            if best_f > STALL_RATIO * mark_f:
                break
            mark_f, mark_it = best_f, it
        if not frame_jac:
            J = getJ(model, data, frame, LWA)
        if position:
            J, rhs = J[:3], ep
        else:
            if axis:  # rotation about the current constrained axis is free: project it out
                Jr = J[3:]
                a = R[:, col]
                Jr -= a[:, None] * (a @ Jr)
            if weighted:
                J[3:] *= w
                e[3:] *= w
            rhs = e
        A = J @ J.T + D
        dv = J.T @ (_solve(A, rhs, signature="dd->d") if positive else np.linalg.solve(A, rhs))
        q = integrate(model, q, dv)
        if limits is None:
            continue
        if entries:
            q[bidx] = _clip(q[bidx], blo, bhi)
        else:
            qb = q[bidx]  # the bounded joints' values are their angles (the difference from neutral is q - 0)
            if (qb < blo).any() or (qb > bhi).any():
                a_ = pin.difference(model, lim.neutral, q)
                a_[lim.bounded_v] = np.clip(a_[lim.bounded_v], blo, bhi)
                q = pin.integrate(model, lim.neutral, a_)
    return DLS(best[0], best[1], best[2], q, pe, ang, converged, n)


class Memo:
    """`dls` with its answers kept by goal, start and rules, for one model, data and frame: a run asked again (the
    Augment prototype asks up to a fifth of its solves twice) is answered from here, with copies of its q's.
    Holds at most `limit` answers (then starts over)."""

    def __init__(self, limit: int = 20000) -> None:
        self.limit = limit
        self.answers: dict = {}
        self.hits = 0

    def dls(self, model, data, frame: int, q: np.ndarray, p_goal: np.ndarray, R_goal: np.ndarray, **rules) -> DLS:
        key = (np.asarray(p_goal, dtype=float).tobytes(), np.asarray(R_goal, dtype=float).tobytes(),
               np.asarray(q, dtype=float).tobytes(), tuple(sorted(rules.items())), native())
        r = self.answers.get(key)
        if r is None:
            if len(self.answers) >= self.limit:
                self.answers.clear()
            r = dls(model, data, frame, q, p_goal, R_goal, **rules)
            r = self.answers[key] = r._replace(q_best=np.array(r.q_best, dtype=float), q=np.array(r.q, dtype=float))
        else:
            self.hits += 1
        return r._replace(q_best=r.q_best.copy(), q=r.q.copy())
