"""The Augment operator's geometry (affpddl.semattach.augment): Algorithm 1's prototype, judging tools against it,
end-on and side grasps. The robot is the built-in Fetch with the torso at 0.2 m; the channel scene is
tests/scenes/channel.pddl's table and walls (a 0.10 m gap).

Checks are independent of the code under test where they can be: the geometric minimum of Δl comes from
RobotModel.ik (not augment's solver), collision claims are re-checked with coal / RobotModel.in_collision.
"""

from __future__ import annotations

import dataclasses

import math

import numpy as np
import pytest
import trimesh

from affpddl.semattach.grasps import grasp_poses, tip_frame
from affpddl.semattach.gripper import FETCH_GRIPPER, bare_tip, gripper_spec
from affpddl.semattach.judge import judge
from affpddl.semattach.kinematics import RobotModel, coal
from affpddl.semattach.prototype import Prototype, prototype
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


def cyl_between(p, q, r, sections=16):
    p, q = np.asarray(p, float), np.asarray(q, float)
    m = trimesh.creation.cylinder(r, float(np.linalg.norm(q - p)), sections=sections)
    m.apply_transform(trimesh.geometry.align_vectors([0, 0, 1], q - p))
    m.apply_translation((p + q) / 2)
    return m


def umbrella():
    """notes/shapes.md's furled umbrella along x: ferrule Ø0.010 (x 0–0.08), canopy Ø0.060 × 0.52, stick Ø0.014,
    grip Ø0.028 to x = 0.82, then a J crook: 3 cylinders Ø0.028 around a 0.045 m radius arc (180°, toward +y)."""
    parts = [cyl_x(0.005, 0.0, 0.082, 16), cyl_x(0.030, 0.08, 0.60), cyl_x(0.007, 0.598, 0.72, 16),
             cyl_x(0.014, 0.718, 0.82, 16)]
    c = np.array([0.82, 0.045, 0.0])
    pts = [c + 0.045 * np.array([math.cos(a), math.sin(a), 0.0]) for a in np.radians([-90, -30, 30, 90])]
    parts += [cyl_between(p, q, 0.014) for p, q in zip(pts, pts[1:])]
    parts += [trimesh.creation.icosphere(1, 0.014).apply_translation(p) for p in pts]
    return union_primitives(parts)


def book():
    return box((0.235, 0.156, 0.030), (0.0, 0.0, 0.0))


def l_hook(L=0.45, w=0.02, arm=0.08):
    """A square shaft along x from 0 to L, an arm at its +x end reaching `arm` beyond the shaft along +y."""
    return union_primitives([box((L, w, w), (L / 2, 0, 0)),
                             box((w, arm + w / 2, w), (L - w / 2, (arm + w / 2) / 2, 0))])


@pytest.fixture(scope="module")
def tools():
    meshes = {"stick50": stick(0.50), "stick20": stick(0.20), "stick70": stick(0.70), "sd": screwdriver(),
              "hook": l_hook(), "board": stick(0.50, 0.12, 0.02), "umbrella": umbrella(), "book": book(),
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
    # in free space nothing narrows the link: the width is no requirement (d_w = 0)
    assert all(p.converged and p.directions == (1, 0, 0) for p in protos)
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
            # the same without the side hold's own reach: judge asks a side hold for the end-on lever only
            "channel-no-side": prototype(channel, [T(1.247, 0.0, PUSH_Z)], side=False),
            "pull": prototype(free, [T(1.30, 0.0, 0.90) @ FLIP], contact="hook"),
            "wide": prototype(free, [T(1.25, 0.0, PUSH_Z)], width0=0.20)}  # a wide link in free space


def test_a_long_stick_pushes_far_and_a_short_one_is_too_short(tools, protos):
    far = protos["far"]
    mesh, d = tools["stick50"]
    v = judge(d, far, rigid=True, mesh=mesh)
    assert v.accepted and len(v.uses) == 2  # either flat end forward, end-on
    assert all(u.lever >= far.lever and u.contact == "flat-end" and u.hold == "end-on" for u in v.uses)
    # held across the gripper the wrist stands beside the stick: 0.49 m of it is too short for that reach
    assert far.side_need > far.lever + 0.2
    assert sum(f"side grasp: too short: 0.486 m from the contact to the farthest grasp point, a side hold needs "
               f"{far.side_need:.3f} m" in r for r in v.reasons) == 2
    mesh, d = tools["stick20"]
    v = judge(d, far, rigid=True, mesh=mesh)
    assert not v.accepted and not v.uses
    assert v.reasons[0].startswith("rejected: flat end at")
    assert "too short: 0.20 m beyond a grasp, the prototype needs " f"{far.lever:.2f} m" in v.reasons[0]


