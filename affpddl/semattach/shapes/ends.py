"""A tool's working ends from its surface alone: every planar face that can meet an object square-on, and the
exact inner face of a hook.

    planar_faces(mesh)                      -> [Face]      the mesh's planar patches (any vertex or face order)
    flat_faces(mesh, axis, c, lo, hi, th)   -> (FlatFace,) the faces a push can be made with
    inner_face(mesh, sd, u, c, off, ...)    -> (Face, deg) a hook's inner face and opening angle (None: none)

Conventions (tool frame, metres; `axis` d is the shaft's unit axis through the point c, its ends at s = lo and
s = hi along d; the tool's length L = hi - lo):

* **Planar face.** Adjacent triangles whose normals differ by less than ``face_angle`` (20°) are joined; a
  group is a face when ``face_share`` (90 %) of its area has normals within ``face_spread`` (8°) of its
  area-weighted normal and every vertex lies within ``face_tol`` (1 mm) of its plane (a jittered mesh's small
  triangles tilt by more than 8° while staying on the plane). A curved surface never passes for a face:
  tessellated finely its triangles join into one group that is not planar; coarsely (facets turning by
  20–25°, a prism of 15 to 18 sides), each facet's boundary is mostly *smooth* (more than ``smooth_share``,
  half, of its length on edges where the surface turns by less than ``smooth_angle``, 25°), where a real
  face's edges are corners. Its centre is the area-weighted centroid; its extents are the in-plane sizes along the
  principal directions of its vertices (longest first).
* **Flat end** (`FlatFace`): a face at an extremity that can meet an object square-on: (a) nothing of the tool
  lies more than ``support_tol`` (2 mm) beyond its plane along its normal (it is a supporting plane of the
  whole tool: an object pressed on it touches it first), or at most tan(``support_deg``, 3°) times its longest
  extent (a corner standing out at a bend tilts the contact by at most 3°; ``standoff`` says by how much);
  (b) its centre lies within ``end_zone`` (20 %) of the length from an end (``sign``: that end, +1 at hi;
  where both zones hold, the end its normal faces);
  (c) its longest extent is at least ``flat_width`` (12 mm: a line of contact across the object; a round end
  at the thesis predicate's own 10 mm limit, an umbrella's Ø10 mm ferrule, is left to it) and its area
  at least ``flat_area`` (20 mm²): a spatula's blade 3 mm thick qualifies by its 45 mm edge. Whether it is
  *usable* depends on how the tool is held: ``tilt`` is the angle between its normal and the use axis
  sign·d (0: an end face; 30°: the back of an L-hook's arm bent at 60° or 120°; 90°: a face along the side, a
  hammer's striking face). ``lever(g)`` = (centre - g)·normal is the reach along the push of a grasp point g;
  ``reach`` is that lever from the opposite end of the axis, the longest any grasp on the axis gives.
* **Hook inner face**: the surface that holds an object pulled back: triangles whose normal lies within
  ``catch_deg`` (65°) of -sd (sd: the axis toward the hook's end), reaching beyond ``off`` from the axis along
  the hook's lateral direction u. The largest planar face made only of such triangles is the inner face
  (exact: its plane, centre and normal); a curved crook has none and gets the area-weighted centroid and mean
  normal of the catching triangles whose centres lie beyond ``off`` instead (``planar`` False). ``opening`` is
  the interior angle of the hook between the handle (-sd) and the arm (the inner face's direction away from
  the axis, in the plane of sd and u): < 90° barbed (the arm turns back toward the handle), 90° square, > 90° open.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh

__all__ = ["Face", "FlatFace", "EndThresholds", "planar_faces", "flat_faces", "inner_face"]


@dataclass(frozen=True)
class EndThresholds:
    face_angle: float = 20.0  # degrees between adjacent triangles joined into one face
    face_spread: float = 8.0  # degrees from the face's normal within which ...
    face_share: float = 0.9  # ... this share of its area lies (small triangles of a jittered mesh may not)
    face_tol: float = 0.001  # m: vertices off the face's plane
    smooth_angle: float = 25.0  # degrees: a boundary edge where the surface turns less is smooth ...
    smooth_share: float = 0.5  # ... and a patch with more of its boundary smooth is a facet of a curve
    support_tol: float = 0.002  # m: how far the tool may stand beyond a flat end's plane ...
    support_deg: float = 3.0  # ... or, over the face's longest extent, at this angle (a bend's corner)
    end_zone: float = 0.20  # fraction of the length from an end
    flat_width: float = 0.012  # m: the face's longest extent
    flat_area: float = 2e-5  # m²
    catch_deg: float = 65.0  # a hook's catching surface: its normal within this of the pull


@dataclass(frozen=True)
class Face:
    """A planar patch of the surface."""

    centre: tuple[float, float, float]
    normal: tuple[float, float, float]  # outward
    area: float
    extents: tuple[float, float]  # in-plane, longest first
    faces: tuple[int, ...]  # triangle indices (sorted)
    planar: bool = True


@dataclass(frozen=True)
class FlatFace:
    """A flat end: a face that can meet an object square-on (see the module's conventions)."""

    sign: int  # the end of the tool axis it is at (+1: the +axis end)
    centre: tuple[float, float, float]
    normal: tuple[float, float, float]
    area: float
    extents: tuple[float, float]
    tilt: float  # degrees between the normal and sign * axis
    reach: float  # lever along the normal from the opposite end of the axis (m)
    standoff: float  # how far the rest of the tool stands beyond its plane (m, <= support_tol)
    reason: str
    faces: tuple[int, ...] = ()  # its triangles in the mesh

    def lever(self, g) -> float:
        return float((np.asarray(self.centre) - np.asarray(g, float)) @ np.asarray(self.normal))


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v)
    return v / n if n > 0 else v


