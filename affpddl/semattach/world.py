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

Mesh input and its degradations
-------------------------------
* missing / unreadable / empty files, non-finite vertices, vertices beyond `MAX_COORDINATE` (10 km) of the mesh's
  origin, no enclosed volume: GeometryError.  Primitive sizes must lie in [`MIN_SIZE`, `MAX_COORDINATE`] (1 um to
  10 km) and positions within `MAX_COORDINATE` of the origin (1e300 is finite, but its products are not).
* a mesh that is not watertight: its boundary loops are closed by fans around each loop's centroid (trimesh's
  own `fill_holes` needs networkx, which this stack does not ship).  A planar hole (a missing cap) is repaired
  exactly; a non-planar one gets a tent of triangles over it.  Holes whose fill would exceed 20 % of the
  surface, non-manifold edges and pinched boundaries are not repaired: GeometryError.
* more than `max_faces` faces (default 200 000): simplified by quadric decimation when the optional
  `fast-simplification` package is installed, else GeometryError (it is not a dependency of this project).
  Without it, an STL, OBJ, PLY or OFF file is refused from its header or face lines before it is loaded (a
  million faces in well under a second, instead of ~10 s and ~1 GB to load them first).
* every repair and simplification made is listed in `World.repairs` as (message, span); the command line prints
  them as warnings at the entry.  `load_mesh` gives any other reader of the scene the same surface.

Queries
-------
`collides` / `colliding` / `penetration` / `distance` (static), `sweep_free` / `sweep_blockers` / `sweep_contact` /
`first_blocker` (translations), `support` / `lowest_z` / `contact_patch` / `is_slidable` / `revolution_axes` /
`is_rollable` (resting), `line_target` / `line_poses` (the f_sl sampler), `placed_mesh`, `initial_overlaps`.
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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Sequence

import numpy as np
import trimesh

from affpddl.model import scene as sc
from affpddl.semattach.kinematics import coal, pose_matrix
from affpddl.semattach.shapes.parts import mesh_key, union_primitives

__all__ = ["GeometryError", "Solid", "RegionGeometry", "World", "CONTACT_TOL", "MAX_FACES", "MAX_COORDINATE",
           "MIN_SIZE", "load_mesh"]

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
    pts = np.vstack([verts, verts])
    convex = coal.Convex(_vec3s(pts), tris)
    if radius > 0:
        convex.setSweptSphereRadius(float(radius))
    return convex, convex.points()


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


# ------------------------------------------------------------------------------------------------ world --
class World:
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

    # ---------------------------------------------------------------------------------------- resting --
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


# ---------------------------------------------------------------------------------------- the builder --
_COACD_CACHE: OrderedDict[str, list] = OrderedDict()


def _decompose(mesh: trimesh.Trimesh) -> list[tuple[np.ndarray, np.ndarray]]:
    key = mesh_key(mesh, purpose="collision", threshold=COACD_THRESHOLD)
    hit = _COACD_CACHE.get(key)
    if hit is not None:
        _COACD_CACHE.move_to_end(key)
        return hit
    import coacd
    coacd.set_log_level("error")
    cm = coacd.Mesh(np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int32))
    parts = coacd.run_coacd(cm, threshold=COACD_THRESHOLD, max_convex_hull=32, seed=0, mcts_iterations=40,
                            mcts_nodes=10, preprocess_mode="off")
    out = [(np.asarray(v, dtype=float), np.asarray(f, dtype=np.int64)) for v, f in parts]
    out.sort(key=lambda vf: tuple(np.round(vf[0].mean(axis=0), 6)))
    _COACD_CACHE[key] = out
    while len(_COACD_CACHE) > 256:
        _COACD_CACHE.popitem(last=False)
    return out


def _convex_piece(verts: np.ndarray, faces: np.ndarray | None, local: np.ndarray) -> _Piece:
    """A convex hull piece built by coal (`buildConvexHull(True, "Qt")`)."""
    verts = np.ascontiguousarray(verts, dtype=float)
    if faces is None or len(faces) == 0:
        faces = trimesh.convex.convex_hull(verts).faces
    model = coal.BVHModelOBBRSS()
    model.beginModel(len(faces), len(verts))
    model.addVertices(verts)
    model.addTriangles(np.ascontiguousarray(faces, dtype=np.int64))
    model.endModel()
    model.buildConvexHull(True, "Qt")
    convex = model.convex
    hv = np.array(convex.points(), dtype=float)
    return _Piece("convex", convex, local, hv)


