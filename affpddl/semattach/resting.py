"""How solids rest: the lowest point of a placed solid, what it stands on, its contact patch, whether it can slide
(a flat face down) or roll (a surface of revolution on its side).  `Resting` is mixed into `World` (world.py), whose
solids, pieces and placements it reads.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh

from .solids import (HORIZONTAL_AXIS, MIN_PATCH_AREA, MIN_PATCH_RATIO, PATCH_BAND, PATCH_BAND_WIDE, REVOLUTION_RMS,
                     _as_pose, _chunks, _Piece, _transform)


class Resting:
    """The resting queries of `World` (a mixin)."""

    def lowest_z(self, name: str, pose) -> float:
        """The height of the solid's lowest point at `pose` (exact for primitives)."""
        pl = self._placed(name, _as_pose(pose))
        return min(_piece_low(p, m)[2] for p, m in zip(self._pieces[name], pl.mats))

    def _surface(self, name: str, pose: np.ndarray) -> "_Surface":
        """The solid's triangles at `pose`, prepared for vertical ray casts (cached for obstacles)."""
        s = self.solids[name]
        if s.kind == "obstacle" and pose is s.pose:
            surf = self._world_tri.get(name)
            if surf is None:
                surf = self._world_tri[name] = _Surface(_transform(s.mesh.triangles, pose))
            return surf
        key = ("surface", name, pose.tobytes())
        surf = self._cache.get(key)
        if surf is None:
            surf = self._cache[key] = _Surface(_transform(s.mesh.triangles, pose))
            if len(self._cache) > 4096:
                self._cache.popitem(last=False)
        return surf

    def support(self, name: str, pose, poses: dict | None = None, tol: float = 0.005) -> str | None:
        """The obstacle or body the solid at `pose` rests on: the solid whose top surface lies under the
        solid's lowest points within `tol` (above or below).  Of several, the one under most of those points,
        then the highest surface, then the first in scene order."""
        pose = _as_pose(pose)
        pieces = self._pieces[name]
        pl = self._placed(name, pose)
        lows = [_piece_low(p, m) for p, m in zip(pieces, pl.mats)]
        z0 = min(p[2] for p in lows)
        foot = [p for p in lows if p[2] <= z0 + tol]
        verts = _transform(self.solids[name].mesh.vertices, pose)
        band = verts[verts[:, 2] <= z0 + PATCH_BAND]
        if len(band) > 16:
            band = band[np.linspace(0, len(band) - 1, 16).astype(int)]
        pts = np.vstack([np.asarray(foot), band]) if len(band) else np.asarray(foot)
        lo_xy, hi_xy = pts[:, :2].min(axis=0), pts[:, :2].max(axis=0)
        best = None
        for order, (other, opose, opl) in enumerate(self._others(name, poses, ())):
            b = opl.box
            if b[0] > hi_xy[0] or b[3] < lo_xy[0] or b[1] > hi_xy[1] or b[4] < lo_xy[1]:
                continue
            if b[5] < z0 - tol or b[2] > z0 + tol:
                continue
            t = self._surface(other, opose).drop(pts[:, :2], z0 + tol)
            ok = t <= 2 * tol
            count = int(ok.sum())
            if not count:
                continue
            top = z0 + tol - float(np.min(t[ok]))
            key = (-count, -top, order)
            if best is None or key < best[0]:
                best = (key, other)
        return None if best is None else best[1]

    def contact_patch(self, name: str, pose, band: float = PATCH_BAND) -> float:
        """Area (m^2) of the convex hull of the mesh vertices within `band` of the solid's lowest vertex."""
        v = _transform(self.solids[name].mesh.vertices, _as_pose(pose))
        z = v[:, 2].min()
        return _area2d(v[v[:, 2] <= z + band, :2])

    def is_slidable(self, name: str, pose, poses: dict | None = None) -> bool:
        """Whether the solid rests on a support with a contact patch, not a point or a line: the mesh vertices
        within 1 mm of its lowest point span at least 1 cm^2, and that patch does not grow by more than 1/0.7
        when the band widens to 5 mm (a flat face does not grow; the strip under a lying cylinder grows like
        sqrt(band) even on a faceted mesh, a sphere's cap like band)."""
        pose = _as_pose(pose)
        if self.support(name, pose, poses) is None:
            return False
        v = _transform(self.solids[name].mesh.vertices, pose)
        z = v[:, 2].min()
        a1 = _area2d(v[v[:, 2] <= z + PATCH_BAND, :2])
        if a1 < MIN_PATCH_AREA:
            return False
        a5 = _area2d(v[v[:, 2] <= z + PATCH_BAND_WIDE, :2])
        return a1 >= MIN_PATCH_RATIO * a5

    def revolution_axes(self, name: str) -> np.ndarray:
        """Unit axes (rows, in the solid's frame, through its centre of mass) about which its mesh is a
        surface of revolution: none, one, or three for a sphere.  From the mesh only: on a surface of
        revolution the normal n at a point p has no azimuthal component, a . ((p - c) x n) = 0, so the axis is
        the least eigenvector of sum w m m^T, m = (p - c) x n over surface samples, and it is accepted when the
        RMS sine of the azimuthal angle is below 0.08 (a 32-gon prism passes, a box does not)."""
        axes = self._revolution.get(name)
        if axes is None:
            axes = self._revolution[name] = _revolution_axes(self.solids[name].mesh)
        return axes

    def is_rollable(self, name: str, pose) -> bool:
        """Whether the solid at `pose` is a surface of revolution about a horizontal axis (within 5 degrees):
        it rests on its round side (a sphere; a cylinder, a rod, a screwdriver lying down)."""
        axes = self.revolution_axes(name)
        if len(axes) == 0:
            return False
        if len(axes) >= 2:  # symmetric about two axes: about all (a sphere), and some of them are horizontal
            return True
        a = _as_pose(pose)[:3, :3] @ axes[0]
        return abs(float(a[2])) <= HORIZONTAL_AXIS


