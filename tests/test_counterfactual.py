"""A tool the planner rejects would indeed have failed: physics agrees with the geometric predicates.

The scene is problems/push-screwdriver.pddl with one screwdriver, lying where the bundled one lies (on the
book, the shaft toward the robot), and no skillet or umbrella; the book stays (it is judged and rejected: no
reachable grasp where it lies).  The screwdriver's handle is Ø0.07 m (thick: wider than the barrier's 0.05 m
slot) or Ø0.032 m (thin, the bundled one), as driver-a of tests/test_variants.py.

(a) The planner finds no plan with the thick driver: it would hold it (shape judged and accepted, a grasp
    reachable) but no stroke through the slot is collision-free with the handle in the model.
(b) Forced: the same scene planned and executed with the held tool's collisions ignored
    (`backend_for(..., ignore_collisions=True)`, `affpddl simulate --ignore-collisions`: the tool is left out
    of the arm's collision model, the arm's own links still avoid everything, so the bare gripper still cannot
    reach through the barrier and the tool is still needed).  The plan is augment driver-a, push; run in
    PyBullet it fails physically: the handle comes down on the barrier, the arm is stopped short of its goal
    (blocked), the handle's middle never gets beyond the barrier's near face nor its end to the can, and the
    can stays where it was.
(c) The same procedure (the same relaxed planning and execution) with the thin driver in the same place puts
    the can beyond the channel: the handle's diameter is the cause, not the procedure.

Physics is checked by its outcome only, on the scene as written and on two perturbed starts (every body
moved by up to 1 mm and turned by up to 1°: tests/perturbation.py): which board edge a jammed handle rests on,
or how far the arm got, is a chaotic detail that another CPU changes, and is not asserted.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from affpddl.cli import main
from affpddl.frontend import load
from affpddl.planner.expansion import Expander
from affpddl.semattach.interface import backend_for
from perturbation import SEEDS, perturbed
from test_variants import DOMAIN, PUSH, SCREWDRIVER, _driver, _edit

THICK, THIN = 0.035, 0.016  # handle radii: Ø0.07 m does not pass the 0.05 m slot, Ø0.032 m does
BARRIER = (0.915, 0.925)  # m: the x of the boards' near and far faces
CAN_BACK = 1.05 - 0.033  # m: the x of the can's side toward the barrier
BOARDS = ("board-left", "board-right")
HANDLE_MIDDLE, HANDLE_END = (0.0, 0.0, 0.0, 1.0), (-0.05, 0.0, 0.0, 1.0)  # in driver-a's frame


def _scene(folder: Path, radius: float) -> str:
    """The bundled push scene with driver-a (handle `radius`) in the screwdriver's place, no skillet or umbrella."""
    text = PUSH.read_text()
    others = text[text.index("    ; a 10-inch skillet"):text.index("    (region beyond")]
    path = folder / f"driver-{radius:.3f}.pddl"
    path.write_text(_edit(text, [(SCREWDRIVER, _driver("driver-a", handle_radius=radius, at=(0.60, -0.50, 3.1416))),
                                 ("can screwdriver book skillet umbrella", "can driver-a book"),
                                 (others, "")]))
    return str(path)


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    folder = tmp_path_factory.mktemp("counterfactual")
    return {THICK: _scene(folder, THICK), THIN: _scene(folder, THIN)}


def _plan(path: str, ignore_collisions: bool, seed: int = 0):
    task = perturbed(load(DOMAIN, path), seed)
    backend = backend_for(task.domain, task.problem, DOMAIN, path, False, ignore_collisions=ignore_collisions).builtin
    return task, backend, Expander(task.domain, task.problem, backend).solve()


