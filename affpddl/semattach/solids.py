"""The world's solids and their collision pieces: `Solid` (a body or obstacle: its watertight mesh and convex
pieces), `RegionGeometry`, the errors of bad geometry (`GeometryError`) and the limits and tolerances they are
checked against; the convex pieces' swept hulls, their placements, and whether points lie inside a mesh.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable

import numpy as np
import trimesh

from affpddl.semattach.kinematics import coal

CONTACT_TOL = 0.002  # m: an overlap up to this is contact, not collision
MAX_FACES = 200_000
MAX_COORDINATE = 1e4  # m: a position or size beyond this is a slip of units, not a scene (and overflows products)
MIN_SIZE = 1e-6  # m: a primitive size or mesh extent below this is degenerate (trimesh merges closer vertices)
ROUND_SECTIONS = 64  # cylinder meshes and the circumscribed prisms of their sweeps
SPHERE_SUBDIVISIONS = 3  # icosphere: 1280 faces
COACD_THRESHOLD = 0.05
MAX_FILL_FRACTION = 0.2  # hole filling may add at most this fraction of the surface area
# is_slidable: the patch of mesh vertices within PATCH_BAND of the lowest point must cover MIN_PATCH_AREA and
# hardly grow when the band widens to PATCH_BAND_WIDE (a flat face does not grow; a curved one grows like
# sqrt(band) across a cylinder and like band on a sphere)
PATCH_BAND = 0.001
PATCH_BAND_WIDE = 0.005
MIN_PATCH_AREA = 1e-4  # m^2 (1 cm^2)
MIN_PATCH_RATIO = 0.7
# is_rollable: RMS of the sine of the angle between the surface normal and the axis-radius plane
REVOLUTION_RMS = 0.08
HORIZONTAL_AXIS = math.sin(math.radians(5.0))


class GeometryError(ValueError):
    """A fault in the user's geometry (a bad mesh file, a body inside a wall, a robot's URDF); `span` is the scene
    entry's.  A ValueError, as the robot model's checks of its joints were before they were given a position."""

    def __init__(self, message: str, span=None) -> None:
        super().__init__(message)
        self.message = message
        self.span = span

    def __str__(self) -> str:
        return f"{self.span}: {self.message}" if self.span is not None else self.message

    def to_diagnostic(self):
        from affpddl.diagnostics import Diagnostic, Severity
        return Diagnostic(Severity.ERROR, self.span, self.message)


@dataclass(frozen=True, eq=False)
class Solid:
    """A body or an obstacle: its surface, its convex collision pieces and its initial pose."""

    name: str
    kind: str  # "body" | "obstacle"
    mesh: trimesh.Trimesh  # in the solid's own frame, watertight
    pieces: tuple  # ((coal shape, 4x4 placement in the solid's frame), ...)
    pose: np.ndarray  # 4x4 initial world pose
    mass: float | None = None
    properties: dict = field(default_factory=dict)
    span: object = None


@dataclass(frozen=True, eq=False)
class RegionGeometry:
    """A region of the scene: a shape at a pose.  `contains` decides on the exact shape (a mesh by ray parity)."""

    name: str
    pose: np.ndarray
    centre: np.ndarray
    mesh: trimesh.Trimesh  # in the world frame
    span: object = None
    _parts: tuple = ()  # ((kind, params, 4x4 in the region frame), ...)

    def contains(self, point) -> bool:
        return bool(self.contains_points(np.asarray(point, dtype=float).reshape(1, 3))[0])

    def contains_points(self, points) -> np.ndarray:
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        inside = np.zeros(len(p), dtype=bool)
        for kind, params, local in self._parts:
            inv = np.linalg.inv(self.pose @ local)
            q = p @ inv[:3, :3].T + inv[:3, 3]
            eps = 1e-9
            if kind == "box":
                inside |= np.all(np.abs(q) <= np.asarray(params) / 2 + eps, axis=1)
            elif kind == "sphere":
                inside |= np.einsum("ij,ij->i", q, q) <= (params[0] + eps) ** 2
            elif kind == "cylinder":
                r, length = params
                inside |= (q[:, 0] ** 2 + q[:, 1] ** 2 <= (r + eps) ** 2) & (np.abs(q[:, 2]) <= length / 2 + eps)
            elif kind == "capsule":
                r, length = params
                z = np.clip(q[:, 2], -length / 2, length / 2)
                dz = q[:, 2] - z
                inside |= q[:, 0] ** 2 + q[:, 1] ** 2 + dz ** 2 <= (r + eps) ** 2
            else:  # a mesh, in its part frame
                inside |= _points_in_mesh(q, params)
        return inside


# --------------------------------------------------------------------------------------------- internals --
class _Piece:
    """One convex collision piece and what the queries need of it."""

    __slots__ = ("kind", "shape", "local", "radius", "length", "inflate", "sweep_local", "corners", "swept",
                 "swept_buf", "n")

    def __init__(self, kind: str, shape, local: np.ndarray, sweep_local: np.ndarray, radius: float = 0.0,
                 length: float = 0.0, lo=None, hi=None) -> None:
        self.kind = kind  # box | sphere | capsule | cylinder | convex
        self.shape = shape
        self.local = local
        self.radius = radius  # sphere / capsule / cylinder radius
        self.length = length  # capsule / cylinder length
        # spheres and capsules are their sweep points inflated by their radius (coal's swept-sphere radius)
        self.inflate = radius if kind in ("sphere", "capsule") else 0.0
        self.sweep_local = np.ascontiguousarray(sweep_local, dtype=float)  # in the piece frame
        if lo is None:
            lo, hi = self.sweep_local.min(axis=0) - self.inflate, self.sweep_local.max(axis=0) + self.inflate
        self.corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        self.n = len(self.sweep_local)
        self.swept, self.swept_buf = _swept_convex(self.sweep_local, self.inflate)


def _vec3s(points: Iterable) -> "coal.StdVec_Vec3s":
    v = coal.StdVec_Vec3s()
    v.extend([np.asarray(p, dtype=float) for p in points])
    return v


def _swept_convex(verts: np.ndarray, radius: float):
    """A coal Convex of 2n points (the piece's vertices at the start and at the end of a translation) whose
    neighbour graph contains the hull edges of the swept hull for every translation: the piece's own hull
    edges in both copies and the edges v -> v + d."""
    pts = np.vstack([verts, verts])
    convex = coal.Convex(_vec3s(pts), _swept_triangles(verts))  # the Convex keeps a copy of the triangles
    if radius > 0:
        convex.setSweptSphereRadius(float(radius))
    return convex, convex.points()


_TRIANGLES: dict[bytes, "coal.StdVec_Triangle"] = {}


def _swept_triangles(verts: np.ndarray) -> "coal.StdVec_Triangle":
    """The triangles of `_swept_convex`'s neighbour graph for these points, memoised by their bytes (every
    backend builds its solids anew; Qhull and the loop below give the same triangles for the same points)."""
    key = np.ascontiguousarray(verts, dtype=np.float64).tobytes()
    tris = _TRIANGLES.get(key)
    if tris is not None:
        return tris
    n = len(verts)
    tris = coal.StdVec_Triangle()
    if n >= 4:
        from scipy.spatial import ConvexHull
        try:
            hull = ConvexHull(verts)
            simplices = hull.simplices
        except Exception:  # flat or degenerate: few points, brute-force support is used (<= 32 points)
            simplices = np.zeros((0, 3), dtype=int)
        edges = set()
        for a, b, c in simplices:
            a, b, c = int(a), int(b), int(c)
            tris.append(coal.Triangle(a, b, c))
            tris.append(coal.Triangle(a + n, b + n, c + n))
            for u, w in ((a, b), (b, c), (c, a)):
                edges.add((min(u, w), max(u, w)))
        for u, w in sorted(edges):
            tris.append(coal.Triangle(u, w, w + n))
            tris.append(coal.Triangle(u, w + n, u + n))
    elif n in (2, 3):
        idx = list(range(n))
        for u in idx:
            for w in idx:
                if u < w:
                    tris.append(coal.Triangle(u, w, w + n))
                    tris.append(coal.Triangle(u, w + n, u + n))
    if n == 1:  # a point pair: the support is brute force
        tris = coal.StdVec_Triangle()
    if len(_TRIANGLES) > 4096:
        _TRIANGLES.clear()
    _TRIANGLES[key] = tris
    return tris


class _Placed:
    """A solid's pieces at one world pose."""

    __slots__ = ("mats", "tfs", "aabbs", "box")

    def __init__(self, pieces: list[_Piece], pose: np.ndarray) -> None:
        self.mats = [pose @ p.local for p in pieces]
        self.tfs = [coal.Transform3s(m[:3, :3].copy(), m[:3, 3].copy()) for m in self.mats]
        aabbs = np.empty((len(pieces), 6))
        for i, (p, m) in enumerate(zip(pieces, self.mats)):
            w = p.corners @ m[:3, :3].T + m[:3, 3]
            aabbs[i, :3] = w.min(axis=0)
            aabbs[i, 3:] = w.max(axis=0)
        self.aabbs = aabbs
        self.box = np.concatenate([aabbs[:, :3].min(axis=0), aabbs[:, 3:].max(axis=0)])