def test_a_hook_pulls_a_straight_stick_does_not(tools, protos):
    pull = protos["pull"]
    mesh, d = tools["hook"]
    v = judge(d, pull, rigid=True, mesh=mesh)
    assert v.accepted and [(u.contact, u.hold) for u in v.uses] == [("hook", "end-on")]
    u = v.uses[0]
    # the contact is the hook's inner face (x = 0.43 in the tool frame), pushing back toward the grasp
    assert u.point[0] == pytest.approx(0.43, abs=2e-3) and u.direction[0] == pytest.approx(-1.0)
    assert u.across < 0.03  # the shaft's diagonal: the hook itself is past the contact
    mesh, d = tools["stick50"]
    v = judge(d, pull, rigid=True, mesh=mesh)
    assert not v.accepted and v.reasons[0] == "rejected: no hook"


def test_too_thick_no_flat_end_and_not_rigid(tools, protos):
    ch = protos["channel"]
    mesh, d = tools["board"]  # 0.12 m wide, thin: it may pass edge-on, so its thinnest extent is what counts
    assert judge(d, ch, rigid=True, mesh=mesh).accepted
    narrow = dataclasses.replace(ch, width=0.005)
    v = judge(d, narrow, rigid=True, mesh=mesh)
    assert not v.accepted
    assert "at its thinnest (0.122 m across), the prototype allows at most 0.005 m" in v.reasons[0]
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
    assert v.accepted and len(v.uses) == 1 and v.uses[0].hold == "end-on"
    # a side hold needs the lever with which the side-held gripper reaches the target: more than the screwdriver has
    assert ch.side_need > 0.40
    assert (f"(not usable) flat end at -axis: side grasp: too short: 0.236 m from the contact to the farthest grasp "
            f"point, a side hold needs {ch.side_need:.3f} m") in "\n".join(v.reasons)
    u = v.uses[0]
    assert u.point[0] == pytest.approx(0.0, abs=1e-3)  # the handle's flat end (x = 0) makes contact
    for g in u.grasp_segment:  # the grasp is on the shaft (x from 0.100 to 0.250)
        assert 0.2 < g[0] <= 0.2505
    assert u.grip == pytest.approx(0.006, abs=1e-3)  # the fingers close on the shaft
    assert u.across == pytest.approx(0.032, abs=1e-3)  # the handle goes into the channel
    # the same verdict from the descriptor alone (no mesh)
    assert judge(d, ch, rigid=True).accepted
    # asked only for the end-on lever, a side hold exists too: still handle first, the grasp on the shaft
    nos = protos["channel-no-side"]
    assert nos.side_lever is None and nos.side_need == nos.lever
    v = judge(d, nos, rigid=True, mesh=mesh)
    side = [u for u in v.uses if u.hold == "side"]
    assert len(side) == 1 and len(v.uses) == 2
    u = side[0]
    assert u.point[0] == pytest.approx(0.0, abs=1e-3) and u.direction[0] == pytest.approx(-1.0)
    assert u.axis[0] == pytest.approx(-1.0)  # grasp -> contact: toward the handle
    (x_long, *_), (x_short, *_) = u.grasp_segment
    assert 0.100 < x_short < x_long <= 0.250  # on the shaft
    assert x_short - u.point[0] == pytest.approx(nos.lever, abs=1e-6)  # the shortest lever: the prototype's
    assert x_long == pytest.approx(0.250 - FETCH_GRIPPER.pad_height / 2, abs=1e-6)  # the pads stay on the shaft
    assert u.levers == pytest.approx((x_long - u.point[0], x_short - u.point[0]), abs=1e-9)
    assert u.grip == pytest.approx(0.006, abs=1e-3)


