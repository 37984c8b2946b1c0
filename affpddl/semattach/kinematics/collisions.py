"""Which collision pairs of a robot's geometry can touch: `PairScreen` (world boxes of the geometries and of the
joints' links, compared before coal is asked), and `SharedCollisions`, the collision data the IK solvers of one
robot geometry share.  `coal` is the collision library (it ships with Pinocchio's wheel).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

try:  # coal ships with the pin wheel
    import coal
except ImportError:  # pragma: no cover - older wheels name it hppfcl
    import hppfcl as coal  # type: ignore[no-redef]

__all__ = ["coal", "PairScreen", "SharedCollisions"]


class PairScreen:
    """The collision pairs of a geometry model that can be in collision: those whose two world axis-aligned
    boxes come within the largest security margin plus `SLACK` of each other. A fixed geometry's box holds
    its shape; a moving geometry's is the box, in the world, of the box in its joint's frame that holds every
    geometry on that joint. Shapes whose boxes are farther apart than that are farther apart than that, so
    coal reports no collision for them (it reports one below the pair's margin, + 1e-6): checking only the
    candidates, in the model's pair order, answers every collision query as checking every pair does. Worth
    it in a scene of many obstacles (a table of 200 tools: ~8000 pairs of which a few dozen are near the arm).

    Boxes of geometries on the universe (fixed obstacles) are computed when `candidates` is given a new
    `fixed_key` (RobotModel.placement_version counts their moves); the joints' at every call, from `data`'s
    joint placements (updateGeometryPlacements must have run for the configuration, on that data)."""

    SLACK = 1e-3  # m beyond the margin
    MIN_PAIRS = 1500  # below this many pairs pinocchio's own loop over every pair is as fast

    def __init__(self, geom, margins) -> None:
        objs = geom.geometryObjects
        n = len(objs)
        corners = np.array([[(b >> 2) & 1, (b >> 1) & 1, b & 1] for b in range(8)], dtype=float)
        self.centre = np.zeros((n, 3))  # each geometry's local box: centre and half extents in its frame
        self.half = np.zeros((n, 3))
        per_joint: dict[int, list[np.ndarray]] = {}
        for i, g in enumerate(objs):
            shape = g.geometry
            shape.computeLocalAABB()
            lo, hi = np.asarray(shape.aabb_local.min_, float), np.asarray(shape.aabb_local.max_, float)
            self.centre[i], self.half[i] = (lo + hi) / 2, (hi - lo) / 2
            if g.parentJoint != 0:  # the box's corners in the joint's frame
                P = g.placement
                per_joint.setdefault(int(g.parentJoint), []).append((lo + corners * (hi - lo)) @ P.rotation.T
                                                                    + P.translation)
        self.joints = sorted(per_joint)
        row = {j: k for k, j in enumerate(self.joints)}
        pts = [np.concatenate(per_joint[j]) for j in self.joints]
        self.j_centre = np.array([(p.min(axis=0) + p.max(axis=0)) / 2 for p in pts]).reshape(-1, 3)
        self.j_half = np.array([(p.max(axis=0) - p.min(axis=0)) / 2 for p in pts]).reshape(-1, 3)
        self.fixed = np.array([i for i in range(n) if objs[i].parentJoint == 0], dtype=int)
        joint_of = np.array([int(g.parentJoint) for g in objs], dtype=int)
        pairs = np.array([(cp.first, cp.second) for cp in geom.collisionPairs], dtype=int).reshape(-1, 2)
        a, b = pairs[:, 0], pairs[:, 1]
        # each pair as (a moving member's joint row, the other member): its test is one entry of a joints x
        # geometries table; the other member moving too: its joint's box stands for it (rows after the fixed)
        swap = joint_of[a] == 0
        m_, o_ = np.where(swap, b, a), np.where(swap, a, b)
        self.static = joint_of[m_] == 0  # neither member moves
        self.p_row = np.array([row.get(int(joint_of[i]), 0) for i in m_], dtype=int)
        self.p_col = np.where(joint_of[o_] == 0, np.searchsorted(self.fixed, o_),
                              len(self.fixed) + np.array([row.get(int(joint_of[i]), 0) for i in o_], dtype=int))
        self.p_a, self.p_b = a, b
        # the moving pairs grouped by their table entry (entry -> its pairs, in order): a query gathers the pairs
        # of the few entries that are near instead of testing every pair
        ncol = len(self.fixed) + len(self.joints)
        cell = np.where(self.static, -1, self.p_row * ncol + self.p_col)
        self._order = np.argsort(cell, kind="stable")
        cells = cell[self._order]
        self._start = np.searchsorted(cells, np.arange(len(self.joints) * ncol), "left")
        self._end = np.searchsorted(cells, np.arange(len(self.joints) * ncol), "right")
        self.reach = (float(np.max(margins)) if len(margins) else 0.0) + self.SLACK
        self.lo = np.zeros((len(self.fixed) + len(self.joints), 3))  # fixed geometries, then joints
        self.hi = np.zeros_like(self.lo)
        self.static_near = np.zeros(len(pairs), bool)
        self.fixed_key = None

    @staticmethod
    def _box(R: np.ndarray, t: np.ndarray, centre: np.ndarray, half: np.ndarray):
        c = np.einsum("kij,kj->ki", R, centre) + t
        h = np.einsum("kij,kj->ki", np.abs(R), half)
        return c - h, c + h

    def refresh(self, gdata, fixed_key=None) -> bool:
        """The fixed geometries' boxes and the near static pairs, recomputed (True) unless fixed_key is the last
        one's (not None)."""
        nf = len(self.fixed)
        if fixed_key is None or fixed_key != self.fixed_key:
            if nf:
                oMg = gdata.oMg
                Ms = [oMg[i] for i in self.fixed.tolist()]
                R = np.array([M.rotation for M in Ms])
                t = np.array([M.translation for M in Ms])
                self.lo[:nf], self.hi[:nf] = self._box(R, t, self.centre[self.fixed], self.half[self.fixed])
            if self.static.any():
                a, b = self.p_a[self.static], self.p_b[self.static]
                lo_g, hi_g = self._geom_boxes(gdata, np.union1d(a, b))
                r = self.reach
                self.static_near[self.static] = np.all((lo_g[a] <= hi_g[b] + r) & (lo_g[b] <= hi_g[a] + r), axis=1)
            self.fixed_key = fixed_key
            return True
        return False

    def candidates(self, gdata, fixed_key=None, data=None) -> list[int]:
        """The indices of the pairs that can be in collision, in order."""
        nf = len(self.fixed)
        self.refresh(gdata, fixed_key)
        if self.joints:
            oMi = data.oMi
            Ms = [oMi[j] for j in self.joints]
            R = np.array([M.rotation for M in Ms])
            t = np.array([M.translation for M in Ms])
            self.lo[nf:], self.hi[nf:] = self._box(R, t, self.j_centre, self.j_half)
        r = self.reach
        lo_j, hi_j = self.lo[nf:], self.hi[nf:]
        table = np.all((lo_j[:, None, :] <= self.hi[None, :, :] + r) & (self.lo[None, :, :] <= hi_j[:, None, :] + r),
                       axis=2)  # joints x (fixed geometries, joints)
        cells = np.flatnonzero(table.ravel()).tolist()
        start, end, order = self._start, self._end, self._order
        parts = [order[start[c]:end[c]] for c in cells if end[c] > start[c]]
        if self.static.any():
            parts.append(np.flatnonzero(self.static_near))
        if not parts:
            return []
        return np.sort(np.concatenate(parts)).tolist()

    def _geom_boxes(self, gdata, ids: np.ndarray):
        n = len(self.centre)
        lo, hi = np.zeros((n, 3)), np.zeros((n, 3))
        oMg = gdata.oMg
        Ms = [oMg[i] for i in ids.tolist()]
        R = np.array([M.rotation for M in Ms]).reshape(-1, 3, 3)
        t = np.array([M.translation for M in Ms]).reshape(-1, 3)
        lo[ids], hi[ids] = self._box(R, t, self.centre[ids], self.half[ids])
        return lo, hi


class SharedCollisions:
    """What the solvers of one robot geometry share: one GeometryData (building one for a scene of many obstacles
    costs more than most of the solves it serves), the geometry ids by name, the pairs' geometry ids, and the
    geometries whose pairs are inactive in it now."""

    def __init__(self, geom) -> None:
        self.gdata = pin.GeometryData(geom)
        self.names = [g.name for g in geom.geometryObjects]
        self.ids: dict[str, list[int]] = {}
        for gid, name in enumerate(self.names):
            self.ids.setdefault(name, []).append(gid)
        self.pair_ids = np.array([(cp.first, cp.second) for cp in geom.collisionPairs], dtype=int).reshape(-1, 2)
        self.off: frozenset = frozenset()
        self.geom = geom
        self._screen: PairScreen | None = None

    def screen(self) -> PairScreen:
        if self._screen is None:
            self._screen = PairScreen(self.geom, [r.security_margin for r in self.gdata.collisionRequests])
        return self._screen
