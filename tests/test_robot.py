"""The built-in Fetch model against the manufacturer's (rtb-data 1.1.0, read in place, never copied).

The manufacturer's description comes from the `rtb-data` wheel (the test extra installs it; without it these
tests fail rather than skip: the comparison is the point).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

import pinocchio as pin  # the `pin` wheel
import rtbdata

from affpddl.model.scene import Pose, Robot  # noqa: E402
from affpddl.semattach.kinematics import FETCH_ARM, FETCH_URDF, RobotModel, coal  # noqa: E402

TORSO = 0.2


def _rtb_urdf() -> tuple[Path, Path]:
    root = Path(rtbdata.__file__).parent / "xacro"
    urdf = root / "fetch_description" / "robots" / "fetch.urdf"
    assert urdf.exists(), f"rtb-data must be 1.1.0 (2.0.0 dropped the Fetch): {urdf} is missing"
    return urdf, root


RTB = _rtb_urdf()


def T(x, y, z):
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


# The channel scene of notes/geometry.md: a table and two walls 0.10 m apart on it.
CHANNEL = [("table", (1.2, 1.2, 0.75), T(1.0, 0.0, 0.375)),
           ("wall_l", (0.6, 0.01, 0.1), T(1.25, 0.055, 0.80)),
           ("wall_r", (0.6, 0.01, 0.1), T(1.25, -0.055, 0.80))]


@pytest.fixture(scope="module")
def fetch() -> RobotModel:
    return RobotModel.fetch(torso=TORSO)


class Reference:
    """The manufacturer's model in Pinocchio: virtual base joints and torso locked, meshes as convex hulls."""

    def __init__(self) -> None:
        urdf, root = RTB
        full = pin.buildModelFromUrdf(str(urdf))
        geom = pin.buildGeomFromUrdf(full, str(urdf), pin.GeometryType.COLLISION, package_dirs=[str(root)])
        q = pin.neutral(full)
        locked = [full.getJointId(n) for n in ("base_joint1", "base_joint2", "torso_lift_joint")]
        q[full.joints[full.getJointId("torso_lift_joint")].idx_q] = TORSO
        self.model, self.geom = pin.buildReducedModel(full, geom, locked, q)
        self.data = self.model.createData()
        for obj in self.geom.geometryObjects:
            if isinstance(obj.geometry, coal.BVHModelBase):
                obj.geometry.buildConvexHull(True, "Qt")
                obj.geometry = obj.geometry.convex
        n = self.geom.ngeoms
        for name, size, pose in CHANNEL:
            self.geom.addGeometryObject(pin.GeometryObject(name, 0, pin.SE3(pose[:3, :3], pose[:3, 3]), coal.Box(*size)))
        for a in range(n):
            for b in range(n, self.geom.ngeoms):
                self.geom.addCollisionPair(pin.CollisionPair(a, b))
        self.gdata = pin.GeometryData(self.geom)
        self.gripper = self.model.getFrameId("gripper_link")
        assert tuple(self.model.names[1:]) == FETCH_ARM

    def q(self, angles) -> np.ndarray:
        return pin.integrate(self.model, pin.neutral(self.model), np.asarray(angles))

    def fk(self, q) -> np.ndarray:
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, self.gripper).homogeneous

    def in_collision(self, q) -> bool:
        return bool(pin.computeCollisions(self.model, self.data, self.geom, self.gdata, q, True))


@pytest.fixture(scope="module")
def reference() -> Reference:
    return Reference()


def test_arm_and_configuration_layout(fetch):
    assert fetch.arm_joints == FETCH_ARM
    assert (fetch.nq, fetch.nv) == (10, 7)  # three continuous joints stored as (cos, sin)
    a = np.array([0.3, -0.5, 2.5, 1.0, -3.0, 0.7, 1.2])
    assert np.allclose(fetch.to_angles(fetch.from_angles(a)), a)
    # straight arm: gripper_link at x = 1.128 m, shoulder-lift height + torso
    assert np.allclose(fetch.fk(fetch.neutral())[:3, 3], [1.1281, 0.0, 0.78601 + TORSO], atol=1e-6)
    assert np.allclose(fetch.fk(fetch.neutral(), "gripper_tip_link")[:3, 3], [1.1591, 0.0, 0.78601 + TORSO])
    rng = np.random.default_rng(1)
    assert all(fetch.within_limits(fetch.random_configuration(rng)) for _ in range(100))


