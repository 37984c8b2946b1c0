"""The robot in PyBullet: its URDF prepared for the simulation (locked joints, inertias, visuals) and loaded.

The URDF (the project's affpddl/semattach/data/fetch.urdf for the built-in `fetch`) is loaded from a
temporary copy in which (a) every movable joint that is not an arm joint is made a fixed joint at its value (the
scene's `:joints`, e.g. torso_lift_joint 0.2, else 0 clipped to its limits: the same rule as RobotModel, so the
kinematics agree), (b) every link without `<inertial>` gets one computed from its collision primitives at
`ROBOT_DENSITY` (the project's URDF has none; PyBullet would otherwise give every link 1 kg and unit inertia),
(c) every link without `<visual>` gets its collision shapes as visuals (for the pictures), (d) relative mesh paths
are made absolute.  It is loaded with `useFixedBase` at the scene's base pose.  `SimWorld.joint_index` maps every
joint name of the URDF to its PyBullet index (locked joints appear as fixed joints).
"""

from __future__ import annotations

import copy
import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Sequence

import numpy as np

from affpddl.sim.bodies import Piece, mass_properties, primitive_inertia, principal
from affpddl.sim.physics import axis_angle, matrix_rpy, pb, pose_matrix, quiet, rpy_matrix, to_pb

ROBOT_DENSITY = 850.0  # kg/m³ for links without <inertial>: the Fetch arm (pan..gripper) gets 15 kg, as the real one
ROBOT_COLOUR = (0.82, 0.83, 0.85, 1.0)


# ------------------------------------------------------------------------------------------------- robot URDF --
def _urdf_shape_inertia(geometry: ET.Element, urdf_dir: Path) -> tuple[float, np.ndarray, np.ndarray] | None:
    """(volume, centroid in the geometry's frame, inertia about it at unit density) of a URDF <geometry>."""
    g = list(geometry)[0]
    if g.tag == "box":
        V, I = primitive_inertia("box", [float(v) for v in g.get("size").split()])
    elif g.tag == "cylinder":
        V, I = primitive_inertia("cylinder", (float(g.get("radius")), float(g.get("length"))))
    elif g.tag == "sphere":
        V, I = primitive_inertia("sphere", (float(g.get("radius")),))
    elif g.tag == "capsule":
        V, I = primitive_inertia("capsule", (float(g.get("radius")), float(g.get("length"))))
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
        T[:3, :3] = rpy_matrix(*[float(v) for v in (o.get("rpy") or "0 0 0").split()])
    return T


def _set_origin(elem: ET.Element, T: np.ndarray) -> None:
    o = elem.find("origin")
    if o is None:
        o = ET.SubElement(elem, "origin")
    o.set("xyz", " ".join(repr(float(v)) for v in T[:3, 3]))
    o.set("rpy", " ".join(repr(float(v)) for v in matrix_rpy(T[:3, :3])))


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
            M[:3, :3] = axis_angle(axis, value)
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
                    props.append(Piece(0, _origin(c), V, cent, I))
            V, com, I = mass_properties(props)
            inertial = ET.SubElement(link, "inertial")
            if V > 0:
                mass = V * density
                w, R = principal(I * density)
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


# ------------------------------------------------------------------------------------------------- loading --
def add_robot(sim, robot, base_dir) -> None:
    """Load the scene's robot (an affpddl.model.scene.Robot) into the SimWorld `sim`: its prepared URDF at the base
    pose, the joint and link indices, the arm's efforts, velocity and position limits; the arm set to zero (clipped
    to its limits) and held there."""
    from affpddl.semattach.kinematics import BUILT_IN

    c = sim.client
    if robot.model is not None:
        urdf, arm, ee = BUILT_IN[robot.model]
        package_dirs: list[Path] = []
    else:
        urdf = Path(robot.urdf)
        if base_dir is not None and not urdf.is_absolute():
            urdf = Path(base_dir) / urdf
        arm, ee = tuple(robot.arm), robot.end_effector
        package_dirs = [Path(urdf).parent]
    path, sim.locked_joints = prepare_urdf(urdf, arm, dict(robot.joints), sim._tmp, package_dirs=package_dirs)
    pos, orn = to_pb(pose_matrix(robot.base.position, robot.base.orientation))
    with quiet():
        rid = pb.loadURDF(str(path), pos, orn, useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE,
                          physicsClientId=c)
    if rid < 0:
        raise RuntimeError(f"PyBullet could not load {urdf}")
    sim.robot, sim.robot_name = rid, robot.name
    sim._names[rid] = robot.name
    base_name = pb.getBodyInfo(rid, physicsClientId=c)[0].decode()
    sim.link_index = {base_name: -1}
    for j in range(pb.getNumJoints(rid, physicsClientId=c)):
        info = pb.getJointInfo(rid, j, physicsClientId=c)
        sim.joint_index[info[1].decode()] = j
        sim.link_index[info[12].decode()] = j
    sim._link_names = {i: n for n, i in sim.link_index.items()}
    if ee not in sim.link_index:
        raise ValueError(f"{urdf}: no link named {ee}")
    sim.arm_joints, sim.end_effector = tuple(arm), ee
    sim._arm_idx = [sim.joint_index[n] for n in arm]
    infos = [pb.getJointInfo(rid, j, physicsClientId=c) for j in sim._arm_idx]
    sim._effort = np.array([i[10] if i[10] > 0 else 100.0 for i in infos])
    sim._velocity = np.array([i[11] if i[11] > 0 else 1.0 for i in infos])
    sim._continuous = np.array([i[2] == pb.JOINT_REVOLUTE and i[8] > i[9] for i in infos])
    sim.lower = np.array([i[8] if i[8] <= i[9] else -math.inf for i in infos])
    sim.upper = np.array([i[9] if i[8] <= i[9] else math.inf for i in infos])
    for link in range(-1, pb.getNumJoints(rid, physicsClientId=c)):
        pb.changeDynamics(rid, link, lateralFriction=sim.friction, restitution=0.0, physicsClientId=c)
    sim.set_arm(np.clip(np.zeros(len(arm)), sim.lower, sim.upper))

