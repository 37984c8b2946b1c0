"""What the gripper holds and how, and the collision model that follows from it.

    HeldTool                     how a tool is held for each stroke mode: its grasp and its contact frames
    Hand(robot, world)           the hand of the robot model: what it holds now, by which grasp
    hand.hold(tool, grasp)       hold the tool by that grasp: its convex pieces attached to the end effector at
                                 the grasp's T_tool_in_gripper (checked against every obstacle from then on)
    hand.empty()                 nothing held: nothing attached
    hand.refresh()               attach again on the next `hold`, even for the same tool and grasp object
                                 (the grasp an executor has taken replaced the planned one)

`Hand(..., collisions=False)` (a diagnostic, `affpddl simulate --ignore-collisions`) never attaches the tool's
body: the hand still holds it by its grasp, and its contacts are used, but no reach, stroke or path check sees it
(the arm's own links still avoid every obstacle, and the bare gripper still cannot pass a slot it would not fit).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .kinematics import RobotModel


@dataclass
class HeldTool:
    """A tool in the gripper: how it is held and the contact regions it offers (gripper_link frame).

    `grasps[mode]` is the grasp the plan uses for the mode; `candidates[mode]` every (use, reachable grasp) of
    the mode in rank order (each a grasps.Grasp, its `use` attached), `grasps[mode]` one of them: the reach and
    stroke checks try them in turn and the first whose motions pass is kept (tooluse.py)."""

    name: str
    grasps: dict[str, object] = field(default_factory=dict)  # mode -> grasps.Grasp
    contacts: dict[str, list[np.ndarray]] = field(default_factory=dict)  # mode -> contact frames in gripper_link
    candidates: dict[str, list] = field(default_factory=dict)  # mode -> grasps.Grasp, best first


class Hand:
    """The robot model's hand: the tool it holds (None: empty), the grasp it holds it by, and the held geometry
    in the robot's collision model (the world's convex pieces of the tool, as `world.solids[tool].pieces`)."""

    def __init__(self, robot: RobotModel, world, *, collisions: bool = True) -> None:
        self.robot, self.world, self.collisions = robot, world, collisions
        self.tool: str | None = None
        self.grasp = None  # the grasps.Grasp the tool is held by
        self._key: tuple | None = None  # (tool, id(grasp)) of what is attached

    def hold(self, tool: str | None, grasp) -> None:
        """Hold `tool` by `grasp` (None, None: nothing); the collision model follows (nothing is redone when the
        same tool is held by the same grasp object)."""
        key = (tool, id(grasp))
        if key == self._key:
            return
        if grasp is not None and self.collisions:  # attach replaces what was held
            T = grasp.T_tool_in_gripper
            self.robot.attach([(shape, T @ local) for shape, local in self.world.solids[tool].pieces], name="held")
        else:
            self.robot.detach()
        self.tool, self.grasp, self._key = (tool if grasp is not None else None), grasp, key

    def empty(self) -> None:
        self.hold(None, None)

    def refresh(self) -> None:
        self._key = None