def planar_faces(mesh: trimesh.Trimesh, th: EndThresholds = EndThresholds()) -> list[Face]:
    """The mesh's planar patches, largest first (ties by centre): independent of vertex and face order."""
    F = np.asarray(mesh.faces)
    if len(F) == 0:
        return []
    normals = np.asarray(mesh.face_normals)
    areas = np.asarray(mesh.area_faces)
    adj = np.asarray(mesh.face_adjacency)
    ang = np.asarray(mesh.face_adjacency_angles)
    parent = np.arange(len(F))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for (a, b) in adj[ang < math.radians(th.face_angle)]:
        ra, rb = find(int(a)), find(int(b))
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)
    roots = np.array([find(i) for i in range(len(F))])
    V = np.asarray(mesh.vertices)
    # boundary edges between groups: their length, and whether the surface turns there by less than
    # smooth_angle (a facet of a tessellated curve has such edges along its length)
    E = np.asarray(mesh.face_adjacency_edges)
    elen = np.linalg.norm(V[E[:, 0]] - V[E[:, 1]], axis=1) if len(E) else np.zeros(0)
    cut = roots[adj[:, 0]] != roots[adj[:, 1]] if len(adj) else np.zeros(0, bool)
    smooth = ang < math.radians(th.smooth_angle)
    perim, soft = np.zeros(len(F)), np.zeros(len(F))
    for side in (0, 1):
        np.add.at(perim, roots[adj[cut, side]], elen[cut])
        np.add.at(soft, roots[adj[cut & smooth, side]], elen[cut & smooth])
    tri_c = V[F].mean(axis=1)
    out: list[Face] = []
    cos_spread = math.cos(math.radians(th.face_spread))
    for r in np.unique(roots):
        idx = np.flatnonzero(roots == r)
        w = areas[idx]
        A = float(w.sum())
        if A <= 0 or soft[r] > th.smooth_share * perim[r]:
            continue
        n = _unit((normals[idx] * w[:, None]).sum(axis=0))
        if float(w[normals[idx] @ n >= cos_spread].sum()) < th.face_share * A:
            continue
        c = (tri_c[idx] * w[:, None]).sum(axis=0) / A
        P = V[np.unique(F[idx])]
        if np.max(np.abs((P - c) @ n)) > th.face_tol:
            continue
        Q = P - c
        Q = Q - np.outer(Q @ n, n)
        _, _, Vt = np.linalg.svd(Q, full_matrices=False)
        proj = Q @ Vt[:2].T
        ext = sorted((float(e) for e in proj.max(axis=0) - proj.min(axis=0)), reverse=True)
        out.append(Face(tuple(float(x) for x in c), tuple(float(x) for x in n), A, (ext[0], ext[1]),
                        tuple(int(i) for i in idx)))
    out.sort(key=lambda f: (-round(f.area, 9), tuple(round(x, 6) for x in f.centre)))
    return out


