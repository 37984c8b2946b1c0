"""The Augment operator's geometry (affpddl.semattach.augment): Algorithm 1's prototype, judging tools against it,
end-on grasps. The robot is the built-in Fetch with the torso at 0.2 m; the channel scene is
tests/scenes/channel.pddl's table and walls (a 0.10 m gap).

Checks are independent of the code under test where they can be: the geometric minimum of Δl comes from
RobotModel.ik (not augment's solver), collision claims are re-checked with coal / RobotModel.in_collision.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from affpddl.semattach.augment import (FETCH_GRIPPER, Prototype, bare_tip, grasp_poses, gripper_spec, judge,
                                       prototype, tip_frame)
from affpddl.semattach.robot import RobotModel, coal
from affpddl.semattach.shapes import describe_tool, union_primitives

TORSO = 0.2
CAN_Z = 0.811  # the can's centre height on the 0.75 m table
PUSH_Z = 0.84  # where a horizontal tool clears the table (at 0.811 the arm's links hit it; see test below)
TABLE_TOP = 0.75


def T(x, y, z):
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


FLIP = np.diag([-1.0, -1.0, 1.0, 1.0])  # a pull target: x toward the robot
CHANNEL = [("table", (1.2, 1.2, 0.75), T(1.0, 0.0, 0.375)),
           ("wall-left", (0.60, 0.01, 0.10), T(1.25, 0.055, 0.80)),
           ("wall-right", (0.60, 0.01, 0.10), T(1.25, -0.055, 0.80))]


def fetch(obstacles=()) -> RobotModel:
    r = RobotModel.fetch(torso=TORSO)
    for name, size, pose in obstacles:
        r.add_box(name, size, pose)
    return r


@pytest.fixture(scope="module")
def free() -> RobotModel:
    return fetch()


@pytest.fixture(scope="module")
def channel() -> RobotModel:
    return fetch(CHANNEL)


@pytest.fixture(scope="module")
def on_table() -> RobotModel:
    return fetch(CHANNEL[:1])


# ------------------------------------------------------------------------------------------------ tools
def cyl_x(r, x0, x1, sections=32):
    m = trimesh.creation.cylinder(r, x1 - x0, sections=sections)
    m.apply_transform(trimesh.geometry.align_vectors([0, 0, 1], [1, 0, 0]))
    m.apply_translation([(x0 + x1) / 2, 0, 0])
    return m


def box(size, centre):
    m = trimesh.creation.box(size)
    m.apply_translation(centre)
    return m


def stick(L, w=0.03, t=0.03):
    return box((L, w, t), (L / 2, 0, 0))


def screwdriver():
    """Handle Ø0.032 × 0.100 from x = 0, shaft Ø0.006 × 0.150 after it (the thesis's screwdriver)."""
    return union_primitives([cyl_x(0.016, 0.0, 0.100), cyl_x(0.003, 0.098, 0.250)])


def l_hook(L=0.45, w=0.02, arm=0.08):
    """A square shaft along x from 0 to L, an arm at its +x end reaching `arm` beyond the shaft along +y."""
    return union_primitives([box((L, w, w), (L / 2, 0, 0)),
                             box((w, arm + w / 2, w), (L - w / 2, (arm + w / 2) / 2, 0))])


@pytest.fixture(scope="module")
def tools():
    meshes = {"stick50": stick(0.50), "stick20": stick(0.20), "sd": screwdriver(), "hook": l_hook(),
              "board": stick(0.50, 0.12, 0.02),
              "rod": trimesh.creation.capsule(0.44, 0.015, count=[24, 24])}  # rounded ends, along z
    return {k: (m, describe_tool(m)) for k, m in meshes.items()}


# ------------------------------------------------------------------------------------------------ prototype
def max_tip_reach(r: RobotModel, z: float) -> float:
    """The farthest x (y = 0, height z) gripper_tip_link reaches pointing along +x, by bisection over
    RobotModel.ik (20 starts each)."""
    lo, hi = 0.9, 1.3
    while hi - lo > 1e-3:
        mid = (lo + hi) / 2
        if r.ik(T(mid, 0.0, z), frame="gripper_tip_link", starts=20, seed=1).success:
            lo = mid
        else:
            hi = mid
    return lo


def test_prototype_length_is_the_geometric_minimum_and_monotone(free):
    reach = max_tip_reach(free, CAN_Z)
    assert 1.10 < reach < 1.17  # notes/geometry.md: gripper_link at ≈ 1.10 m, the tip 0.031 m further
    xs = [1.15, 1.25, 1.40, 1.60]
    protos = [prototype(free, [T(x, 0.0, CAN_Z)]) for x in xs]
    lengths = [p.length for p in protos]
    assert all(p.converged and p.directions == (1, -1, 0) for p in protos)
    assert all(b > a + 0.05 for a, b in zip(lengths, lengths[1:]))  # monotone in the distance
    for x, p in zip(xs, protos):
        assert abs(p.length - (x - reach)) < 0.02, (x, p.length, x - reach)
        # and that length does reach the target, by the other IK: the tip frame at the target shifted back by Δl
        shifted = T(x - p.length - 0.003, 0.0, CAN_Z)
        assert free.ik(shifted, frame="gripper_tip_link", starts=20, seed=2).success
        assert p.reasons[1].startswith(f"Δl = {p.length:.2f} m to reach (") and f"{x:.2f}" in p.reasons[1]
    assert protos[0].lever == pytest.approx(protos[0].length + 0.031)


def test_zero_length_for_a_reachable_target(free):
    p = prototype(free, [T(0.95, 0.1, 0.9), T(0.8, -0.2, 1.0)])
    assert (p.length, p.clear_length, p.directions) == (0.0, 0.0, (0, 0, 0))
    assert p.width == pytest.approx(gripper_spec(free).width)
    assert p.lever == pytest.approx(0.031) and p.converged
    assert "no augmentation needed" in p.reasons[0]


def test_farthest_target_is_the_hardest(free):
    targets = [T(1.20, 0.0, PUSH_Z), T(1.50, 0.0, PUSH_Z), T(0.90, 0.0, PUSH_Z)]
    p = prototype(free, targets)
    assert p.farthest.index == 1 and p.farthest.error > p.errors[0] > p.errors[2] == 0.0
    assert p.reached[0]  # the easier one is reached by the same prototype


def test_width_shrinks_to_the_channel_and_stays_in_free_space(free, channel):
    target = [T(1.247, 0.0, PUSH_Z)]  # the can's back face, 0.30 m inside the 0.10 m channel
    open_space = prototype(free, target)
    assert open_space.width == pytest.approx(0.128075, abs=1e-6)  # the palm's width: nothing to shrink for
    p = prototype(channel, target)
    assert p.converged, p.reasons
    assert 0.090 < p.width < 0.100 and p.directions[1] == -1
    assert any("wall-left" in r and "wall-right" in r for r in p.reasons)
    # the arm configuration is collision-free and puts the prototype's tip on the target
    assert p.q is not None and not channel.in_collision(p.q)
    tip = channel.fk(p.q) @ np.r_[p.tip_offset + p.needed, 0, 0, 1]
    assert np.linalg.norm(tip[:3] - target[0][:3, 3]) < 2e-3
    # independently: a capsule of that width along the link clears the walls, one 1 cm wider does not
    G = channel.fk(p.q)
    req = coal.DistanceRequest()

    def min_dist(width):
        r = width / 2
        M = np.eye(4)
        M[:3, :3] = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]
        M[0, 3] = p.tip_offset + (p.needed - r) / 2
        cap = coal.Capsule(r, p.needed - r)
        W = G @ M
        out = []
        for _, size, pose in CHANNEL[1:]:
            res = coal.DistanceResult()
            out.append(coal.distance(cap, coal.Transform3s(W[:3, :3], W[:3, 3]), coal.Box(*size),
                                     coal.Transform3s(pose[:3, :3], pose[:3, 3]), req, res))
        return min(out)

    assert min_dist(p.width) > 0.0
    assert min_dist(p.width + 0.01) < 0.0


