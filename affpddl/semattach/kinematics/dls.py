"""The damped-least-squares iteration, the kernel of every inverse kinematics in affpddl (`RobotModel.ik`, and
`Solver.solve` behind the Augment operator, the reach checks and the motions).

    dls(model, data, frame, q, p_goal, R_goal, mode=..., ...)  -> DLS   the best q and its errors; the last q

One function over Pinocchio's model and data and numpy arrays, every rule that differs between its callers a
parameter: a compiled kernel with the same signature can replace it.
"""

from __future__ import annotations

import math
from typing import Callable, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.linalg._umath_linalg import solve1 as _solve  # the kernel of np.linalg.solve (one rhs)

try:  # np.clip's ufunc, without its Python dispatch (the loop clips every iteration)
    from numpy._core.umath import clip as _clip
except ImportError:  # pragma: no cover - numpy < 2
    from numpy.core.umath import clip as _clip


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
        stall: bool = False, bounds: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
        clamp: Callable[[np.ndarray], np.ndarray] | None = None, jacobian: str = "joints") -> DLS:
    """Damped least squares of `frame` from q toward the world pose (p_goal, R_goal): the kernel of every IK.

    Each iteration evaluates the error at q — position ``p_goal - p``; rotation, by `mode`: 'pose' the whole
    rotation (``R log3(Rᵀ R_goal)``), 'axis' / 'zaxis' only the frame's x / z axis onto the goal's (rotation about
    it free: the Jacobian's rotation rows lose that component), 'position' none — stops when the position error
    is below `tol` and the rotation error below `rot_tol`, and otherwise steps ``dv = Jᵀ (J Jᵀ + damping·I)⁻¹ e``
    (rotation rows and error weighted by `w_rot`), ``q ← integrate(q, dv)``, then the caller's joint limits:
    `bounds` (indices into q, lower, upper) clips those entries, `clamp(q)` returns q kept within them by any
    other rule (None: not applied).  `stall`: also stop when, over 10 iterations, the best error has improved by less
    than 2 %.  `jacobian`: "joints" (computeJointJacobians, then the frame's) or "frame" (computeFrameJacobian:
    the frame's support only); the two agree to rounding (~1e-16), each caller keeps the one its answers were
    measured with.  The frame's placement is read from `data` after the Jacobian (both routines leave it there).
    A damped system is positive definite: it is solved by np.linalg.solve's own LAPACK kernel without its checks;
    undamped, a singular system raises as np.linalg.solve does."""
    col = 2 if mode == "zaxis" else 0  # the constrained axis of the frame
    perp = 0 if col == 2 else 2
    axis = mode in ("axis", "zaxis")
    position = mode == "position"
    g0, g1, g2 = (float(x) for x in R_goal[:, col])
    w = w_rot
    weighted = w != 1.0  # a weight of 1 changes nothing: no multiplications
    if bounds is not None:
        bidx, blo, bhi = bounds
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
        if stall and it - mark_it >= 10:
            if best_f > 0.98 * mark_f:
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
        if bounds is not None:
            q[bidx] = _clip(q[bidx], blo, bhi)
        if clamp is not None:
            q = clamp(q)
    return DLS(best[0], best[1], best[2], q, pe, ang, converged, n)