def flat_faces(mesh: trimesh.Trimesh, axis, c, lo: float, hi: float, th: EndThresholds = EndThresholds(),
               faces: list[Face] | None = None) -> tuple[FlatFace, ...]:
    """Every flat end of the tool (module conventions), ordered by end (+axis first), then by tilt, then by
    the longer reach."""
    d = _unit(np.asarray(axis, float))
    c = np.asarray(c, float)
    V = np.asarray(mesh.vertices)
    L = hi - lo
    out = []
    for f in faces if faces is not None else planar_faces(mesh, th):
        n, fc = np.asarray(f.normal), np.asarray(f.centre)
        if f.extents[0] < th.flat_width or f.area < th.flat_area:
            continue
        standoff = float(np.max(V @ n) - fc @ n)
        if standoff > max(th.support_tol, math.tan(math.radians(th.support_deg)) * f.extents[0]):
            continue
        s = float(fc @ d)
        near_hi, near_lo = s >= hi - th.end_zone * L, s <= lo + th.end_zone * L
        if not (near_hi or near_lo):
            continue
        sign = (1 if float(n @ d) >= 0 else -1) if (near_hi and near_lo) else (1 if near_hi else -1)
        cos_t = float(np.clip(n @ (sign * d), -1.0, 1.0))
        tilt = math.degrees(math.acos(cos_t))
        rear = c + ((lo if sign > 0 else hi) - float(c @ d)) * d
        reach = float((fc - rear) @ n)
        name = "+axis" if sign > 0 else "-axis"
        reason = (f"flat face at {name}: {f.extents[0] * 1000:.0f} × {f.extents[1] * 1000:.0f} mm, normal "
                  f"{tilt:.0f}° from the axis, reach {reach:.3f} m from the far end")
        out.append(FlatFace(sign, f.centre, f.normal, f.area, f.extents, tilt, reach, max(standoff, 0.0), reason,
                            f.faces))
    out.sort(key=lambda e: (-e.sign, round(e.tilt, 1), -round(e.reach, 4), tuple(round(x, 5) for x in e.centre)))
    return tuple(out)


def inner_face(mesh: trimesh.Trimesh, sd, u, c, off: float, s_min: float = -math.inf,
               th: EndThresholds = EndThresholds(), faces: list[Face] | None = None
               ) -> tuple[Face | None, float | None]:
    """A hook's inner face: the surface reaching beyond lateral offset `off` from the axis line through c
    along u, at axial coordinates (along sd) of at least `s_min`, that faces back toward the grasp (sd: the
    axis toward the hook's end, u: the hook's lateral direction); and the hook's opening angle (degrees).
    (None, None) when no surface there faces back."""
    sd, u, c = _unit(np.asarray(sd, float)), _unit(np.asarray(u, float)), np.asarray(c, float)
    V, F = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    normals, areas = np.asarray(mesh.face_normals), np.asarray(mesh.area_faces)
    tri = V[F]
    lat = (tri - c) @ u
    ax = tri @ sd
    cos_c = math.cos(math.radians(th.catch_deg))
    back = (normals @ (-sd) >= cos_c) & (ax.min(axis=1) >= s_min - 1e-9)
    chosen = None
    for f in faces if faces is not None else planar_faces(mesh, th):
        idx = np.asarray(f.faces)
        if back[idx].all() and lat[idx].max() > off and (chosen is None or f.area > chosen.area):
            chosen = f
    if chosen is None:  # a curved crook: the catching triangles beyond `off` together
        idx = np.flatnonzero(back & (lat.mean(axis=1) >= off))
        if len(idx) == 0:
            return None, None
        w = areas[idx]
        cc = (tri[idx].mean(axis=1) * w[:, None]).sum(axis=0) / w.sum()
        n = _unit((normals[idx] * w[:, None]).sum(axis=0))
        chosen = Face(tuple(float(x) for x in cc), tuple(float(x) for x in n), float(w.sum()), (0.0, 0.0),
                      tuple(int(i) for i in idx), planar=False)
    n = np.asarray(chosen.normal)
    # the arm runs along the inner face, away from the axis: in the plane of sd and u, normal to the face's
    # normal, with a positive component along u
    m_sd, m_u = float(n @ sd), float(n @ u)
    arm = -m_u * sd + m_sd * u
    if arm @ u < 0:
        arm = -arm
    opening = math.degrees(math.acos(float(np.clip(_unit(arm) @ (-sd), -1.0, 1.0))))
    return chosen, opening
