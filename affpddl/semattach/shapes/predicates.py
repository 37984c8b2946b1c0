"""Tool descriptors from surface geometry alone: length, width, hook, flat end, sharp end.

Rules (measured in notes/shapes.md on labelled synthetic tools):

* tool axis: the long axis of the *shaft* — the part with the largest superquadric half-extent; length is the
  mesh's extent along it; width/thickness the shaft's extents across it; `envelope` the whole tool's.
* hook: a part other than the shaft that lies within 20 % of the length from one end and reaches
  ≥ 0.03 m beyond the shaft surface (measured along the part's own lateral direction), and whose surface
  there holds an object pulled back: an inner face beyond half that reach whose normal lies within 65° of
  the pull (ends.inner_face; a bend that only deflects the shaft has none). Any arm angle qualifies, barbed
  (the arm turned back toward the handle, opening < 90°) or open (> 90°); ``HookDescriptor.inner`` is the
  exact inner face and ``opening`` its interior angle with the handle.
* ends: the end part reaches furthest along ±axis (ties within 3 mm: the one best aligned with the axis).
  Cuts are normal to the end part's long axis when that is within 35° of the tool axis, else normal to the
  tool axis, 3 mm and 12 mm behind the tip; the area ratio A(3)/A(12) decides. Flat: ratio ≥ 0.85 and the
  face ≥ 10 mm wide. Sharp: ratio < 0.2 and the end part aligned with the tool axis.
* flat faces (``ToolDescriptor.flats``, ends.flat_faces): every planar face at an extremity that an object can
  meet square-on, whatever its direction (a blade's 3 mm edge, the back or the tip of a hook's arm, a hammer's
  face); the two axis ends above are the thesis's predicates, these are every end a push can be made with.
"""

from __future__ import annotations

import hashlib
import math

from dataclasses import dataclass, field

import numpy as np
import trimesh

from . import stored
from .ends import EndThresholds, Face, FlatFace, flat_faces, inner_face, planar_faces
from .parts import Part, PartAnalysis, analyse_parts, mesh_key

__all__ = ["Region", "EndDescriptor", "HookDescriptor", "ToolDescriptor", "describe_tool", "Thresholds", "Face",
           "FlatFace"]


@dataclass(frozen=True)
class Thresholds:
    end_zone: float = 0.20  # fraction of the length from an end where a hook part must lie
    hook_reach: float = 0.03  # m beyond the shaft surface
    stick_ratio: float = 2.0  # long / mid extent of a stick-like part
    near_cut: float = 0.003  # m behind the tip
    far_cut: float = 0.012
    flat_ratio: float = 0.85
    flat_width: float = 0.010
    sharp_ratio: float = 0.20
    aligned_deg: float = 35.0
    tie: float = 0.003
    ends: EndThresholds = EndThresholds()  # planar faces, flat faces, a hook's inner face


@dataclass(frozen=True)
class Region:
    """A contact region: centre, unit direction (outward normal of an end face, or a hook's reach), size."""

    centre: tuple[float, float, float]
    direction: tuple[float, float, float]
    size: float
    part: int


@dataclass(frozen=True)
class EndDescriptor:
    sign: int  # +1 or -1 along the tool axis
    tip: tuple[float, float, float]
    flat: bool
    sharp: bool
    area_ratio: float
    face_width: float
    aligned: bool
    region: Region
    reason: str


@dataclass(frozen=True)
class HookDescriptor:
    sign: int
    reach: float  # m beyond the shaft surface
    angle: float | None  # degrees between the part's long axis and the shaft (None: not stick-like)
    region: Region
    reason: str
    inner: Face | None = None  # the face that holds an object pulled back (exact where it is planar)
    opening: float | None = None  # the hook's interior angle with the handle (deg): < 90 barbed, > 90 open