def _circumscribed_prism(r: float, length: float, sections: int = ROUND_SECTIONS) -> np.ndarray:
    R = r / math.cos(math.pi / sections)
    th = 2 * math.pi * np.arange(sections) / sections
    ring = np.column_stack([R * np.cos(th), R * np.sin(th)])
    return np.vstack([np.column_stack([ring, np.full(sections, -length / 2)]),
                      np.column_stack([ring, np.full(sections, length / 2)])])


class _Builder:
    """Turns one scene entry's shape into (mesh, pieces), raising GeometryError at the entry's span."""

    def __init__(self, name: str, span, base: Path | None, max_faces: int, notes: list | None = None) -> None:
        self.name = name
        self.span = span
        self.base = base
        self.max_faces = max_faces
        self.notes = notes if notes is not None else []  # (message, span) of each repair or simplification made

    def note(self, message: str) -> None:
        self.notes.append((message, self.span))

    def fail(self, message: str):
        raise GeometryError(message, self.span)

    def pose(self, pose: sc.Pose, what: str) -> np.ndarray:
        if not (_finite(pose.position) and _finite(pose.orientation)):
            self.fail(f"{what} is not finite: {tuple(pose.position) + tuple(pose.orientation)}")
        if max(abs(float(c)) for c in pose.position) > MAX_COORDINATE:
            self.fail(f"{what} lies beyond {MAX_COORDINATE:g} m of the origin: {tuple(pose.position)}")
        if math.sqrt(sum(float(c) ** 2 for c in pose.orientation)) < 1e-9:
            self.fail(f"{what} has a zero quaternion")
        return pose_matrix(pose.position, pose.orientation)

    def sizes(self, kind: str, values: Sequence[float]) -> None:
        if not _finite(values):
            self.fail(f"the {kind} of '{self.name}' has a size that is not finite: {tuple(values)}")
        if min(values) <= 0:
            self.fail(f"the {kind} of '{self.name}' needs positive sizes, not {tuple(values)}")
        if min(values) < MIN_SIZE or max(values) > MAX_COORDINATE:
            self.fail(f"the {kind} of '{self.name}' needs sizes between {MIN_SIZE:g} m and {MAX_COORDINATE:g} m, "
                      f"not {tuple(values)}")

    def shape(self, shape, local: np.ndarray) -> tuple[trimesh.Trimesh, list[_Piece]]:
        """The shape's mesh and pieces, both placed by `local` (in the solid's frame)."""
        if isinstance(shape, sc.Box):
            self.sizes("box", shape.size)
            size = np.asarray(shape.size, dtype=float)
            mesh = trimesh.creation.box(extents=size)
            corners = np.array([[x, y, z] for x in (-.5, .5) for y in (-.5, .5) for z in (-.5, .5)]) * size
            pieces = [_Piece("box", coal.Box(*map(float, size)), local, corners, lo=-size / 2, hi=size / 2)]
        elif isinstance(shape, sc.Sphere):
            self.sizes("sphere", (shape.radius,))
            r = float(shape.radius)
            mesh = trimesh.creation.icosphere(subdivisions=SPHERE_SUBDIVISIONS, radius=r)
            pieces = [_Piece("sphere", coal.Sphere(r), local, np.zeros((1, 3)), radius=r)]
        elif isinstance(shape, sc.Cylinder):
            self.sizes("cylinder", (shape.radius, shape.length))
            r, length = float(shape.radius), float(shape.length)
            mesh = trimesh.creation.cylinder(radius=r, height=length, sections=ROUND_SECTIONS)
            pieces = [_Piece("cylinder", coal.Cylinder(r, length), local, _circumscribed_prism(r, length),
                             radius=r, length=length, lo=np.array([-r, -r, -length / 2]),
                             hi=np.array([r, r, length / 2]))]
        elif isinstance(shape, sc.Capsule):
            self.sizes("capsule", (shape.radius, shape.length))
            r, length = float(shape.radius), float(shape.length)
            mesh = trimesh.creation.capsule(height=length, radius=r, count=[32, 32])
            ends = np.array([[0.0, 0.0, -length / 2], [0.0, 0.0, length / 2]])
            pieces = [_Piece("capsule", coal.Capsule(r, length), local, ends, radius=r, length=length)]
        elif isinstance(shape, sc.Mesh):
            mesh = self.mesh_file(shape)
            if mesh.is_convex:
                pieces = [_convex_piece(mesh.vertices, mesh.faces, local)]
            else:
                pieces = [_convex_piece(v, f, local) for v, f in _decompose(mesh)]
        elif isinstance(shape, sc.Compound):
            if not shape.parts:
                self.fail(f"the compound of '{self.name}' has no parts")
            meshes, pieces = [], []
            for k, part in enumerate(shape.parts):
                T = self.pose(part.pose, f"the pose of part {k + 1} of '{self.name}'")
                m, ps = self.shape(part.shape, local @ T)
                meshes.append(m)
                pieces.extend(ps)
            try:
                mesh = union_primitives(meshes)
            except Exception as exc:
                self.fail(f"the parts of '{self.name}' could not be joined into one closed surface ({exc})")
            return mesh, pieces
        else:
            self.fail(f"'{self.name}' has a shape this world cannot build: {type(shape).__name__}")
        if not isinstance(shape, sc.Compound):
            mesh = mesh.copy()
            mesh.apply_transform(local)
        return mesh, pieces

    def finish(self, mesh: trimesh.Trimesh) -> trimesh.Trimesh:
        if not mesh.is_watertight:
            self.fail(f"the surface of '{self.name}' is not closed")
        return mesh

    def mesh_file(self, shape: sc.Mesh) -> trimesh.Trimesh:
        path = Path(shape.path)
        if not path.is_absolute() and self.base is not None:
            path = self.base / path
        label = shape.path
        if not _finite(shape.scale) or min(shape.scale) <= 0:
            self.fail(f"the mesh scale of '{self.name}' must be positive and finite, not {tuple(shape.scale)}")
        if not path.is_file():
            self.fail(f"mesh file '{label}' not found (looked for {path})")
        counted = _face_count(path)
        if counted is not None and counted > self.max_faces and not _can_simplify():
            self.fail(self.too_many(label, counted))  # refused from the file's header or lines, before loading it
        try:
            loaded = trimesh.load(str(path), force="mesh", process=False)  # processing drops NaN vertices silently
        except ImportError as exc:  # a reader trimesh needed for this content is missing: it is not a mesh we read
            self.fail(f"cannot read mesh file '{label}': trimesh could not parse it ({exc})")
        except Exception as exc:  # trimesh raises many kinds
            self.fail(f"cannot read mesh file '{label}': {exc or type(exc).__name__}")
        if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
            self.fail(f"mesh file '{label}' has no triangles (empty, or not a mesh format trimesh reads)")
        mesh = loaded
        if not np.all(np.isfinite(mesh.vertices)):
            self.fail(f"mesh file '{label}' has vertices that are not finite numbers")
        scale = np.asarray(shape.scale, dtype=float)
        reach = float(np.max(np.abs(mesh.vertices))) * float(np.max(scale))
        if not math.isfinite(reach) or reach > MAX_COORDINATE:
            self.fail(f"mesh file '{label}' has vertices {reach:g} m from its origin, beyond {MAX_COORDINATE:g} m "
                      f"(check its units and :scale)")
        mesh.process()  # what loading does by default: merge duplicate vertices
        if not np.allclose(scale, 1.0):
            mesh.apply_transform(np.diag([*scale, 1.0]))
        if len(mesh.faces) > self.max_faces:
            mesh = self.simplify(mesh, label)
        mesh.merge_vertices()
        mesh.remove_unreferenced_vertices()
        if not mesh.is_watertight:
            mesh = self.repair(mesh, label)
        if not mesh.is_winding_consistent:
            try:
                trimesh.repair.fix_winding(mesh)
            except Exception:
                pass
            if not mesh.is_winding_consistent:
                self.fail(f"mesh file '{label}' has inconsistently oriented triangles that could not be fixed")
        with np.errstate(all="ignore"):  # trimesh divides by the volume for the centre of mass: a flat mesh has none
            volume = float(mesh.volume)
        if volume < 0:
            mesh.invert()
            volume = -volume
        scale_len = float(np.max(mesh.extents)) if len(mesh.vertices) else 0.0
        if scale_len < MIN_SIZE or not volume > 1e-9 * scale_len ** 3:
            self.fail(f"mesh file '{label}' encloses no volume (a flat or degenerate surface)")
        return mesh

    def too_many(self, label: str, faces: int) -> str:
        return (f"mesh file '{label}' has {faces} faces, more than the limit of {self.max_faces}; "
                f"simplify it (or install fast-simplification to let affpddl do it)")

    def simplify(self, mesh: trimesh.Trimesh, label: str) -> trimesh.Trimesh:
        if not _can_simplify():
            self.fail(self.too_many(label, len(mesh.faces)))
        try:
            out = mesh.simplify_quadric_decimation(face_count=self.max_faces)
        except Exception as exc:
            self.fail(f"mesh file '{label}' has {len(mesh.faces)} faces, more than the limit of {self.max_faces}, "
                      f"and simplifying it failed ({exc})")
        self.note(f"mesh file '{label}' has {len(mesh.faces)} faces, more than the limit of {self.max_faces}: "
                  f"simplified to {len(out.faces)}")
        return out

    def repair(self, mesh: trimesh.Trimesh, label: str) -> trimesh.Trimesh:
        fixed, why = _fill_holes(mesh)
        if fixed is None:
            self.fail(f"mesh file '{label}' is not watertight and cannot be repaired ({why}); a body needs a closed "
                      f"surface")
        added = 1.0 - float(mesh.area) / float(fixed.area) if fixed.area > 0 else 0.0
        self.note(f"mesh file '{label}' is not watertight: its holes were closed with "
                  f"{len(fixed.faces) - len(mesh.faces)} triangles ({added:.1%} of the surface)")
        return fixed


