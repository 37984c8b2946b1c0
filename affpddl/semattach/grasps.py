"""Grasping a tool for a use (thesis §5.1.3): grasp poses of a tool lying in the scene, end-on or across the gripper,
each with its pick and approach poses and (given the robot) their collision-free IK; and the contact point's frame
in the gripper's coordinates, which every reach with the held tool aims.

    grasp_poses(descriptor, mesh, use, pose)    -> [Grasp]     T_tool_in_gripper, grasp point, lever, pick pose
                                                               (end-on or side, as the Use's hold)
    tip_frame(grasp)                            -> 4x4         the contact-point frame in gripper_link coordinates

The conventions (tip, engage target, tool, tool and contact frames) are affpddl.semattach.gripper's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable

import numpy as np

from .gripper import FETCH_GRIPPER, GripperSpec
from .judge import Use
from .kinematics import RobotModel, coal
from .kinematics.frames import coal_tf, cross3, tx
from .kinematics.ik import Solver, Stats, solver
from .sections import tool_sections
from .shapes.predicates import Region, ToolDescriptor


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
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, cross3(x, y), o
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
    geo = tool_sections(mesh, np.asarray(descriptor.axis, float))
    p_long, p_short = (np.asarray(p, float) for p in use.grasp_segment)
    span = float(np.linalg.norm(p_short - p_long))
    bs = np.linspace(0.0, span, max(1, offsets)) if span > 1e-6 else np.array([0.0])
    sv = None
    if robot is not None:
        sv = solver(robot, exclude, seed, stats)
    up = np.array([0.0, 0.0, 1.0])
    T_contact = contact_frame(np.asarray(use.point, float), np.asarray(use.direction, float))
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
            y = math.cos(phi) * u_thin + math.sin(phi) * cross3(ax, u_thin)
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
            approaches.append(("axial", pick @ tx(-approach_distance)))
            dev = min(abs(math.remainder(phi, math.pi)), math.pi)
            q = q_pre = None
            chosen, pre_pose, reason = "", None, ""
            if sv is not None:
                q, err, pairs, _ = sv.free_ik(pick, sv.seeds(None, 1, starts), screen=True)
                if q is None:
                    reason = (f"pick pose in collision ({', '.join(pairs[:3])})" if pairs
                              else f"pick pose out of reach (by {err:.3f} m)")
                else:
                    chosen, pre_pose, q_pre, reason = _approach(sv, q, approaches, exclude)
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
        self.items = [(nm, sh, coal_tf(np.asarray(T, float))) for nm, sh, T in robot.fixed_obstacles() if nm not in ex]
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
            tf = coal_tf(pose @ M)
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
    geo = tool_sections(mesh, d) if mesh is not None else None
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
        x0 = cross3(ax, [1.0, 0, 0] if abs(ax[0]) < 0.9 else [0, 1.0, 0])
    x0 = x0 / np.linalg.norm(x0)
    x1 = cross3(ax, x0)
    sv = solver(robot, exclude, seed, stats) if robot is not None else None
    fingers = _Fingers(robot, exclude, gs) if robot is not None else None
    T_contact = contact_frame(np.asarray(use.point, float), np.asarray(use.direction, float))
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
            e1 = cross3(ax, [1.0, 0, 0] if abs(ax[0]) < 0.9 else [0, 1.0, 0])
            e1 /= np.linalg.norm(e1)
            e2 = cross3(ax, e1)
            P = Q = np.array([a * e1 + b * e2 for a in (-w, w) for b in (-w, w)])
            u_thin = e1
        u_perp = cross3(ax, u_thin)
        for k in range(max(1, rolls)):
            th = 2 * math.pi * k / max(1, rolls)
            x = math.cos(th) * x0 + math.sin(th) * x1
            y = cross3(ax, x)  # y = z × x with z = ax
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
                approaches.append(("lateral", pick @ tx(-approach_distance)))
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
                chosen, pre_pose, q_pre, reason = _approach(sv, q, approaches, exclude)
                break
            grasp = Grasp(use, T_tg, tuple(float(v) for v in g), float(L), float(phi), grip, pick, pre_pose, chosen,
                          q, q_pre, reason, T_tg @ T_contact, "side", float(depth))
            rank = (0 if (sv is None or grasp.reachable) else 1, round(abs(float(L) - pref), 6),
                    0 if chosen == "above" else 1, round(depth, 6), round(dev, 6), k)
            out.append((rank, grasp))
    out.sort(key=lambda r: r[0])
    return [g for _, g in out[:n]]


CLEAR_STARTS = 6  # further IK starts for a pre-grasp configuration closer to an obstacle than the robot's margin


def _approach(sv: "Solver", q: np.ndarray, approaches, exclude: Iterable[str] = ()):
    """The first approach (name, pre-pick pose) with a collision-free IK near q: (name, pose, q_pre, reason);
    ("", None, None, why) when none has one.  The pre-grasp configuration is where the executor's joint-space
    path to the grasp ends (motions.plan), so it must be free in that path's collision model: the robot's own,
    with its security margin (`RobotModel.set_margin`; the solver's checks are contact), the obstacles of
    `exclude` (the tool) left out.  A solution nearer than the margin is solved again from the seeds one at a
    time, then from CLEAR_STARTS more random starts, the first one clear of the margin kept."""
    reason = ""
    for name, pre in approaches:
        seeds = [q] + sv.seeds(None, 0, 2)
        qp, _, pp, _ = sv.free_ik(pre, seeds, screen=True)
        if qp is None:
            reason = f"no collision-free approach ({', '.join(pp[:3]) or 'out of reach'})"
            continue
        near = _within_margin(sv.robot, qp, exclude)
        if not near:
            return name, pre, qp, ""
        for seed in seeds[1:] + sv.seeds(None, 0, CLEAR_STARTS):
            qc = sv.free_ik(pre, [seed])[0]
            if qc is not None and not _within_margin(sv.robot, qc, exclude):
                return name, pre, qc, ""
        reason = (f"no approach clear of the arm's margin ({sv.robot.margin:.3f} m) at the pre-grasp pose "
                  f"({', '.join(f'{a}–{b}' for a, b in near[:3])})")
    return "", None, None, reason


def _within_margin(robot: RobotModel, q: np.ndarray, exclude: Iterable[str]) -> list[tuple[str, str]]:
    """The robot model's colliding pairs at q (its security margin counted), those with an excluded geometry
    left out."""
    ex = set(exclude)
    if not getattr(robot, "margin", 0.0):
        return []  # no margin: the solver's contact check was this one
    return [(a, b) for a, b in robot.colliding_pairs(q) if a not in ex and b not in ex]


def contact_frame(p: np.ndarray, x: np.ndarray) -> np.ndarray:
    """A frame at p with x along `x` (y, z: any fixed completion; rotation about x is free)."""
    ref = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    return _frame(p, x, cross3(ref, x))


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
    return grasp.T_tool_in_gripper @ contact_frame(p, x)