@dataclass(frozen=True)
class ToolDescriptor:
    axis: tuple[float, float, float]
    length: float
    width: float
    thickness: float
    envelope: float  # largest extent across the axis of the whole tool
    ends: tuple[EndDescriptor, EndDescriptor]  # (+axis end, -axis end)
    hooks: tuple[HookDescriptor, ...]
    n_parts: int
    reasons: tuple[str, ...] = field(default=())
    flats: tuple[FlatFace, ...] = field(default=())  # every flat end (ends.flat_faces), +axis end first

    @property
    def has_hook(self) -> bool:
        return bool(self.hooks)

    @property
    def has_flat_end(self) -> bool:
        return any(e.flat for e in self.ends)

    @property
    def has_sharp_end(self) -> bool:
        return any(e.sharp for e in self.ends)

    def explain(self) -> str:
        return "\n".join(self.reasons)


def _axis_sign(d: np.ndarray) -> np.ndarray:
    return d if d[np.argmax(np.abs(d))] >= 0 else -d


def _frame(part: Part) -> tuple[np.ndarray, np.ndarray]:
    """Axes of the part's superquadric, longest first, and the hull's extents along them."""
    axes = np.array([ax for _, ax in part.superquadric.axes_by_size()])
    proj = part.vertices @ axes.T
    return axes, proj.max(axis=0) - proj.min(axis=0)


def _stick(part: Part, th: Thresholds) -> tuple[bool, np.ndarray]:
    axes, ext = _frame(part)
    order = np.argsort(-ext, kind="stable")
    return bool(ext[order[0]] >= th.stick_ratio * ext[order[1]]), axes[order[0]]


def _loops(segments: np.ndarray) -> list[np.ndarray]:
    """Group section segments (M, 2, 3) into connected loops (by shared end points)."""
    pts = segments.reshape(-1, 3)
    keys = np.round(pts / 1e-7).astype(np.int64)
    _, inv = np.unique(keys, axis=0, return_inverse=True)
    inv = inv.reshape(-1, 2)
    parent = np.arange(inv.max() + 1)

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for a, b in inv:
        ra, rb = find(a), find(b)
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)
    roots = np.array([find(a) for a in inv[:, 0]])
    return [segments[roots == r] for r in np.unique(roots)]


def _section(mesh: trimesh.Trimesh, origin: np.ndarray, normal: np.ndarray, near: np.ndarray):
    """Area and width of the cross-section loop nearest to `near` in the plane (origin, normal)."""
    segs, faces = trimesh.intersections.mesh_plane(mesh, normal, origin, return_faces=True)
    if len(segs) == 0:
        return 0.0, 0.0, origin
    # orient every segment counter-clockwise about `normal` (the solid lies to its left)
    fn = mesh.face_normals[faces]
    t = np.cross(normal, fn)
    flip = np.einsum("ij,ij->i", segs[:, 1] - segs[:, 0], t) < 0
    segs = segs.copy()
    segs[flip] = segs[flip][:, ::-1]
    best = None
    for loop in _loops(segs):
        mid = loop.mean(axis=1)
        dist = float(np.min(np.linalg.norm(mid - near, axis=1)))
        if best is None or dist < best[0]:
            best = (dist, loop)
    loop = best[1]
    p1, p2 = loop[:, 0] - origin, loop[:, 1] - origin
    area = abs(0.5 * float(np.einsum("ij,j->", np.cross(p1, p2), normal)))
    pts = loop.reshape(-1, 3)
    c = pts.mean(axis=0)
    q = pts - c
    q = q - np.outer(q @ normal, normal)
    _, _, Vt = np.linalg.svd(q, full_matrices=False)
    proj = q @ Vt[:2].T
    width = float(np.min(proj.max(axis=0) - proj.min(axis=0)))
    return area, width, c


def _lateral(points: np.ndarray, origin: np.ndarray, d: np.ndarray) -> np.ndarray:
    v = points - origin
    return v - np.outer(v @ d, d)


