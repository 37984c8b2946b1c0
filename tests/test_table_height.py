"""Tool use at table height (issue 13, item 5): ManiSkill3's PullCubeTool-v1 adapted to the Fetch.

An L tool of two boxes (handle 0.20 × 0.05 × 0.05 m, hook 0.05 × 0.10 × 0.05 m at its far end) lies on the
table; a 4 cm cube lies on the bare table top beyond the bare gripper's reach; the goal region is within it.
A level hand at the cube's height meets the table with its arm at every added length, so Algorithm 1's end-on
loops find nothing; a side hold with the wrist pitched down (the tool held from above, level, at the cube's
height) reaches with a short lever. The prototype, the judge, the grasp and the whole run in physics are
checked here; physics by its outcome only, on the scene as written and on perturbed starts
(tests/perturbation.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

import affpddl
from affpddl.semattach.judge import judge
from affpddl.semattach.kinematics import RobotModel
from affpddl.semattach.motions import frame_along
from affpddl.semattach.prototype import prototype
from affpddl.semattach.shapes import describe_tool, union_primitives
from perturbation import SEEDS, perturbed

TABLE_TOP = 0.75
CUBE = 0.04


def scene(cube_x: float, cube_y: float = 0.05, tool_y: float = -0.25) -> str:
    return f"""(define (problem pull-cube-tool)
  (:domain tool-use)
  (:objects fetch - robot
            cube ltool - physobj
            goal - pose)
  (:init (robotHandEmpty fetch))
  (:goal (objectAtPose cube goal))
  (:scene
    (robot fetch :model fetch :base (0 0 0) :joints ((torso_lift_joint 0.2)))
    (obstacle table :shape (box 1.2 1.2 0.75) :pose (1.0 0 0.375))
    (body cube :shape (box {CUBE} {CUBE} {CUBE}) :pose ({cube_x} {cube_y} {TABLE_TOP + CUBE / 2}) :mass 0.1
          :properties ((rigidity true)))
    (body ltool
          :shape (compound (part (box 0.20 0.05 0.05) :pose (0.10 0 0))
                           (part (box 0.05 0.10 0.05) :pose (0.225 0.025 0)))
          :pose (0.50 {tool_y} 0.776) :mass 0.3 :properties ((rigidity true)))
    (region goal :shape (box 0.10 0.10 0.10) :pose (0.72 {cube_y} {TABLE_TOP + CUBE / 2}))))
