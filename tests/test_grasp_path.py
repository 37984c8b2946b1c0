"""The path to a grasp is one checked motion of planner and executor (issue 13, item 1): Augment keeps a grasp only
when the joint-space path from the hub (motions.hub, where the arm rests) to its pre-grasp configuration exists in
the robot model the executor plans in (with its clearance), and the executor runs that path, waypoint for waypoint.

The cells are the bundled grid's (bench/grids/tooluse.toml): a stick and a spatula lying on a stand, taken from
the side, whose pre-grasp configuration used to put the wrist within the model's 8 mm clearance of the stand
(the IK solver checks contact only): the executor's RRT then refused its goal, and augment failed with "no
collision-free path for the arm"."""

from __future__ import annotations

import dataclasses
import inspect
from pathlib import Path

import numpy as np
import pytest

import affpddl
from affpddl.evaluate.grid import load_grid
from affpddl.model.state import State
from affpddl.semattach.graspplan import PRE_GRASP_PATH, check_path
from affpddl.semattach.kinematics import pose_matrix
from affpddl.semattach.motions import frame_along, hub
from affpddl.semattach.strokeplan import MotionFailure

ROOT = Path(__file__).resolve().parents[1]
GRID = ROOT / "bench" / "grids" / "tooluse.toml"
DOMAIN = ROOT / "domains" / "tooluse.pddl"


def grid_problem(tmp_path: Path, cell_id: str) -> Path:
    cell = next(c for c in load_grid(GRID).cells() if c.id == cell_id)
    path = tmp_path / f"{cell_id}.pddl"
    path.write_text(cell.problem(0), encoding="utf-8")
    return path


def _tool(plan) -> str:
    return next(args[1] for name, args in plan.result.plan if name == "augment")


@pytest.mark.parametrize("cell_id", ["push-0.spatula-1.stand.s0", "push-0.stick-1.stand.s0"])
def test_a_tool_on_a_stand_taken_from_the_side_runs_the_checked_path(tmp_path, cell_id, monkeypatch):
    """Every candidate grasp's pre-grasp configuration is free in the executor's collision model (its
    clearance counted, the tool out of the way); the kept grasp has a checked path from the hub; the executor
    runs exactly a path Augment's check computed (none of its own), from the hub, and the push then succeeds in
    physics."""
    import affpddl.semattach.reach as reach
    from affpddl.sim.execute import Executor
    from affpddl.sim.world import SimWorld

    computed = []  # (every path graspplan.check_path computed, whether Augment's grasp check asked for it)

    def spy(*args, **kwargs):
        out = check_path(*args, **kwargs)
        computed.append((out, any(f.function == "_grasp_runs" for f in inspect.stack()[1:6])))
        return out

    monkeypatch.setattr(reach, "check_path", spy)

    problem = grid_problem(tmp_path, cell_id)
    task = affpddl.load(DOMAIN, problem)
    plan = affpddl.plan(task)
    assert plan.result.found, plan.result.reason
    backend = plan.backend.builtin
    tool = _tool(plan)
    state = State(frozenset(task.problem.init))
    held = backend.tool_in_hand(tool, state)
    for candidates in held.candidates.values():
        for g in candidates:
            backend.hold(None, None)
            backend.place(state, ignore=(tool,))
            assert not backend.robot.in_collision(g.q_pre), backend.robot.colliding_pairs(g.q_pre)
    grasp = next(iter(held.grasps.values()))
    checked = backend.grasp_path(tool, grasp, state)
    assert checked is not None and np.allclose(checked.start, backend.hub())
    with SimWorld.from_scene(task.problem.scene, problem.parent) as sim:
        executor = Executor(task.domain, task.problem, backend, sim)
        result = executor.execute(first=plan.result)  # as `affpddl simulate` runs it
    ran = [angles for kind, angles in executor.ran if kind == PRE_GRASP_PATH]
    assert ran, "the executor ran no checked path to the grasp"
    # the tool settles in physics (the scene has it a hair above its support), and Augment judges it again where
    # it lies then: the first path run (from the hub, where the arm starts) is one Augment's check computed
    assert computed and all(by_augment for _, by_augment in computed), "a path was planned outside Augment's check"
    assert any(not isinstance(m, MotionFailure) and len(m.path) == len(ran[0]) and np.allclose(
        np.asarray([backend.robot.to_angles(q) for q in m.path]), np.asarray(ran[0]), atol=1e-9)
        for m, _ in computed), "the executed path is not one the planner's check computed"
    assert np.allclose(ran[0][0], backend.robot.to_angles(backend.hub()), atol=1e-9)
    assert result.success, result.reason



