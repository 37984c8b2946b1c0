"""A scene in PyBullet: the robot, the fixed obstacles and the movable bodies, with physics.

    from affpddl.frontend import load
    from affpddl.sim.world import SimWorld
    task = load("domains/tooluse.pddl", "problems/push-screwdriver.pddl")
    with SimWorld.from_scene(task.problem.scene, "problems") as sim:
        sim.settle(0.5)
        print(sim.body_pose("can"))

Every world has a physics client of its own (`p.connect(p.DIRECT)`, never the global default client), so several
worlds may live in one process; `close()` (or the `with` block) disconnects it and removes its temporary files.
A floor plane at z = 0 catches whatever falls off the table; it is not a scene obstacle and its contacts are never
checked.

`SimWorld` is the one public class; it holds the client and the names of what is in it, and answers the observed
state (body, link and gripper poses, velocities, the scene now) and stepping (with step hooks).  The rest lives in
modules of one job each, whose docstrings state their conventions:

- affpddl.sim.physics: PyBullet imported silenced (`quiet`), gravity, time step and friction, pose conversions;
- affpddl.sim.bodies: the scene's obstacles and bodies as multibodies (shapes, compounds of any size, meshes split
  by CoACD, exact mass properties);
- affpddl.sim.robot: the robot's URDF prepared for PyBullet (locked joints, inertias, visuals) and loaded;
- affpddl.sim.arm: the arm's moves (`ArmMoves`: joint-space moves, Cartesian lines, blocked detection);
- affpddl.sim.grasp: grasps as constraints and what the hand holds (`Grasping`);
- affpddl.sim.contacts: the contact points between bodies, obstacles and the robot.
"""

from __future__ import annotations

import shutil
import tempfile
import weakref
from dataclasses import replace
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from affpddl.model import scene as sc
from affpddl.sim.arm import ArmMoves
from affpddl.sim.bodies import DEFAULT_DENSITY, OBSTACLE_COLOUR, PALETTE, WALL_COLOUR, add_body
from affpddl.sim.contacts import Contact
from affpddl.sim.contacts import contacts as contacts_in
from affpddl.sim.grasp import Grasping
from affpddl.sim.physics import (DEFAULT_FRICTION, GRAVITY, TIME_STEP, from_pb, inverse, matrix_to_quat, pb,
                                 pose_matrix, quat_to_matrix, quiet, to_pb)
from affpddl.sim.robot import add_robot, prepare_urdf

# what other modules took from here before the split
__all__ = ["SimWorld", "Contact", "pb", "quiet", "pose_matrix", "quat_to_matrix", "matrix_to_quat", "prepare_urdf",
           "TIME_STEP", "DEFAULT_FRICTION", "DEFAULT_DENSITY"]

FLOOR_COLOUR = (0.93, 0.93, 0.91, 1.0)


class SimWorld(ArmMoves, Grasping):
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
                add_body(sim, ob.name, ob.shape, ob.pose, None, colours.get(ob.name, default), static=True,
                         base_dir=base_dir, density=density, mesh_pieces=mesh_pieces)
            for k, body in enumerate(scene.bodies.values()):
                colour = colours.get(body.name, PALETTE[k % len(PALETTE)])
                add_body(sim, body.name, body.shape, body.pose, body.mass, colour, static=False, base_dir=base_dir,
                         density=density, mesh_pieces=mesh_pieces)
            if scene.robot is not None:
                add_robot(sim, scene.robot, base_dir)
        except Exception:
            sim.close()
            raise
        return sim

    def links_of(self, name: str) -> list[int]:
        """The PyBullet link indices of a body or obstacle: [-1] (the base), and one more link for every further
        MAX_SHAPES (affpddl.sim.bodies) pieces of a compound."""
        return list(self._links[self._id(name)])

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
            return from_pb(pos, orn)
        pos, orn = pb.getBasePositionAndOrientation(bid, physicsClientId=self.client)
        return from_pb(pos, orn) @ inverse(self._com[bid])

    def set_body_pose(self, name: str, T: np.ndarray) -> None:
        """Teleport a body (its own frame to T), at rest."""
        bid = self.bodies[name]
        pos, orn = to_pb(np.asarray(T, dtype=float) @ self._com[bid])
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
            return from_pb(pos, orn) @ inverse(self._base_inertial())
        st = pb.getLinkState(self.robot, idx, computeForwardKinematics=1, physicsClientId=self.client)
        return from_pb(st[4], st[5])

    def _base_inertial(self) -> np.ndarray:
        d = pb.getDynamicsInfo(self.robot, -1, physicsClientId=self.client)
        return from_pb(d[3], d[4])

    def gripper_pose(self) -> np.ndarray:
        """4x4 world pose of the end-effector link (gripper_link for the Fetch)."""
        return self.link_pose(self.end_effector)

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
        return contacts_in(self, a, b)
