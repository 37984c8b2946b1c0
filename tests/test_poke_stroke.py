"""A poke is run as a stroke, so the planner checks that stroke (issue 13: the bundled grid re-planned a can a
pull had tipped over to `poke` three times, and each poke found no collision-free stroke).  The thesis's poke asks
for reach to the body and a straight line, not for reach to the target; the executor still pushes the body all the
way (bt.contract.motion_of), so its straightLineExists, asked for a poke, holds only when that push is feasible."""

from __future__ import annotations

from pathlib import Path

from affpddl.api import load
from affpddl.model.state import CONTEXT, State
from affpddl.planner.expansion import Expander
from affpddl.semattach.interface import backend_for

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = ROOT / "domains" / "tooluse.pddl"

# a can lying on its side (it rolls) on a long table, within the bare hand's reach; the region along a free
# straight line from it, 1.6 m out: beyond any stroke of the arm
SCENE = """(define (problem poke-far)
  (:domain tool-use)
  (:objects fetch - robot can - physobj far - pose)
  (:init (robotHandEmpty fetch))
  (:goal (objectAtPose can far))
  (:scene
    (robot fetch :model fetch :base (0 0 0) :joints ((torso_lift_joint 0.2)))
    (obstacle table :shape (box 1.6 1.2 0.75) :pose (1.2 0 0.375))
    (body can :shape (cylinder 0.033 0.122) :pose (0.75 0 0.784 1.5708 0 0) :mass 0.3
          :properties ((rigidity true)))
    (region far :shape (box 0.12 0.12 0.12) :pose ({x} 0 0.784))))
"""


def _setup(tmp_path, x: float):
    problem = tmp_path / "poke.pddl"
    problem.write_text(SCENE.format(x=x))
    task = load(DOMAIN, problem)
    backend = backend_for(task.domain, task.problem, DOMAIN, problem, False)
    expander = Expander(task.domain, task.problem, backend)
    return task, backend.builtin, expander


def _in_context(expander, state: State, action: str) -> State:
    return expander.context(state, next(a for a in expander.domain.actions if a.name == action))


def test_a_poke_beyond_every_stroke_has_no_straight_line_though_the_line_is_free(tmp_path):
    task, backend, expander = _setup(tmp_path, 1.85)
    state = State(frozenset(task.problem.init))
    assert backend.is_rollable("can", state) and backend.line_free("can", "far", state)
    assert not backend.straight_line_exists("can", "far", _in_context(expander, state, "poke"))
    assert backend.motion_failures or backend.pose_solution("far", "fetch", state, "push") is None
    # asked for a push (which asks for reach to the target itself) or by the tree, it is the line alone
    assert backend.straight_line_exists("can", "far", _in_context(expander, state, "push"))
    assert backend.straight_line_exists("can", "far", state)


def test_a_poke_within_reach_keeps_its_straight_line(tmp_path):
    task, backend, expander = _setup(tmp_path, 0.95)
    state = State(frozenset(task.problem.init))
    assert backend.straight_line_exists("can", "far", _in_context(expander, state, "poke"))
    assert any(m.body == "can" and m.target == "far" for m in backend.checked_strokes)