@dataclasses.dataclass(frozen=True)
class _Grasp:
    q_pre: np.ndarray | None


def test_a_pre_grasp_in_collision_is_refused_naming_the_motion_and_what_it_meets(fetch):
    """check_path plans from the hub with the executor's limits: a free pre-grasp configuration has a path
    ending there; one in collision (a block where the gripper would be) is refused with the pair it meets."""
    start = hub(fetch)
    assert start is not None
    res = fetch.ik(frame_along(np.array((0.7, 0.0, 0.95)), (0.0, 0.0, -1.0)), collision_free=True)
    assert res.success
    motion = check_path(fetch, start, _Grasp(res.q), "grasp of stick")
    assert not isinstance(motion, MotionFailure)
    assert np.allclose(motion.start, start) and np.allclose(motion.goal, res.q)
    again = check_path(fetch, start, _Grasp(res.q), "grasp of stick")  # seeded: the same path each time
    assert len(again.path) == len(motion.path) and all(np.allclose(a, b) for a, b in zip(again.path, motion.path))
    fetch.add_box("block", (0.12, 0.12, 0.12), pose_matrix((0.7, 0.0, 0.95)))  # where the gripper is at q
    failure = check_path(fetch, start, _Grasp(res.q), "grasp of stick")
    assert isinstance(failure, MotionFailure) and failure.motion == PRE_GRASP_PATH
    assert "block" in failure.detail
    assert str(failure).startswith("the path to the pre-grasp of the grasp of stick failed: the pre-grasp "
                                   "configuration collides")


def test_augment_refuses_a_grasp_with_no_path_and_says_so(tmp_path):
    """A grasp whose pre-grasp configuration collides has no path: `grasp_path` refuses it, the failure names
    the motion and the colliding pair, and explain's motion records carry it."""
    problem = grid_problem(tmp_path, "push-0.spatula-1.stand.s0")
    task = affpddl.load(DOMAIN, problem)
    plan = affpddl.plan(task)
    backend = plan.backend.builtin
    tool = _tool(plan)
    state = State(frozenset(task.problem.init))
    grasp = next(iter(backend.tool_in_hand(tool, state).grasps.values()))
    backend.hold(None, None)
    backend.place(state, ignore=(tool,))
    # a pre-grasp configuration with the fingers, pointing down, into the tool's support: not one to move to
    poses = backend.poses(state)
    support = backend.world.support(tool, poses[tool], poses)
    assert support is not None
    inside = np.array(backend.world.solids[support].pose[:3, 3], dtype=float)  # its middle (the tool overhangs it)
    inside[2] = backend.world.lowest_z(tool, poses[tool])  # gripper_link on its top: the fingertips 31 mm in
    res = backend.robot.ik(frame_along(inside, (0.0, 0.0, -1.0)), starts=10)
    assert res.success
    blocked = dataclasses.replace(grasp, q_pre=res.q)
    assert backend.robot.in_collision(res.q)
    assert backend.grasp_path(tool, blocked, state) is None
    failure = backend.grasp_failure(tool, blocked)
    assert failure is not None and failure.motion == PRE_GRASP_PATH and "collides" in failure.detail
    assert support in failure.detail  # the pair it meets, by name
    assert any(r["motion"] == PRE_GRASP_PATH and r["of"] == f"grasp of {tool}" for r in backend.motion_failures)