def _piece_low(p: _Piece, m: np.ndarray) -> np.ndarray:
    """The piece's lowest point in the world (one of them when a face or an edge is lowest: their middle)."""
    R, t = m[:3, :3], m[:3, 3]
    if p.kind == "cylinder":
        a = R[:, 2]
        az = float(a[2])
        end = t - (p.length / 2) * math.copysign(1.0, az) * a if abs(az) > 1e-12 else t.copy()
        down = np.array([0.0, 0.0, -1.0]) + az * a  # -z made perpendicular to the axis
        norm = float(np.linalg.norm(down))
        return end if norm < 1e-9 else end + p.radius * down / norm
    w = p.sweep_local @ R.T + t
    z = w[:, 2]
    low = w[z <= z.min() + 1e-9].mean(axis=0)
    if p.inflate:
        low = low - np.array([0.0, 0.0, p.inflate])
    return low


def _area2d(xy: np.ndarray) -> float:
    if len(xy) < 3:
        return 0.0
    from scipy.spatial import ConvexHull
    try:
        return float(ConvexHull(xy).volume)
    except Exception:  # collinear or coincident points
        return 0.0


_SAMPLE_BARY = np.array([[1 / 3, 1 / 3, 1 / 3], [2 / 3, 1 / 6, 1 / 6], [1 / 6, 2 / 3, 1 / 6], [1 / 6, 1 / 6, 2 / 3]])


def _revolution_axes(mesh: trimesh.Trimesh) -> np.ndarray:
    tri = np.asarray(mesh.triangles)
    normals = np.asarray(mesh.face_normals)
    areas = np.asarray(mesh.area_faces)
    c = np.asarray(mesh.center_mass if mesh.is_volume else mesh.centroid)
    pts = np.einsum("sk,fkd->fsd", _SAMPLE_BARY, tri).reshape(-1, 3) - c
    nrm = np.repeat(normals, len(_SAMPLE_BARY), axis=0)
    w = np.repeat(areas / len(_SAMPLE_BARY), len(_SAMPLE_BARY))
    m = np.cross(pts, nrm)
    M = (m * w[:, None]).T @ m
    _, vecs = np.linalg.eigh(M)
    axes = []
    for k in range(3):
        a = vecs[:, k]
        radial = pts - np.outer(pts @ a, a)
        rho2 = np.einsum("ij,ij->i", radial, radial)
        denom = float(w @ rho2)
        if denom <= 1e-18:
            continue
        rms = math.sqrt(max(float(a @ M @ a), 0.0) / denom)
        if rms < REVOLUTION_RMS:
            axes.append(a / np.linalg.norm(a))
    return np.array(axes).reshape(-1, 3)


class _Surface:
    """Triangles prepared for vertical rays: the drop from a height to the first surface below, per point."""

    __slots__ = ("v0", "inv", "z", "bbox")

    def __init__(self, tri: np.ndarray) -> None:
        e1 = tri[:, 1, :2] - tri[:, 0, :2]
        e2 = tri[:, 2, :2] - tri[:, 0, :2]
        det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
        keep = det > 1e-14  # facing up (counter-clockwise seen from above): a top surface
        tri, e1, e2, det = tri[keep], e1[keep], e2[keep], det[keep]
        self.v0 = tri[:, 0, :2]
        # (u, v) = inv @ (p - v0): the barycentric coordinates of p's projection
        self.inv = np.stack([np.column_stack([e2[:, 1], -e2[:, 0]]), np.column_stack([-e1[:, 1], e1[:, 0]])],
                            axis=1) / det[:, None, None]
        self.z = np.column_stack([tri[:, 0, 2], tri[:, 1, 2] - tri[:, 0, 2], tri[:, 2, 2] - tri[:, 0, 2]])
        self.bbox = np.column_stack([tri[:, :, :2].min(axis=1), tri[:, :, :2].max(axis=1)])

    def drop(self, xy: np.ndarray, z_from: float) -> np.ndarray:
        """For each point (x, y), the distance down from z_from to the first triangle at or below it (inf: none)."""
        out = np.full(len(xy), np.inf)
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        sel = np.nonzero((self.bbox[:, 0] <= hi[0]) & (self.bbox[:, 2] >= lo[0]) &
                         (self.bbox[:, 1] <= hi[1]) & (self.bbox[:, 3] >= lo[1]))[0]
        if len(sel) == 0:
            return out
        for chunk in _chunks(len(xy), len(sel)):
            d = xy[chunk, None, :] - self.v0[None, sel]  # (k, m, 2)
            uv = np.einsum("mij,kmj->kmi", self.inv[sel], d)
            u, v = uv[..., 0], uv[..., 1]
            eps = 1e-9
            inside = (u >= -eps) & (v >= -eps) & (u + v <= 1 + eps)
            z = self.z[sel, 0] + u * self.z[sel, 1] + v * self.z[sel, 2]
            t = z_from - z
            t = np.where(inside & (t >= -1e-12), t, np.inf)
            out[chunk] = t.min(axis=1)
        return out
