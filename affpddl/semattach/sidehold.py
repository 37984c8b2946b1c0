"""The side hold's reach: how long a tool held across the gripper must be for the hand to put its end on the
hardest target of Algorithm 1 (affpddl.semattach.prototype), and at which rotation of the wrist about the tool's
axis (its pitch) and depth in the gripper the arm is collision-free there.

`side_reach(solver, tip, L0, q0, ...)` -> SideReach: Algorithm 1's length loop from the end-on lever L0 with the
gripper's z along the approach axis, then its arm-clearance extension over SIDE_ANGLES and depths.
`first_free(free_at, start, limit, ...)`: that extension's search for the least collision-free length, which
the end-on hold's loop (prototype.py) uses too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pinocchio as pin

from .gripper import SIDE_HOLD
from .kinematics.frames import rz, se3, tx
from .kinematics.ik import ROT_SCALE, Solver, Stats


# rotations of a side hold about the tool's axis (gripper z), tried in turn; for a level tool the wrist's pitch is
# 90° - |a| (0: top-down, ±π/4: 45°, ±π/2: level beside the tool); the last four add pitches of 70° and 25°
SIDE_ANGLES = (0.0, math.pi / 4, -math.pi / 4, math.pi / 2, -math.pi / 2, 3 * math.pi / 4, -3 * math.pi / 4, math.pi,
                math.radians(20.0), -math.radians(20.0), math.radians(65.0), -math.radians(65.0))


@dataclass(frozen=True)
class SideReach:
    """The side hold's lever at the hardest target (`side_reach`)."""

    lever: float  # inf: no side hold reaches it
    q: np.ndarray | None
    reason: str
    depth: float = 0.0  # the tool's axis this far toward the fingertips (gripper +x) from gripper_link
    pitch: float | None = None  # the gripper's x below the horizontal (rad)


def pitch_of(sv: Solver, q: np.ndarray) -> float:
    sv.stats.fk += 1
    pin.forwardKinematics(sv.m, sv.d, q)
    x = pin.updateFramePlacement(sv.m, sv.d, sv.fid).rotation[:, 0]
    return float(math.asin(max(-1.0, min(1.0, -float(x[2])))))


def first_free(free_at, start: float, limit: float, step: float, reach_tol: float, clear_tol: float):
    """The arm-clearance extension of Algorithm 1's length loop, for either hold: from `start` (a length at which
    the arm collides), the least length up to `limit` at which `free_at(length, hint)` -> (q or None, error,
    pairs, extra) finds a collision-free configuration.  A linear scan by `step` (the collision-free window can
    be narrow), given up after two lengths in a row the arm does not even reach (error > `reach_tol`: too close
    to the robot now), then bisection to `clear_tol`.  (length, q, extra, the last length scanned); length, q
    and extra None when none is free."""
    lo, hi, q_hi, x_hi, out = start, None, None, None, 0
    while lo + step <= limit:
        cand = lo + step
        qc, ec, _, xc = free_at(cand, None)
        if qc is not None:
            hi, q_hi, x_hi = cand, qc, xc
            break
        out = out + 1 if ec > reach_tol else 0
        if out >= 2:
            break
        lo = cand
    if hi is None:
        return None, None, None, lo
    while hi - lo > clear_tol:
        mid = (lo + hi) / 2
        qc, _, _, xc = free_at(mid, q_hi)
        if qc is not None:
            hi, q_hi, x_hi = mid, qc, xc
        else:
            lo = mid
    return hi, q_hi, x_hi, lo


