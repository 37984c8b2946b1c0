"""The end effector and the conventions the Augment operator's geometry (thesis §5.1) is written in: the gripper's
dimensions (`GripperSpec`, measured on the robot model by `gripper_spec`), the bare tip's frame (`bare_tip`), the
contact kinds (`CONTACTS`) and the side hold's frame (`SIDE_HOLD`).  The operator itself is in three modules:

    prototype(robot, targets, contact=...)      -> Prototype   Δl, width, directions, the hardest target, reasons
    judge(descriptor, proto, rigid=..., mesh=)  -> Verdict     accepted?, reasons, the ways to hold it (Use)
    grasp_poses(descriptor, mesh, use, pose)    -> [Grasp]     T_tool_in_gripper, grasp point, lever, pick pose
                                                               (end-on or side, as the Use's hold)
    tip_frame(grasp)                            -> 4x4         the contact-point frame in gripper_link coordinates

Conventions (fixed with the lead; every 4x4 is a homogeneous transform, metres):

* **Tip.** The bare gripper's tip is the frame ``gripper_tip_link``, ``tip_offset`` = 0.031 m beyond
  ``gripper_link`` along the gripper's +x, the approach axis.
* **Engage target.** A world frame at the contact point whose x axis is the direction in which the end effector
  must push there (push: the motion direction; pull: toward the robot). Rotation about that x is free.
* **Tool.** A link held one of two ways (``Use.hold`` / ``Grasp.hold``), the grasp point a point on the tool's
  axis, the contact end forward, roll about the axis free:
  - *end-on*: the axis along gripper +x, the grasp point at gripper_link's origin; the part behind it must stay
    ``palm_margin`` = 7 mm clear of the palm, whose face is ``palm`` = 0.032 m behind gripper_link: at most
    0.025 m of tool behind the grasp. The cross-section under the finger pads (x from -0.030 to +0.032 m about
    gripper_link) must fit the 0.10 m opening along the finger (y) axis.
  - *side* (the power grasp of a stick): the axis (grasp -> contact) along gripper +z, across the approach axis x
    and the finger axis y; the grasp point at gripper_link + ``depth``·x, depth in [0, ``side_depth`` = 0.025 m]
    (0 where it can be: toward the fingertips when the palm or a table asks for it). Anywhere along the tool
    where the slab under the pads (±0.014 m along the axis) fits the opening about the axis and, within the
    palm's height (±0.048 m along the axis), the tool reaches at most 0.025 m + depth from its axis toward the
    palm. The rest of the tool behind the grasp may be any length. (The hold with the axis along -z is this one
    turned by π about x, which the wrist's continuous roll joint makes the same.)
* **Prototype link.** Δl (``length``) is added beyond the tip, so a tool must offer a *lever* (grasp point →
  contact point, measured along the tool axis) of at least ``tip_offset + Δl`` (``Prototype.lever``).
  For a push (``contact`` "flat-end" / "sharp-end") the approach axis is the target's +x; for a pull
  ("hook") it is the target's -x: the tool reaches past the contact and its hook pulls back toward the robot.
  The virtual link is realised as IK of gripper_link on the target shifted back by ``tip_offset + Δl`` along the
  approach axis (the same as an extra frame Δl beyond the tip: the real arm's kinematics, limits and collisions).
  A side hold puts the wrist beside the tool instead of behind it, so it needs a longer lever to reach as far:
  ``Prototype.side_lever`` (the same loop with gripper z along the approach axis), and judge asks side holds for
  ``side_need`` = max(lever, side_lever).
* **Tool frame.** The frame the tool's mesh (and its ToolDescriptor) is expressed in. ``tool_pose`` is that
  frame's world pose. ``Grasp.T_tool_in_gripper`` is the tool frame in gripper_link coordinates:

      T_world_tool = T_world_gripper_link @ grasp.T_tool_in_gripper
      T_world_gripper_link = T_world_tool @ inv(grasp.T_tool_in_gripper)      (the pick pose)

* **Contact frame.** ``tip_frame(grasp)`` is the contact point's frame in gripper_link coordinates, x = the
  direction that contact pushes (a flat end: its outward face normal; a hook: back along the tool toward the
  grasp). The gripper pose that puts the contact at an engage target T is ``T @ inv(tip_frame(grasp))``
  (times any rotation about T's x on the left of the inverse, i.e. ``T @ Rx(a) @ inv(tip)``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .kinematics import RobotModel
from .kinematics.frames import tx


# contact kind -> sign of the approach axis relative to the engage target's x
CONTACTS = {"flat-end": +1, "sharp-end": +1, "hook": -1}


@dataclass(frozen=True)
class GripperSpec:
    """The end effector's dimensions, in gripper_link coordinates (x forward, y the finger axis)."""

    tip_offset: float = 0.031  # gripper_link -> tip frame along +x
    palm: float = 0.032  # palm face behind gripper_link (along -x)
    palm_margin: float = 0.007  # clearance kept between the tool's rear end and the palm face
    opening: float = 0.10  # finger opening along y
    pad_back: float = 0.030  # finger pads span x in [-pad_back, pad_front] about gripper_link
    pad_front: float = 0.032
    pad_height: float = 0.0283  # finger pad extent along z
    pad_thickness: float = 0.014  # finger pad extent along y (outward from its contact face)
    width: float = 0.128  # palm extent along y (the prototype's starting width)
    height: float = 0.0815  # palm extent along z (the prototype's height, never changed)
    side_depth: float = 0.025  # side grasp: how far toward the fingertips (+x) the tool's axis may sit

    @property
    def behind_max(self) -> float:
        """How much tool may lie behind the grasp point (end-on), or toward the palm from the axis (side)."""
        return self.palm - self.palm_margin

    @property
    def side_reach_max(self) -> float:
        """Side grasp: how far the tool may reach from its axis toward the palm, with the axis at its deepest."""
        return self.behind_max + self.side_depth


