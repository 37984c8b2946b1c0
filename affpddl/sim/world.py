"""A scene in PyBullet: the robot, the fixed obstacles and the movable bodies, with physics.

    from affpddl.frontend import load
    from affpddl.sim.world import SimWorld
    task = load("domains/tooluse.pddl", "problems/push-screwdriver.pddl")
    with SimWorld.from_scene(task.problem.scene, "problems") as sim:
        sim.settle(0.5)
        print(sim.body_pose("can"))

Every world has a physics client of its own (`p.connect(p.DIRECT)`, never the global default client), so several
worlds may live in one process; `close()` (or the `with` block) disconnects it and removes its temporary files.

Physics.  Gravity -9.81 m/s² along -z, a fixed time step of 1/240 s (`TIME_STEP`), and the same lateral friction
coefficient on every shape, `DEFAULT_FRICTION` = 0.5 (the value of notes/scenes.md; PyBullet's own default is also
0.5, but it is set explicitly here so the number is ours), no restitution, no rolling friction.  A floor plane at
z = 0 catches whatever falls off the table; it is not a scene obstacle and its contacts are never checked.

Obstacles are static (mass 0).  A body is dynamic with its `:mass`, or with volume × `DEFAULT_DENSITY` (500 kg/m³,
a light wood) when the scene gives none.  Its inertia is computed exactly from its shapes at uniform density (boxes,
cylinders, spheres, capsules analytically, meshes by trimesh) and given to PyBullet as principal moments about the
centre of mass, in principal axes (`changeDynamics(localInertiaDiagonal=...)`): PyBullet's own estimate for a
compound is that of its bounding box.  A compound is one multibody whose collision shape is the array of its parts
(`createCollisionShapeArray`, each part at its local pose).  PyBullet keeps at most `MAX_SHAPES` (16) shapes of
an array and drops the rest without a word, so a body of more pieces (a pan of 24 wall boxes, a mesh split into
many convex pieces) is built as one multibody of several links: the base holds the first 16 pieces, and every
further 16 are a link fixed to the base (`JOINT_FIXED`, reduced coordinates: exactly rigid, no self-collision),
every link's frame the body's own, each with its pieces' share of the mass and their inertia.  `links_of(name)`
lists a body's link indices; contacts, grasps and pictures take all of them.  PyBullet keeps a body's position as that of its centre
of mass; the offset (and the principal axes) are stored per body and `body_pose` returns the pose of the scene
body's own frame, `set_body_pose` takes one.

Meshes: read, scaled and repaired as the planner's world reads them (`affpddl.semattach.world.load_mesh`: an
open surface is closed there, so CoACD here works on the same closed surface).  An obstacle's mesh is used as it
is (a concave triangle mesh, which PyBullet allows for static bodies only); a body's mesh is split into convex pieces by CoACD (or used as its convex
hull when it is convex already, or when `mesh_pieces="hull"`), each written to a temporary OBJ.  PyBullet pads
mesh shapes with a collision margin of about 1 mm (a mesh body would rest 1 mm above the table); a body with mesh
pieces gets `MESH_MARGIN` = 0.1 mm instead.

The robot.  The URDF (the project's affpddl/semattach/data/fetch.urdf for the built-in `fetch`) is loaded from a
temporary copy in which (a) every movable joint that is not an arm joint is made a fixed joint at its value (the
scene's `:joints`, e.g. torso_lift_joint 0.2, else 0 clipped to its limits: the same rule as RobotModel, so the
kinematics agree), (b) every link without `<inertial>` gets one computed from its collision primitives at
`ROBOT_DENSITY` (the project's URDF has none; PyBullet would otherwise give every link 1 kg and unit inertia),
(c) every link without `<visual>` gets its collision shapes as visuals (for the pictures), (d) relative mesh paths
are made absolute.  It is loaded with `useFixedBase` at the scene's base pose.  `joint_index` maps every joint name
of the URDF to its PyBullet index (locked joints appear as fixed joints).

Control.  The arm is driven by PyBullet's position motors with the URDF's efforts as force limits
(`POSITION_CONTROL`, a velocity constraint whose impulse per step is capped at effort × dt, with the interpolated
path's velocity as feed-forward) and its motions are timed so that no joint exceeds the URDF's velocity limit.
The arm is never teleported while it moves: it is a dynamic multibody whose links push what they touch through
contacts, and what pushes back (a heavy body, a wall) slows or stops it within its efforts.  A body moves only
because something touches it.  `set_arm` is the one kinematic reset (for setting up a state), and the motors then
hold the arm there.

Silencing: PyBullet prints its build time on import and C++ warnings on stdout that Python cannot intercept;
fd 1 is redirected to /dev/null around the import, connect, loadURDF and the shape creation calls.
"""

from __future__ import annotations

import contextlib
import copy
import math
import os
import shutil
import sys
import tempfile
import weakref
import xml.etree.ElementTree as ET
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable, Iterable, Sequence

import numpy as np