@functools.lru_cache(maxsize=None)
def _forced(path: str, seed: int):
    """Plan with the held tool's collisions ignored and run the tree in PyBullet from the start perturbed by
    `seed`: (plan, outcome, whether the tool touched the barrier, the largest x its handle's middle and its
    handle's end reached, the can's displacement in xy)."""
    from affpddl.sim.execute import Executor
    from affpddl.sim.world import SimWorld

    task, backend, result = _plan(path, True, seed)
    assert result.found, result.reason
    seen = {"touched": False, "middle": -np.inf, "end": -np.inf}
    with SimWorld.from_scene(task.problem.scene, Path(path).parent) as sim:
        can0 = sim.body_pose("can")[:2, 3].copy()

        def watch(s):
            T = s.body_pose("driver-a")
            seen["middle"] = max(seen["middle"], float((T @ HANDLE_MIDDLE)[0]))
            seen["end"] = max(seen["end"], float((T @ HANDLE_END)[0]))
            seen["touched"] = seen["touched"] or any(s.contacts("driver-a", board) for board in BOARDS)
        sim.add_step_hook(watch)
        outcome = Executor(task.domain, task.problem, backend, sim).execute(replans=0, first=result)
        sim.remove_step_hook(watch)
        moved = sim.body_pose("can")[:2, 3] - can0
    return result.plan, outcome, seen, moved


def test_the_planner_rejects_the_thick_driver_though_it_could_hold_it(scenes):
    """No plan: the thick driver is accepted by its shape and can be grasped where it lies, but no stroke with
    it in the hand passes the slot; nothing else on the table serves (the book has no reachable grasp)."""
    _, backend, result = _plan(scenes[THICK], False)
    assert not result.found
    notes = "\n".join(backend.notes)
    assert "driver-a for push: accepted" in notes, notes
    assert "driver-a for push: grasp at" in notes, notes
    assert "book for push: no use has a reachable grasp where it lies" in notes, notes


@pytest.mark.parametrize("seed", SEEDS)
def test_forced_with_the_tools_collisions_ignored_the_thick_handle_jams_in_the_slot(scenes, seed):
    """Ignoring the held tool's collisions the planner takes the thick driver; in simulation its handle comes
    down on the barrier and does not pass the slot: physics, not a check of the executor, stops the arm
    short of its goal, and the can stays where it was."""
    plan, outcome, seen, moved = _forced(scenes[THICK], seed)
    assert plan == [("augment", ("fetch", "driver-a")), ("push", ("can", "beyond", "fetch"))]
    assert not outcome.success
    assert outcome.goals == [("(objectAtPose can beyond)", False)]
    (run,) = outcome.runs
    assert run.executed == ["augment"]  # the grasp was taken; the push was attempted and stopped
    assert run.failure.startswith("push could not be carried out (the arm stopped"), run.failure
    assert "(blocked)" in run.failure, run.failure  # the arm did not get there, not "no collision-free ..."
    assert seen["touched"], "the handle never touched the barrier"
    assert seen["middle"] < BARRIER[1], seen  # the handle did not pass the slot
    assert seen["end"] < CAN_BACK, seen  # nor did its end reach the can
    assert np.linalg.norm(moved) < 0.005, moved  # the can never moved


@pytest.mark.parametrize("seed", SEEDS)
def test_the_same_forced_procedure_with_the_thin_driver_succeeds(scenes, seed):
    """The control: the same relaxed planning and execution, the same place, a handle Ø0.032 m: the handle
    goes through the slot and the can is pushed beyond the channel."""
    plan, outcome, seen, moved = _forced(scenes[THIN], seed)
    assert plan == [("augment", ("fetch", "driver-a")), ("push", ("can", "beyond", "fetch"))]
    assert outcome.success, outcome.reason
    assert outcome.goals == [("(objectAtPose can beyond)", True)]
    assert seen["middle"] > BARRIER[1] + 0.05, seen  # the handle passed the slot
    assert moved[0] > 0.05, moved  # pushed along the channel, beyond it


def test_simulate_ignore_collisions_is_the_same_diagnostic_from_the_command_line(scenes):
    """`affpddl simulate --ignore-collisions` on the thick scene: a plan, run, and the push blocked (exit 1);
    without the flag there is no plan at all."""
    forced = CliRunner().invoke(main, ["simulate", str(DOMAIN), scenes[THICK], "--ignore-collisions",
                                       "--replans", "0"])
    assert forced.exit_code == 1, forced.output
    assert "tree: failure; executed: augment; push could not be carried out (the arm stopped" in forced.output
    assert "goal (objectAtPose can beyond): does not hold" in forced.output
    plain = CliRunner().invoke(main, ["simulate", str(DOMAIN), scenes[THICK]])
    assert plain.exit_code == 1 and "no plan exists" in plain.output, plain.output
