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
    PyBullet it fails physically: the handle comes down on the barrier and ends wedged across the slot,
    touching both boards at the slot's inner edges (only a handle wider than the slot touches both at once),
    the arm stopped short of its goal (blocked), the can untouched in the channel.
(c) The same procedure (the same relaxed planning and execution) with the thin driver in the same place puts
    the can beyond the channel: the handle's diameter is the cause, not the procedure.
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
from test_variants import DOMAIN, PUSH, SCREWDRIVER, _driver, _edit

THICK, THIN = 0.035, 0.016  # handle radii: Ø0.07 m does not pass the 0.05 m slot, Ø0.032 m does
SLOT_HALF = 0.025  # m: the slot's inner edges are at y = ±0.025 (board-left, board-right)
BOARDS = ("board-left", "board-right")
CAN_START = np.array([1.05, 0.0])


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


def _plan(path: str, ignore_collisions: bool):
    task = load(DOMAIN, path)
    backend = backend_for(task.domain, task.problem, DOMAIN, path, False, ignore_collisions=ignore_collisions).builtin
    return task, backend, Expander(task.domain, task.problem, backend).solve()


@functools.lru_cache(maxsize=None)
def _forced(path: str):
    """Plan with the held tool's collisions ignored and run the tree in PyBullet, watching the tool's contacts
    with the barrier: (plan, outcome, the tool's board contacts as (time, board, point on the board) in order,
    the simulated time at the end, the can's final xy)."""
    from affpddl.sim.execute import Executor
    from affpddl.sim.world import SimWorld

    task, backend, result = _plan(path, True)
    assert result.found, result.reason
    touches = []
    with SimWorld.from_scene(task.problem.scene, Path(path).parent) as sim:
        def watch(s):
            touches.extend((s.time, board, c.position_b) for board in BOARDS for c in s.contacts("driver-a", board))
        sim.add_step_hook(watch)
        outcome = Executor(task.domain, task.problem, backend, sim).execute(replans=0, first=result)
        sim.remove_step_hook(watch)
        end, can = sim.time, sim.body_pose("can")[:2, 3]
    return result.plan, outcome, touches, end, can


def test_the_planner_rejects_the_thick_driver_though_it_could_hold_it(scenes):
    """No plan: the thick driver is accepted by its shape and can be grasped where it lies, but no stroke with
    it in the hand passes the slot; nothing else on the table serves (the book has no reachable grasp)."""
    _, backend, result = _plan(scenes[THICK], False)
    assert not result.found
    notes = "\n".join(backend.notes)
    assert "driver-a for push: accepted" in notes, notes
    assert "driver-a for push: grasp at" in notes, notes
    assert "book for push: no use has a reachable grasp where it lies" in notes, notes


def test_forced_with_the_tools_collisions_ignored_the_thick_handle_jams_in_the_slot(scenes):
    """Ignoring the held tool's collisions the planner takes the thick driver; in simulation its handle comes
    down on the barrier and is stopped wedged across the slot, on both boards' inner edges: physics, not a
    check of the executor, ends the push, and the can stays where it was."""
    plan, outcome, touches, end, can = _forced(scenes[THICK])
    assert plan == [("augment", ("fetch", "driver-a")), ("push", ("can", "beyond", "fetch"))]
    assert not outcome.success
    assert outcome.goals == [("(objectAtPose can beyond)", False)]
    (run,) = outcome.runs
    assert run.executed == ["augment"]  # the grasp was taken; the push was attempted and stopped
    assert run.failure.startswith("push could not be carried out (the arm stopped"), run.failure
    assert "(blocked)" in run.failure, run.failure  # the arm did not get there, not "no collision-free ..."
    assert touches, "the handle never touched the barrier"
    last = [(board, p) for t, board, p in touches if t > end - 0.5]  # the arm's last half second: stopped
    for board in BOARDS:  # the handle rests on both edges of the slot at once: it is wider than the slot
        at = [p for b, p in last if b == board]
        assert at, f"the handle does not touch {board} where it stopped: {touches[-3:]}"
        assert all(abs(abs(p[1]) - SLOT_HALF) < 0.003 for p in at), at
    assert np.linalg.norm(can - CAN_START) < 0.01, can  # never reached


def test_the_same_forced_procedure_with_the_thin_driver_succeeds(scenes):
    """The control: the same relaxed planning and execution, the same place, a handle Ø0.032 m: the push
    goes through the slot and the can ends beyond the channel."""
    plan, outcome, _, _, can = _forced(scenes[THIN])
    assert plan == [("augment", ("fetch", "driver-a")), ("push", ("can", "beyond", "fetch"))]
    assert outcome.success, outcome.reason
    assert outcome.goals == [("(objectAtPose can beyond)", True)]
    assert can[0] > 1.10, can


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
