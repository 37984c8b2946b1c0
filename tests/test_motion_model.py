"""One motion model for planner and executor (issue 13, item 1): the Cartesian line solver of the model layer
(semattach/cartesian.py) says where a line fails and against what; a push or pull the planner accepts has a checked
stroke (semattach/strokeplan.py) and the executor runs its waypoints as they are; a stroke that is infeasible is
rejected with the motion that failed named."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import affpddl
from affpddl.evaluate.grid import load_grid
from affpddl.semattach.cartesian import COLLISION, NO_IK, cartesian_line
from affpddl.semattach.kinematics import RobotModel, pose_matrix
from affpddl.semattach.motions import frame_along

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = ROOT / "domains" / "tooluse.pddl"

GRID = """
[grid]
domain = "{domain}"
placements = ["{placement}"]

[[family]]
name = "stick"
kind = "stick"
length = [0.5, 0.65]
width = 0.015

[[family]]
name = "spatula"
kind = "spatula"
blade_width = [0.05]
bend = 0

[[family]]
name = "hook"
kind = "l-hook"
shaft = [0.35, 0.5]
arm = 0.07
angle = [45, 90, 135]

[[template]]
name = "push"
kind = "push-slot"
slot_width = 0.065
can_offset = 0.12
families = ["stick", "spatula"]

[[template]]
name = "pull"
kind = "pull-channel"
channel_width = 0.24
can_x = 0.98
region_x = 0.74
families = ["hook"]
"""


def cell_problem(tmp_path: Path, cell_id: str, placement: str = "table", k: int = 0) -> Path:
    """The cell's problem file (k >= 1: its k-th perturbed start, the tool and the can moved up to 5 mm and
    turned up to 3 degrees, the grid's default jitter)."""
    grid = tmp_path / "g.toml"
    grid.write_text(GRID.format(domain=DOMAIN.as_posix(), placement=placement), encoding="utf-8")
    cell = next(c for c in load_grid(grid).cells() if c.id == cell_id)
    path = tmp_path / cell.file_name(k)
    path.write_text(cell.problem(k), encoding="utf-8")
    return path


# -------------------------------------------------------------------------------------------- the line solver --
@pytest.fixture(scope="module")
def fetch():
    robot = RobotModel.fetch(torso=0.2)
    robot.add_box("table", (1.2, 1.2, 0.75), pose_matrix((1.0, 0.0, 0.375)))
    return robot


def _start(robot, position):
    """The gripper pointing down at `position`, collision-free."""
    res = robot.ik(frame_along(np.array(position), (0.0, 0.0, -1.0)), collision_free=True, starts=10)
    assert res.success
    return res.q


def test_a_line_into_the_table_fails_at_a_waypoint_against_the_table(fetch):
    q = _start(fetch, (0.6, 0.0, 0.95))
    end = fetch.fk(q).copy()
    end[2, 3] = 0.60  # the gripper down through the table top (0.75)
    line = cartesian_line(fetch, q, end, 25)
    assert not line.ok and line.failure.kind == COLLISION
    assert 1 <= line.failure.waypoint < 25 and any("table" in a + b for a, b in line.failure.pairs)
    assert len(line.angles) == line.failure.waypoint  # the waypoints solved before it
    assert "collides in the robot model" in str(line.failure)


def test_a_line_beyond_the_arm_fails_with_the_ik_error_and_a_free_line_passes(fetch):
    q = _start(fetch, (0.6, 0.0, 0.95))
    far = fetch.fk(q).copy()
    far[0, 3] = 2.0
    line = cartesian_line(fetch, q, far, 25)
    assert not line.ok and line.failure.kind == NO_IK and line.failure.error > 0
    near = fetch.fk(q).copy()
    near[0, 3] += 0.1
    line = cartesian_line(fetch, q, near, 25)
    assert line.ok and len(line.angles) == 26
    assert np.allclose(fetch.fk(fetch.from_angles(line.angles[-1]))[:3, 3], near[:3, 3], atol=1e-3)
    steps = np.abs(np.diff(np.asarray(line.angles), axis=0)).max()
    assert steps <= 0.35  # continuous: no joint jumps between waypoints


# ------------------------------------------------------------------------------------------- checked strokes --
def _stroke_modes(result) -> list[str]:
    return [name for name, _ in result.plan if name in ("push", "pull")]


@pytest.mark.parametrize("cell_id", ["push-0.stick-0.table.s0", "push-0.stick-1.table.s0",
                                     "pull-0.hook-1.table.s0", "pull-0.hook-4.table.s0"])
