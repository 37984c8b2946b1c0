"""A tool's mesh along an axis: its extremes, its cross-sections and their widths, radial extents, slabs (exact on the
mesh, as judging a tool against a prototype and grasping it need them).

    tool_sections(mesh, axis) -> ToolSections     cached per (mesh, axis), least recently used dropped
"""

from __future__ import annotations

import math

import numpy as np

from .kinematics.frames import cross3
from .shapes.parts import mesh_key


class ToolSections:
    """Mesh queries along a tool axis: extremes, sections and radial extents (exact on the mesh: a convex
    function on a triangle ∩ slab peaks at a vertex or on the slab's planes)."""

    def __init__(self, mesh, axis: np.ndarray) -> None:
        self.mesh = mesh
        self.V = np.asarray(mesh.vertices, dtype=float)
        self.d = axis / np.linalg.norm(axis)
        self.s = self.V @ self.d
        self.lo, self.hi = float(self.s.min()), float(self.s.max())
        e1 = cross3(self.d, [1.0, 0, 0] if abs(self.d[0]) < 0.9 else [0, 1.0, 0])
        self.e1 = e1 / np.linalg.norm(e1)
        self.e2 = cross3(self.d, self.e1)
        self._sec: dict = {}
        self._widths: dict = {}  # (s, c's bytes, dirs) -> widths' answer: judging asks the same few many times
        self._cuts: dict = {}  # s -> cut(s)

    def section(self, s: float) -> np.ndarray:
        """3D points of the mesh's section at axis coordinate s (clamped 0.5 mm inside the tool)."""
        s = float(np.clip(s, self.lo + 5e-4, self.hi - 5e-4))
        key = round(s, 6)
        if key not in self._sec:
            import trimesh
            segs = trimesh.intersections.mesh_plane(self.mesh, self.d, self.d * s)
            self._sec[key] = np.asarray(segs, dtype=float).reshape(-1, 3)
        return self._sec[key]

    def lateral(self, P: np.ndarray, c: np.ndarray) -> np.ndarray:
        v = P - c
        return v - np.outer(v @ self.d, self.d)

    def centre(self, s: float) -> np.ndarray:
        P = self.section(s)
        if len(P) == 0:
            return self.d * s
        L = np.stack([P @ self.e1, P @ self.e2], axis=1)
        mid = (L.min(axis=0) + L.max(axis=0)) / 2
        return self.d * s + mid[0] * self.e1 + mid[1] * self.e2

    def widths(self, s: float, c: np.ndarray, dirs: int = 36):
        """(thinnest extent, its lateral direction, largest extent) of the section at s.  Memoised on the exact
        arguments (the same answer, a fresh direction array each call)."""
        key = (float(s), np.asarray(c, dtype=float).tobytes(), int(dirs))
        hit = self._widths.get(key)
        if hit is None:
            hit = self._widths[key] = self._widths_of(s, c, dirs)
        return hit[0], hit[1].copy(), hit[2]

    def _widths_of(self, s: float, c: np.ndarray, dirs: int):
        P = self.section(s)
        if len(P) == 0:
            return 0.0, self.e1, 0.0
        lat = self.lateral(P, c)
        th = np.linspace(0, math.pi, dirs, endpoint=False)
        U = np.cos(th)[:, None] * self.e1 + np.sin(th)[:, None] * self.e2
        pr = lat @ U.T
        ext = pr.max(axis=0) - pr.min(axis=0)
        k = int(np.argmin(ext))
        return float(ext[k]), U[k], float(ext.max())

    def extent_along(self, s: float, c: np.ndarray, u: np.ndarray) -> float:
        P = self.section(s)
        if len(P) == 0:
            return 0.0
        pr = self.lateral(P, c) @ u
        return float(pr.max() - pr.min())

    def axis_point(self) -> np.ndarray:
        """A point of the tool's axis line: the median of the section centres at 9 stations along the length
        (robust to a head or hook at an end: most stations cut the shaft)."""
        if not hasattr(self, "_axis_pt"):
            C = np.array([self.centre(self.lo + f * (self.hi - self.lo)) for f in np.linspace(0.1, 0.9, 9)])
            lat = np.median(np.stack([C @ self.e1, C @ self.e2], axis=1), axis=0)
            self._axis_pt = lat[0] * self.e1 + lat[1] * self.e2
        return self._axis_pt

    def cut(self, s: float) -> np.ndarray:
        """The points where the mesh's edges cross the plane at axis coordinate s (the section's vertices);
        memoised on s (judging and grasping ask the same slabs again; the array is not to be changed)."""
        key = float(s)
        hit = self._cuts.get(key)
        if hit is None:
            if len(self._cuts) > 4096:
                self._cuts.clear()
            hit = self._cuts[key] = self._cut(key)
        return hit

    def _cut(self, s: float) -> np.ndarray:
        if not hasattr(self, "_E"):
            E = np.asarray(self.mesh.edges_unique, dtype=int)
            self._E, self._ea, self._eb = E, self.s[E[:, 0]], self.s[E[:, 1]]
            self._emin, self._emax = np.minimum(self._ea, self._eb), np.maximum(self._ea, self._eb)
        m = (self._emin < s) & (self._emax > s)
        if not m.any():
            return np.zeros((0, 3))
        E, a, b = self._E[m], self._ea[m], self._eb[m]
        t = (s - a) / (b - a)
        P0, P1 = self.V[E[:, 0]], self.V[E[:, 1]]
        return P0 + t[:, None] * (P1 - P0)

    def slab(self, s0: float, s1: float) -> np.ndarray:
        """Points whose convex hull is the mesh's surface within s in [s0, s1]: the vertices inside and the two
        boundary sections (exact for a maximum of any convex function, e.g. a projection, over the slab)."""
        s0, s1 = min(s0, s1), max(s0, s1)
        inside = self.V[(self.s >= s0) & (self.s <= s1)]
        return np.concatenate([inside, self.cut(s0), self.cut(s1)], axis=0)

    def radial_max(self, c: np.ndarray, s0: float, s1: float) -> float:
        """Largest distance from the axis line through c over the slab s in [s0, s1]."""
        s0, s1 = min(s0, s1), max(s0, s1)
        inside = self.V[(self.s >= s0) & (self.s <= s1)]
        pts = [inside, self.section(s0), self.section(s1)]
        P = np.concatenate([p for p in pts if len(p)], axis=0) if any(len(p) for p in pts) else np.zeros((0, 3))
        if len(P) == 0:
            return 0.0
        return float(2 * np.max(np.linalg.norm(self.lateral(P, c), axis=1)))


_GEOMS: dict = {}


_GEOMS_SIZE = 256  # as many as the shape analyses kept (shapes.parts)


def tool_sections(mesh, axis) -> ToolSections:
    key = (mesh_key(mesh), tuple(np.round(axis, 9)))
    g = _GEOMS.pop(key, None)
    if g is None:
        g = ToolSections(mesh, np.asarray(axis, float))
    _GEOMS[key] = g  # least recently used first: a scene of many tools keeps every tool's sections
    while len(_GEOMS) > _GEOMS_SIZE:
        del _GEOMS[next(iter(_GEOMS))]
    return g