def side_reach(sv: Solver, tip: np.ndarray, L0: float, q0: np.ndarray, *, tol: float, rot_tol: float,
                gamma: float, max_iter: int, max_lever: float, clear_step: float, clear_tol: float, starts: int,
                arm_clearance: bool, stats: Stats, depths: Sequence[float] = (0.0,)) -> SideReach:
    """The side hold's lever at the hardest target (`tip`: the engage target with x along the approach axis):
    Algorithm 1's length loop from L0 (the end-on lever) with the gripper's z along the approach axis, then its
    arm-clearance extension over rotations about that axis (the wrist's pitch, `SIDE_ANGLES`) and over `depths`
    (the tool's axis that far toward the fingertips, as a side grasp may hold it: a wrist pitched down over a
    table stands higher by as much, which keeps the fingers off the table when the contact is at the height of
    an object lying on it). Depth 0 at every rotation is tried before any other depth."""

    def goal_T(L: float, a: float = 0.0, depth: float = 0.0) -> np.ndarray:
        return tip @ tx(-L) @ SIDE_HOLD @ rz(a) @ tx(-depth)

    L, q, it, warm, grew, err = L0, q0, 0, False, 0, math.inf
    while True:
        g = se3(goal_T(L))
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
            return SideReach(math.inf, None, f"side hold: the lever did not converge (L = {L:.3f} m, error "
                                             f"{err:.4f} m): no side hold reaches the hardest target")
        L += gamma * err
        it += 1
    L_reach = L

    def free_at(L_: float, hint):
        sv.stats.fk += 1
        pin.forwardKinematics(sv.m, sv.d, q)
        xq = pin.updateFramePlacement(sv.m, sv.d, sv.fid).rotation[:, 0]
        G0 = goal_T(L_)
        a_q = math.atan2(float(xq @ G0[:3, 1]), float(xq @ G0[:3, 0]))  # q's own rotation about the axis first
        seeds = ([hint] if hint is not None else []) + [q] + sv.seeds(None, 0, 2)
        best, pairs = math.inf, []
        for depth in depths:
            for a in (a_q,) + SIDE_ANGLES:
                qf, e, pp, _ = sv.free_ik(goal_T(L_, a, depth), seeds, (0.0,), tol, rot_tol)
                if qf is not None:
                    return qf, 0.0, [], depth
                best, pairs = min(best, e), pairs or pp
        return None, best, pairs, 0.0

    q_free, e_ik, pairs, depth = free_at(L, None)
    extra = f"{L - L0:+.2f} m on the end-on lever {L0:.2f} m" + (
        ": the wrist stands beside the tool, not behind it" if L > L0 + 1e-3 else "")

    def how(qf, d) -> str:
        p = math.degrees(pitch_of(sv, qf))
        return f"the wrist pitched {p:.0f}° down" + (f", the tool {d * 1000:.0f} mm toward the fingertips" if d else "")

    if q_free is not None:
        return SideReach(L, q_free, f"side hold (tool across the gripper): lever ≥ {L:.2f} m ({extra}; {it} "
                                    f"iterations; {how(q_free, depth)})", depth, pitch_of(sv, q_free))
    if not (arm_clearance and e_ik <= tol):
        why = f"collides: {', '.join(pairs[:3])}" if e_ik <= tol else f"misses the target by {e_ik:.3f} m"
        return SideReach(math.inf, None, f"side hold: no collision-free arm configuration at lever {L:.2f} m "
                                         f"(the arm {why})")
    hi_, q_hi, d_hi, scanned = first_free(free_at, L, max_lever, clear_step, tol, clear_tol)
    if hi_ is None:
        return SideReach(math.inf, None, f"side hold: the arm collides ({', '.join(pairs[:3])}) at every lever "
                                         f"from {L:.2f} m to {scanned:.2f} m")
    extra = f"{hi_ - L0:+.2f} m on the end-on lever {L0:.2f} m"
    return SideReach(hi_, q_hi, (f"side hold (tool across the gripper): lever ≥ {hi_:.2f} m ({extra}; reached at "
                                 f"{L_reach:.2f} m, raised to keep the arm clear of {', '.join(pairs[:3])}; "
                                 f"{how(q_hi, d_hi)})"), d_hi, pitch_of(sv, q_hi))
