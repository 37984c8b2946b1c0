"""Building the world's solids from a scene: primitives meshed, compounds unioned, mesh files loaded, scaled, checked
and repaired (`load_mesh`), convex pieces (CoACD parts of a concave mesh), regions.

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
"""

from __future__ import annotations

import math
from collections import OrderedDict
from pathlib import Path
from typing import Sequence

import numpy as np
import trimesh

from affpddl.model import scene as sc
from affpddl.semattach.kinematics import coal, pose_matrix
from affpddl.semattach.shapes.parts import mesh_key, union_primitives

from .solids import (COACD_THRESHOLD, MAX_COORDINATE, MAX_FACES, MAX_FILL_FRACTION, MIN_SIZE, ROUND_SECTIONS, 
                     SPHERE_SUBDIVISIONS, GeometryError, RegionGeometry, _finite, _Piece)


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