# ------------------------------------------------------------------------------------------------ grasps
def test_grasps_respect_the_prototype_and_can_be_picked(tools, protos, on_table):
    far = protos["far"]
    mesh, d = tools["stick50"]
    use = next(u for u in judge(d, far, rigid=True, mesh=mesh).uses
               if u.sign > 0 and u.hold == "end-on")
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
    use = next(u for u in judge(d, protos["far"], rigid=True, mesh=mesh).uses
               if u.sign > 0 and u.hold == "end-on")
    grasps = grasp_poses(d, mesh, use, T(0.45, 0.30, TABLE_TOP + 0.015), robot=on_table, rolls=4, offsets=2)
    assert grasps and not any(g.reachable for g in grasps)
    assert all("table" in g.reason for g in grasps if "collision" in g.reason)
    assert any("gripper_link_0–table" in g.reason for g in grasps)


# ------------------------------------------------------------------------------------------------ side holds
def side_pose(x, z, a):
    """gripper_link at (x, 0, z) holding a tool across it (its z along world +x, away from the robot), the
    approach axis x turned by a about that z from straight down."""
    R = np.eye(4)
    R[:3, 0] = (0.0, math.sin(a), -math.cos(a))
    R[:3, 1] = (0.0, math.cos(a), math.sin(a))
    R[:3, 2] = (1.0, 0.0, 0.0)
    R[:3, 3] = (x, 0.0, z)
    return R


def test_the_side_hold_needs_a_longer_lever(free, protos):
    """Held across the gripper the tool leaves the wrist beside the grasp instead of behind it: gripper_link, so
    turned, reaches ≈ 0.3 m less far. The prototype's side lever is that reach, checked here by RobotModel.ik."""
    far = protos["far"]
    assert far.converged and far.side_lever > far.lever + 0.25 and far.side_need == far.side_lever
    assert any(r.startswith(f"side hold (tool across the gripper): lever ≥ {far.side_lever:.2f} m")
               for r in far.reasons)
    angles = np.linspace(-math.pi, math.pi, 12, endpoint=False)

    def reached(lever):
        return any(free.ik(side_pose(1.45 - lever, PUSH_Z, a), starts=8, seed=4).success for a in angles)

    assert reached(far.side_lever + 0.01)
    assert not reached(far.side_lever - 0.03)
    assert far.side_q is not None and not free.in_collision(far.side_q)
    G = free.fk(far.side_q)
    assert np.allclose(G[:3, 2], [1.0, 0, 0], atol=2e-3)  # the tool axis along the push
    assert np.allclose(G[:3, 3], [1.45 - far.side_lever, 0.0, PUSH_Z], atol=2e-3)


def palm_clearance(robot: RobotModel, mesh, T_tool_in_gripper) -> float:
    """How far the tool's surface (vertices + 20000 samples) stays outside the palm box gripper_link_0 of the robot
    model (negative: inside it)."""
    fe = robot.model.frames[robot.ee_frame]
    g = next(g for g in robot.geom.geometryObjects if g.name == "gripper_link_0")
    M = (fe.placement.inverse() * g.placement).homogeneous  # the palm box in gripper_link coordinates
    pts = np.vstack([mesh.vertices, trimesh.sample.sample_surface(mesh, 20000, seed=0)[0]])
    P = (np.linalg.inv(M) @ T_tool_in_gripper @ np.c_[pts, np.ones(len(pts))].T).T[:, :3]
    return float(np.min(np.max(np.abs(P) - np.asarray(g.geometry.halfSide), axis=1)))


def open_pads_lowest(pick) -> float:
    """The lowest point of the finger pads opened to 0.10 m (0.060 × 0.014 × 0.0283 each) at a gripper pose."""
    gs = FETCH_GRIPPER
    xs, zs = (-gs.pad_back, gs.pad_front), (-gs.pad_height / 2, gs.pad_height / 2)
    ys = (gs.opening / 2, gs.opening / 2 + gs.pad_thickness)
    pts = np.array([[x, s * y, z, 1.0] for x in xs for y in ys for z in zs for s in (1, -1)])
    return float((pick @ pts.T)[2].min())