def test_the_arm_itself_is_kept_clear(channel):
    """At the can's centre height a horizontal arm hits the table for most reaches, and the palm (0.128 m)
    does not fit the channel: Algorithm 1's collision-agnostic Δl is lengthened until the arm is clear."""
    p = prototype(channel, [T(1.247, 0.0, CAN_Z)])
    assert p.clear_length > p.length + 0.05
    assert any("raised to" in r for r in p.reasons)
    assert p.q is not None and not channel.in_collision(p.q)
    assert p.lever == pytest.approx(p.clear_length + 0.031)


def test_non_convergence_is_reported_not_hidden(free):
    # a "push" toward the robot from beyond the arm's reach: the tool would have to point back at the robot
    p = prototype(free, [T(1.30, 0.0, PUSH_Z) @ FLIP])
    assert not p.converged
    assert any("did not converge" in r for r in p.reasons)
    assert p.stats.seconds < 2.0


def test_pull_approaches_against_the_target_direction(free):
    p = prototype(free, [T(1.30, 0.0, 0.90) @ FLIP], contact="hook")
    assert p.converged and p.contact == "hook" and 0.12 < p.length < 0.22
    R = free.fk(p.q)[:3, :3]
    assert R[:, 0] @ np.array([1.0, 0, 0]) > 0.999  # the tool points away from the robot, its hook pulls back


