"""Judging a tool against the prototype (thesis §5.1.2): from its shape alone, whether it offers the prototype's
contact (a flat end, a sharp end, a hook) with the lever and no more than the width the prototype allows, and the
ways to hold it for that (each a `Use`: end-on or across the gripper).

    judge(descriptor, proto, rigid=..., mesh=)  -> Verdict     accepted?, reasons, the ways to hold it (Use)

The conventions (tip, engage target, tool, tool and contact frames) are affpddl.semattach.gripper's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .gripper import GripperSpec
from .kinematics.frames import cross3
from .prototype import Prototype
from .sections import ToolSections, tool_sections
from .shapes.predicates import Region, ToolDescriptor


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
    # every way to hold it that failed, each "<region and hold>: <the failed check>" (also when accepted)
    rejected: tuple[str, ...] = ()

    def explain(self) -> str:
        return "\n".join(self.reasons)


def _side_uses(geo: "ToolSections | None", descriptor: ToolDescriptor, sign: int, region: Region, pt: np.ndarray,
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
        e2 = cross3(ax, e1)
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


def _more_flat_ends(descriptor: ToolDescriptor, d: np.ndarray, geo: "ToolSections | None", cands: list,
                    needs_of: dict, need: float, need_side: float, max_tilt: float) -> None:
    """Add to `cands` the descriptor's flat faces (ToolDescriptor.flats) that are not its axis ends' flat faces
    already there: a blade's edge, the back of a bent arm. A face whose normal n is tilted from the use axis
    ax = sign·d is held with the tool tilted so that n meets the object square-on; its reach along the push
    from a grasp point g on the axis is (p - g)·n = (p - f)·n + t·(ax·n), t the axial lever, f the axis point
    at p's axial coordinate: the axial lever that gives a reach of `need` is (need - (p - f)·n) / (ax·n), kept
    in `needs_of` (end-on, side). Faces tilted more than `max_tilt` degrees are left out (held by the handle the
    tool would push across its own axis)."""
    line = geo.axis_point() if geo is not None else None
    for f in descriptor.flats:
        if f.tilt > max_tilt + 1.0:  # (1°: what a mesh's rounding moves a face tilted exactly max_tilt by)
            continue
        n, p = np.asarray(f.normal, float), np.asarray(f.centre, float)
        if any(c[0] == f.sign and float(np.asarray(c[3]) @ n) > math.cos(math.radians(10.0))
               and abs(float((np.asarray(c[2]) - p) @ n)) < 0.002 for c in cands):
            continue  # the face of an axis end the thesis's predicate found flat (its contact on this plane)
        ax = f.sign * d
        if line is None:
            lat_n = 0.0
        else:
            foot = line + (float(p @ ax) - float(line @ ax)) * ax
            lat_n = float((p - foot) @ n)
        cos = float(ax @ n)
        region = Region(f.centre, f.normal, f.extents[0], -1)
        name = "+" if f.sign > 0 else "-"
        label = (f"flat face at {name}axis ({f.extents[0] * 1000:.0f} × {f.extents[1] * 1000:.0f} mm"
                 + (f", {f.tilt:.0f}° from the axis)" if f.tilt > 0.5 else ")"))
        needs_of[id(region)] = ((need - lat_n) / cos, (need_side - lat_n) / cos)
        cands.append((f.sign, region, p, n, label))


def judge(descriptor: ToolDescriptor, proto: Prototype, *, rigid: bool | None, mesh=None,
          gripper: GripperSpec | None = None, holds: Sequence[str] = ("end-on", "side"),
          lever_margin: float = 0.02, max_tilt: float = 60.0) -> Verdict:
    """Boolean checks of a tool against the prototype (§5.1.2), from geometry and the given `rigid` only.

    For every region of the prototype's contact kind (flat ends for "flat-end", sharp ends for "sharp-end",
    hooks for "hook"), with that region forward, two holds are checked (`holds`). The flat ends are the axis
    ends the thesis's predicate finds flat, then every other flat face of the descriptor (`flats`) tilted at
    most `max_tilt` from the axis; for a tilted face the levers below are axial, and the need is the axial
    lever that gives the prototype's reach along the face's normal (`_more_flat_ends`):

    * **end-on** (axis along the gripper's +x; only when the prototype found a collision-free arm configuration
      for it, ``proto.end_on_free``: a level hand at a table's height collides at every Δl): the grasp point lies on the axis within `behind_max` (0.025 m) of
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
    geo = tool_sections(mesh, d) if mesh is not None else None
    if geo is not None:
        s_hi, s_lo = geo.hi, geo.lo
    else:
        s_hi = float(np.asarray(descriptor.ends[0].tip) @ d)
        s_lo = float(np.asarray(descriptor.ends[1].tip) @ d)
    need = proto.lever
    check_w = proto.directions[1] < 0

    cands = []  # (sign, region, contact point, push direction, kind-specific note)
    needs_of: dict[int, tuple[float, float]] = {}  # a tilted flat face's region (by id) -> (end-on, side) need
    depth_of: dict[int, float] = {}  # a hook region (by id) -> how far it reaches beyond the shaft
    kind = proto.contact
    if kind in ("flat-end", "sharp-end"):
        attr = "flat" if kind == "flat-end" else "sharp"
        for e in descriptor.ends:
            if getattr(e, attr):
                cands.append((e.sign, e.region, np.asarray(e.region.centre, float),
                              np.asarray(e.region.direction, float), f"{attr} end at {'+' if e.sign > 0 else '-'}axis"))
        if attr == "flat":
            _more_flat_ends(descriptor, d, geo, cands, needs_of, proto.lever, proto.side_need, max_tilt)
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
    need_all = need
    for sign, region, pt, push, label in cands:
        need, need_side = needs_of.get(id(region), (need_all, need_s))
        if "side" in holds:
            su, sb = _side_uses(geo, descriptor, sign, region, pt, push, label, kind, need_side, proto, gs,
                                check_w)
        else:
            su, sb = [], []
        if "end-on" not in holds or not proto.end_on_free:
            if "end-on" in holds:  # the arm collides at every Δl with a tool held straight out of the fingers
                blockers.append(f"{label}: end-on: no collision-free arm configuration reaches the hardest target "
                                f"with a tool held straight out of the fingers (the prototype's end-on loops); "
                                f"only a side hold can serve")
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
    return Verdict(accepted, tuple(reasons), uses if accepted else [], tuple(blockers))
