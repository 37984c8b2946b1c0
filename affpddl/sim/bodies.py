"""The scene's obstacles and bodies as PyBullet multibodies: their shapes, compounds of any size, mass properties.

Obstacles are static (mass 0).  A body is dynamic with its `:mass`, or with volume × `DEFAULT_DENSITY` (500 kg/m³,
a light wood) when the scene gives none.  Its inertia is computed exactly from its shapes at uniform density (boxes,
cylinders, spheres, capsules analytically, meshes by trimesh) and given to PyBullet as principal moments about the
centre of mass, in principal axes (`changeDynamics(localInertiaDiagonal=...)`): PyBullet's own estimate for a
compound is that of its bounding box.  A compound is one multibody whose collision shape is the array of its parts
(`createCollisionShapeArray`, each part at its local pose).  PyBullet keeps at most `MAX_SHAPES` (16) shapes of
an array and drops the rest without a word, so a body of more pieces (a pan of 24 wall boxes, a mesh split into
many convex pieces) is built as one multibody of several links: the base holds the first 16 pieces, and every
further 16 are a link fixed to the base (`JOINT_FIXED`, reduced coordinates: exactly rigid, no self-collision),
every link's frame the body's own, each with its pieces' share of the mass and their inertia.  `SimWorld.links_of`
lists a body's link indices; contacts, grasps and pictures take all of them.  PyBullet keeps a body's position as
that of its centre of mass; the offset (and the principal axes) are stored per body (`SimWorld._com`) and
`SimWorld.body_pose` returns the pose of the scene body's own frame, `set_body_pose` takes one.

Meshes: read, scaled and repaired as the planner's world reads them (`affpddl.semattach.world.load_mesh`: an
open surface is closed there, so CoACD here works on the same closed surface).  An obstacle's mesh is used as it
is (a concave triangle mesh, which PyBullet allows for static bodies only); a body's mesh is split into convex
pieces by CoACD (or used as its convex hull when it is convex already, or when `mesh_pieces="hull"`), each written
to a temporary OBJ.  PyBullet pads mesh shapes with a collision margin of about 1 mm (a mesh body would rest 1 mm
above the table); a body with mesh pieces gets `MESH_MARGIN` = 0.1 mm instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Sequence

import numpy as np

from affpddl.model import scene as sc
from affpddl.sim.physics import pb, pose_matrix, quiet, to_pb

DEFAULT_DENSITY = 500.0  # kg/m³ for a body without :mass
ROLLING_FRICTION = 1e-3  # m: rolling resistance of bodies (Bullet lets a lying cylinder creep into a roll without it)
MAX_SHAPES = 16  # shapes PyBullet keeps of one shape array (createCollisionShapeArray drops the rest, silently)
MESH_MARGIN = 1e-4  # m: the collision margin of mesh shapes (PyBullet's default, ~1 mm, lifts them off a table)

PALETTE = (  # body colours, in the scene's order (RGBA)
    (0.86, 0.20, 0.18, 1.0), (0.20, 0.47, 0.80, 1.0), (0.95, 0.65, 0.10, 1.0), (0.30, 0.68, 0.30, 1.0),
    (0.58, 0.35, 0.72, 1.0), (0.10, 0.70, 0.75, 1.0), (0.85, 0.45, 0.65, 1.0), (0.55, 0.55, 0.20, 1.0),
)
OBSTACLE_COLOUR = (0.62, 0.47, 0.33, 1.0)
WALL_COLOUR = (0.55, 0.57, 0.60, 1.0)


# ------------------------------------------------------------------------------------------- mass properties --
def primitive_inertia(kind: str, dims) -> tuple[float, np.ndarray]:
    """Volume and inertia tensor at unit density about the centre, in the shape's axes."""
    if kind == "box":
        a, b, c = dims
        V = a * b * c
        return V, V / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
    if kind == "cylinder":
        r, h = dims
        V = math.pi * r * r * h
        ixx = V * (3 * r * r + h * h) / 12.0
        return V, np.diag([ixx, ixx, V * r * r / 2.0])
    if kind == "sphere":
        (r,) = dims
        V = 4.0 / 3.0 * math.pi * r ** 3
        return V, np.eye(3) * 0.4 * V * r * r
    if kind == "capsule":
        r, h = dims
        mc, ms = math.pi * r * r * h, 4.0 / 3.0 * math.pi * r ** 3
        izz = mc * r * r / 2 + ms * 0.4 * r * r
        ixx = mc * (h * h / 12 + r * r / 4) + ms * (0.4 * r * r + h * h / 4 + 3 * h * r / 8)
        return mc + ms, np.diag([ixx, ixx, izz])
    raise ValueError(kind)