FETCH_GRIPPER = GripperSpec()


def gripper_spec(robot: RobotModel, tip_frame: str = "gripper_tip_link", **overrides) -> GripperSpec:
    """The Fetch numbers, with tip offset, width and height measured on `robot`'s model (the end-effector link's
    geometries: for the Fetch the palm, 0.128 × 0.0815 m, and the finger pads)."""
    m = robot.model
    fe = m.frames[robot.ee_frame]
    kw = {}
    if m.existFrame(tip_frame):
        ft = m.frames[m.getFrameId(tip_frame)]
        if ft.parentJoint == fe.parentJoint:
            kw["tip_offset"] = float((fe.placement.inverse() * ft.placement).translation[0])
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    objs = list(robot.geom.geometryObjects)
    own = [g for g in objs if getattr(g, "parentFrame", None) == robot.ee_frame]  # the end effector's own link
    for g in own or objs:
        if g.parentJoint != fe.parentJoint:
            continue
        shape = g.geometry
        shape.computeLocalAABB()
        a, b = np.asarray(shape.aabb_local.min_), np.asarray(shape.aabb_local.max_)
        M = (fe.placement.inverse() * g.placement).homogeneous
        corners = np.array([[x, y, z, 1.0] for x in (a[0], b[0]) for y in (a[1], b[1]) for z in (a[2], b[2])])
        c = (M @ corners.T).T[:, :3]
        if c[:, 0].max() < -0.2:
            continue
        lo, hi = np.minimum(lo, c.min(axis=0)), np.maximum(hi, c.max(axis=0))
    if np.all(np.isfinite(lo)):
        kw["width"], kw["height"] = float(hi[1] - lo[1]), float(hi[2] - lo[2])
    kw.update(overrides)
    return replace(FETCH_GRIPPER, **kw)


FLIP = np.diag([-1.0, -1.0, 1.0, 1.0])  # Rz(pi): x -> -x


# gripper_link of a side hold in the frame of its "tip" pose: the gripper's z along that frame's x (the approach
# axis), its x along the frame's -z (for an engage target with z up: the approach axis x pointing down)
SIDE_HOLD = np.array([[0.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [-1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def bare_tip(robot: RobotModel, tip_frame: str = "gripper_tip_link") -> np.ndarray:
    """The bare gripper's tip frame in gripper_link coordinates (x = its approach/push direction)."""
    return tx(gripper_spec(robot, tip_frame).tip_offset)