def _overlap(a: np.ndarray, b: np.ndarray, margin: float = 0.0) -> bool:
    return bool(a[0] <= b[3] + margin and b[0] <= a[3] + margin and a[1] <= b[4] + margin
                and b[1] <= a[4] + margin and a[2] <= b[5] + margin and b[2] <= a[5] + margin)


def _overlaps(a: np.ndarray, boxes: np.ndarray, margin: float = 0.0) -> np.ndarray:
    return np.all(a[:3] <= boxes[:, 3:] + margin, axis=1) & np.all(boxes[:, :3] <= a[3:] + margin, axis=1)


def _finite(values) -> bool:
    try:
        return all(math.isfinite(float(v)) for v in values)
    except (TypeError, ValueError):
        return False


# ------------------------------------------------------------------------------------------- geometry --
def _as_pose(pose) -> np.ndarray:
    if isinstance(pose, np.ndarray) and pose.dtype == np.float64 and pose.shape == (4, 4) and pose.flags.c_contiguous:
        return pose
    return np.ascontiguousarray(pose, dtype=float).reshape(4, 4)


def _transform(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    return p @ pose[:3, :3].T + pose[:3, 3]


def _box_gap(a: np.ndarray, b: np.ndarray) -> float:
    gap = np.maximum(0.0, np.maximum(a[:3] - b[3:], b[:3] - a[3:]))
    return float(np.linalg.norm(gap))


def _ray_params(origins: np.ndarray, direction: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """(k, m) ray parameters t of the hits of rays origin + t direction with the triangles (inf: no hit)."""
    v0, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    p = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-18
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = origins[:, None, :] - v0[None, :, :]
    u = np.einsum("kmd,md->km", s, p) * inv
    q = np.cross(s, e1[None, :, :])
    v = (q @ direction) * inv
    t = np.einsum("kmd,md->km", q, e2) * inv
    eps = 1e-12
    hit = ok[None, :] & (u >= -eps) & (v >= -eps) & (u + v <= 1 + eps) & (t >= 0)
    return np.where(hit, t, np.inf)


def _chunks(k: int, m: int):
    step = max(1, 2_000_000 // max(m, 1))
    for i in range(0, k, step):
        yield slice(i, min(k, i + step))


_PARITY_DIR = np.array([0.5773, 0.3141, 0.7536])
_PARITY_DIR = _PARITY_DIR / np.linalg.norm(_PARITY_DIR)


def _points_in_mesh(points: np.ndarray, mesh: trimesh.Trimesh) -> np.ndarray:
    """Whether each point is inside the closed mesh: the parity of a ray's crossings, the ray in a direction no
    axis-aligned edge or face of a modelled shape is likely to contain."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    tri = np.asarray(mesh.triangles)
    out = np.zeros(len(points), dtype=bool)
    lo, hi = mesh.bounds
    cand = np.all(points >= lo - 1e-9, axis=1) & np.all(points <= hi + 1e-9, axis=1)
    idx = np.nonzero(cand)[0]
    for sl in _chunks(len(idx), len(tri)):
        t = _ray_params(points[idx[sl]], _PARITY_DIR, tri)
        out[idx[sl]] = (np.isfinite(t) & (t > 1e-12)).sum(axis=1) % 2 == 1
    return out
