"""Algorithm 1 of the thesis (§5.1.1): the tool prototype, the minimal augmentation Δ = (Δl, w, 0) of the end effector
with which the robot reaches the hardest engage target, and the lever a side hold needs for it.

    prototype(robot, targets, contact=...)      -> Prototype   Δl, width, directions, the hardest target, reasons
    link_shape(kind, width, height, length, tip_offset) -> (coal shape, placement in gripper_link): the added link
    LinkScene(robot, scene, exclude, stats)     the scene the added link is checked against (`depth`)

The conventions (tip, engage target, tool, prototype link, tool and contact frames) are affpddl.semattach.gripper's.

Algorithm 1 as implemented (see `prototype` for the details and the extension for an arm that collides):
lines 3-10 rank the targets by the bare gripper's collision-free IK error; lines 12-18 add length,
``Δl ← Δl + γ·err`` with a collision-agnostic IK at Δl (read: the link *is* Δl; the pseudo-code's
``l ← l + l_a`` would add the running total again, and line 28 reports l_a); lines 20-27 shrink the width,
``w ← w - γ·err`` with err = IK error + the link's collision depth against the scene. The hook's lateral offset
is not part of Δ (as in the thesis, Δ = (Δl, w, 0)): a pull's link runs straight to the contact, through the
target (which `exclude` leaves out).  A push's link is centred in the gap it stands in before its width is
found, as the executor centres a held tool at each engage frame (one rule: `motions.centring_shift` of the
gaps `world.side_gap` measures): on the line from a can 4 mm off a 0.04 m slot's axis the link passed the slot
7-9 mm off its middle and allowed 0.019 m, not 0.036 m, so the decision flipped with the start.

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
* At table height (an object a few centimetres tall lying on the 0.75 m table: a 4 cm cube, contact at 0.77 m)
  a level hand collides with the table at every Δl (upper arm, elbow), so the end-on loops find nothing
  (``end_on_free`` False: judge then offers only side holds). The side hold with the wrist pitched down reaches:
  gripper_link pointing straight down reaches x ≈ 0.82 there, the fingers clearing the table only with the
  tool's axis 20–25 mm toward the fingertips (``side_depth``), so a contact at x = 0.95 needs a lever of
  ≈ 0.13 m — a 0.20 m L tool held from above by its handle (tests/test_table_height.py).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Callable, Iterable, Sequence

import numpy as np
import pinocchio as pin

from .gripper import CONTACTS, FLIP, GripperSpec, gripper_spec
from .kinematics import RobotModel, coal
from .kinematics.frames import coal_tf, rx, se3, tx
from .kinematics.ik import ROT_SCALE, Stats, solver
from .motions import CENTRING_REACH, centring_shift
from .sidehold import first_free, side_reach
from .world import side_gap


Scene = Sequence[tuple[str, object, np.ndarray]]


class LinkScene:
    """The scene the added link is checked against: coal shapes at world poses, or a callable
    ``f(shape, pose_4x4) -> signed distance`` (negative: penetration)."""

    def __init__(self, robot: RobotModel, scene, exclude: Iterable[str], stats: Stats) -> None:
        ex = set(exclude)
        self.fn = scene if callable(scene) else None
        items = [] if self.fn else (robot.fixed_obstacles() if scene is None else list(scene))
        self.items = [(n, s, coal_tf(np.asarray(T, float))) for n, s, T in items if n not in ex]
        self.stats = stats
        self.req = coal.DistanceRequest()
        self.res = coal.DistanceResult()
        self.signed = coal.DistanceRequest()
        self.signed.enable_signed_distance = True

    def depth(self, shape, T: np.ndarray, clearance: float) -> tuple[float, list[tuple[str, float]]]:
        """Sum over the scene of max(0, clearance - signed distance), and the bodies that contribute."""
        if self.fn is not None:
            self.stats.distances += 1
            dist = float(self.fn(shape, T))
            return max(0.0, clearance - dist), ([("scene", dist)] if dist < clearance else [])
        tf = coal_tf(T)
        total, hits = 0.0, []
        for name, s, tfo in self.items:
            self.stats.distances += 1
            self.res.clear()  # a DistanceResult keeps the minimum over calls (and returns it)
            dist = coal.distance(shape, tf, s, tfo, self.req, self.res)
            if dist < clearance:
                total += clearance - dist
                hits.append((name, dist))
        return total, hits

    def side_gaps(self, shape, T: np.ndarray, side: np.ndarray, reach: float) -> tuple[float, float]:
        """The smallest gaps from the shape at T to the scene on the side of the horizontal unit vector `side`
        and on the other (inf: none within `reach`; a callable scene tells no sides), by `world.side_gap`'s
        rule, as `World.side_gaps` measures a held tool's."""
        gaps = [math.inf, math.inf]
        if self.fn is not None:
            return gaps[0], gaps[1]
        tf = coal_tf(T)
        for _, s, tfo in self.items:
            self.stats.distances += 1
            hit = side_gap(shape, tf, s, tfo, side, reach, self.signed, self.res)
            if hit is not None:
                gaps[hit[0]] = min(gaps[hit[0]], hit[1])
        return gaps[0], gaps[1]