# ------------------------------------------------------------------------------------------------ judging
@pytest.fixture(scope="module")
def protos(free, channel):
    return {"far": prototype(free, [T(1.45, 0.0, PUSH_Z)]),  # Δl ≈ 0.31
            "channel": prototype(channel, [T(1.247, 0.0, PUSH_Z)]),  # Δl ≈ 0.12, width ≈ 0.097
            "pull": prototype(free, [T(1.30, 0.0, 0.90) @ FLIP], contact="hook")}


def test_a_long_stick_pushes_far_and_a_short_one_is_too_short(tools, protos):
    far = protos["far"]
    mesh, d = tools["stick50"]
    v = judge(d, far, rigid=True, mesh=mesh)
    assert v.accepted and len(v.uses) == 2  # either flat end forward
    assert all(u.lever >= far.lever and u.contact == "flat-end" for u in v.uses)
    mesh, d = tools["stick20"]
    v = judge(d, far, rigid=True, mesh=mesh)
    assert not v.accepted and not v.uses
    assert v.reasons[0].startswith("rejected: flat end at")
    assert "too short: 0.20 m beyond a grasp, the prototype needs " f"{far.lever:.2f} m" in v.reasons[0]


def test_a_hook_pulls_a_straight_stick_does_not(tools, protos):
    pull = protos["pull"]
    mesh, d = tools["hook"]
    v = judge(d, pull, rigid=True, mesh=mesh)
    assert v.accepted and [u.contact for u in v.uses] == ["hook"]
    u = v.uses[0]
    # the contact is the hook's inner face (x = 0.43 in the tool frame), pushing back toward the grasp
    assert u.point[0] == pytest.approx(0.43, abs=2e-3) and u.direction[0] == pytest.approx(-1.0)
    assert u.across < 0.03  # the shaft's diagonal: the hook itself is past the contact
    mesh, d = tools["stick50"]
    v = judge(d, pull, rigid=True, mesh=mesh)
    assert not v.accepted and v.reasons[0] == "rejected: no hook"


def test_too_thick_no_flat_end_and_not_rigid(tools, protos):
    ch = protos["channel"]
    mesh, d = tools["board"]  # 0.12 m wide
    v = judge(d, ch, rigid=True, mesh=mesh)
    assert not v.accepted
    assert f"too thick: 0.122 m across, the prototype allows at most {ch.width:.3f} m" in v.reasons[0]
    assert judge(d, protos["far"], rigid=True, mesh=mesh).accepted  # in free space it is fine
    mesh, d = tools["rod"]
    v = judge(d, ch, rigid=True, mesh=mesh)
    assert not v.accepted and v.reasons[0].startswith("rejected: no flat end")
    mesh, d = tools["stick50"]
    v = judge(d, ch, rigid=False, mesh=mesh)
    assert not v.accepted and "not rigid" in v.reasons[0]
    assert judge(d, ch, rigid=None, mesh=mesh).accepted  # unknown rigidity is noted, not held against it