def describe_tool(
    mesh: trimesh.Trimesh, analysis: PartAnalysis | None = None, thresholds: Thresholds = Thresholds(), **kw
) -> ToolDescriptor:
    """Describe a watertight tool mesh (world frame) from its geometry; `kw` goes to `analyse_parts`.
    Memoised by the mesh's geometry, the analysis and the thresholds (descriptors are immutable)."""
    th = thresholds
    an = analysis if analysis is not None else analyse_parts(mesh, **kw)
    memo = (mesh_key(mesh), an.key, th)
    if memo in _MEMO:
        return _MEMO[memo]
    if len(_MEMO) > 256:
        _MEMO.clear()
    # also kept in the analysis cache (shapes.stored), by the same geometry, analysis and thresholds
    key = hashlib.sha1(repr(memo).encode()).hexdigest()
    out = stored.load(key)
    if out is None:
        out = stored.store(key, _describe(mesh, an, th))
    _MEMO[memo] = out
    return out


_MEMO: dict = {}


def _describe(mesh: trimesh.Trimesh, an: PartAnalysis, th: Thresholds) -> ToolDescriptor:
    parts = an.parts
    V = np.asarray(mesh.vertices)
    reasons: list[str] = []
    # the shaft: the longest stick-like part (a skillet's handle, not its wider pan); else the largest part
    sizes = [max(p.superquadric.sizes) for p in parts]
    sticks = [i for i, p in enumerate(parts) if _stick(p, th)[0]]
    main = max(sticks, key=lambda i: (sizes[i], -i)) if sticks else int(np.argmax(sizes))
    shaft = parts[main]
    _, d = _stick(shaft, th)
    d = _axis_sign(d / np.linalg.norm(d))
    proj = V @ d
    lo, hi = float(proj.min()), float(proj.max())
    length = hi - lo
    axes, ext = _frame(shaft)
    across = sorted((float(e) for ax, e in zip(axes, ext) if abs(ax @ d) < 0.7), reverse=True)
    width, thickness = (across + [0.0, 0.0])[:2]
    c0 = shaft.vertices.mean(axis=0)
    lat_all = _lateral(V, c0, d)
    envelope = float(2 * np.max(np.linalg.norm(lat_all, axis=1)))
    faces = planar_faces(mesh, th.ends)
    reasons.append(f"{len(parts)} part(s); shaft = part {main}; length {length * 1000:.0f} mm along the shaft axis, "
                   f"width {width * 1000:.0f} mm, thickness {thickness * 1000:.0f} mm, envelope {envelope * 1000:.0f} mm")

    # --- hooks
    hooks: list[HookDescriptor] = []
    for sign in (1, -1):
        end = hi if sign > 0 else -lo
        for i, p in enumerate(parts):
            if i == main:
                continue
            pp = sign * (p.vertices @ d)
            if pp.max() < end - th.end_zone * length:
                continue
            lat = _lateral(p.vertices, c0, d)
            r = np.linalg.norm(lat, axis=1)
            k = int(np.argmax(r))
            if r[k] < 1e-6:
                continue
            u = lat[k] / r[k]
            # the reach's direction: the farthest vertices' mean direction (a box-like arm has two farthest
            # corners, one either side of its mid-plane: either alone tilts the hook toward it); only ties within
            # 45° of the farthest one (a disc's rim is tied all round)
            tied = (r >= r[k] - 1e-6) & (lat @ u >= r * math.cos(math.pi / 4))
            m = lat[tied].sum(axis=0)
            u = m / np.linalg.norm(m) if np.linalg.norm(m) > 1e-9 else u
            shaft_surface = float(np.max(_lateral(shaft.vertices, c0, d) @ u))
            beyond = float(r[k] - shaft_surface)
            stick, ax = _stick(p, th)
            angle = float(np.degrees(np.arccos(min(1.0, abs(float(ax @ d)))))) if stick else None
            end_name = "+axis" if sign > 0 else "-axis"
            if beyond < th.hook_reach:
                continue
            inner, opening = inner_face(mesh, sign * d, u, c0, shaft_surface + 0.5 * beyond,
                                        s_min=float(pp.min()) - 0.002, th=th.ends, faces=faces)
            if inner is None:
                reasons.append(f"no hook from part {i} at {end_name}: reaches {beyond * 1000:.0f} mm beyond the "
                               f"shaft but no surface there faces back toward the grasp (within "
                               f"{th.ends.catch_deg:.0f}° of the pull)")
                continue
            region = Region(tuple(float(x) for x in p.vertices.mean(axis=0)), tuple(float(x) for x in u),
                            beyond, i)
            how = f", at {angle:.0f}° to the shaft" if angle is not None else " (compact part)"
            kind = "barbed" if opening < 80 else "open" if opening > 100 else "square"
            face = "planar" if inner.planar else "curved"
            reason = (f"hook at {end_name}: part {i} reaches {beyond * 1000:.0f} mm beyond the shaft surface{how}; "
                      f"{face} inner face at {opening:.0f}° to the handle ({kind})")
            hooks.append(HookDescriptor(sign, beyond, angle, region, reason, inner, float(opening)))
            reasons.append(reason)
    if not hooks:
        reasons.append(f"no hook: no part near an end reaches {th.hook_reach * 1000:.0f} mm beyond the shaft "
                       f"with a surface facing back toward the grasp")

    # --- ends
    ends = []
    for sign in (1, -1):
        sd = sign * d
        end = float(np.max(V @ sd))
        reach = [float(np.max(p.vertices @ sd)) for p in parts]
        cands = [i for i, r in enumerate(reach) if r >= max(reach) - th.tie]
        info = {}
        for i in cands:
            stick, ax = _stick(parts[i], th)
            info[i] = (stick, ax, abs(float(ax @ d)) if stick else 0.0)
        ei = max(cands, key=lambda i: (info[i][2], -i))
        stick, ax, cos = info[ei]
        aligned = bool(stick and cos >= np.cos(np.radians(th.aligned_deg))) or (ei == main)
        n = (ax if float(ax @ sd) > 0 else -ax) if (stick and aligned) else sd
        zone = V[(V @ sd) >= end - th.end_zone * length]
        tip = zone[int(np.argmax(zone @ n))]
        a3, w3, c3 = _section(mesh, tip - th.near_cut * n, n, tip - th.near_cut * n)
        a12, _, _ = _section(mesh, tip - th.far_cut * n, n, c3 - (th.far_cut - th.near_cut) * n)
        ratio = a3 / a12 if a12 > 0 else 0.0
        flat = ratio >= th.flat_ratio and w3 >= th.flat_width
        sharp = ratio < th.sharp_ratio and aligned
        name = "+axis" if sign > 0 else "-axis"
        if flat:
            reason = f"flat end at {name}: area ratio {ratio:.2f}, face {w3 * 1000:.0f} mm"
        elif sharp:
            reason = f"sharp end at {name}: area ratio {ratio:.2f} (< {th.sharp_ratio})"
        else:
            why = []
            if ratio < th.flat_ratio:
                why.append(f"area ratio {ratio:.2f} < {th.flat_ratio}")
            elif w3 < th.flat_width:
                why.append(f"face {w3 * 1000:.0f} mm < {th.flat_width * 1000:.0f} mm")
            if ratio < th.sharp_ratio and not aligned:
                why.append("end part not aligned with the tool axis")
            reason = f"end at {name} neither flat nor sharp: " + ", ".join(why or [f"area ratio {ratio:.2f}"])
        centre = c3 + th.near_cut * n
        region = Region(tuple(float(x) for x in centre), tuple(float(x) for x in n), w3, ei)
        ends.append(EndDescriptor(sign, tuple(float(x) for x in tip), flat, sharp, float(ratio), w3, aligned,
                                  region, reason))
        reasons.append(reason)
    flats = flat_faces(mesh, d, c0, lo, hi, th.ends, faces=faces)
    reasons.extend(f.reason for f in flats)
    return ToolDescriptor(tuple(float(x) for x in d), length, width, thickness, envelope, tuple(ends),
                          tuple(hooks), len(parts), tuple(reasons), flats)