def load_mesh(shape: sc.Mesh, base_dir=None, *, name: str = "", span=None,
              max_faces: int = MAX_FACES) -> trimesh.Trimesh:
    """A scene mesh file as the planner's world uses it: loaded, scaled, checked and, if needed, repaired or
    simplified (see the module's "Mesh input and its degradations"); a fault is a GeometryError at `span`.
    Whatever else reads the scene's meshes (the simulator) gets the same closed surface from here."""
    base = Path(base_dir) if base_dir is not None else None
    return _Builder(name or str(shape.path), span, base, max_faces).mesh_file(shape)


def _can_simplify() -> bool:
    """Whether the optional `fast-simplification` package (trimesh's quadric decimation) can be imported."""
    try:
        import fast_simplification  # noqa: F401
    except ImportError:
        return False
    return True


def _count_in(path: Path, needle: bytes, start: bytes = b"") -> int:
    """Occurrences of `needle` in the file (and of `start` at its very beginning), read in 16 MB chunks."""
    count, tail = 0, b""
    with open(path, "rb") as f:
        head = True
        while chunk := f.read(1 << 24):
            data = tail + chunk
            count += data.count(needle)
            if head and start and data.startswith(start):
                count += 1
            head = False
            tail = data[-(len(needle) - 1):] if len(needle) > 1 else b""
    return count