def test_the_screwdriver_pushes_handle_first_held_by_its_shaft(tools, protos):
    ch = protos["channel"]
    assert 0.10 < ch.lever < 0.22  # longer than the handle, shorter than the tool
    mesh, d = tools["sd"]
    v = judge(d, ch, rigid=True, mesh=mesh)
    assert v.accepted and len(v.uses) == 1
    u = v.uses[0]
    assert u.point[0] == pytest.approx(0.0, abs=1e-3)  # the handle's flat end (x = 0) makes contact
    for g in u.grasp_segment:  # the grasp is on the shaft (x from 0.100 to 0.250)
        assert 0.2 < g[0] <= 0.2505
    assert u.grip == pytest.approx(0.006, abs=1e-3)  # the fingers close on the shaft
    assert u.across == pytest.approx(0.032, abs=1e-3)  # the handle goes into the channel
    # the same verdict from the descriptor alone (no mesh)
    assert judge(d, ch, rigid=True).accepted


# ------------------------------------------------------------------------------------------------ grasps
def test_grasps_respect_the_prototype_and_can_be_picked(tools, protos, on_table):
    far = protos["far"]
    mesh, d = tools["stick50"]
    use = next(u for u in judge(d, far, rigid=True, mesh=mesh).uses if u.sign > 0)
    # lying on the table along x, centred at (0.62, 0.30): its rear end overhangs the table's edge (x = 0.40)
    pose = T(0.37, 0.30, TABLE_TOP + 0.015)
    grasps = grasp_poses(d, mesh, use, pose, robot=on_table)
    assert grasps
    for g in grasps:
        assert g.lever >= far.lever - 1e-9
        gp = np.asarray(g.grasp_point)
        assert -1e-4 <= gp[0] <= FETCH_GRIPPER.behind_max + 1e-4  # at most 0.025 m of stick behind it
        assert g.grip <= FETCH_GRIPPER.opening
        # conventions: T_world_tool = T_world_gripper @ T_tool_in_gripper, grasp point at gripper_link
        assert np.allclose(g.pick @ g.T_tool_in_gripper, pose)
        assert np.allclose((g.T_tool_in_gripper @ np.r_[gp, 1])[:3], 0.0, atol=1e-9)
        assert np.allclose(g.T_tool_in_gripper[:3, :3] @ np.asarray(use.axis), [1.0, 0, 0])  # axis along +x
    keys = [(not g.reachable, -round(g.lever, 6)) for g in grasps]  # reachable first, then the longest lever
    assert keys == sorted(keys)
    best = grasps[0]
    assert best.reachable and best.approach in ("above", "axial")
    assert np.allclose(on_table.fk(best.q), best.pick, atol=2e-3) and not on_table.in_collision(best.q)
    assert not on_table.in_collision(best.q_pre)
    assert on_table.ik(best.pick, collision_free=True, seed=3).success  # the project's own IK agrees
    # the contact frame: at the stick's far end, x along the push
    tip = best.pick @ tip_frame(best)
    assert np.allclose(tip[:3, 3], (pose @ np.r_[use.point, 1])[:3], atol=1e-9)
    assert np.allclose(tip[:3, 0], pose[:3, :3] @ np.asarray(use.direction))
    assert np.allclose(bare_tip(on_table), T(0.031, 0, 0))


def test_a_tool_lying_fully_on_the_table_cannot_be_picked_end_on(tools, protos, on_table):
    """With the tool's axis along the gripper's x, the palm (0.041 m below the axis) goes into the table unless
    the tool's rear end overhangs the edge."""
    mesh, d = tools["stick50"]
    use = next(u for u in judge(d, protos["far"], rigid=True, mesh=mesh).uses if u.sign > 0)
    grasps = grasp_poses(d, mesh, use, T(0.45, 0.30, TABLE_TOP + 0.015), robot=on_table, rolls=4, offsets=2)
    assert grasps and not any(g.reachable for g in grasps)
    assert all("table" in g.reason for g in grasps if "collision" in g.reason)
    assert any("gripper_link_0–table" in g.reason for g in grasps)