def test_base_pose_moves_the_robot():
    yaw = np.pi / 2
    base = np.eye(4)
    base[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    base[:3, 3] = (1.0, 2.0, 0.0)
    r = RobotModel.fetch(torso=TORSO, base=base)
    assert np.allclose(r.fk(r.neutral())[:3, 3], [1.0, 2.0 + 1.1281, 0.78601 + TORSO], atol=1e-6)


def test_fk_equals_the_manufacturers(fetch, reference):
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(1000):
        a = rng.uniform(fetch.lower, fetch.upper)
        mine, theirs = fetch.fk(fetch.from_angles(a)), reference.fk(reference.q(a))
        worst = max(worst, np.abs(mine[:3, 3] - theirs[:3, 3]).max())
        assert np.allclose(mine[:3, :3], theirs[:3, :3], atol=1e-6)
    assert worst < 1e-6


def test_collisions_are_conservative_against_the_manufacturers_meshes(reference):
    mine = RobotModel.fetch(torso=TORSO, self_collision=False)
    for name, size, pose in CHANNEL:
        mine.add_box(name, size, pose)
    rng = np.random.default_rng(2)
    missed, agree, hits, n = 0, 0, 0, 1500
    for _ in range(n):
        a = rng.uniform(mine.lower, mine.upper)
        theirs, ours = reference.in_collision(reference.q(a)), mine.in_collision(mine.from_angles(a))
        missed += theirs and not ours
        agree += theirs == ours
        hits += theirs
    assert hits > n // 10  # the sample does exercise the obstacles
    assert missed == 0
    assert agree / n >= 0.95


def test_self_collision(fetch):
    q = fetch.neutral()
    assert not fetch.in_collision(q)
    # elbow folded fully with the shoulder lifted down: the gripper comes back into the torso or base
    folded = fetch.from_angles([0.0, 1.518, 0.0, -2.251, 0.0, -2.16, 0.0])
    pairs = fetch.colliding_pairs(folded)
    assert pairs and fetch.in_collision(folded)


def test_ik_reaches_reachable_targets(fetch):
    rng = np.random.default_rng(3)
    solved = 0
    for _ in range(30):
        goal = fetch.fk(fetch.random_configuration(rng))
        res = fetch.ik(goal, seed=7)
        if res.success:
            solved += 1
            assert fetch.within_limits(res.q)
            assert np.allclose(fetch.fk(res.q), goal, atol=1e-3)
    assert solved >= 27
    # deterministic for a seed
    goal = fetch.fk(fetch.random_configuration(rng))
    assert np.array_equal(fetch.ik(goal, seed=5).q, fetch.ik(goal, seed=5).q)


def test_ik_rejects_an_unreachable_target_fast(fetch):
    far = T(1.30, 0.0, 0.811)  # the can in the channel scene (notes/geometry.md): out of reach
    fetch.ik(far)
    t = time.process_time()  # CPU time: a loaded machine does not change it
    for _ in range(100):
        res = fetch.ik(far)
    per_call = (time.process_time() - t) / 100
    assert not res.success and res.reason == "out of reach"
    assert per_call < 1e-3  # screened, not iterated (tens of ms when iterated)
    assert fetch.can_possibly_reach([0.9, 0.0, 0.9])


def test_collision_free_ik_avoids_the_table():
    r = RobotModel.fetch(torso=TORSO)
    for name, size, pose in CHANNEL:
        r.add_box(name, size, pose)
    down = np.array([[0, 0, 1, 0.70], [0, 1, 0, 0.3], [-1, 0, 0, 0.85], [0, 0, 0, 1.0]])  # top-down above the table
    res = r.ik(down, collision_free=True, seed=1)
    assert res.success and not r.in_collision(res.q)


def test_from_scene_built_in_and_by_path(tmp_path):
    spec = Robot("fetch", "fetch", None, Pose(), (("torso_lift_joint", TORSO),))
    built_in = RobotModel.from_scene(spec)
    by_path = RobotModel.from_scene(Robot("fetch", None, str(FETCH_URDF), Pose(), (("torso_lift_joint", TORSO),),
                                          FETCH_ARM, "gripper_link"))
    rng = np.random.default_rng(4)
    for _ in range(20):
        q = built_in.random_configuration(rng)
        assert np.allclose(built_in.fk(q), by_path.fk(q))
    with pytest.raises(ValueError, match="outside its limits"):
        RobotModel.from_scene(Robot("fetch", "fetch", None, Pose(), (("torso_lift_joint", 0.5),)))


def test_manufacturer_urdf_by_path(reference):
    urdf, root = RTB
    spec = Robot("fetch", None, str(urdf), Pose(), (("torso_lift_joint", TORSO),), FETCH_ARM, "gripper_link")
    r = RobotModel.from_scene(spec, package_dirs=[root])
    assert r.arm_joints == FETCH_ARM  # base_joint1/2 locked because they are not in the arm
    a = np.random.default_rng(5).uniform(r.lower, r.upper)
    assert np.allclose(r.fk(r.from_angles(a)), reference.fk(reference.q(a)), atol=1e-9)
