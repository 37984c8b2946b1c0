"""affpddl.sim: the PyBullet world of a scene, its pictures, and pictures of behaviour trees.

The scene is tests/scenes/channel.pddl's (the thesis's channel: the can between two walls, the tools on the
left).  A test that needs a body the scene lacks (a block to push with the bare gripper) adds it to a copy.
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import trimesh
from PIL import Image

from affpddl.bt import model as bt
from affpddl.frontend import load
from affpddl.model import scene as sc
from affpddl.semattach.kinematics import RobotModel, boxes_from_scene, pose_matrix
from affpddl.sim.gif import GifRecorder
from affpddl.sim.render import Box, Camera, Label, Point, Segment, render_png
from affpddl.sim.tree_svg import tree_png, tree_svg
from affpddl.sim.world import SimWorld
from perturbation import SEEDS, jitter

ROOT = Path(__file__).resolve().parents[1]
# The gripper rolled 90° about its axis: the fingers vertical, the palm's 0.0815 m thickness across the channel.
ROLLED = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])


@pytest.fixture(scope="module")
def scene():
    task = load(ROOT / "domains/tooluse.pddl", ROOT / "tests/scenes/channel.pddl")
    return task.problem.scene


@pytest.fixture(scope="module")
def model(scene):
    rm = RobotModel.from_scene(scene.robot)
    for name, size, pose in boxes_from_scene(scene):
        rm.add_box(name, size, pose)
    return rm


@pytest.fixture
def sim(scene):
    with SimWorld.from_scene(scene, ROOT / "problems") as world:
        yield world


def _scene_pose(body) -> np.ndarray:
    return pose_matrix(body.pose.position, body.pose.orientation)


def _rotation_angle(R: np.ndarray) -> float:
    return math.acos(max(-1.0, min(1.0, (np.trace(R) - 1) / 2)))


def _pose_at(R: np.ndarray, p) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def _reach(model, T) -> np.ndarray:
    res = model.ik(T, None, collision_free=True, starts=20)
    assert res.success, f"no collision-free IK for {T[:3, 3]}: {res.reason}"
    return res.q


# ---------------------------------------------------------------------------------------------------- world --
def test_every_pose_at_t0_is_the_scenes(sim, scene):
    compounds = [b.name for b in scene.bodies.values() if isinstance(b.shape, sc.Compound)]
    assert {"screwdriver", "skillet", "umbrella"} <= set(compounds)
    for body in scene.bodies.values():
        np.testing.assert_allclose(sim.body_pose(body.name), _scene_pose(body), atol=1e-6, err_msg=body.name)
    for ob in scene.obstacles.values():
        np.testing.assert_allclose(sim.body_pose(ob.name), _scene_pose(ob), atol=1e-6, err_msg=ob.name)
    # A compound's centre of mass is not its frame's origin, and the masses are the scene's.
    import pybullet as pb

    skillet = sim.bodies["skillet"]
    info = pb.getDynamicsInfo(skillet, -1, physicsClientId=sim.client)
    assert info[0] == pytest.approx(1.2)
    assert np.linalg.norm(info[3]) > 0.005


def test_bodies_resting_on_the_table_stay_put(sim, scene):
    overlapping = {c.a for name in sim.bodies for c in sim.contacts(name) if c.b in sim.bodies}
    resting = [n for n in sim.bodies if n not in overlapping]
    # The scene's umbrella overlaps the skillet by 1 cm (its shaft reaches y = -0.23, the pan's rim -0.22):
    # physics pushes them apart, so they are not "resting".  Everything else must be.
    assert {"can", "screwdriver", "book"} <= set(resting)
    before = sim.snapshot()
    sim.settle(1.0)
    after = sim.snapshot()
    for name in resting:
        moved = float(np.linalg.norm(after[name][:3, 3] - before[name][:3, 3]))
        turned = _rotation_angle(before[name][:3, :3].T @ after[name][:3, :3])
        assert moved < 1e-3, f"{name} moved {moved * 1000:.2f} mm"
        assert turned < 0.01, f"{name} turned {turned:.4f} rad"


def test_gripper_pose_is_the_models_fk(sim, scene, model):
    rm = RobotModel.from_scene(scene.robot)
    rng = np.random.default_rng(7)
    for _ in range(25):
        q = rm.random_configuration(rng)
        sim.set_arm(rm.to_angles(q))
        np.testing.assert_allclose(sim.gripper_pose(), rm.fk(q), atol=1e-5)
        np.testing.assert_allclose(sim.arm_angles(), rm.to_angles(q), atol=1e-9)
    # held still by the motors, the arm sags by less than 1 mm in a second under gravity
    q = _reach(model, _pose_at(np.eye(3), (0.80, 0.25, 1.0)))
    sim.set_arm(model.to_angles(q))
    sim.settle(1.0)
    assert not sim.contacts("fetch")
    assert np.linalg.norm(sim.gripper_pose()[:3, 3] - model.fk(q)[:3, 3]) < 1e-3


def test_worlds_are_independent(scene):
    with SimWorld.from_scene(scene) as a, SimWorld.from_scene(scene) as b:
        assert a.client != b.client
        a.set_body_pose("can", _pose_at(np.eye(3), (1.28, 0.0, 1.2)))  # lifted: it falls in a, not in b
        a.settle(0.2)
        assert a.body_pose("can")[2, 3] < 1.2 - 0.1
        np.testing.assert_allclose(b.body_pose("can"), _scene_pose(scene.bodies["can"]), atol=1e-6)
        a.close()
        b.settle(0.05)  # b still works with a gone
        np.testing.assert_allclose(b.body_pose("can")[:3, 3], scene.bodies["can"].pose.position, atol=1e-3)


def test_mesh_body_and_mesh_obstacle(scene, tmp_path):
    # an L-hook: concave, so it is split into convex pieces (CoACD); the same mesh as a static obstacle
    a = trimesh.creation.box((0.30, 0.02, 0.02))
    a.apply_translation((0.15, 0, 0))
    b = trimesh.creation.box((0.02, 0.08, 0.02))
    b.apply_translation((0.29, 0.04, 0))
    hook = trimesh.boolean.union([a, b])
    assert not hook.is_convex
    hook.export(tmp_path / "hook.obj")
    body = sc.Body("hook", sc.Mesh(str(tmp_path / "hook.obj"), (1.0, 1.0, 1.0)),
                   sc.Pose((0.80, 0.35, 0.76), (0.9238795, 0.0, 0.0, 0.3826834)), 0.2)
    ob = sc.Obstacle("bar", sc.Mesh("hook.obj", (1.0, 1.0, 2.0)), sc.Pose((0.90, -0.45, 0.77)))
    world = dataclasses.replace(scene, bodies={**scene.bodies, "hook": body}, obstacles={**scene.obstacles, "bar": ob})
    with SimWorld.from_scene(world, tmp_path) as sim:
        import pybullet as pb

        assert len(pb.getCollisionShapeData(sim.bodies["hook"], -1, physicsClientId=sim.client)) >= 2
        np.testing.assert_allclose(sim.body_pose("hook"), _scene_pose(body), atol=1e-6)
        np.testing.assert_allclose(sim.body_pose("bar"), _scene_pose(ob), atol=1e-6)
        sim.settle(1.0)
        assert np.linalg.norm(sim.body_pose("hook")[:3, 3] - body.pose.position) < 1e-3
        assert sim.contacts("hook", "table")


def test_an_open_mesh_body_is_the_planners_repaired_surface(scene, tmp_path):
    """A body mesh with a hole (a box without its top): the simulator takes the closed surface the planner's world
    repaired (`load_mesh`), scaled once, and builds its pieces in well under a second; CoACD on the open surface
    itself took minutes."""
    import time

    box = trimesh.creation.box((0.03, 0.03, 0.05))
    top = np.nonzero(box.face_normals[:, 2] > 0.9)[0]
    trimesh.Trimesh(box.vertices, np.delete(box.faces, top, axis=0), process=False).export(tmp_path / "open.stl")
    body = sc.Body("cup", sc.Mesh(str(tmp_path / "open.stl"), (2.0, 2.0, 2.0)), sc.Pose((0.80, 0.35, 0.80)), 0.2)
    world = dataclasses.replace(scene, bodies={**scene.bodies, "cup": body})
    t0 = time.perf_counter()
    with SimWorld.from_scene(world, tmp_path) as sim:
        built = time.perf_counter() - t0
        sim.settle(1.0)
        z = sim.body_pose("cup")[2, 3]
    assert built < 10.0, f"building the world took {built:.1f} s"
    assert abs(z - (0.75 + 0.05)) < 2e-3  # scaled once: 0.10 m tall, resting on the table top at 0.75


# --------------------------------------------------------------------------------------------------- motion --
def _yaw(angle: float) -> tuple[float, float, float, float]:
    return (math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2))


@pytest.mark.parametrize("seed", SEEDS)
def test_bare_gripper_pushes_a_block_and_nothing_else_moves(scene, model, seed):
    # A 0.12 m cube on the open table, pushed along +x by the fingertips at 0.10 m above the table; from the
    # scene as written and with the cube moved by up to 1 mm and turned by up to 1° (tests/perturbation.py).
    (dx, dy, turn), = jitter(seed)
    block = sc.Body("block", sc.Box((0.12, 0.12, 0.12)), sc.Pose((0.78 + dx, dy, 0.81), _yaw(turn)), 0.3)
    with_block = dataclasses.replace(scene, bodies={**scene.bodies, "block": block})
    with SimWorld.from_scene(with_block) as sim:
        start = _pose_at(np.eye(3), (0.67, 0.0, 0.85))
        q = _reach(model, start)
        sim.set_arm(model.to_angles(q))
        sim.settle(0.2)
        before = sim.snapshot()
        assert not sim.contacts("fetch", "block")
        push = 0.12
        gap = (0.78 + dx - 0.06) - (0.67 + 0.031)  # block's back face - fingertips
        assert sim.move_linear(model, q, _pose_at(np.eye(3), (0.67 + push, 0.0, 0.85)), n=20), sim.last_failure
        after = sim.snapshot()
        d = after["block"][:3, 3] - before["block"][:3, 3]
        assert d[0] == pytest.approx(push - gap, abs=0.015)
        assert abs(d[1]) < 0.01 and abs(d[2]) < 0.002
        np.testing.assert_allclose(sim.gripper_pose()[:3, 3], (0.67 + push, 0.0, 0.85), atol=2e-3)
        for name in ("can", "screwdriver", "book"):
            assert np.linalg.norm(after[name][:3, 3] - before[name][:3, 3]) < 1e-3, name


def test_move_arm_stops_when_the_arm_hits_the_table(sim, model):
    q = _reach(model, _pose_at(np.eye(3), (0.75, 0.0, 0.90)))
    sim.set_arm(model.to_angles(q))
    down = model.ik(_pose_at(np.eye(3), (0.75, 0.0, 0.60)), q, starts=1)  # 0.15 m into the table
    assert down.success
    assert not sim.move_arm([model.to_angles(down.q)])
    assert "table" in sim.last_failure
    assert sim.gripper_pose()[2, 3] > 0.75  # it stopped at the table top
    assert sim.move_arm([model.to_angles(down.q)], allowed=["table"]) is False  # the table still blocks it
    assert "blocked" in sim.last_failure


@pytest.mark.parametrize("seed", SEEDS)
def test_held_tool_follows_the_gripper_and_pushes_the_can(sim, model, seed):
    """From the scene as written and with the can moved by up to 1 mm and turned by up to 1°, and the hand's
    start moved by up to 1 mm (tests/perturbation.py): the tool stays in the grasp, nothing moves the can
    before the tool touches it, and the can is pushed along the channel."""
    (cx, cy, turn), (hx, hy, _) = jitter(seed, 2)
    can = sim.body_pose("can").copy()
    can[:3, :3] = pose_matrix((0, 0, 0), _yaw(turn))[:3, :3] @ can[:3, :3]
    can[0, 3] += cx
    can[1, 3] += cy
    sim.set_body_pose("can", can)
    pitch = math.radians(8)  # tilted down a little: the tool meets the can low enough not to tip it
    R = np.array([[math.cos(pitch), 0, math.sin(pitch)], [0, 1, 0], [-math.sin(pitch), 0, math.cos(pitch)]]) @ ROLLED
    start = _pose_at(R, (0.90 + hx, hy, 0.84))
    q = _reach(model, start)
    sim.set_arm(model.to_angles(q))
    # the screwdriver in the hand along the gripper's axis, the grasp 2 cm from the handle's end
    sim.set_body_pose("screwdriver", sim.gripper_pose() @ pose_matrix((0.03, 0.0, 0.0)))
    sim.attach("screwdriver")
    assert sim.held() == "screwdriver"
    assert not sim.contacts("screwdriver")  # neither the fingers nor anything else

    rel0 = np.linalg.inv(sim.gripper_pose()) @ sim.body_pose("screwdriver")
    can0 = sim.body_pose("can")[:3, 3]
    log = {"dev": 0.0, "touched": False, "moved_before_touch": 0.0}

    def watch(s):
        rel = np.linalg.inv(s.gripper_pose()) @ s.body_pose("screwdriver")
        log["dev"] = max(log["dev"], float(np.linalg.norm(rel[:3, 3] - rel0[:3, 3])))
        log["touched"] = log["touched"] or bool(s.contacts("screwdriver", "can"))
        if not log["touched"]:
            log["moved_before_touch"] = max(log["moved_before_touch"],
                                            float(np.linalg.norm(s.body_pose("can")[:3, 3] - can0)))

    sim.add_step_hook(watch)
    goal = _pose_at(R, (1.07 + hx, hy, 0.84))
    assert sim.move_linear(model, q, goal, n=20), sim.last_failure
    sim.remove_step_hook(watch)
    assert log["dev"] < 2e-3
    assert log["touched"]
    assert log["moved_before_touch"] < 5e-4
    d = sim.body_pose("can")[:3, 3] - can0
    assert d[0] > 0.02  # pushed along the channel
    assert abs(d[1]) < 0.01
    assert sim.detach() == "screwdriver" and sim.held() is None


def test_the_open_hand_takes_a_tool_without_shoving_it(sim, model):
    """The model's fingers are fixed closed; moving in to grasp, they would push the tool ahead of them.  With
    `reach_around` the hand passes around it: the tool is where it lay when the grasp closes."""
    tool = sim.body_pose("screwdriver")
    across = tool[:3, 1].copy()
    across[2] = 0.0
    down = np.array([0.0, 0.0, -1.0])
    R = np.column_stack([down, across / np.linalg.norm(across), np.cross(down, across / np.linalg.norm(across))])
    grip = _pose_at(R, tool[:3, 3] + np.array([0.0, 0.0, 0.02]))  # from above, the fingers across the handle
    above = grip.copy()
    above[2, 3] += 0.08
    q = _reach(model, above)
    sim.set_arm(model.to_angles(q))
    sim.settle(0.2)
    before = sim.body_pose("screwdriver")
    sim.reach_around("screwdriver")
    assert sim.move_linear(model, q, grip, n=10, check_model_collisions=False), sim.last_failure
    assert np.linalg.norm(sim.body_pose("screwdriver")[:3, 3] - before[:3, 3]) < 1e-3
    sim.attach("screwdriver")
    assert sim.held() == "screwdriver"


def test_the_motion_checks_bound_a_held_tool_and_keep_it_off_the_robot(model):
    """plan_path's segment checks: no point of the arm or of a held tool moves more than the lever bound
    says between two checks; and a tool swung into the robot's own body is a collision there, which the
    reach checks (tool against obstacles only) do not see."""
    import coal

    from affpddl.semattach.motions import Collisions, lever_arms

    rng = np.random.default_rng(1)
    bare = lever_arms(model)
    rod = pose_matrix((-0.35, 0.0, 0.0))  # a 0.9 m rod held at 0.1 m from its front end, pointing back
    model.attach([(coal.Box(0.9, 0.02, 0.02), rod)], name="held")
    try:
        levers = lever_arms(model)
        assert np.all(levers > bare + 0.3)
        for _ in range(50):
            a = rng.uniform(model.lower, model.upper)
            b = a + rng.uniform(-0.2, 0.2, len(a))
            far = pose_matrix((-0.8, 0.0, 0.0))  # the rod's far end, in gripper_link
            pa = model.fk(model.from_angles(a)) @ far
            pb = model.fk(model.from_angles(b)) @ far
            assert np.linalg.norm(pa[:3, 3] - pb[:3, 3]) <= levers @ np.abs(b - a) + 1e-9
        # the hand in front of the chest, the rod pointing back into the torso
        q = _reach(model, _pose_at(np.eye(3), (0.80, 0.0, 1.0)))
        free_start = _reach(model, _pose_at(np.eye(3), (1.0, 0.0, 1.0)))
        assert not model.in_collision(q)  # the reach check: the rod meets no obstacle
        assert Collisions(model, free_start)(q)  # the motion check: it is in the torso
    finally:
        model.detach()


# ---------------------------------------------------------------------------------------------- pictures --
def test_render_png_with_overlays(sim, tmp_path):
    camera = Camera(width=320, height=200)
    magenta = (255, 0, 255)
    target = (1.0, -0.3, 0.75)  # on the table top
    path = tmp_path / "scene.png"
    render_png(sim, path, camera, overlays=[
        Box(pose_matrix((1.70, 0.0, 0.80)), (0.2, 0.2, 0.1), (0, 160, 0)),
        Segment((0.6, 0.3, 0.8), (0.9, 0.3, 0.8), (0.0, 0.0, 1.0), 3),
        Point(target, magenta, 4),
        Label((1.28, 0.0, 0.9), "can <&>"),
    ])
    img = Image.open(path)
    assert img.format == "PNG" and img.size == (320, 200)
    assert len(img.convert("RGB").getcolors(1 << 20)) > 50
    u, v, w = camera.project([target])[0]
    assert w > 0 and 0 <= u < 320 and 0 <= v < 200
    assert img.convert("RGB").getpixel((int(u), int(v))) == magenta
    # without the overlay that pixel is the scene's, not magenta
    plain = render_png(sim, tmp_path / "plain.png", camera)
    assert plain.getpixel((int(u), int(v))) != magenta


def test_gif_recorder_grabs_frames_while_the_arm_moves(sim, model, tmp_path):
    q0 = _reach(model, _pose_at(np.eye(3), (0.70, 0.2, 0.95)))
    q1 = _reach(model, _pose_at(np.eye(3), (0.70, -0.2, 0.95)))
    sim.set_arm(model.to_angles(q0))
    path = tmp_path / "motion.gif"
    with GifRecorder(sim, path, every=24) as gif:
        assert sim.move_arm([model.to_angles(q1)], steps_per_segment=120)
    img = Image.open(path)
    assert img.format == "GIF" and img.size == (320, 240)
    assert img.n_frames >= 4
    assert img.n_frames <= len(gif.frames)
    assert img.info["duration"] >= 1000 / 15


# ---------------------------------------------------------------------------------------------------- trees --
def _tree() -> bt.Tree:
    C, A = bt.Condition, bt.Action
    grasp = bt.ppa([C("robotHolding", (("r", "fetch"), ("o", "screwdriver")))],
                   [C("robotHandEmpty", (("r", "fetch"),)), C("canReachObj", (("r", "fetch"), ("o", "screwdriver")))],
                   A("pick", (("r", "fetch"), ("o", "screwdriver"))))
    push = bt.ppa([C("objectAtPose", (("o", "can"), ("p", "beyond")))],
                  [grasp, bt.Inverter(C("blocked", (("o", "can"),)))],
                  A("push", (("r", "fetch"), ("t", "screwdriver"), ("o", "can"), ("p", "beyond")), link="L1"),
                  brought_down=[A("augment", (("t", "screwdriver"),))], attempts=3, name='push <can> & "go"')
    return bt.Tree(bt.Sequence([push, C("robotHandEmpty", (("r", "fetch"),))], reactive=True))


def test_tree_svg_is_well_formed_and_byte_stable(tmp_path):
    tree = _tree()
    svg = tree_svg(tree)
    assert svg == tree_svg(_tree())
    root = ET.fromstring(svg.encode("utf-8"))
    ns = "{http://www.w3.org/2000/svg}"
    assert root.tag == f"{ns}svg"
    groups = [g for g in root.findall(f"{ns}g")]
    legend = [g for g in groups if g.get("class") == "legend"]
    drawn = [g for g in groups if g.get("class") != "legend"]
    assert len(legend) == 1  # the key to the symbols, above the tree
    legend_texts = " ".join(t.text for t in legend[0].iter(f"{ns}text"))
    for key in ("reactive sequence", "sequence with memory", "reactive fallback", "condition", "action", "*n"):
        assert key in legend_texts, key
    texts = [t.text for g in drawn for t in g.iter(f"{ns}text")]
    assert 'push <can> & "go"' in texts  # escaped in the file, intact when read
    assert "push(fetch,screwdriver,can,beyond)*L1" in texts
    assert "→" in texts and "→*" in texts and "?" in texts and "↻ 3" in texts and "¬" in texts
    leaves = [n for _, n in bt.walk(tree) if isinstance(n, bt.LEAVES)]
    ellipses = [e for g in drawn for e in g.iter(f"{ns}ellipse")]
    assert len(ellipses) == sum(isinstance(n, bt.Condition) for n in leaves)
    # consecutive leaves stack in a column: top to bottom in their order, one x
    at = [(g.find(f"{ns}text").text, float(g.find(f"{ns}ellipse").get("cx")), float(g.find(f"{ns}ellipse").get("cy")))
          for g in drawn if g.get("class") == "condition"]
    (_, x2, y2), = [a for a in at if a[0] == "canReachObj(fetch,screwdriver)"]
    # the grasp's preconditions (robotHandEmpty, canReachObj) in one column, in their order
    assert any(t == "robotHandEmpty(fetch)" and abs(x - x2) < 60 and y < y2 for t, x, y in at)
    png = tree_png(tree, tmp_path / "tree.png")
    assert Image.open(tmp_path / "tree.png").size == png.size and png.size[0] > 200


def test_a_planned_tree_fits_a_screen_and_collapses_into_its_ppas(tmp_path):
    """pull-then-push's tree (three PPAs, 23 leaves) was 6644 x 741 px; stacked it fits 2400 px (2298 since the
    brought-down push runs under a fallback of its own, with no spurious halt), and each PPA collapsed into one
    box (its postconditions, its action) it fits a 1920 x 1080 screen."""
    from affpddl.planner.expansion import Expander
    from affpddl.semattach.interface import backend_for

    domain, problem = ROOT / "domains/tooluse.pddl", ROOT / "problems/pull-then-push.pddl"
    task = load(domain, problem)
    backend = backend_for(task.domain, task.problem, domain, problem, False)
    plain = Expander(task.domain, task.problem, backend, alternatives=1).solve()  # the tree without alternatives
    full = tree_png(plain.tree, tmp_path / "full.png")
    assert full.size[0] <= 2400 and full.size[1] <= 1080, full.size
    # the default tree also keeps an alternative pull (to the second sampled pose): wider when drawn in full,
    # it still fits a screen with its PPAs collapsed
    result = Expander(task.domain, task.problem, backend).solve()
    collapsed = tree_png(result.tree, tmp_path / "collapsed.png", collapse=True)
    assert collapsed.size[0] <= 1920 and collapsed.size[1] <= 1080, collapsed.size
    svg = ET.fromstring(tree_svg(result.tree, collapse=True).encode("utf-8"))
    ns = "{http://www.w3.org/2000/svg}"
    ppas = [g for g in svg.findall(f"{ns}g") if g.get("class") == "ppa"]
    assert len(ppas) == 3  # the push, the augment (then push) and the pull
    lines = [" ".join(t.text for t in g.iter(f"{ns}text")) for g in ppas]
    assert any(line.startswith("? objectAtPose(can,aside) ⇐ push(can,aside,fetch)") for line in lines), lines