@contextlib.contextmanager
def quiet(fds: tuple[int, ...] = (1,)):
    """Redirect the process's file descriptors `fds` (1: C printf) to /dev/null for the block."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:  # pragma: no cover
            pass
    saved = []
    try:
        for fd in fds:
            saved.append((fd, os.dup(fd)))
    except OSError:  # pragma: no cover - no such fd
        for _, s in saved:
            os.close(s)
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        for fd, _ in saved:
            os.dup2(devnull, fd)
        yield
    finally:
        _c_flush()  # what C buffered goes to /dev/null, not out after the restore
        for fd, s in saved:
            os.dup2(s, fd)
            os.close(s)
        os.close(devnull)


def _c_flush() -> None:
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except Exception:  # pragma: no cover - no libc
        pass


with quiet((1, 2)):  # the build time goes to stderr
    import pybullet as pb

from affpddl.model import scene as sc  # noqa: E402

TIME_STEP = 1.0 / 240.0
GRAVITY = -9.81
DEFAULT_FRICTION = 0.5  # lateral friction coefficient of every shape (notes/scenes.md)
DEFAULT_DENSITY = 500.0  # kg/m³ for a body without :mass
ROBOT_DENSITY = 850.0  # kg/m³ for links without <inertial>: the Fetch arm (pan..gripper) gets 15 kg, as the real one
ROLLING_FRICTION = 1e-3  # m: rolling resistance of bodies (Bullet lets a lying cylinder creep into a roll without it)
MAX_SHAPES = 16  # shapes PyBullet keeps of one shape array (createCollisionShapeArray drops the rest, silently)
MESH_MARGIN = 1e-4  # m: the collision margin of mesh shapes (PyBullet's default, ~1 mm, lifts them off a table)
POSITION_GAIN = 0.3  # PyBullet motor kp (fraction of the position error corrected per step)
VELOCITY_GAIN = 1.0  # kd: the interpolated velocity is fed forward in full
ACCELERATION = 1.5  # rad/s² (m/s²): the joints' acceleration limit for smooth joint-space moves (as Fetch's MoveIt)

PALETTE = (  # body colours, in the scene's order (RGBA)
    (0.86, 0.20, 0.18, 1.0), (0.20, 0.47, 0.80, 1.0), (0.95, 0.65, 0.10, 1.0), (0.30, 0.68, 0.30, 1.0),
    (0.58, 0.35, 0.72, 1.0), (0.10, 0.70, 0.75, 1.0), (0.85, 0.45, 0.65, 1.0), (0.55, 0.55, 0.20, 1.0),
)
OBSTACLE_COLOUR = (0.62, 0.47, 0.33, 1.0)
WALL_COLOUR = (0.55, 0.57, 0.60, 1.0)
ROBOT_COLOUR = (0.82, 0.83, 0.85, 1.0)
FLOOR_COLOUR = (0.93, 0.93, 0.91, 1.0)


# ----------------------------------------------------------------------------------------------- small geometry --
def pose_matrix(position=(0.0, 0.0, 0.0), orientation=(1.0, 0.0, 0.0, 0.0)) -> np.ndarray:
    """4x4 from a position and a unit quaternion (w x y z)."""
    T = np.eye(4)
    T[:3, :3] = quat_to_matrix(orientation)
    T[:3, 3] = position
    return T


def quat_to_matrix(q) -> np.ndarray:
    w, x, y, z = (float(c) for c in q)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def matrix_to_quat(R: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (w x y z) of a rotation matrix."""
    R = np.asarray(R, dtype=float)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        w, x, y, z = 0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) * 2
        w, x, y, z = (R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s
    elif R[1, 1] > R[2, 2]:
        s = math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2]) * 2
        w, x, y, z = (R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s
    else:
        s = math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1]) * 2
        w, x, y, z = (R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if w < 0:
        n = -n
    return (w / n, x / n, y / n, z / n)


def _xyzw(q_wxyz) -> list[float]:
    w, x, y, z = q_wxyz
    return [x, y, z, w]


def _from_pb(pos, orn_xyzw) -> np.ndarray:
    x, y, z, w = orn_xyzw
    return pose_matrix(pos, (w, x, y, z))


def _to_pb(T: np.ndarray) -> tuple[list[float], list[float]]:
    return [float(v) for v in T[:3, 3]], _xyzw(matrix_to_quat(T[:3, :3]))


def _inv(T: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def _rpy_matrix(r: float, p: float, y: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _matrix_rpy(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll, pitch, yaw (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    sp = -float(R[2, 0])
    if abs(sp) < 1 - 1e-12:
        return math.atan2(R[2, 1], R[2, 2]), math.asin(sp), math.atan2(R[1, 0], R[0, 0])
    # gimbal lock: put it all in yaw
    return 0.0, math.copysign(math.pi / 2, sp), math.atan2(-R[0, 1], R[1, 1])


def _axis_angle(axis, angle: float) -> np.ndarray:
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def _log3(R: np.ndarray) -> np.ndarray:
    """Rotation vector of R."""
    c = max(-1.0, min(1.0, (np.trace(R) - 1) / 2))
    angle = math.acos(c)
    if angle < 1e-9:
        return np.zeros(3)
    if math.pi - angle < 1e-6:
        # near pi: the axis from the symmetric part
        M = (R + np.eye(3)) / 2
        k = int(np.argmax(np.diag(M)))
        axis = M[:, k] / math.sqrt(max(M[k, k], 1e-12))
        return axis * angle
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (2 * math.sin(angle))
    return w * angle


def _exp3(w: np.ndarray) -> np.ndarray:
    angle = float(np.linalg.norm(w))
    if angle < 1e-12:
        return np.eye(3)
    return _axis_angle(w / angle, angle)


# ------------------------------------------------------------------------------------------- mass properties --
def _primitive_inertia(kind: str, dims) -> tuple[float, np.ndarray]:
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
class _Piece:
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


def _mass_properties(pieces: Sequence[_Piece]) -> tuple[float, np.ndarray, np.ndarray]:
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


def _principal(I: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Principal moments and a right-handed rotation whose columns are the principal axes."""
    w, R = np.linalg.eigh((I + I.T) / 2)
    if np.linalg.det(R) < 0:
        R[:, 2] = -R[:, 2]
    return np.maximum(w, 1e-12), R


# ----------------------------------------------------------------------------------------------- scene shapes --
def _shape_pieces(shape, base_dir: Path | None, tmp: Path, *, static: bool, mesh_pieces: str,
                  pose: np.ndarray | None = None) -> list[_Piece]:
    pose = np.eye(4) if pose is None else pose
    zero = np.zeros(3)
    if isinstance(shape, sc.Box):
        V, I = _primitive_inertia("box", shape.size)
        return [_Piece(pb.GEOM_BOX, pose, V, zero, I, half_extents=tuple(s / 2 for s in shape.size))]
    if isinstance(shape, sc.Cylinder):
        V, I = _primitive_inertia("cylinder", (shape.radius, shape.length))
        return [_Piece(pb.GEOM_CYLINDER, pose, V, zero, I, radius=shape.radius, length=shape.length)]
    if isinstance(shape, sc.Sphere):
        V, I = _primitive_inertia("sphere", (shape.radius,))
        return [_Piece(pb.GEOM_SPHERE, pose, V, zero, I, radius=shape.radius)]
    if isinstance(shape, sc.Capsule):
        V, I = _primitive_inertia("capsule", (shape.radius, shape.length))
        return [_Piece(pb.GEOM_CAPSULE, pose, V, zero, I, radius=shape.radius, length=shape.length)]
    if isinstance(shape, sc.Compound):
        out: list[_Piece] = []
        for part in shape.parts:
            out += _shape_pieces(part.shape, base_dir, tmp, static=static, mesh_pieces=mesh_pieces,
                                 pose=pose @ pose_matrix(part.pose.position, part.pose.orientation))
        return out
    if isinstance(shape, sc.Mesh):
        return _mesh_pieces(shape, base_dir, tmp, static=static, mesh_pieces=mesh_pieces, pose=pose)
    raise TypeError(f"unknown shape {shape!r}")


def _mesh_pieces(shape, base_dir, tmp: Path, *, static: bool, mesh_pieces: str, pose: np.ndarray) -> list[_Piece]:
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
        return [_Piece(pb.GEOM_MESH, pose, V, np.asarray(solid.center_mass), I, file=str(whole),
                       visual_file=str(whole), concave=True)]
    if mesh_pieces == "hull" or mesh.is_convex:
        hulls = [mesh.convex_hull]
    else:
        hulls = _coacd(mesh)
    out = []
    for k, hull in enumerate(hulls):
        f = tmp / f"{stem}_{k}.obj"
        hull.export(str(f), file_type="obj")
        out.append(_Piece(pb.GEOM_MESH, pose, float(abs(hull.volume)), np.asarray(hull.center_mass),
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


# ------------------------------------------------------------------------------------------------- robot URDF --
def _urdf_shape_inertia(geometry: ET.Element, urdf_dir: Path) -> tuple[float, np.ndarray, np.ndarray] | None:
    """(volume, centroid in the geometry's frame, inertia about it at unit density) of a URDF <geometry>."""
    g = list(geometry)[0]
    if g.tag == "box":
        V, I = _primitive_inertia("box", [float(v) for v in g.get("size").split()])
    elif g.tag == "cylinder":
        V, I = _primitive_inertia("cylinder", (float(g.get("radius")), float(g.get("length"))))
    elif g.tag == "sphere":
        V, I = _primitive_inertia("sphere", (float(g.get("radius")),))
    elif g.tag == "capsule":
        V, I = _primitive_inertia("capsule", (float(g.get("radius")), float(g.get("length"))))
    elif g.tag == "mesh":
        import trimesh

        try:
            mesh = trimesh.load(g.get("filename"), force="mesh")
        except Exception:
            return None
        scale = [float(v) for v in (g.get("scale") or "1 1 1").split()]
        S = np.eye(4)
        S[0, 0], S[1, 1], S[2, 2] = scale
        mesh.apply_transform(S)
        hull = mesh.convex_hull
        return float(abs(hull.volume)), np.asarray(hull.center_mass), np.asarray(hull.moment_inertia)
    else:
        return None
    return V, np.zeros(3), I


def _origin(elem: ET.Element | None) -> np.ndarray:
    T = np.eye(4)
    o = elem.find("origin") if elem is not None else None
    if o is not None:
        T[:3, 3] = [float(v) for v in (o.get("xyz") or "0 0 0").split()]
        T[:3, :3] = _rpy_matrix(*[float(v) for v in (o.get("rpy") or "0 0 0").split()])
    return T


def _set_origin(elem: ET.Element, T: np.ndarray) -> None:
    o = elem.find("origin")
    if o is None:
        o = ET.SubElement(elem, "origin")
    o.set("xyz", " ".join(repr(float(v)) for v in T[:3, 3]))
    o.set("rpy", " ".join(repr(float(v)) for v in _matrix_rpy(T[:3, :3])))


def _resolve_mesh(filename: str, urdf_dir: Path, package_dirs: Sequence[Path]) -> str:
    if filename.startswith("package://"):
        rest = filename[len("package://"):]
        for root in package_dirs:
            for cand in (Path(root) / rest, Path(root) / rest.split("/", 1)[-1]):
                if cand.is_file():
                    return str(cand.resolve())
        # look upwards from the URDF for the package folder
        pkg, _, sub = rest.partition("/")
        for up in [urdf_dir, *urdf_dir.parents]:
            cand = up / pkg / sub
            if cand.is_file():
                return str(cand.resolve())
        return filename
    if filename.startswith("file://"):
        filename = filename[len("file://"):]
    path = Path(filename)
    return str(path if path.is_absolute() else (urdf_dir / path).resolve())


def prepare_urdf(src: str | Path, arm: Sequence[str], fixed: dict[str, float], out: Path, *,
                 density: float = ROBOT_DENSITY, colour=ROBOT_COLOUR,
                 package_dirs: Sequence[Path] = ()) -> tuple[Path, dict[str, float]]:
    """Write PyBullet's copy of a robot URDF (see the module docstring); return it and the locked joint values."""
    src = Path(src)
    tree = ET.parse(src)
    root = tree.getroot()
    urdf_dir = src.parent.resolve()
    for m in root.iter("mesh"):
        if m.get("filename"):
            m.set("filename", _resolve_mesh(m.get("filename"), urdf_dir, package_dirs))
    joints = {j.get("name"): j for j in root.findall("joint")}
    unknown = [n for n in list(arm) + list(fixed) if n not in joints]
    if unknown:
        raise ValueError(f"{src}: no joint named {', '.join(unknown)}")
    locked: dict[str, float] = {}
    for name, j in joints.items():
        kind = j.get("type")
        if kind not in ("revolute", "continuous", "prismatic") or name in arm:
            continue
        lim = j.find("limit")
        lo = float(lim.get("lower", "-inf")) if lim is not None and kind != "continuous" else -math.inf
        hi = float(lim.get("upper", "inf")) if lim is not None and kind != "continuous" else math.inf
        if name in fixed:
            value = float(fixed[name])
            if not lo - 1e-9 <= value <= hi + 1e-9:
                raise ValueError(f"{name} = {value} is outside its limits [{lo:g}, {hi:g}]")
        else:
            value = float(np.clip(0.0, lo, hi))
        axis_el = j.find("axis")
        axis = [float(v) for v in (axis_el.get("xyz") if axis_el is not None else "1 0 0").split()]
        M = np.eye(4)
        if kind == "prismatic":
            M[:3, 3] = np.asarray(axis) / np.linalg.norm(axis) * value
        else:
            M[:3, :3] = _axis_angle(axis, value)
        _set_origin(j, _origin(j) @ M)
        j.set("type", "fixed")
        locked[name] = value
    material = ET.SubElement(root, "material", name="affpddl_robot_colour")
    ET.SubElement(material, "color", rgba=" ".join(str(c) for c in colour))
    for link in root.findall("link"):
        cols = link.findall("collision")
        if link.find("inertial") is None:
            props = []
            for c in cols:
                g = c.find("geometry")
                got = _urdf_shape_inertia(g, urdf_dir) if g is not None else None
                if got is not None:
                    V, cent, I = got
                    props.append(_Piece(0, _origin(c), V, cent, I))
            V, com, I = _mass_properties(props)
            inertial = ET.SubElement(link, "inertial")
            if V > 0:
                mass = V * density
                w, R = _principal(I * density)
            else:  # a frame-only link (gripper_tip_link)
                mass, w, R = 0.01, np.full(3, 1e-6), np.eye(3)
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = R, com
            _set_origin(inertial, T)
            ET.SubElement(inertial, "mass", value=repr(float(mass)))
            ET.SubElement(inertial, "inertia", ixx=repr(float(w[0])), ixy="0", ixz="0", iyy=repr(float(w[1])),
                          iyz="0", izz=repr(float(w[2])))
        if link.find("visual") is None:
            for c in cols:
                v = ET.SubElement(link, "visual")
                for child in c:
                    v.append(copy.deepcopy(child))
                ET.SubElement(v, "material", name="affpddl_robot_colour")
    # The <material> must come before its use for some readers: move it to the top.
    root.remove(material)
    root.insert(0, material)
    path = out / f"{root.get('name', 'robot')}_sim.urdf"
    tree.write(path, encoding="unicode")
    return path, locked


# ------------------------------------------------------------------------------------------------------ world --
@dataclass(frozen=True)
class Contact:
    """One contact point (only those with contactDistance < 0 are reported)."""

    a: str  # body, obstacle or robot name
    b: str
    link_a: str | None  # the robot link when a is the robot, else None
    link_b: str | None
    position_a: tuple[float, float, float]  # on a, world frame
    position_b: tuple[float, float, float]
    normal: tuple[float, float, float]  # on b, pointing from b to a
    distance: float  # negative: penetration depth
    force: float  # normal force (N) of the last step


class SimWorld:
    """A scene in its own PyBullet physics client.  See the module docstring."""

    def __init__(self, *, gui: bool = False, time_step: float = TIME_STEP, friction: float = DEFAULT_FRICTION,
                 floor: bool = True) -> None:
        with quiet():
            self.client = pb.connect(pb.GUI if gui else pb.DIRECT)
        if self.client < 0:
            raise RuntimeError("could not connect to PyBullet")
        self._tmp = Path(tempfile.mkdtemp(prefix="affpddl-sim-"))
        self._finalizer = weakref.finalize(self, SimWorld._cleanup, self.client, str(self._tmp))
        self.time_step = float(time_step)
        self.friction = float(friction)
        self.time = 0.0
        self.steps = 0
        self.scene = None
        self.bodies: dict[str, int] = {}
        self.obstacles: dict[str, int] = {}
        self.colours: dict[str, tuple[float, float, float, float]] = {}
        self._com: dict[int, np.ndarray] = {}  # body id -> pose of its inertial frame in the body's frame
        self._links: dict[int, list[int]] = {}  # body id -> its link indices (-1: the base)
        self._names: dict[int, str] = {}
        self.robot: int | None = None
        self.robot_name: str | None = None
        self.joint_index: dict[str, int] = {}
        self.link_index: dict[str, int] = {}
        self._link_names: dict[int, str] = {}
        self.arm_joints: tuple[str, ...] = ()
        self.end_effector: str | None = None
        self.locked_joints: dict[str, float] = {}
        self._arm_idx: list[int] = []
        self._effort = np.zeros(0)
        self._velocity = np.zeros(0)
        self._continuous = np.zeros(0, dtype=bool)
        self._target = np.zeros(0)
        self._attached: tuple[str, int, list[int]] | None = None  # (body, constraint, hand links)
        self._reenable: list[tuple[int, list[int]]] = []  # bodies whose hand collisions wait to be re-enabled
        self._reaching: tuple[int, list[int]] | None = None  # the body the open hand is moving in to take
        self._hooks: list[Callable[["SimWorld"], None]] = []
        self.last_failure: str | None = None
        self.floor: int | None = None
        pb.resetSimulation(physicsClientId=self.client)
        pb.setGravity(0, 0, GRAVITY, physicsClientId=self.client)
        pb.setPhysicsEngineParameter(fixedTimeStep=self.time_step, deterministicOverlappingPairs=1,
                                     physicsClientId=self.client)
        if floor:
            with quiet():
                col = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=self.client)
                vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=[5, 5, 0.0005], rgbaColor=FLOOR_COLOUR,
                                           visualFramePosition=[0, 0, -0.0005], physicsClientId=self.client)
                self.floor = pb.createMultiBody(0, col, vis, physicsClientId=self.client)
            pb.changeDynamics(self.floor, -1, lateralFriction=self.friction, physicsClientId=self.client)

    @staticmethod
    def _cleanup(client: int, tmp: str) -> None:
        try:
            if pb.isConnected(physicsClientId=client):
                pb.disconnect(physicsClientId=client)
        except Exception:  # pragma: no cover
            pass
        shutil.rmtree(tmp, ignore_errors=True)

    def close(self) -> None:
        self._finalizer()

    def __enter__(self) -> "SimWorld":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ---------------------------------------------------------------------------------------------- building --
    @classmethod
    def from_scene(cls, scene, base_dir: str | Path | None = None, *, gui: bool = False,
                   friction: float = DEFAULT_FRICTION, density: float = DEFAULT_DENSITY,
                   time_step: float = TIME_STEP, floor: bool = True, mesh_pieces: str = "coacd",
                   colours: dict[str, Sequence[float]] | None = None) -> "SimWorld":
        """A world of an affpddl.model.scene.Scene: its obstacles, bodies and robot (if any).

        `base_dir` resolves relative mesh and URDF paths (the reader already makes them absolute against the
        problem file's folder).  `colours` overrides the colour (RGBA) of a named body or obstacle.
        """
        sim = cls(gui=gui, time_step=time_step, friction=friction, floor=floor)
        try:
            sim.scene = scene
            colours = dict(colours or {})
            for ob in scene.obstacles.values():
                default = WALL_COLOUR if "wall" in ob.name.lower() else OBSTACLE_COLOUR
                sim._add(ob.name, ob.shape, ob.pose, None, colours.get(ob.name, default), static=True,
                         base_dir=base_dir, density=density, mesh_pieces=mesh_pieces)
            for k, body in enumerate(scene.bodies.values()):
                sim._add(body.name, body.shape, body.pose, body.mass, colours.get(body.name, PALETTE[k % len(PALETTE)]),
                         static=False, base_dir=base_dir, density=density, mesh_pieces=mesh_pieces)
            if scene.robot is not None:
                sim._add_robot(scene.robot, base_dir)
        except Exception:
            sim.close()
            raise
        return sim

    def _add(self, name: str, shape, pose, mass: float | None, colour, *, static: bool, base_dir,
             density: float, mesh_pieces: str) -> int:
        c = self.client
        pieces = _shape_pieces(shape, Path(base_dir) if base_dir is not None else None, self._tmp, static=static,
                               mesh_pieces=mesh_pieces)
        V, com, I = _mass_properties(pieces)
        rho = 0.0
        if not static:
            body_mass = float(mass) if mass is not None else V * density
            rho = body_mass / V if V > 0 else density
        # PyBullet keeps only MAX_SHAPES shapes of a shape array: more pieces are the links of one multibody, each
        # of up to MAX_SHAPES pieces, fixed to the base (chunk 0), every link's frame the body's frame.
        chunks = [pieces[i:i + MAX_SHAPES] for i in range(0, len(pieces), MAX_SHAPES)]
        masses, inertials, moments = [], [], []
        for chunk in chunks:
            v, centre, inertia = _mass_properties(chunk)
            T = np.eye(4)
            if not static:
                w, R = _principal(inertia * rho)
                T[:3, :3], T[:3, 3] = R, centre
                moments.append(w)
            masses.append(0.0 if static else max(v * rho, 1e-6))
            inertials.append(T)
        with quiet():
            cols = [self._collision(chunk) for chunk in chunks]
            vis = [self._visual(chunk) for chunk in chunks]
            pos, orn = _to_pb(pose_matrix(pose.position, pose.orientation))
            ipos, iorn = _to_pb(inertials[0])
            links = {}
            if len(chunks) > 1:
                frames = [_to_pb(T) for T in inertials[1:]]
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
        self._links[bid] = list(range(-1, len(chunks) - 1))
        for link, chunk in zip(self._links[bid], chunks):
            if not static:
                pb.changeDynamics(bid, link, localInertiaDiagonal=[float(v) for v in moments[link + 1]],
                                  physicsClientId=c)
            if any(p.geom == pb.GEOM_MESH for p in chunk):  # PyBullet pads a mesh by 1 mm: it would float on it
                pb.changeDynamics(bid, link, collisionMargin=MESH_MARGIN, physicsClientId=c)
            pb.changeDynamics(bid, link, lateralFriction=self.friction, restitution=0.0,
                              rollingFriction=0.0 if static else ROLLING_FRICTION, spinningFriction=0.0,
                              physicsClientId=c)
            pb.changeVisualShape(bid, link, rgbaColor=list(colour), physicsClientId=c)
        self._com[bid] = inertials[0]
        self._names[bid] = name
        self.colours[name] = tuple(colour)
        (self.obstacles if static else self.bodies)[name] = bid
        return bid

    def _collision(self, pieces: Sequence[_Piece]) -> int:
        """One collision shape of at most MAX_SHAPES pieces (a single concave mesh as a triangle mesh)."""
        c = self.client
        if len(pieces) == 1 and pieces[0].concave:
            p = pieces[0]
            pos, orn = _to_pb(p.pose)
            return pb.createCollisionShape(pb.GEOM_MESH, fileName=p.file, flags=pb.GEOM_FORCE_CONCAVE_TRIMESH,
                                           collisionFramePosition=pos, collisionFrameOrientation=orn, physicsClientId=c)
        return pb.createCollisionShapeArray(**self._arrays(pieces, visual=False), physicsClientId=c)

    def _visual(self, pieces: Sequence[_Piece]) -> int:
        """The visual shape of at most MAX_SHAPES pieces (a mesh's whole surface on its first piece), -1: none."""
        vis = [replace(p, file=p.visual_file) if p.geom == pb.GEOM_MESH else p
               for p in pieces if p.geom != pb.GEOM_MESH or p.visual_file]
        if not vis:
            return -1
        return pb.createVisualShapeArray(**self._arrays(vis, visual=True), physicsClientId=self.client)

    def links_of(self, name: str) -> list[int]:
        """The PyBullet link indices of a body or obstacle: [-1] (the base), and one more link for every further
        MAX_SHAPES pieces of a compound."""
        return list(self._links[self._id(name)])

    @staticmethod
    def _arrays(pieces: Sequence[_Piece], visual: bool) -> dict:
        kw = dict(shapeTypes=[p.geom for p in pieces], radii=[p.radius for p in pieces],
                  halfExtents=[list(p.half_extents) for p in pieces], lengths=[p.length for p in pieces],
                  fileNames=[p.file for p in pieces], meshScales=[[1, 1, 1] for _ in pieces])
        frames = [_to_pb(p.pose) for p in pieces]
        pre = "visual" if visual else "collision"
        kw[f"{pre}FramePositions"] = [f[0] for f in frames]
        kw[f"{pre}FrameOrientations"] = [f[1] for f in frames]
        return kw

    def _add_robot(self, robot, base_dir) -> None:
        from affpddl.semattach.kinematics import BUILT_IN

        c = self.client
        if robot.model is not None:
            urdf, arm, ee = BUILT_IN[robot.model]
            package_dirs: list[Path] = []
        else:
            urdf = Path(robot.urdf)
            if base_dir is not None and not urdf.is_absolute():
                urdf = Path(base_dir) / urdf
            arm, ee = tuple(robot.arm), robot.end_effector
            package_dirs = [Path(urdf).parent]
        path, self.locked_joints = prepare_urdf(urdf, arm, dict(robot.joints), self._tmp, package_dirs=package_dirs)
        pos, orn = _to_pb(pose_matrix(robot.base.position, robot.base.orientation))
        with quiet():
            rid = pb.loadURDF(str(path), pos, orn, useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE,
                              physicsClientId=c)
        if rid < 0:
            raise RuntimeError(f"PyBullet could not load {urdf}")
        self.robot, self.robot_name = rid, robot.name
        self._names[rid] = robot.name
        base_name = pb.getBodyInfo(rid, physicsClientId=c)[0].decode()
        self.link_index = {base_name: -1}
        for j in range(pb.getNumJoints(rid, physicsClientId=c)):
            info = pb.getJointInfo(rid, j, physicsClientId=c)
            self.joint_index[info[1].decode()] = j
            self.link_index[info[12].decode()] = j
        self._link_names = {i: n for n, i in self.link_index.items()}
        if ee not in self.link_index:
            raise ValueError(f"{urdf}: no link named {ee}")
        self.arm_joints, self.end_effector = tuple(arm), ee
        self._arm_idx = [self.joint_index[n] for n in arm]
        infos = [pb.getJointInfo(rid, j, physicsClientId=c) for j in self._arm_idx]
        self._effort = np.array([i[10] if i[10] > 0 else 100.0 for i in infos])
        self._velocity = np.array([i[11] if i[11] > 0 else 1.0 for i in infos])
        self._continuous = np.array([i[2] == pb.JOINT_REVOLUTE and i[8] > i[9] for i in infos])
        self.lower = np.array([i[8] if i[8] <= i[9] else -math.inf for i in infos])
        self.upper = np.array([i[9] if i[8] <= i[9] else math.inf for i in infos])
        for link in range(-1, pb.getNumJoints(rid, physicsClientId=c)):
            pb.changeDynamics(rid, link, lateralFriction=self.friction, restitution=0.0, physicsClientId=c)
        self.set_arm(np.clip(np.zeros(len(arm)), self.lower, self.upper))

    # -------------------------------------------------------------------------------------------- state --
    def _id(self, name: str) -> int:
        if name in self.bodies:
            return self.bodies[name]
        if name in self.obstacles:
            return self.obstacles[name]
        if self.robot is not None and name in (self.robot_name, "robot"):
            return self.robot
        raise KeyError(f"no body, obstacle or robot named {name!r}")

    def body_pose(self, name: str) -> np.ndarray:
        """4x4 world pose of the body's (or obstacle's) own frame, as in the scene."""
        bid = self._id(name)
        if bid == self.robot:
            pos, orn = pb.getBasePositionAndOrientation(bid, physicsClientId=self.client)
            return _from_pb(pos, orn)
        pos, orn = pb.getBasePositionAndOrientation(bid, physicsClientId=self.client)
        return _from_pb(pos, orn) @ _inv(self._com[bid])

    def set_body_pose(self, name: str, T: np.ndarray) -> None:
        """Teleport a body (its own frame to T), at rest."""
        bid = self.bodies[name]
        pos, orn = _to_pb(np.asarray(T, dtype=float) @ self._com[bid])
        pb.resetBasePositionAndOrientation(bid, pos, orn, physicsClientId=self.client)
        pb.resetBaseVelocity(bid, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)

    def body_velocity(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Linear velocity of the centre of mass and angular velocity, world frame."""
        v, w = pb.getBaseVelocity(self._id(name), physicsClientId=self.client)
        return np.array(v), np.array(w)

    def snapshot(self) -> dict[str, np.ndarray]:
        """Every body's pose (name -> 4x4), for re-planning from the simulated state."""
        return {name: self.body_pose(name) for name in self.bodies}

    def scene_now(self):
        """The scene with every body at its simulated pose (robot, obstacles and regions unchanged)."""
        if self.scene is None:
            raise ValueError("this world was not built from a scene")
        bodies = {}
        for name, body in self.scene.bodies.items():
            T = self.body_pose(name)
            bodies[name] = replace(body, pose=sc.Pose(tuple(float(v) for v in T[:3, 3]), matrix_to_quat(T[:3, :3])))
        return replace(self.scene, bodies=bodies)

    def link_pose(self, link: str) -> np.ndarray:
        """4x4 world pose of a robot link's frame (not its centre of mass)."""
        idx = self.link_index[link]
        if idx < 0:
            pos, orn = pb.getBasePositionAndOrientation(self.robot, physicsClientId=self.client)
            return _from_pb(pos, orn) @ _inv(self._base_inertial())
        st = pb.getLinkState(self.robot, idx, computeForwardKinematics=1, physicsClientId=self.client)
        return _from_pb(st[4], st[5])

    def _base_inertial(self) -> np.ndarray:
        d = pb.getDynamicsInfo(self.robot, -1, physicsClientId=self.client)
        return _from_pb(d[3], d[4])

    def gripper_pose(self) -> np.ndarray:
        """4x4 world pose of the end-effector link (gripper_link for the Fetch)."""
        return self.link_pose(self.end_effector)

    def arm_angles(self) -> np.ndarray:
        """The measured arm joint values, in `arm_joints` order."""
        states = pb.getJointStates(self.robot, self._arm_idx, physicsClientId=self.client)
        return np.array([s[0] for s in states])

    def arm_velocities(self) -> np.ndarray:
        states = pb.getJointStates(self.robot, self._arm_idx, physicsClientId=self.client)
        return np.array([s[1] for s in states])

    def set_arm(self, q_angles: Sequence[float]) -> None:
        """Kinematic reset of the arm (one value per arm joint, `arm_joints` order), at rest; the motors then hold
        it there.  A held body is carried along (its pose relative to the gripper kept)."""
        q = np.asarray(q_angles, dtype=float)
        if q.shape != (len(self._arm_idx),):
            raise ValueError(f"expected {len(self._arm_idx)} arm joint values, got {q.shape}")
        rel = None
        if self._attached is not None:
            rel = _inv(self.gripper_pose()) @ self.body_pose(self._attached[0])
        for j, v in zip(self._arm_idx, q):
            pb.resetJointState(self.robot, j, float(v), 0.0, physicsClientId=self.client)
        self._command(q, np.zeros_like(q))
        if rel is not None:
            self.set_body_pose(self._attached[0], self.gripper_pose() @ rel)

    def _command(self, q: np.ndarray, v: np.ndarray) -> None:
        self._target = np.array(q, dtype=float)
        n = len(self._arm_idx)
        pb.setJointMotorControlArray(self.robot, self._arm_idx, pb.POSITION_CONTROL,
                                     targetPositions=[float(x) for x in q], targetVelocities=[float(x) for x in v],
                                     forces=[float(x) for x in self._effort], positionGains=[POSITION_GAIN] * n,
                                     velocityGains=[VELOCITY_GAIN] * n, physicsClientId=self.client)

    # -------------------------------------------------------------------------------------------- stepping --
    def add_step_hook(self, hook: Callable[["SimWorld"], None]) -> None:
        """Call hook(sim) after every physics step (GifRecorder uses it)."""
        self._hooks.append(hook)

    def remove_step_hook(self, hook: Callable[["SimWorld"], None]) -> None:
        if hook in self._hooks:
            self._hooks.remove(hook)

    def step(self, n: int = 1) -> None:
        for _ in range(int(n)):
            pb.stepSimulation(physicsClientId=self.client)
            self.steps += 1
            self.time = self.steps * self.time_step
            if self._reenable:
                self._try_reenable()
            for hook in list(self._hooks):
                hook(self)

    def settle(self, seconds: float) -> None:
        """Let physics run for `seconds` of simulated time, the arm held at its target."""
        self.step(int(round(seconds / self.time_step)))

    # -------------------------------------------------------------------------------------------- contacts --
    def contacts(self, a: str, b: str | None = None) -> list[Contact]:
        """The contact points between a and b (or a and anything), penetrating ones only (distance < 0).

        Names are bodies, obstacles, or the robot (its scene name or "robot").  The contacts are computed for the
        current state (`performCollisionDetection`), so they hold after a teleport too."""
        c = self.client
        pb.performCollisionDetection(physicsClientId=c)
        ia = self._id(a)
        pts = pb.getContactPoints(bodyA=ia, physicsClientId=c) if b is None else \
            pb.getContactPoints(bodyA=ia, bodyB=self._id(b), physicsClientId=c)
        return [self._contact(p) for p in pts if p[8] < 0]

    def _contact(self, p) -> Contact:
        def link(body, idx):
            return self._link_names.get(idx) if body == self.robot else None

        return Contact(self._names.get(p[1], "floor" if p[1] == self.floor else str(p[1])),
                       self._names.get(p[2], "floor" if p[2] == self.floor else str(p[2])),
                       link(p[1], p[3]), link(p[2], p[4]), tuple(p[5]), tuple(p[6]), tuple(p[7]), float(p[8]),
                       float(p[9]))

    def _robot_hit(self, allowed: Iterable[str]) -> Contact | None:
        """A penetrating contact of a robot link with an obstacle not in `allowed` (from the last step)."""
        allowed_ids = {self.obstacles[n] for n in allowed if n in self.obstacles}
        watch = set(self.obstacles.values()) - allowed_ids
        if not watch:
            return None
        for p in pb.getContactPoints(bodyA=self.robot, physicsClientId=self.client):
            if p[2] in watch and p[8] < 0:
                return self._contact(p)
        return None

    # ---------------------------------------------------------------------------------------------- motion --
    def move_arm(self, waypoints: Sequence[Sequence[float]], steps_per_segment: int = 60, *,
                 allowed: Iterable[str] = (), hold: float = 0.5, tolerance: float = 0.01,
                 smooth: bool = True) -> bool:
        """Drive the arm through joint-space waypoints (one value per arm joint each), with physics.

        Each segment (from the measured configuration to the first waypoint, then between waypoints) takes at
        least `steps_per_segment` physics steps, more if a joint would exceed its velocity limit or, `smooth`,
        the acceleration limit `ACCELERATION`.  `smooth` (joint-space moves between distant waypoints): each
        segment goes from rest to rest along a minimum-jerk profile, so that a heavy tool in the hand is not
        jerked at full speed into a stop (the position motors would then overshoot and swing).  Not `smooth`
        (a dense path, as a Cartesian line): linear interpolation at constant velocity.  After the last waypoint
        the arm gets up to `hold` seconds to settle at it.
        Returns False and stops (holding the arm where it is) when a robot link penetrates an obstacle not named
        in `allowed`, or when the arm ends more than `tolerance` rad (or m) from the last waypoint (something
        blocked it); `last_failure` says which.  Touching bodies is what the arm is for and never fails.
        """
        self.last_failure = None
        allowed = tuple(allowed)
        current = self.arm_angles()
        dt = self.time_step
        for w in waypoints:
            goal = np.asarray(w, dtype=float)
            if goal.shape != current.shape:
                raise ValueError(f"a waypoint has {goal.shape} values, expected {current.shape}")
            delta = goal - current
            need = float(np.max(np.abs(delta) / self._velocity)) / dt if len(delta) else 0.0
            if smooth and len(delta):  # minimum jerk: peak velocity 1.875 D/T, peak acceleration 5.774 D/T²
                need = max(1.875 * need, math.sqrt(5.774 * float(np.max(np.abs(delta))) / ACCELERATION) / dt)
            n = max(int(steps_per_segment), int(math.ceil(need - 1e-9)), 1)
            T = n * dt
            for k in range(1, n + 1):
                if smooth:
                    t = k / n
                    s_, ds = t ** 3 * (10 - 15 * t + 6 * t * t), 30 * t * t * (1 - t) ** 2 / T
                    self._command(current + delta * s_, delta * ds)
                else:
                    self._command(current + delta * (k / n), delta / T)
                if not self._step_clear(allowed):
                    return False
            current = goal
        self._command(current, np.zeros_like(current))
        for _ in range(int(round(hold / self.time_step))):
            err = float(np.max(np.abs(self.arm_angles() - current)))
            if err < 1e-3 and float(np.max(np.abs(self.arm_velocities()))) < 1e-2:
                break
            if not self._step_clear(allowed):
                return False
        err = float(np.max(np.abs(self.arm_angles() - current)))
        if err > tolerance:
            self.last_failure = f"the arm stopped {err:.3f} from its goal (blocked)"
            return False
        return True

    def _step_clear(self, allowed) -> bool:
        """One physics step; False (the arm stopped, `last_failure` set) when a link hit a forbidden obstacle."""
        self.step()
        hit = self._robot_hit(allowed)
        if hit is None:
            return True
        self._stop()
        self.last_failure = f"{hit.link_a} hit {hit.b} at t={self.time:.3f} s"
        return False

    def _stop(self) -> None:
        self._command(self.arm_angles(), np.zeros(len(self._arm_idx)))

    def move_linear(self, robot_model, start_q, end_pose: np.ndarray, n: int = 30, *, speed: float = 0.1,
                    allowed: Iterable[str] = (), max_joint_step: float = 0.35, frame: str | None = None,
                    check_model_collisions: bool = True, collides: Callable | None = None) -> bool:
        """A Cartesian straight line of the end effector (or `frame`) from its pose at `start_q` to `end_pose`.

        `start_q` is a configuration of `robot_model` (its Pinocchio q, nq values), or one value per arm joint
        (nv values), or None for the arm's present configuration.  The line is cut into `n` waypoints (position
        linear, orientation along the geodesic); each is solved with robot_model.ik seeded by the previous
        solution (one start, so the path is continuous; continuous joints unwrapped), and checked against the
        model's own obstacles with robot_model.in_collision (`check_model_collisions`; `collides(q)` instead when
        given), all before anything moves (`linear_path`).  Then, if the arm is not at `start_q`, it is first
        brought there in joint space, and the waypoints are executed with `move_arm` at `speed` m/s.  False when
        a waypoint has no IK solution or collides in the model, or a joint would jump more than `max_joint_step`
        between waypoints (nothing has moved then), or `move_arm` fails; `last_failure` says which."""
        path = self.linear_path(robot_model, start_q, end_pose, n, max_joint_step=max_joint_step, frame=frame,
                                check_model_collisions=check_model_collisions, collides=collides)
        if path is None:
            return False
        T0 = robot_model.fk(robot_model.from_angles(np.asarray(path[0])[self._to_model(robot_model)]), frame)
        length = float(np.linalg.norm(np.asarray(end_pose, dtype=float)[:3, 3] - T0[:3, 3]))
        steps = max(1, int(math.ceil(length / n / speed / self.time_step)))
        waypoints = path[1:]
        here = self.arm_angles()
        start = path[0]
        if float(np.max(np.abs(here - start))) > 1e-3:
            waypoints = [start] + waypoints
        return self.move_arm(waypoints, steps, allowed=allowed, smooth=False)

    def _to_model(self, robot_model) -> list[int]:
        return [self.arm_joints.index(j) for j in robot_model.arm_joints]

    def linear_path(self, robot_model, start_q, end_pose: np.ndarray, n: int = 30, *, max_joint_step: float = 0.35,
                    frame: str | None = None, check_model_collisions: bool = True,
                    collides: Callable | None = None) -> list[np.ndarray] | None:
        """The joint-space waypoints (simulator order, n + 1 of them, the first at `start_q`) of `move_linear`'s
        line, computed and checked in the model without moving anything; None (`last_failure` says why) when the
        line has no continuous, collision-free solution."""
        self.last_failure = None
        model_joints = tuple(robot_model.arm_joints)
        if set(model_joints) != set(self.arm_joints):
            raise ValueError(f"the robot model's arm {model_joints} is not the simulated arm {self.arm_joints}")
        to_sim = [model_joints.index(j) for j in self.arm_joints]
        to_model = [self.arm_joints.index(j) for j in model_joints]
        if start_q is None:
            q = robot_model.from_angles(self.arm_angles()[to_model])
        else:
            start_q = np.asarray(start_q, dtype=float)
            if len(start_q) == robot_model.nq and robot_model.nq != robot_model.nv:
                q = start_q
            elif len(start_q) == robot_model.nv:
                q = robot_model.from_angles(start_q)
            else:
                raise ValueError(f"start_q has {len(start_q)} values; "
                                 f"expected nq={robot_model.nq} or nv={robot_model.nv}")
        angles0 = robot_model.to_angles(q)
        if start_q is not None and len(start_q) == robot_model.nv:
            angles0 = np.asarray(start_q, dtype=float)
        cont = self._continuous[to_model]
        T0 = robot_model.fk(q, frame)
        T1 = np.asarray(end_pose, dtype=float)
        w = _log3(T0[:3, :3].T @ T1[:3, :3])
        path = [angles0]
        q_prev = q
        for i in range(1, n + 1):
            t = i / n
            T = np.eye(4)
            T[:3, :3] = T0[:3, :3] @ _exp3(w * t)
            T[:3, 3] = T0[:3, 3] + (T1[:3, 3] - T0[:3, 3]) * t
            res = robot_model.ik(T, q_prev, starts=1, frame=frame)
            if not res.success:  # slow convergence near a singularity or a limit: longer from the same seed (and
                # no stagnation exit: its iterates are the first call's, so the answers are those without one)
                res = robot_model.ik(T, q_prev, starts=1, frame=frame, max_iter=500, stall=False)
            if not res.success:
                self.last_failure = f"no IK solution at waypoint {i}/{n} ({res.reason}, error {res.error:.4f} m)"
                return None
            if check_model_collisions and (robot_model.in_collision if collides is None else collides)(res.q):
                pairs = robot_model.colliding_pairs(res.q)
                self.last_failure = f"waypoint {i}/{n} collides in the robot model: {pairs[:3]}"
                return None
            a = robot_model.to_angles(res.q)
            prev = path[-1]
            a[cont] = prev[cont] + (a[cont] - prev[cont] + math.pi) % (2 * math.pi) - math.pi
            jump = float(np.max(np.abs(a - prev)))
            if jump > max_joint_step:
                self.last_failure = f"a joint jumps {jump:.2f} rad at waypoint {i}/{n}"
                return None
            path.append(a)
            q_prev = res.q
        return [np.asarray(a)[to_sim] for a in path]

    # ---------------------------------------------------------------------------------------------- grasp --
    def _hand_links(self) -> list[int]:
        """The end-effector link and every link below it."""
        c = self.client
        ee = self.link_index[self.end_effector]
        out = [ee]
        for j in range(pb.getNumJoints(self.robot, physicsClientId=c)):
            parent = pb.getJointInfo(self.robot, j, physicsClientId=c)[16]
            if parent in out and j not in out:
                out.append(j)
        return out

    def attach(self, body: str) -> None:
        """Grasp: a fixed constraint between the end-effector link and the body at their present relative pose;
        the hand's collisions with the body are disabled (the fingers close around it)."""
        if self._attached is not None:
            raise RuntimeError(f"already holding {self._attached[0]}")
        c = self.client
        bid = self.bodies[body]
        ee = self.link_index[self.end_effector]
        st = pb.getLinkState(self.robot, ee, computeForwardKinematics=1, physicsClientId=c)
        link_com = _from_pb(st[0], st[1])
        pos, orn = pb.getBasePositionAndOrientation(bid, physicsClientId=c)
        body_com = _from_pb(pos, orn)
        rel = _inv(link_com) @ body_com  # body's inertial frame in the link's inertial frame
        ppos, porn = _to_pb(rel)
        cid = pb.createConstraint(self.robot, ee, bid, -1, pb.JOINT_FIXED, [0, 0, 0], ppos, [0, 0, 0],
                                  parentFrameOrientation=porn, childFrameOrientation=[0, 0, 0, 1],
                                  physicsClientId=c)
        pb.changeConstraint(cid, maxForce=1000.0, physicsClientId=c)
        hand = self._hand_links()
        self._reenable = [(b, links) for b, links in self._reenable if b != bid]
        for link in hand:
            for part in self._links[bid]:
                pb.setCollisionFilterPair(self.robot, bid, link, part, 0, physicsClientId=c)
        self._attached = (body, cid, hand)
        self._reaching = None

    def reach_around(self, body: str) -> None:
        """The hand opens to take the body: its collisions with the body are off while it moves in (the model's
        fingers are fixed closed; open, they pass around the part they will close on, and do not shove the body
        ahead of the grasp).  `attach` keeps them off; `withdraw` (a grasp given up) turns them back on as soon
        as the hand is clear of the body."""
        c = self.client
        bid = self.bodies[body]
        hand = self._hand_links()
        self._reenable = [(b, links) for b, links in self._reenable if b != bid]
        for link in hand:
            for part in self._links[bid]:
                pb.setCollisionFilterPair(self.robot, bid, link, part, 0, physicsClientId=c)
        self._reaching = (bid, hand)

    def withdraw(self) -> None:
        """Give up the grasp `reach_around` began: the hand's collisions with the body come back once apart."""
        if self._reaching is not None:
            self._reenable.append(self._reaching)
            self._reaching = None
            self._try_reenable()

    def detach(self) -> str | None:
        """Release the held body (None when nothing is held).  The hand's collisions with it come back as soon
        as the two no longer overlap (the fingers open)."""
        if self._attached is None:
            return None
        body, cid, hand = self._attached
        pb.removeConstraint(cid, physicsClientId=self.client)
        self._attached = None
        self._reenable.append((self.bodies[body], hand))
        self._try_reenable()
        return body

    def _try_reenable(self) -> None:
        keep = []
        for bid, links in self._reenable:
            near = any(pb.getClosestPoints(self.robot, bid, 0.002, linkIndexA=link, physicsClientId=self.client)
                       for link in links)
            if near:
                keep.append((bid, links))
            else:
                for link in links:
                    for part in self._links[bid]:
                        pb.setCollisionFilterPair(self.robot, bid, link, part, 1, physicsClientId=self.client)
        self._reenable = keep

    def held(self) -> str | None:
        """The name of the held body, or None."""
        return None if self._attached is None else self._attached[0]