def _face_count(path: Path) -> int | None:
    """A lower bound of the triangles a mesh file holds, read without parsing it (None: not known for this
    format): a binary STL's header count, an ASCII STL's facets, an OBJ's face lines, a PLY's or an OFF's
    header.  It lets a file far over `max_faces` be refused at once instead of after seconds of loading."""
    suffix = path.suffix.lower()
    try:
        size = path.stat().st_size
        with open(path, "rb") as f:
            head = f.read(4096)
        if suffix == ".stl":
            if len(head) >= 84:
                n = int(np.frombuffer(head[80:84], dtype="<u4")[0])
                if size == 84 + 50 * n:
                    return n  # binary
            if head.lstrip().lower().startswith(b"solid"):
                return _count_in(path, b"endfacet")
            return None
        if suffix == ".obj":
            return _count_in(path, b"\nf ", start=b"f ")
        if suffix == ".ply":
            for line in head.split(b"\n"):
                words = line.split()
                if words[:2] == [b"element", b"face"] and len(words) == 3:
                    return int(words[2])
                if words[:1] == [b"end_header"]:
                    break
            return None
        if suffix == ".off":
            lines = [ln.split(b"#")[0].strip() for ln in head.split(b"\n")]
            lines = [ln for ln in lines if ln]
            words = lines[0].split() if lines else []
            if words and words[0].upper().endswith(b"OFF"):  # OFF, COFF, NOFF, ...; the counts on its line or the next
                counts = words[1:] or (lines[1].split() if len(lines) > 1 else [])
                return int(counts[1]) if len(counts) >= 2 else None
            return None
    except (OSError, ValueError, IndexError):
        return None
    return None


