"""The thesis scenarios (problems/): golden trees, the decisions they must show, BT.CPP loading, simulation.

Each golden file in tests/golden/scenarios/ is what `affpddl plan domains/tooluse.pddl problems/NAME.pddl`
writes; a change to one needs a commit message saying what changed in the decisions and why it is right.
Planning a scenario takes seconds (the geometry is real), so each is planned once per test process.
"""

from __future__ import annotations

import functools
from pathlib import Path

import behaviortreepy as btpy
import numpy as np
import pytest
from click.testing import CliRunner

from affpddl.bt.btcpp import executable_xml
from affpddl.bt.xml import nodes_model, to_xml
from affpddl.cli import main
from affpddl.frontend import load
from affpddl.planner.expansion import Expander
from affpddl.semattach.interface import backend_for

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = ROOT / "domains" / "tooluse.pddl"
GOLDEN = ROOT / "tests" / "golden" / "scenarios"

# scenario -> (the tool the plan must pick up, the motion it must make with it)
PLANNED = {
    "push-screwdriver": ("screwdriver", "push"),
    "pull-skillet": ("skillet", "pull"),
    "pull-umbrella": ("umbrella", "pull"),
}


@functools.lru_cache(maxsize=None)
def planned(name: str):
    problem = ROOT / "problems" / f"{name}.pddl"
    task = load(DOMAIN, problem)
    backend = backend_for(task.domain, task.problem, DOMAIN, problem, False)
    result = Expander(task.domain, task.problem, backend).solve()
    return task, backend.builtin, result


@pytest.mark.parametrize("name", sorted(PLANNED))
def test_the_tree_is_the_golden_one(name):
    _, _, result = planned(name)
    assert result.found, result.reason
    assert to_xml(result.tree) == (GOLDEN / f"{name}.xml").read_text()


@pytest.mark.parametrize("name", sorted(PLANNED))
def test_the_plan_augments_with_the_right_tool_and_then_acts(name):
    tool, motion = PLANNED[name]
    _, _, result = planned(name)
    assert result.plan == [("augment", ("fetch", tool)), (motion, ("can", result.plan[1][1][1], "fetch"))]


def test_the_screwdriver_is_held_by_its_shaft_and_pushes_with_its_handle():
    """Non-canonical use (thesis §7.3.1): the only flat end is the handle's; the grasp is on the shaft."""
    _, backend, _ = planned("push-screwdriver")
    held = backend.tool_in_hand("screwdriver", None)
    grasp = held.grasps["push"]
    # the screwdriver's frame: handle over x in [-0.05, 0.05], shaft over [0.05, 0.20]
    assert grasp.use.contact == "flat-end" and grasp.use.point[0] < -0.045
    assert 0.05 < grasp.grasp_point[0] < 0.20


def test_the_other_tools_are_judged_by_their_geometry():
    _, backend, _ = planned("push-screwdriver")
    notes = "\n".join(backend.notes)
    assert "umbrella for push: rejected: no flat end" in notes
    _, backend, _ = planned("pull-skillet")
    notes = "\n".join(backend.notes)
    assert "skillet for pull: accepted" in notes and "hook at -axis" in notes  # the pan, beside the handle


def test_the_umbrella_is_held_part_way_along_not_at_its_end():
    _, backend, _ = planned("pull-umbrella")
    grasp = backend.tool_in_hand("umbrella", None).grasps["pull"]
    assert grasp.hold == "side" and grasp.lever < 0.5  # by the ferrule its crook would be 0.77 m ahead


@pytest.mark.parametrize("name", sorted(PLANNED))
def test_the_tree_loads_in_behaviortree_cpp(name):
    _, _, result = planned(name)
    factory = btpy.BehaviorTreeFactory()
    for kind, node_id, _ports in nodes_model(result.tree):
        if kind == "Condition":
            factory.register_simple_condition(node_id, lambda node: btpy.NodeStatus.SUCCESS)
        else:
            factory.register_simple_action(node_id, lambda node: btpy.NodeStatus.SUCCESS)
    tree = factory.create_tree_from_text(executable_xml(result.tree))
    assert tree.tick_once() == btpy.NodeStatus.SUCCESS


def test_planning_is_deterministic_across_processes_and_backends():
    task, _, first = planned("push-screwdriver")
    problem = ROOT / "problems" / "push-screwdriver.pddl"
    again = Expander(task.domain, task.problem, backend_for(task.domain, task.problem, DOMAIN, problem, False)).solve()
    assert to_xml(again.tree) == to_xml(first.tree)


