"""The geometric world of a problem: its scene's bodies, obstacles and regions as solids that can be placed,
collided, swept and rested on.  This is the one collision layer every geometric check uses (coal, the FCL fork
that comes with `pin`).

Representation
--------------
Every body and obstacle becomes a `Solid`:

* `mesh`: one watertight surface in the solid's own frame (primitives meshed by trimesh, compounds unioned by
  `parts.union_primitives`, mesh files loaded, scaled and, if needed, repaired; see below).  Shape analysis
  (slidable, rollable) reads only this mesh, never the shape's type name.
* `pieces`: convex collision pieces in the solid's frame.  Box, sphere, cylinder and capsule parts are coal
  primitives (exact); a mesh is one convex hull when it is convex, else the convex hulls of its CoACD parts
  (threshold 0.05, cached by `parts.mesh_key`).  Hulls are built by coal's `buildConvexHull(True, "Qt")`
  (`buildConvexRepresentation` does not build a hull).  CoACD hulls fill a concave mesh's hollows up to the
  concavity threshold: a collision check of a concave mesh is conservative by that much.

Tolerances
----------
* Contact is not collision: two solids overlapping by at most `tol` (default 2 mm, a coal negative security
  margin) are touching.  A can standing on the table, a book lying on it, a body slid along it are free.
  `penetration` and `distance` report the exact depth / signed distance regardless.
* `from_scene` rejects a body that starts more than `tol` inside an obstacle (body-body overlaps are not
  rejected; `initial_overlaps()` lists them).

Sweeps
------
`sweep_free` checks a pure translation exactly: a convex piece translated by d sweeps the convex hull of its
vertices at the start and at the end.  Each piece owns a coal `Convex` with 2n points whose neighbour graph
(the piece's hull edges in both copies plus the edges v -> v + d) is fixed at build time, so a sweep only
rewrites the points in place (coal's hill-climbing support needs a graph that contains the hull's edges; this one
does, for any d).  Spheres and capsules sweep as a point pair / parallelogram with coal's swept-sphere radius:
exact.  A box's vertices are its corners: exact.  A cylinder sweeps as its circumscribed 64-gon prism:
conservative by r (1/cos(pi/64) - 1) = 0.12 % of its radius.

Queries
-------
`collides` / `colliding` / `penetration` / `distance` (static), `sweep_free` / `sweep_blockers` / `sweep_contact` /
`first_blocker` (translations), `support` / `lowest_z` / `contact_patch` / `is_slidable` / `revolution_axes` /
`is_rollable` (resting), `line_target` / `line_poses` (the f_sl sampler), `placed_mesh`, `initial_overlaps`.
The resting queries are
resting.py's (`Resting`, mixed in); the solids' types and the inside tests are solids.py's, the mesh input meshes.py's.
Poses are 4x4 world matrices of a solid's own frame; `poses` maps body names to poses (absent: initial pose).

Speed
-----
coal shapes, requests, results, obstacle placements and each piece's swept-hull object are built once; placements
of bodies are cached by pose; every coal call is behind an axis-aligned-bounds test.  No decision depends on a
solid's name: names are only keys and labels.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import trimesh

from affpddl.semattach.kinematics import coal
from affpddl.semattach.shapes.parts import mesh_key, union_primitives

from .meshes import _Builder, _region, load_mesh
from .resting import Resting
from .solids import (CONTACT_TOL, MAX_COORDINATE, MAX_FACES, MIN_SIZE, GeometryError, RegionGeometry, Solid,
                     _as_pose, _box_gap, _overlap, _Piece, _Placed, _points_in_mesh)

__all__ = ["GeometryError", "Solid", "RegionGeometry", "World", "CONTACT_TOL", "MAX_FACES", "MAX_COORDINATE",
           "MIN_SIZE", "load_mesh"]


# ------------------------------------------------------------------------------------------------ world --
class World(Resting):
    """The solids and regions of one scene; every query is pure (initial poses are kept, never changed)."""

    def __init__(self, solids: dict[str, Solid], geoms: dict[str, list[_Piece]], regions: dict[str, RegionGeometry],
                 tol: float = CONTACT_TOL) -> None:
        self.solids = solids
        self._pieces = geoms
        self.regions = regions
        self.tol = float(tol)
        self.bodies = tuple(n for n, s in solids.items() if s.kind == "body")
        self.obstacles = tuple(n for n, s in solids.items() if s.kind == "obstacle")
        self._order = {n: i for i, n in enumerate(solids)}
        self._static = {n: _Placed(geoms[n], solids[n].pose) for n in self.obstacles}
        self._cache: OrderedDict = OrderedDict()
        self._world_tri: dict = {}
        self._revolution: dict = {}
        self._hit = coal.CollisionRequest()
        self._hit.enable_contact = False
        self._hit.num_max_contacts = 1
        self._hit.security_margin = -self.tol
        self._depth = coal.CollisionRequest()
        self._depth.enable_contact = True
        self._depth.num_max_contacts = 1
        self._depth.security_margin = 0.0
        self._res = coal.CollisionResult()
        self._dreq = coal.DistanceRequest()
        self._dres = coal.DistanceResult()
        self._nreq = coal.DistanceRequest()
        self._nreq.enable_signed_distance = True
        self._clear_reqs: dict[float, object] = {}
        self._identity = coal.Transform3s()
        self.repairs: tuple[tuple[str, object], ...] = ()  # (message, span): the mesh repairs `from_scene` made

    # ------------------------------------------------------------------------------------------ build --
    @classmethod
    def from_scene(cls, scene, base_dir=None, *, tol: float = CONTACT_TOL, max_faces: int = MAX_FACES) -> "World":
        """Build the world of a `affpddl.model.scene.Scene`; a fault in it is a GeometryError at its entry.

        Relative mesh paths are resolved against `base_dir` (the scene reader has already made them absolute
        against the problem file's folder)."""
        base = Path(base_dir) if base_dir is not None else None
        solids: dict[str, Solid] = {}
        geoms: dict[str, list[_Piece]] = {}
        notes: list[tuple[str, object]] = []
        entries = [("obstacle", o) for o in scene.obstacles.values()] + [("body", b) for b in scene.bodies.values()]
        for kind, entry in entries:
            builder = _Builder(entry.name, entry.span, base, max_faces, notes)
            pose = builder.pose(entry.pose, f"the pose of '{entry.name}'")
            pose.setflags(write=False)  # shared by every query: never changed
            mesh, pieces = builder.shape(entry.shape, np.eye(4))
            mesh = builder.finish(mesh)
            mass = getattr(entry, "mass", None)
            props = dict(getattr(entry, "properties", ()) or ())
            solids[entry.name] = Solid(entry.name, kind, mesh, tuple((p.shape, p.local) for p in pieces), pose,
                                       mass, props, entry.span)
            geoms[entry.name] = pieces
        regions: dict[str, RegionGeometry] = {}
        for entry in scene.regions.values():
            regions[entry.name] = _region(entry, base, max_faces, notes)
        world = cls(solids, geoms, regions, tol)
        world.repairs = tuple(notes)
        world._check_initial()
        return world

    def _check_initial(self) -> None:
        for b in self.bodies:
            s = self.solids[b]
            for o in self.obstacles:
                depth = self._pair_depth(b, s.pose, o, self.solids[o].pose)
                if depth > self.tol:
                    raise GeometryError(f"body '{b}' starts inside obstacle '{o}' (they overlap by "
                                        f"{depth * 1000:.1f} mm; at most {self.tol * 1000:.0f} mm counts as contact)",
                                        s.span)
        for name, reg in self.regions.items():
            pts = np.vstack([reg.mesh.vertices, reg.centre[None]])
            # the region pulled 1 mm towards its centre: a region lying on a table top is not inside the table
            vec = pts - reg.centre
            norm = np.linalg.norm(vec, axis=1, keepdims=True)
            pts = reg.centre + vec * np.clip(1 - 0.001 / np.maximum(norm, 1e-12), 0, 1)
            for o in self.obstacles:
                sol = self.solids[o]
                box = self._static[o].box
                if not (np.all(pts >= box[:3] - 1e-9) and np.all(pts <= box[3:] + 1e-9)):
                    continue
                inv = np.linalg.inv(sol.pose)
                local = pts @ inv[:3, :3].T + inv[:3, 3]
                if np.all(_points_in_mesh(local, sol.mesh)):
                    raise GeometryError(f"region '{name}' lies entirely inside obstacle '{o}'; no object can be "
                                        f"placed there", reg.span)

    def initial_overlaps(self) -> list[tuple[str, str, float]]:
        """(body, body, depth) for bodies that start overlapping by more than the contact tolerance."""
        out = []
        for i, a in enumerate(self.bodies):
            for b in self.bodies[i + 1:]:
                d = self._pair_depth(a, self.solids[a].pose, b, self.solids[b].pose)
                if d > self.tol:
                    out.append((a, b, d))
        return out

    # --------------------------------------------------------------------------------------- placement --
    def _placed(self, name: str, pose: np.ndarray) -> _Placed:
        if name in self._static and pose is self.solids[name].pose:
            return self._static[name]
        key = (name, pose.tobytes())
        pl = self._cache.get(key)
        if pl is None:
            pl = _Placed(self._pieces[name], pose)
            self._cache[key] = pl
            if len(self._cache) > 4096:
                self._cache.popitem(last=False)
        return pl

    def _others(self, name: str, poses, ignore) -> list[tuple[str, np.ndarray, _Placed]]:
        """(name, pose, placement) of every solid but `name` and those in `ignore`, bodies at `poses`."""
        out = []
        skip = set(ignore) if ignore else ()
        for o in self.obstacles:
            if o != name and o not in skip:
                out.append((o, self.solids[o].pose, self._static[o]))
        for b in self.bodies:
            if b == name or b in skip:
                continue
            p = poses.get(b) if poses else None
            pose = self.solids[b].pose if p is None else _as_pose(p)
            out.append((b, pose, self._placed(b, pose)))
        return out

    def placed_mesh(self, name: str, pose=None) -> trimesh.Trimesh:
        s = self.solids[name]
        m = s.mesh.copy()
        m.apply_transform(s.pose if pose is None else _as_pose(pose))
        return m

    # ------------------------------------------------------------------------------------------ checks --
    def collides(self, name: str, pose, poses: dict | None = None, ignore: Sequence[str] = ()) -> bool:
        """Whether the solid at `pose` overlaps (by more than the contact tolerance) an obstacle or another body
        (at its pose in `poses`, else its initial pose), except those in `ignore`."""
        pl = self._placed(name, _as_pose(pose))
        req, res = self._hit, self._res
        mine = self._pieces[name]
        for other, _, opl in self._others(name, poses, ignore):
            if not _overlap(pl.box, opl.box):
                continue
            theirs = self._pieces[other]
            for i, p in enumerate(mine):
                a = pl.aabbs[i]
                for j, q in enumerate(theirs):
                    if not _overlap(a, opl.aabbs[j]):
                        continue
                    res.clear()
                    if coal.collide(p.shape, pl.tfs[i], q.shape, opl.tfs[j], req, res):
                        return True
        return False

    def colliding(self, name: str, pose, poses: dict | None = None, ignore: Sequence[str] = ()) -> list[str]:
        """The solids the solid at `pose` collides with (see `collides`)."""
        pl = self._placed(name, _as_pose(pose))
        req, res = self._hit, self._res
        out = []
        for other, _, opl in self._others(name, poses, ignore):
            if not _overlap(pl.box, opl.box):
                continue
            hit = False
            for i, p in enumerate(self._pieces[name]):
                for j, q in enumerate(self._pieces[other]):
                    if hit or not _overlap(pl.aabbs[i], opl.aabbs[j]):
                        continue
                    res.clear()
                    hit = coal.collide(p.shape, pl.tfs[i], q.shape, opl.tfs[j], req, res)
            if hit:
                out.append(other)
        return out

    def _pair_depth(self, a: str, a_pose: np.ndarray, b: str, b_pose: np.ndarray) -> float:
        pa, pb = self._placed(a, a_pose), self._placed(b, b_pose)
        if not _overlap(pa.box, pb.box):
            return 0.0
        req, res = self._depth, self._res
        depth = 0.0
        for i, p in enumerate(self._pieces[a]):
            for j, q in enumerate(self._pieces[b]):
                if not _overlap(pa.aabbs[i], pb.aabbs[j]):
                    continue
                res.clear()
                if coal.collide(p.shape, pa.tfs[i], q.shape, pb.tfs[j], req, res) and res.numContacts():
                    depth = max(depth, -float(res.getContact(0).penetration_depth))
        return depth if depth > 1e-9 else 0.0  # touching faces come out at ~1e-11

    def penetration(self, name: str, pose, poses: dict | None = None, ignore: Sequence[str] = ()) -> float:
        """The largest penetration depth (m) of the solid at `pose` into any other solid; 0 when free or touching."""
        pose = _as_pose(pose)
        depth = 0.0
        for other, opose, _ in self._others(name, poses, ignore):
            depth = max(depth, self._pair_depth(name, pose, other, opose))
        return depth

    def distance(self, a_name: str, a_pose, b_name: str, b_pose) -> float:
        """The signed distance between two solids at poses: the gap, or minus the penetration depth."""
        pa, pb = self._placed(a_name, _as_pose(a_pose)), self._placed(b_name, _as_pose(b_pose))
        best = math.inf
        for i, p in enumerate(self._pieces[a_name]):
            for j, q in enumerate(self._pieces[b_name]):
                gap = _box_gap(pa.aabbs[i], pb.aabbs[j])
                if gap >= best:
                    continue
                self._dres.clear()
                d = coal.distance(p.shape, pa.tfs[i], q.shape, pb.tfs[j], self._dreq, self._dres)
                best = min(best, float(d))
        return best

    def side_gaps(self, name: str, pose, side, poses: dict | None = None, ignore: Sequence[str] = (),
                  reach: float = 0.03) -> tuple[float, float]:
        """The smallest gaps from the solid at `pose` to the solids beside it, on the side of the horizontal
        unit vector `side` and on the other (inf: none within `reach`): a solid counts on a side when the line
        between the nearest points is within 60° of that direction (a wall ahead or behind counts on neither)."""
        pl = self._placed(name, _as_pose(pose))
        side = np.asarray(side, dtype=float)
        gaps = [math.inf, math.inf]
        req = self._nreq
        for other, _, opl in self._others(name, poses, ignore):
            if not _overlap(pl.box, opl.box, reach):
                continue
            for i, p in enumerate(self._pieces[name]):
                for j, q in enumerate(self._pieces[other]):
                    if _box_gap(pl.aabbs[i], opl.aabbs[j]) > reach:
                        continue
                    hit = side_gap(p.shape, pl.tfs[i], q.shape, opl.tfs[j], side, reach, req, self._dres)
                    if hit is not None:
                        gaps[hit[0]] = min(gaps[hit[0]], hit[1])
        return gaps[0], gaps[1]

    # ------------------------------------------------------------------------------------------ sweeps --
    def _clear_req(self, clearance: float):
        req = self._clear_reqs.get(clearance)
        if req is None:
            req = coal.CollisionRequest()
            req.enable_contact = False
            req.num_max_contacts = 1
            req.security_margin = float(clearance)
            self._clear_reqs[clearance] = req
        return req

    def _sweep_hits(self, name: str, start: np.ndarray, d: np.ndarray, poses, ignore, clearance: float,
                    first: bool) -> list[str]:
        """The solids the translation of the solid from `start` by `d` runs into (the first one found if
        `first`).  With a clearance, the solid's support at the start is checked with the contact tolerance only
        (a body slid along a table stays on it)."""
        pl = self._placed(name, start)
        pieces = self._pieces[name]
        swept_boxes = np.empty((len(pieces), 6))
        worlds = []
        for i, p in enumerate(pieces):
            m = pl.mats[i]
            w = p.sweep_local @ m[:3, :3].T + m[:3, 3]
            worlds.append(w)
            lo, hi = w.min(axis=0), w.max(axis=0)
            swept_boxes[i, :3] = np.minimum(lo, lo + d) - p.inflate
            swept_boxes[i, 3:] = np.maximum(hi, hi + d) + p.inflate
        box = np.concatenate([swept_boxes[:, :3].min(axis=0), swept_boxes[:, 3:].max(axis=0)])
        res = self._res
        support = None
        if clearance > 0:
            support = self.support(name, start, poses)
        margin = max(clearance, 0.0)
        filled = [False] * len(pieces)
        out = []
        for other, _, opl in self._others(name, poses, ignore):
            if not _overlap(box, opl.box, margin):
                continue
            req = self._hit if (clearance <= 0 or other == support) else self._clear_req(clearance)
            hit = False
            for i, p in enumerate(pieces):
                if hit:
                    break
                for j, q in enumerate(self._pieces[other]):
                    if not _overlap(swept_boxes[i], opl.aabbs[j], margin):
                        continue
                    if not filled[i]:
                        n = p.n
                        p.swept_buf[:n] = worlds[i]
                        p.swept_buf[n:] = worlds[i] + d
                        filled[i] = True
                    res.clear()
                    if coal.collide(p.swept, self._identity, q.shape, opl.tfs[j], req, res):
                        hit = True
                        break
            if hit:
                out.append(other)
                if first:
                    return out
        return out

    def sweep_free(self, name: str, start, end, poses: dict | None = None, ignore: Sequence[str] = (),
                   clearance: float = 0.0) -> bool:
        """Whether the pure translation of the solid from `start` to the position of `end` (keeping the
        orientation of `start`) meets nothing: exact for translation (swept convex hulls), round parts
        conservative by their circumscribed prisms.  `clearance` > 0 demands that gap from every solid but the
        one the solid rests on at the start."""
        start = _as_pose(start)
        d = _as_pose(end)[:3, 3] - start[:3, 3]
        return not self._sweep_hits(name, start, d, poses, ignore, clearance, True)

    def sweep_blockers(self, name: str, start, end, poses: dict | None = None, ignore: Sequence[str] = (),
                       clearance: float = 0.0) -> list[str]:
        """Every solid the translation runs into (scene order)."""
        start = _as_pose(start)
        d = _as_pose(end)[:3, 3] - start[:3, 3]
        return self._sweep_hits(name, start, d, poses, ignore, clearance, False)

    def sweep_contact(self, name: str, start, end, poses: dict | None = None, ignore: Sequence[str] = (),
                      resolution: float = 1e-4) -> tuple[float, str] | None:
        """(fraction of the path at the first contact, the solid met first), or None when the sweep is free.
        The fraction is found by bisection on the swept hull, to `resolution` metres of path."""
        start = _as_pose(start)
        d = _as_pose(end)[:3, 3] - start[:3, 3]
        blockers = self._sweep_hits(name, start, d, poses, ignore, 0.0, False)
        if not blockers:
            return None
        length = float(np.linalg.norm(d))
        best = None
        for b in blockers:
            only_b = [x for x in self.solids if x != b and x != name]  # ignore all but this blocker
            lo, hi = 0.0, 1.0
            if self._sweep_hits(name, start, d * 0.0, poses, only_b, 0.0, True):
                lo = hi = 0.0
            while (hi - lo) * length > resolution:
                mid = (lo + hi) / 2
                if self._sweep_hits(name, start, d * mid, poses, only_b, 0.0, True):
                    hi = mid
                else:
                    lo = mid
            if best is None or hi < best[0]:
                best = (hi, b)
        return best

    def first_blocker(self, name: str, start, end, poses: dict | None = None, ignore: Sequence[str] = ()) -> str | None:
        """The solid the translation from `start` to `end` runs into first, or None when it is free."""
        hit = self.sweep_contact(name, start, end, poses, ignore)
        return None if hit is None else hit[1]

    # ------------------------------------------------------------------------------------- line poses --
    def line_target(self, name: str, region: str, poses: dict | None = None) -> np.ndarray:
        """The pose a straight-line motion of the body must reach: its current pose moved (same height, same
        orientation) to above/below the region's centre."""
        cur = self._current(name, poses)
        g = cur.copy()
        c = self.regions[region].centre
        g[0, 3], g[1, 3] = c[0], c[1]
        return g

    def _current(self, name: str, poses) -> np.ndarray:
        p = poses.get(name) if poses else None
        return self.solids[name].pose if p is None else _as_pose(p)

    def line_poses(self, name: str, region: str, poses: dict | None = None, *, n: int = 8, seed: int = 0,
                   reachable: Callable[[np.ndarray], float] | None = None, samples: int = 256,
                   separation: float = 0.01, clearance: float = 0.0) -> list[np.ndarray]:
        """Poses of the body on its current support surface (its current height and orientation) from which a
        straight translation to the region target (`line_target`: the region's centre at the body's height)
        is free, and at which the body is collision-free: the f_sl relation.

        Candidates: the current pose, then `samples` positions on each of two spirals, around the region's
        centre and around the current pose (radius r_k = R k / samples, golden-angle steps, a seeded rotation
        and jitter; denser near the centres), reaching every point of the support's bounds, and positions along
        the line target -> current pose extended behind it.  They are ordered by `reachable(position)` (higher
        first; a NaN or -inf score drops the position) when given, else by the distance from the current pose,
        and checked in that order until `n` are found: on the same support, free, line free.  Accepted poses are
        at least `separation` apart.  Empty when the body rests on nothing, the target is not inside the region
        or the body would collide at the target.  Deterministic for a seed."""
        cur = self._current(name, poses)
        target = self.line_target(name, region, poses)
        if not self.regions[region].contains(target[:3, 3]) or self.collides(name, target, poses):
            return []
        sup = self.support(name, cur, poses)
        if sup is None:
            return []
        sbox = self._placed(sup, self._current(sup, poses) if sup in self.bodies else self.solids[sup].pose).box
        rng = np.random.default_rng(seed)
        p0 = cur[:3, 3].copy()
        cands = [p0[:2]]
        golden = math.pi * (3.0 - math.sqrt(5.0))
        corners = np.array([[sbox[0], sbox[1]], [sbox[0], sbox[4]], [sbox[3], sbox[1]], [sbox[3], sbox[4]]])
        for centre in (target[:2, 3], p0[:2]):
            radius = float(np.max(np.linalg.norm(corners - centre, axis=1)))
            k = np.arange(1, samples + 1)
            r = radius * k / samples * rng.uniform(0.85, 1.15, samples)
            th = k * golden + rng.uniform(0, 2 * math.pi)
            cands.extend(np.column_stack([centre[0] + r * np.cos(th), centre[1] + r * np.sin(th)]))
        d = p0[:2] - target[:2, 3]
        dn = float(np.linalg.norm(d))
        if dn > 1e-9:
            u = d / dn
            span = float(np.max(np.linalg.norm(corners - target[:2, 3], axis=1)))
            for s in np.arange(0.0, span, 0.02):
                cands.append(target[:2, 3] + u * s)
        cands = np.asarray(cands)
        inside = (cands[:, 0] >= sbox[0]) & (cands[:, 0] <= sbox[3]) & \
            (cands[:, 1] >= sbox[1]) & (cands[:, 1] <= sbox[4])
        cands = cands[inside]
        pos = np.column_stack([cands, np.full(len(cands), p0[2])])
        dist = np.linalg.norm(cands - p0[:2], axis=1)
        if reachable is not None:
            score = np.array([float(reachable(p)) for p in pos])
            keep = np.isfinite(score) | (score == math.inf)
            order = [i for i in np.lexsort((np.arange(len(pos)), dist, -score)) if keep[i]]
        else:
            order = list(np.lexsort((np.arange(len(pos)), dist)))
        out: list[np.ndarray] = []
        for i in order:
            if len(out) >= n:
                break
            p = pos[i]
            if any(np.linalg.norm(q[:3, 3] - p) < separation for q in out):
                continue
            cand = cur.copy()
            cand[:3, 3] = p
            if self.collides(name, cand, poses):
                continue
            if not self.sweep_free(name, cand, target, poses, clearance=clearance):
                continue
            if self.support(name, cand, poses) != sup:
                continue
            out.append(cand)
        return out


def side_gap(shape_a, tf_a, shape_b, tf_b, side: np.ndarray, reach: float, req, res) -> tuple[int, float] | None:
    """On which side of shape a (coal, at transform tf_a) shape b lies, and how far: (0, gap) on the side of
    the horizontal unit vector `side`, (1, gap) on the other, None when b is farther than `reach` or on neither
    (the line between the nearest points more than 60° from `side`: ahead, behind, above, below).  The gap is
    the signed distance (`req` a coal.DistanceRequest with enable_signed_distance; `res` a DistanceResult,
    cleared here).  The one rule `World.side_gaps` and the tool prototype's link (prototype.py) both use."""
    res.clear()
    d = float(coal.distance(shape_a, tf_a, shape_b, tf_b, req, res))
    if d > reach:
        return None
    v = np.asarray(res.getNearestPoint2()) - np.asarray(res.getNearestPoint1())
    if d <= 1e-9 or float(np.linalg.norm(v)) < 1e-9:
        v = np.asarray(res.normal, dtype=float)
    n = float(np.linalg.norm(v))
    c = float(v @ side) / n if n > 1e-12 else 0.0
    if abs(c) < 0.5:
        return None
    return (0 if c > 0 else 1), d