def check_side_grasps(grasps, use, proto, pose):
    """What every side grasp must satisfy: the prototype's lever, the conventions, the tool axis along gripper z;
    a reachable one of a tool lying on the table keeps the open fingers above the table."""
    assert grasps
    for g in grasps:
        if g.reachable:
            assert open_pads_lowest(g.pick) > TABLE_TOP and open_pads_lowest(g.pre_pick) > TABLE_TOP
        gp = np.asarray(g.grasp_point)
        assert g.hold == "side" and 0.0 <= g.depth <= FETCH_GRIPPER.side_depth
        assert g.lever >= proto.lever - 1e-9 and g.lever >= use.need - 1e-9
        assert (np.asarray(use.point) - gp) @ np.asarray(use.axis) == pytest.approx(g.lever, abs=1e-9)
        assert np.allclose(g.pick @ g.T_tool_in_gripper, pose, atol=1e-9)  # T_world_tool = pick @ T_tool_in_gripper
        assert np.allclose((g.T_tool_in_gripper @ np.r_[gp, 1])[:3], [g.depth, 0, 0], atol=1e-9)
        assert np.allclose(g.T_tool_in_gripper[:3, :3] @ np.asarray(use.axis), [0, 0, 1.0], atol=1e-9)
        assert g.grip <= FETCH_GRIPPER.opening


def check_picked_from_above(robot, mesh, best, use, pose):
    assert best.reachable and best.approach == "above", best.reason
    assert best.pick[:3, 0] @ np.array([0, 0, -1.0]) > 0.99  # approaching straight down
    assert best.pick[2, 3] - FETCH_GRIPPER.pad_front > TABLE_TOP  # the finger pads end above the table
    assert np.allclose(best.pre_pick, T(0, 0, 0.10) @ best.pick)
    assert np.allclose(robot.fk(best.q), best.pick, atol=2e-3) and not robot.in_collision(best.q)
    assert np.allclose(robot.fk(best.q_pre), best.pre_pick, atol=2e-3) and not robot.in_collision(best.q_pre)
    assert robot.ik(best.pick, collision_free=True, seed=3).success  # the project's own IK agrees
    assert palm_clearance(robot, mesh, best.T_tool_in_gripper) > 0.0
    tip = best.pick @ tip_frame(best)  # the contact frame: at the use's contact point, x along its push
    assert np.allclose(tip[:3, 3], (pose @ np.r_[use.point, 1])[:3], atol=1e-9)
    assert np.allclose(tip[:3, 0], pose[:3, :3] @ np.asarray(use.direction), atol=1e-9)