def _region(entry: sc.Region, base: Path | None, max_faces: int, notes: list | None = None) -> RegionGeometry:
    b = _Builder(entry.name, entry.span, base, max_faces, notes)
    pose = b.pose(entry.pose, f"the pose of region '{entry.name}'")
    parts: list = []

    def walk(shape, local):
        if isinstance(shape, sc.Box):
            b.sizes("box", shape.size)
            parts.append(("box", tuple(map(float, shape.size)), local))
        elif isinstance(shape, sc.Sphere):
            b.sizes("sphere", (shape.radius,))
            parts.append(("sphere", (float(shape.radius),), local))
        elif isinstance(shape, sc.Cylinder):
            b.sizes("cylinder", (shape.radius, shape.length))
            parts.append(("cylinder", (float(shape.radius), float(shape.length)), local))
        elif isinstance(shape, sc.Capsule):
            b.sizes("capsule", (shape.radius, shape.length))
            parts.append(("capsule", (float(shape.radius), float(shape.length)), local))
        elif isinstance(shape, sc.Mesh):
            parts.append(("mesh", b.mesh_file(shape), local))
        elif isinstance(shape, sc.Compound):
            if not shape.parts:
                b.fail(f"the compound of region '{entry.name}' has no parts")
            for k, part in enumerate(shape.parts):
                walk(part.shape, local @ b.pose(part.pose, f"the pose of part {k + 1} of region '{entry.name}'"))
        else:
            b.fail(f"region '{entry.name}' has a shape this world cannot build: {type(shape).__name__}")

    walk(entry.shape, np.eye(4))
    mesh, _ = b.shape(entry.shape, np.eye(4))
    mesh = mesh.copy()
    mesh.apply_transform(pose)
    if isinstance(entry.shape, (sc.Box, sc.Sphere, sc.Cylinder, sc.Capsule)):
        centre = pose[:3, 3].copy()
    else:
        centre = np.asarray(mesh.center_mass if mesh.is_volume else mesh.bounds.mean(axis=0), dtype=float)
    pose.setflags(write=False)
    centre.setflags(write=False)
    return RegionGeometry(entry.name, pose, centre, mesh, entry.span, tuple(parts))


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


def _fill_holes(mesh: trimesh.Trimesh) -> tuple[trimesh.Trimesh | None, str]:
    """Close every boundary loop by a fan around its centroid; (None, why) when the mesh cannot be closed so."""
    faces = np.asarray(mesh.faces)
    directed = np.vstack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    key = np.sort(directed, axis=1)
    uniq, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    if np.any(counts > 2):
        return None, f"{int(np.sum(counts > 2))} edges are shared by more than two triangles"
    boundary = directed[counts[inverse] == 1]
    succ: dict[int, int] = {}
    for a, b in boundary:
        # the fill face runs the edge the other way: b -> a
        if int(b) in succ:
            return None, "its boundary touches itself at a vertex"
        succ[int(b)] = int(a)
    verts = [np.asarray(mesh.vertices)]
    new_faces = [faces]
    nv = len(mesh.vertices)
    added = 0.0
    seen: set[int] = set()
    for startv in sorted(succ):
        if startv in seen:
            continue
        loop = [startv]
        seen.add(startv)
        v = succ[startv]
        while v != startv:
            if v in seen or v not in succ:
                return None, "its boundary edges do not form closed loops"
            loop.append(v)
            seen.add(v)
            v = succ[v]
        if len(loop) < 3:
            return None, "a boundary loop has fewer than three edges"
        ring = mesh.vertices[loop]
        centre = ring.mean(axis=0)
        verts.append(centre[None])
        c = nv
        nv += 1
        fan = np.array([[loop[i], loop[(i + 1) % len(loop)], c] for i in range(len(loop))])
        new_faces.append(fan)
        nxt = np.roll(ring, -1, axis=0)
        added += 0.5 * float(np.linalg.norm(np.cross(ring - centre, nxt - centre), axis=1).sum())
    if added > MAX_FILL_FRACTION * float(mesh.area + added):
        return None, f"its holes would need {added / (mesh.area + added):.0%} of the surface to be filled"
    out = trimesh.Trimesh(np.vstack(verts), np.vstack(new_faces), process=True)
    if not out.is_watertight:
        return None, "filling its holes did not close it"
    return out, ""