@dataclass
class Piece:
    """One collision shape of a body in the body's frame, with its mass properties at unit density."""

    geom: int  # pb.GEOM_*
    pose: np.ndarray  # 4x4 in the body's frame
    volume: float
    centroid: np.ndarray  # in the piece's frame
    inertia: np.ndarray  # about the centroid, piece axes, unit density
    radius: float = 0.0
    half_extents: tuple[float, float, float] = (0.0, 0.0, 0.0)
    length: float = 0.0
    file: str = ""
    visual_file: str = ""  # a mesh piece's visual (the whole mesh, on the first piece only)
    concave: bool = False


def mass_properties(pieces: Sequence[Piece]) -> tuple[float, np.ndarray, np.ndarray]:
    """Total volume, centroid and inertia about it (unit density, body axes) of a set of pieces."""
    V = sum(p.volume for p in pieces)
    if V <= 0:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    cents = [p.pose[:3, :3] @ p.centroid + p.pose[:3, 3] for p in pieces]
    com = sum(p.volume * c for p, c in zip(pieces, cents)) / V
    I = np.zeros((3, 3))
    for p, c in zip(pieces, cents):
        R = p.pose[:3, :3]
        d = c - com
        I += R @ p.inertia @ R.T + p.volume * (float(d @ d) * np.eye(3) - np.outer(d, d))
    return V, com, I