"""


def _domain():
    from pathlib import Path

    return Path(__file__).resolve().parents[1] / "domains" / "tooluse.pddl"


def box(size, centre):
    m = trimesh.creation.box(size)
    m.apply_translation(centre)
    return m


def l_tool():
    return union_primitives([box((0.20, 0.05, 0.05), (0.10, 0, 0)), box((0.05, 0.10, 0.05), (0.225, 0.025, 0))])


@pytest.fixture(scope="module")
def on_table() -> RobotModel:
    r = RobotModel.fetch(torso=0.2)
    T = np.eye(4)
    T[:3, 3] = (1.0, 0.0, TABLE_TOP / 2)
    r.add_box("table", (1.2, 1.2, TABLE_TOP), T)
    return r


@pytest.fixture(scope="module")
def table_proto(on_table):
    """The pull prototype for a contact behind the cube at x = 0.95, at its middle height."""
    target = frame_along(np.array([0.95, 0.05, TABLE_TOP + CUBE / 2]), np.array([-1.0, 0.0, 0.0]))
    return prototype(on_table, [target], contact="hook")


def test_a_level_hand_collides_and_a_wrist_pitched_down_reaches(on_table, table_proto):
    p = table_proto
    assert not p.end_on_free and not p.converged  # a level hand at 0.77 m: the arm meets the table
    assert any("the arm collides" in r for r in p.reasons)
    assert p.usable and p.side_q is not None
    assert 0.05 < p.side_lever < 0.18, p.reasons  # a short tool serves, held from above
    assert p.side_pitch > math.radians(45.0)  # the wrist pitched down, not level
    assert 0.0 < p.side_depth <= p.gripper.side_depth  # the tool toward the fingertips: the fingers clear the table
    # independently of the prototype's solver: the configuration is collision-free in the robot model, and its
    # gripper points down within 45°, the grasp centre (gripper_link + depth·x) at the contact's height
    assert not on_table.in_collision(p.side_q)
    G = on_table.fk(p.side_q)
    assert -G[2, 0] > math.cos(math.radians(45.0))
    grasp_centre = G[:3, 3] + p.side_depth * G[:3, 0]
    assert abs(grasp_centre[2] - (TABLE_TOP + CUBE / 2)) < 0.005


def test_a_box_arm_hooks_square_to_the_handle():
    """The arm of an L of two boxes of square section: its reach is straight across the handle, level (either
    farthest corner alone would tilt it 20° toward it and put the contact off the tool's mid-plane)."""
    d = describe_tool(l_tool())
    assert len(d.hooks) == 1
    u = np.asarray(d.hooks[0].region.direction)
    assert abs(u @ np.asarray(d.axis)) < 1e-3 and abs(u[2]) < 1e-3 and u[1] > 0.999


def test_only_side_holds_when_the_arm_collides_end_on(table_proto):
    m = l_tool()
    v = judge(describe_tool(m), table_proto, rigid=True, mesh=m)
    assert v.accepted, v.reasons
    assert {u.hold for u in v.uses} == {"side"}
    assert any("end-on: no collision-free arm configuration" in b for b in v.rejected)
    assert all(u.levers[0] >= table_proto.side_need - 1e-9 for u in v.uses)


@pytest.fixture(scope="module")
def pull_cube(tmp_path_factory):
    path = tmp_path_factory.mktemp("table") / "pull-cube-tool.pddl"
    path.write_text(scene(0.91))
    return affpddl.load(_domain(), path)


@pytest.mark.parametrize("seed", SEEDS)
def test_a_short_l_tool_pulls_a_cube_lying_on_the_table(pull_cube, seed):
    task = perturbed(pull_cube, seed)
    plan = affpddl.plan(task)
    assert [str(s) for s in plan.steps] == ["(augment fetch ltool)", "(pull cube goal fetch)"]
    held = plan.backend.builtin.tool_in_hand("ltool", None) if seed == 0 else None
    if held is not None:
        g = held.grasps["pull"]
        assert g.hold == "side" and g.approach == "above" and g.lever < 0.186
    out = affpddl.simulate(task, plan=plan)
    assert out.success, out.goals


def test_beyond_the_tool_the_rejection_says_what_a_side_hold_needs(tmp_path):
    """The cube 0.17 m farther: the top-down hold would need more lever than the 0.20 m tool offers."""
    path = tmp_path / "far.pddl"
    path.write_text(scene(1.08))
    task = affpddl.load(_domain(), path)
    with pytest.raises(affpddl.NoPlan):
        affpddl.plan(task)
    text = affpddl.explain(task)
    line = next(ln for ln in text.splitlines() if ln.startswith("- ltool for pull"))
    assert "side grasp: too short" in line and "a side hold needs" in line
    need = float(line.split("a side hold needs ")[1].split(" m")[0])
    assert 0.186 < need < 0.5


# ------------------------------------------------------------------------------------ the evaluate template --
PULL_TABLE_GRID = """[grid]
domain = "{domain}"
perturbations = 1

[[family]]
name = "ltool"
kind = "l-hook"
shaft = 0.2
arm = 0.075
width = 0.05
thickness = 0.05

[[template]]
name = "table"
kind = "pull-table"
draw = {draw}
"""


def test_the_pull_table_template_randomises_a_cube_on_the_bare_table(tmp_path):
    from affpddl.evaluate.grid import load_grid
    from affpddl.frontend import load

    path = tmp_path / "g.toml"
    path.write_text(PULL_TABLE_GRID.format(domain=_domain().as_posix(), draw="{ min = 0, max = 4, steps = 5 }"))
    cells = load_grid(path).cells()
    assert len(cells) == 5
    bodies = []
    for c in cells:
        for k in (0, 1):
            text = c.problem(k)
            assert c.problem(k) == text  # a pure function of the cell
            out = tmp_path / f"{c.id}.{k}.pddl"
            out.write_text(text)
            task = load(_domain(), out)  # it checks
            scene = task.problem.scene
            assert len(scene.obstacles) == 1  # the table alone
            cube = next(b for b in scene.bodies.values() if "box 0.04 0.04 0.04" in text and b.mass == 0.1)
            x, y, z = cube.pose.position
            assert abs(z - (TABLE_TOP + CUBE / 2)) < 1e-9
            if k == 0:
                bodies.append((round(x, 4), round(y, 4)))
                assert abs(x - 0.90) <= 0.03 + 1e-9 and abs(y - 0.05) <= 0.03 + 1e-9
    assert bodies[0] == (0.9, 0.05)  # draw 0: as given
    assert len(set(bodies)) == 5  # every draw elsewhere


def test_a_pull_table_draw_below_zero_is_an_error(tmp_path):
    from affpddl.diagnostics import DiagnosticError
    from affpddl.evaluate.grid import load_grid

    path = tmp_path / "g.toml"
    path.write_text(PULL_TABLE_GRID.format(domain=_domain().as_posix(), draw="-1"))
    with pytest.raises(DiagnosticError) as e:
        load_grid(path)
    assert "non-negative" in str(e.value)