def test_push_screwdriver_succeeds_in_simulation(tmp_path):
    """The tree run by BT.CPP against PyBullet: the screwdriver is grasped from above by its shaft, threaded
    through the slot, and pushes the can beyond the channel; success is read off the simulated world."""
    gif = tmp_path / "run.gif"
    tree = tmp_path / "tree.xml"
    result = CliRunner().invoke(main, ["simulate", str(DOMAIN), str(ROOT / "problems" / "push-screwdriver.pddl"),
                                       "--tree", str(tree), "--gif", str(gif)])
    assert result.exit_code == 0, result.output
    assert "goal (objectAtPose can beyond): holds" in result.output
    assert "executed: augment, push" in result.output
    assert tree.read_text() == (GOLDEN / "push-screwdriver.xml").read_text()
    assert gif.stat().st_size > 10_000


def test_render_draws_the_prototype_and_the_chosen_tool(tmp_path):
    from PIL import Image

    out, svg = tmp_path / "scene.png", tmp_path / "tree.svg"
    result = CliRunner().invoke(main, ["render", str(DOMAIN), str(ROOT / "problems" / "push-screwdriver.pddl"),
                                       "-o", str(out), "--tree", str(svg), "--size", "400,300"])
    assert result.exit_code == 0, result.output
    image = np.asarray(Image.open(out).convert("RGB"))
    assert image.shape == (300, 400, 3)
    # the contact (red) and grasp (green) markers of the chosen tool are drawn
    assert ((image[:, :, 0] > 200) & (image[:, :, 1] < 60) & (image[:, :, 2] < 60)).sum() > 10
    assert ((image[:, :, 1] > 150) & (image[:, :, 0] < 60) & (image[:, :, 2] < 100)).sum() > 10
    assert svg.read_text().startswith("<svg") or "<svg" in svg.read_text()[:200]


def _execute_with_the_can_moved_to(x: float, y: float, monkeypatch=None):
    """Run push-screwdriver in simulation, moving the can to (x, y) right after Augment."""
    from affpddl.sim.execute import Executor
    from affpddl.sim.world import SimWorld

    task, _, result = planned("push-screwdriver")
    problem = ROOT / "problems" / "push-screwdriver.pddl"
    backend = backend_for(task.domain, task.problem, DOMAIN, problem, False).builtin
    starts = []
    if monkeypatch is not None:  # record the state every re-expansion starts from
        original = Expander.__init__

        def init(self, *a, **k):
            starts.append(k.get("initial"))
            original(self, *a, **k)

        monkeypatch.setattr(Expander, "__init__", init)

    def disturb(sim, executed):
        if executed == 1:
            T = sim.body_pose("can").copy()
            T[0, 3], T[1, 3] = x, y
            sim.set_body_pose("can", T)
            sim.settle(0.3)

    with SimWorld.from_scene(task.problem.scene, problem.parent) as sim:
        outcome = Executor(task.domain, task.problem, backend, sim, disturb=disturb).execute(replans=1, first=result)
        return outcome, [s for s in starts if s is not None], sim.body_pose("can")


def test_the_tree_reacts_to_the_can_moved_mid_run():
    """Moved back along the channel after the grasp: every condition is re-read on the simulated world at the
    next tick, and the push starts from where the can now is."""
    outcome, _, can = _execute_with_the_can_moved_to(0.82, 0.0)
    assert outcome.success and outcome.runs[0].executed == ["augment", "push"]
    assert 0.92 <= can[0, 3] <= 1.00


def test_a_failing_tree_is_re_expanded_from_the_observed_state(monkeypatch):
    """Moved out of the channel to the robot's side of the barrier: the straight line through the slot is
    gone, the tree fails, and the task is planned again from the observed state — the screwdriver in the
    hand, the can where the simulator has it (the plan found there, if any, is run as a new tree)."""
    outcome, starts, _ = _execute_with_the_can_moved_to(0.62, 0.14, monkeypatch)
    assert outcome.runs[0].status == "FAILURE"
    assert starts, "no re-expansion from an observed state"
    observed = starts[0]
    assert observed.value("fetch", "eeconfig") == "screwdriver" and observed.value("screwdriver", "boundedness") == "true"
    assert observed.value("can", "pose") is None  # the can's pose is the simulator's, not a symbolic one
    assert outcome.reason.startswith("re-planning found no plan") or len(outcome.runs) == 2