def principal(I: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Principal moments and a right-handed rotation whose columns are the principal axes."""
    w, R = np.linalg.eigh((I + I.T) / 2)
    if np.linalg.det(R) < 0:
        R[:, 2] = -R[:, 2]
    return np.maximum(w, 1e-12), R



# ----------------------------------------------------------------------------------------------- scene shapes --
def shape_pieces(shape, base_dir: Path | None, tmp: Path, *, static: bool, mesh_pieces: str,
                  pose: np.ndarray | None = None) -> list[Piece]:
    pose = np.eye(4) if pose is None else pose
    zero = np.zeros(3)
    if isinstance(shape, sc.Box):
        V, I = primitive_inertia("box", shape.size)
        return [Piece(pb.GEOM_BOX, pose, V, zero, I, half_extents=tuple(s / 2 for s in shape.size))]
    if isinstance(shape, sc.Cylinder):
        V, I = primitive_inertia("cylinder", (shape.radius, shape.length))
        return [Piece(pb.GEOM_CYLINDER, pose, V, zero, I, radius=shape.radius, length=shape.length)]
    if isinstance(shape, sc.Sphere):
        V, I = primitive_inertia("sphere", (shape.radius,))
        return [Piece(pb.GEOM_SPHERE, pose, V, zero, I, radius=shape.radius)]
    if isinstance(shape, sc.Capsule):
        V, I = primitive_inertia("capsule", (shape.radius, shape.length))
        return [Piece(pb.GEOM_CAPSULE, pose, V, zero, I, radius=shape.radius, length=shape.length)]
    if isinstance(shape, sc.Compound):
        out: list[Piece] = []
        for part in shape.parts:
            out += shape_pieces(part.shape, base_dir, tmp, static=static, mesh_pieces=mesh_pieces,
                                pose=pose @ pose_matrix(part.pose.position, part.pose.orientation))
        return out
    if isinstance(shape, sc.Mesh):
        return _mesh_pieces(shape, base_dir, tmp, static=static, mesh_pieces=mesh_pieces, pose=pose)
    raise TypeError(f"unknown shape {shape!r}")


def _mesh_pieces(shape, base_dir, tmp: Path, *, static: bool, mesh_pieces: str, pose: np.ndarray) -> list[Piece]:
    from affpddl.semattach.world import load_mesh

    # the surface the planner's collision world uses: loaded, scaled, and repaired or simplified as there (an
    # open mesh closed: CoACD on the open one takes minutes and cuts other pieces than the planner checked)
    mesh = load_mesh(shape, base_dir)
    stem = f"mesh{len(list(tmp.iterdir()))}"
    whole = tmp / f"{stem}.obj"
    mesh.export(str(whole), file_type="obj")
    solid = mesh if mesh.is_watertight else mesh.convex_hull
    if static:
        V, I = float(abs(solid.volume)), np.asarray(solid.moment_inertia)
        return [Piece(pb.GEOM_MESH, pose, V, np.asarray(solid.center_mass), I, file=str(whole),
                       visual_file=str(whole), concave=True)]
    if mesh_pieces == "hull" or mesh.is_convex:
        hulls = [mesh.convex_hull]
    else:
        hulls = _coacd(mesh)
    out = []
    for k, hull in enumerate(hulls):
        f = tmp / f"{stem}_{k}.obj"
        hull.export(str(f), file_type="obj")
        out.append(Piece(pb.GEOM_MESH, pose, float(abs(hull.volume)), np.asarray(hull.center_mass),
                          np.asarray(hull.moment_inertia), file=str(f), visual_file=str(whole) if k == 0 else ""))
    return out


def _coacd(mesh, threshold: float = 0.05, max_parts: int = 16):
    import trimesh

    try:
        import coacd
    except ImportError:  # pragma: no cover
        return [mesh.convex_hull]
    coacd.set_log_level("error")
    with quiet():
        parts = coacd.run_coacd(coacd.Mesh(np.asarray(mesh.vertices, dtype=np.float64),
                                           np.asarray(mesh.faces, dtype=np.int32)),
                                threshold=threshold, max_convex_hull=max_parts, seed=0)
    hulls = [trimesh.Trimesh(v, f).convex_hull for v, f in parts]
    return [h for h in hulls if h.volume > 0] or [mesh.convex_hull]


# ------------------------------------------------------------------------------------------------ multibodies --
def add_body(sim, name: str, shape, pose, mass: float | None, colour, *, static: bool, base_dir, density: float,
             mesh_pieces: str) -> int:
    """Build an obstacle (`static`) or a body of the scene in the SimWorld `sim` and register it there (`bodies`
    or `obstacles`, its links, centre-of-mass frame, name and colour); its PyBullet id."""
    c = sim.client
    pieces = shape_pieces(shape, Path(base_dir) if base_dir is not None else None, sim._tmp, static=static,
                          mesh_pieces=mesh_pieces)
    V, com, I = mass_properties(pieces)
    rho = 0.0
    if not static:
        body_mass = float(mass) if mass is not None else V * density
        rho = body_mass / V if V > 0 else density
    # PyBullet keeps only MAX_SHAPES shapes of a shape array: more pieces are the links of one multibody, each
    # of up to MAX_SHAPES pieces, fixed to the base (chunk 0), every link's frame the body's frame.
    chunks = [pieces[i:i + MAX_SHAPES] for i in range(0, len(pieces), MAX_SHAPES)]
    masses, inertials, moments = [], [], []
    for chunk in chunks:
        v, centre, inertia = mass_properties(chunk)
        T = np.eye(4)
        if not static:
            w, R = principal(inertia * rho)
            T[:3, :3], T[:3, 3] = R, centre
            moments.append(w)
        masses.append(0.0 if static else max(v * rho, 1e-6))
        inertials.append(T)
    with quiet():
        cols = [_collision(c, chunk) for chunk in chunks]
        vis = [_visual(c, chunk) for chunk in chunks]
        pos, orn = to_pb(pose_matrix(pose.position, pose.orientation))
        ipos, iorn = to_pb(inertials[0])
        links = {}
        if len(chunks) > 1:
            frames = [to_pb(T) for T in inertials[1:]]
            links = dict(linkMasses=masses[1:], linkCollisionShapeIndices=cols[1:], linkVisualShapeIndices=vis[1:],
                         linkPositions=[[0, 0, 0]] * (len(chunks) - 1),
                         linkOrientations=[[0, 0, 0, 1]] * (len(chunks) - 1),
                         linkInertialFramePositions=[f[0] for f in frames],
                         linkInertialFrameOrientations=[f[1] for f in frames],
                         linkParentIndices=[0] * (len(chunks) - 1),
                         linkJointTypes=[pb.JOINT_FIXED] * (len(chunks) - 1),
                         linkJointAxis=[[0, 0, 1]] * (len(chunks) - 1))
        bid = pb.createMultiBody(masses[0], cols[0], vis[0], basePosition=pos, baseOrientation=orn,
                                 baseInertialFramePosition=ipos, baseInertialFrameOrientation=iorn,
                                 physicsClientId=c, **links)
    if bid < 0:
        raise RuntimeError(f"PyBullet could not create {name}")
    sim._links[bid] = list(range(-1, len(chunks) - 1))
    for link, chunk in zip(sim._links[bid], chunks):
        if not static:
            pb.changeDynamics(bid, link, localInertiaDiagonal=[float(v) for v in moments[link + 1]],
                              physicsClientId=c)
        if any(p.geom == pb.GEOM_MESH for p in chunk):  # PyBullet pads a mesh by 1 mm: it would float on it
            pb.changeDynamics(bid, link, collisionMargin=MESH_MARGIN, physicsClientId=c)
        pb.changeDynamics(bid, link, lateralFriction=sim.friction, restitution=0.0,
                          rollingFriction=0.0 if static else ROLLING_FRICTION, spinningFriction=0.0,
                          physicsClientId=c)
        pb.changeVisualShape(bid, link, rgbaColor=list(colour), physicsClientId=c)
    sim._com[bid] = inertials[0]
    sim._names[bid] = name
    sim.colours[name] = tuple(colour)
    (sim.obstacles if static else sim.bodies)[name] = bid
    return bid


def _collision(c: int, pieces: Sequence[Piece]) -> int:
    """One collision shape of at most MAX_SHAPES pieces (a single concave mesh as a triangle mesh)."""
    if len(pieces) == 1 and pieces[0].concave:
        p = pieces[0]
        pos, orn = to_pb(p.pose)
        return pb.createCollisionShape(pb.GEOM_MESH, fileName=p.file, flags=pb.GEOM_FORCE_CONCAVE_TRIMESH,
                                       collisionFramePosition=pos, collisionFrameOrientation=orn, physicsClientId=c)
    return pb.createCollisionShapeArray(**_arrays(pieces, visual=False), physicsClientId=c)


def _visual(c: int, pieces: Sequence[Piece]) -> int:
    """The visual shape of at most MAX_SHAPES pieces (a mesh's whole surface on its first piece), -1: none."""
    vis = [replace(p, file=p.visual_file) if p.geom == pb.GEOM_MESH else p
           for p in pieces if p.geom != pb.GEOM_MESH or p.visual_file]
    if not vis:
        return -1
    return pb.createVisualShapeArray(**_arrays(vis, visual=True), physicsClientId=c)


def _arrays(pieces: Sequence[Piece], visual: bool) -> dict:
    kw = dict(shapeTypes=[p.geom for p in pieces], radii=[p.radius for p in pieces],
              halfExtents=[list(p.half_extents) for p in pieces], lengths=[p.length for p in pieces],
              fileNames=[p.file for p in pieces], meshScales=[[1, 1, 1] for _ in pieces])
    frames = [to_pb(p.pose) for p in pieces]
    pre = "visual" if visual else "collision"
    kw[f"{pre}FramePositions"] = [f[0] for f in frames]
    kw[f"{pre}FrameOrientations"] = [f[1] for f in frames]
    return kw