def _side_of(T: np.ndarray) -> np.ndarray | None:
    """The horizontal unit vector to the left of a frame's x (None: x vertical)."""
    x = np.asarray(T, dtype=float)[:3, 0]
    n = math.hypot(float(x[0]), float(x[1]))
    return None if n < 1e-6 else np.array([-x[1] / n, x[0] / n, 0.0])


def link_shape(kind: str, width: float, height: float, length: float, tip_offset: float):
    """The added link as a coal shape and its placement in gripper_link coordinates: it spans x in
    [tip_offset, tip_offset + length] (a capsule's far cap ends at the contact point)."""
    if kind == "box":
        shape = coal.Box(float(length), float(width), float(height))
        return shape, tx(tip_offset + length / 2)
    if kind != "capsule":
        raise ValueError(f"link must be 'capsule' or 'box', not {kind!r}")
    r = width / 2
    lz = max(length - r, 0.0)
    M = np.eye(4)
    M[:3, :3] = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]  # capsule z along gripper x
    M[0, 3] = tip_offset + (length - r) / 2 if length >= r else tip_offset + length - r
    return coal.Capsule(float(r), float(lz)), M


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
    # the side hold found: how far the tool's axis sits toward the fingertips (m, in [0, side_depth]: raised off a
    # table below a wrist pitched down) and the wrist's pitch, the gripper's x below the horizontal (rad; pi/2:
    # top-down)
    side_depth: float = 0.0
    side_pitch: float | None = None
    # an end-on hold has a collision-free arm configuration at the hardest target (Δl = needed); False: the arm
    # collides at every Δl tried (a level hand at a table's height), so only a side hold can serve
    end_on_free: bool = True
    # how far the hardest target was moved along its left (the horizontal perpendicular to its x, m) to centre a
    # push's link in the gap it stands in; the width, the configurations and the side hold are those found there
    centred: float = 0.0

    @property
    def needed(self) -> float:
        """The added length a tool must provide: max(length, clear_length)."""
        return max(self.length, self.clear_length)

    @property
    def lever(self) -> float:
        """The shortest grasp -> contact distance (along the tool axis) a tool must offer."""
        return self.tip_offset + self.needed if self.directions[0] > 0 else self.tip_offset

    @property
    def usable(self) -> bool:
        """Some hold of a tool can serve it: the end-on loops converged, or a side hold reaches the target."""
        return self.converged or (self.side_lever is not None and math.isfinite(self.side_lever))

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
       Extension, for a push: first the hardest target is moved aside (along the horizontal perpendicular to its
       x, at most motions.CENTRING_MAX) to centre the link, at the width the scene leaves it there, in the gap
       it stands in (the obstacles within motions.CENTRING_REACH on either side), as the executor's engage frames
       centre a held tool; kept when the arm reaches the moved target collision-free (``centred``).  The width
       loop, the box link's rolls and the side hold (5.) are then those of the moved target.
    5. Extension (`side`): the same length loop and arm clearance for a *side hold* — gripper_link at the
       hardest target shifted back by L along the approach axis, its z (not its x) along that axis, rotation
       about it free — from the end-on lever up: ``side_lever``. The wrist then stands beside the tool instead
       of behind it, so the side hold needs a longer lever (Fetch, torso 0.2, at 0.84 m: gripper_link reaches
       x ≈ 1.09 end-on but ≈ 0.79 turned so, 0.30 m less). judge asks side holds for ``side_need``. The
       rotations about the axis are the wrist's pitch (top-down, 70°, 45°, 25°, level; `sidehold.SIDE_ANGLES`), and the
       tool's axis may sit up to the gripper's ``side_depth`` toward the fingertips, as a side grasp holds it
       (a wrist pitched down at a table's height then keeps its fingers off the table): ``side_depth``,
       ``side_pitch``. This also runs when the end-on loops found no collision-free arm (``end_on_free``
       False, converged False): a prototype is ``usable`` when either hold can serve.

    Iterations are guarded by `max_iter`; a loop that does not converge leaves converged=False and a reason.
    """
    t_start = time.perf_counter()
    if contact not in CONTACTS:
        raise ValueError(f"contact must be one of {', '.join(CONTACTS)}, not {contact!r}")
    if not targets:
        raise ValueError("no targets")
    stats = Stats()
    sv = solver(robot, exclude, seed, stats)
    spec = gripper_spec(robot, tip_frame)
    t0 = spec.tip_offset
    w0 = float(spec.width if width0 is None else width0)
    h0 = float(spec.height if height0 is None else height0)
    sc = LinkScene(robot, collision, exclude, stats)
    flip = np.eye(4) if CONTACTS[contact] > 0 else FLIP
    tips = [np.asarray(T, dtype=float) @ flip for T in targets]  # tip poses: x = approach axis

    def goal_T(k: int, dl: float) -> np.ndarray:  # gripper_link on target k with Δl, roll 0
        return tips[k] @ tx(-(t0 + dl))

    def goal(k: int, dl: float) -> pin.SE3:
        return se3(goal_T(k, dl))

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
        hi_, q_hi, ac, scanned = first_free(free_at, length, max_length, clear_step, tol, clear_tol)
        if hi_ is None:
            converged = False
            reasons.append(f"the arm collides ({', '.join(first_pairs[:3])}) at every Δl from {length:.2f} m "
                           f"to {scanned:.2f} m")
        else:
            roll = ac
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
            shape, M = link_shape(link, wa, h0, dl_final, t0)
            Tg = tips[kf] @ roll_T @ tx(-(t0 + dl_final))
            cd, hits_n = sc.depth(shape, Tg @ M, clearance) if dl_final > 0 else (0.0, [])
            hits = hits_n or hits
            err_w = 0.0 + cd  # line 24: the IK error is 0 here (a collision-free arm solution exists)
            wa -= gamma * err_w  # line 25
            if wa <= 1e-3:
                what = ", ".join(sorted({h for h, _ in hits})) or "the target"
                return max(wa, 0.0), False, hits, f"the added link collides with {what} whatever its width"
        return wa, ok, hits, ""

    # ---- extension: a push's link centred in the gap it stands in, as the executor's engage frames centre a held
    # tool (motions.Strokes._centring): the hardest target moved aside (at most CENTRING_MAX) by the same rule
    # (`centring_shift` of the link's side gaps, `world.side_gap`), measured on a link of the width the scene
    # leaves it where it stands; kept when the arm reaches the moved target collision-free
    centred = 0.0
    side_dir = _side_of(tips[kf])
    if q_free is not None and dl_final > 0 and CONTACTS[contact] > 0 and side_dir is not None:
        w_here, _, _, _ = width_loop(np.eye(4))
        shape, M = link_shape(link, max(w_here, 2e-3), h0, dl_final, t0)
        gaps = sc.side_gaps(shape, tips[kf] @ tx(-(t0 + dl_final)) @ M, side_dir, CENTRING_REACH)
        shift = centring_shift(*gaps)
        if shift != 0.0:
            kept = tips[kf]
            tips[kf] = kept.copy()
            tips[kf][:3, 3] += side_dir * shift
            q_c, _, _, roll_c = free_at(dl_final, q_free)
            if q_c is None:
                tips[kf] = kept
                reasons.append(f"the link is {abs(shift) * 1000:.1f} mm off the middle of its gap (gaps "
                               f"{gaps[0]:.3f} and {gaps[1]:.3f} m), but the arm reaches the target moved so only "
                               f"in collision: kept where it was")
            else:
                centred, q_free, roll = shift, q_c, roll_c
                reasons.append(f"the link centred in its gap (gaps {gaps[0]:.3f} and {gaps[1]:.3f} m, as a held "
                               f"tool's engage frames are): the hardest target moved {abs(shift) * 1000:.1f} mm "
                               f"aside")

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
            wk, ok, hk, why = width_loop(rx(a))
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
    side_lever, side_q, side_depth, side_pitch = None, None, 0.0, None
    if side and len_ok:
        sr = side_reach(sv, tips[kf], t0 + dl_final, q_free if q_free is not None else q, tol=tol,
                         rot_tol=rot_tol, gamma=gamma, max_iter=max_iter, max_lever=t0 + max_length,
                         clear_step=clear_step, clear_tol=clear_tol, starts=starts, arm_clearance=arm_clearance,
                         stats=stats, depths=(0.0, 0.02, spec.side_depth))
        side_lever, side_q, side_depth, side_pitch = sr.lever, sr.q, sr.depth, sr.pitch
        reasons.append(sr.reason)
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
                     None if side_lever is None else float(side_lever), side_q, float(side_depth), side_pitch,
                     q_free is not None, float(centred))