RZ = np.array([[0.0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])  # tool x along world -y


@pytest.mark.parametrize("name, proto_name, pose", [
    # the screwdriver along x centred at (0.62, 0.30), on its handle (Ø0.032); asked for the end-on lever only (at
    # the channel's reach a side hold would need 0.44 m, test above)
    ("sd", "channel-no-side", T(0.62 - 0.125, 0.30, TABLE_TOP + 0.016)),
    # the 0.50 m stick along y centred at (0.62, -0.30): wholly on the table (y from -0.55 to -0.05)
    ("stick50", "channel", T(0.62, -0.05, TABLE_TOP + 0.015) @ RZ)])
def test_a_tool_lying_on_the_table_is_side_grasped_from_above(tools, protos, on_table, name, proto_name, pose):
    proto = protos[proto_name]
    mesh, d = tools[name]
    corners = (pose @ np.c_[trimesh.bounds.corners(mesh.bounds), np.ones(8)].T).T[:, :3]
    assert corners[:, 0].min() > 0.40 and np.abs(corners[:, 1]).max() < 0.60  # nothing overhangs the table
    assert corners[:, 2].min() == pytest.approx(TABLE_TOP)
    v = judge(d, proto, rigid=True, mesh=mesh)
    held = [min(max(u.need + 0.02, u.levers[1]), u.levers[0]) for u in v.uses]
    keys = [(u.levers[0] < u.need + 0.02 - 1e-9, round(h, 6), u.hold != "end-on") for u, h in zip(v.uses, held)]
    assert keys == sorted(keys)  # the documented order
    use = next(u for u in v.uses if u.hold == "side")
    grasps = grasp_poses(d, mesh, use, pose, robot=on_table)
    check_side_grasps(grasps, use, proto, pose)
    best = grasps[0]
    check_picked_from_above(on_table, mesh, best, use, pose)
    assert best.lever == pytest.approx(min(use.need + 0.02, use.levers[0]), abs=1e-9)  # the compact hold first
    assert best.depth > 0.015  # the axis 15-16 mm above the table: held toward the fingertips
    if name == "sd":
        assert 0.100 < best.grasp_point[0] < 0.250 and use.point[0] == pytest.approx(0.0, abs=1e-3)  # shaft, handle
    # the end-on use of the same tool, lying so, cannot be picked (the palm meets the table)
    end_on = next(u for u in v.uses if u.hold == "end-on")
    assert not any(g.reachable for g in grasp_poses(d, mesh, end_on, pose, robot=on_table, rolls=4, offsets=1))


def test_an_umbrella_is_held_part_way_along_for_a_pull(tools, protos, on_table):
    """notes/scenes.md: held by its ferrule the crook is 0.8 m ahead of the gripper, too far to pull the can all the
    way in; held part way along it is not."""
    pull = protos["pull"]
    mesh, d = tools["umbrella"]
    v = judge(d, pull, rigid=True, mesh=mesh)
    assert v.accepted and sorted(u.hold for u in v.uses) == ["end-on", "side"]
    side, end_on = v.uses  # the compact hold first
    assert side.hold == "side" and side.contact == end_on.contact == "hook"
    assert 0.80 < side.point[0] < 0.81 and side.direction[0] == pytest.approx(-1.0)  # the crook's inner face
    assert end_on.levers[1] > 0.75  # by the ferrule
    assert side.need == pytest.approx(pull.side_need) and pull.side_need > pull.lever
    assert side.levers[1] == pytest.approx(pull.side_need, abs=1e-9) and side.levers[1] < 0.60
    assert side.levers[0] == pytest.approx(side.point[0] - FETCH_GRIPPER.pad_height / 2, abs=1e-3)
    for p in side.grasp_segment:  # on the ferrule and the canopy
        assert 0.0 < p[0] < 0.60 and abs(p[1]) < 1e-3 and abs(p[2]) < 1e-3
    # lying on the table at y = -0.30 from x = 0.42, the crook flat
    pose = T(0.42, -0.30, TABLE_TOP + 0.030)
    corners = (pose @ np.c_[trimesh.bounds.corners(mesh.bounds), np.ones(8)].T).T[:, :3]
    assert corners[:, 0].min() > 0.40 and corners[:, 2].min() == pytest.approx(TABLE_TOP)
    grasps = grasp_poses(d, mesh, side, pose, robot=on_table)
    check_side_grasps(grasps, side, pull, pose)
    best = grasps[0]
    check_picked_from_above(on_table, mesh, best, side, pose)
    assert best.lever == pytest.approx(pull.side_need + 0.02, abs=1e-9)  # 0.27 m shorter than by the ferrule
    assert 0.08 < best.grasp_point[0] < 0.60  # on the canopy (Ø0.06): within 2 mm of the palm face at depth 0
    assert best.depth == pytest.approx(0.030 - FETCH_GRIPPER.behind_max, abs=1e-3)


def test_a_book_has_no_side_grasp_but_keeps_its_end_on_use(tools, protos):
    wide = protos["wide"]  # a push the book is long and (with this prototype) narrow enough for
    mesh, d = tools["book"]
    v = judge(d, wide, rigid=True, mesh=mesh)
    assert v.accepted and len(v.uses) == 2 and all(u.hold == "end-on" for u in v.uses)
    text = "\n".join(v.reasons)
    for end in "+-":  # either end forward: 0.156 m across the fingers, or 0.078 m from the axis into the palm
        assert (f"(not usable) flat end at {end}axis: side grasp: with the fingers across its 0.030 m thickness the "
                f"tool reaches 0.078 m toward the palm (at most 0.050 m") in text
        assert (f"turned to clear the palm, the section 0.156 m wide under the pads does not fit the 0.100 m "
                f"opening") in text
    assert 0.156 > FETCH_GRIPPER.opening and 0.078 > FETCH_GRIPPER.palm + FETCH_GRIPPER.side_depth
    only_side = judge(d, wide, rigid=True, mesh=mesh, holds=("side",))
    assert not only_side.accepted and only_side.reasons[0].startswith(
        "rejected: flat end at +axis: side grasp: with the fingers across its 0.030 m thickness")
    # a stick's section fits: side holds along it; a board 0.12 m wide does not (0.06 m into the palm)
    mesh, d = tools["stick70"]
    assert [u.hold for u in judge(d, wide, rigid=True, mesh=mesh).uses].count("side") == 2
    mesh, d = tools["board"]
    v = judge(d, wide, rigid=True, mesh=mesh)
    assert v.accepted and all(u.hold == "end-on" for u in v.uses)
    assert "the tool reaches 0.060 m toward the palm (at most 0.050 m" in "\n".join(v.reasons)