def test_the_executor_runs_the_stroke_the_planner_checked(tmp_path, cell_id):
    """Sticks of two lengths pushing through a slot, L-hooks at two angles pulling: the plan's stroke has a
    StrokeMotion, and the stroke the executor runs is its waypoints exactly."""
    from affpddl.sim.execute import Executor
    from affpddl.sim.world import SimWorld

    problem = cell_problem(tmp_path, cell_id)
    task = affpddl.load(DOMAIN, problem)
    plan = affpddl.plan(task)
    assert plan.result.found, plan.result.reason
    backend = plan.backend.builtin
    checked = list(backend.checked_strokes)
    assert checked and _stroke_modes(plan.result)
    with SimWorld.from_scene(task.problem.scene, problem.parent) as sim:
        executor = Executor(task.domain, task.problem, backend, sim)
        executor.execute(replans=0, first=plan.result)
    ran = [angles for kind, angles in executor.ran if kind == "stroke"]
    assert ran, "the executor ran no checked stroke"
    first = np.asarray(ran[0])
    assert any(len(m.stroke.angles) == len(first) and np.allclose(np.asarray(m.stroke.angles), first, atol=1e-9)
               for m in checked), "the executed stroke is not one the planner checked"


def test_a_stroke_with_no_ik_at_a_waypoint_is_rejected_or_planned_another_way(tmp_path):
    """The spatula pushing through the slot: before, the planner accepted it and the executor then met "no IK
    solution at waypoint 17/25"; now every push the plan keeps has a checked stroke, and where a stroke was
    refused the failure names the motion, the waypoint and what it met."""
    from affpddl.api import search

    problem = cell_problem(tmp_path, "push-0.spatula-0.table.s0")
    result, _, backend, _ = search(affpddl.load(DOMAIN, problem))
    backend = backend.builtin
    if result.found:
        assert "push" in _stroke_modes(result) and backend.checked_strokes
    else:
        assert backend.motion_failures
    for failure in backend.motion_failures:
        assert failure["motion"] in ("engage", "stroke", "approach", "retreat")
        assert failure["detail"]
        if "waypoint" in failure:
            assert 1 <= failure["waypoint"] <= failure["waypoints"]
            assert failure["kind"] in ("no-ik", "collision", "jump")


def test_explain_names_the_failed_motion(tmp_path):
    """The spatula's push refused: `explain` says which motion failed and why, and its JSON lists each failed
    motion check with the motion, what it moved and the detail."""
    import json

    from click.testing import CliRunner

    from affpddl.cli import main

    problem = cell_problem(tmp_path, "push-0.spatula-0.table.s0")
    runner = CliRunner()
    text = runner.invoke(main, ["explain", str(DOMAIN), str(problem), "--no-cache"]).output
    out = runner.invoke(main, ["explain", str(DOMAIN), str(problem), "--format", "json", "--no-cache"]).output
    data = json.loads(out[out.index("{"):out.rindex("}") + 1])
    assert data["motions"], "no failed motion check recorded"
    for failure in data["motions"]:
        assert failure["motion"] in ("engage", "stroke", "approach", "retreat") and failure["detail"]
        assert f"the {failure['motion']} of the {failure['of']} failed: {failure['detail']}" in text


# ----------------------------------------------------------------------------------------------- margins --
class _Slab:
    """A region 0.08 m deep along x about x = 0 (only `contains` is asked of a region here)."""

    def contains(self, p) -> bool:
        return abs(float(np.asarray(p)[0])) <= 0.04 + 1e-9


def test_a_stroke_that_falls_short_still_ends_well_inside_its_region():
    """A push toward the region's centre may end short of it where the arm reaches no further, but never with
    the body at the region's edge: it keeps strokeplan.INSIDE within, so that a few mm of slip or lag do not
    leave it outside (before, an end 0.04 m short of a 0.08 m region's centre was allowed: its very edge)."""
    from affpddl.semattach.motions import ENGAGE_GAP
    from affpddl.semattach.strokeplan import INSIDE, OVERSHOOT, stroke_ends

    d, start, goal = np.array([1.0, 0.0, 0.0]), np.array([-0.2, 0.0, 0.0]), np.zeros(3)
    ends = stroke_ends(np.eye(4), d, start, goal, _Slab())
    arrived = [float(e[0, 3]) - ENGAGE_GAP + float(start[0]) for e in ends]  # where the body's centre ends
    assert abs(arrived[0] - OVERSHOOT) < 1e-9  # first: a little beyond the centre
    assert len(arrived) >= 2 and all(_Slab().contains(np.array([a - INSIDE, 0.0, 0.0])) for a in arrived)


def test_a_long_stick_on_a_stand_pushes_through_the_slot_from_a_perturbed_start(tmp_path):
    """The 0.65 m stick lying on a stand, its start and the can's perturbed (5 mm, 3 degrees): it plans, and in
    physics the can ends in its region (before, the stick tipped off its stand as the run started and the
    plan was for a tool no longer where it lay)."""
    from click.testing import CliRunner

    from affpddl.cli import main

    problem = cell_problem(tmp_path, "push-0.stick-1.stand.s0", placement="stand", k=1)
    result = CliRunner().invoke(main, ["simulate", str(DOMAIN), str(problem)])
    assert result.exit_code == 0, result.output
    assert "success" in result.output.splitlines()[-1]
