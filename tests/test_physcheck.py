"""The physics check (`--physics-check`, affpddl.sim.physcheck): off by default, it confirms a thesis
scenario's stroke without changing its tree, and rejects a stroke that geometry allows but physics defeats, naming
what stopped it in `explain`.

The physics cases assert robust outcomes only: a can of 500 kg cannot be pushed by the arm's efforts at any start
near the scene's (the can moved ±5 mm along the stroke), and the words of the rejection name the can, never a
distance that depends on the contact's detail.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import affpddl
from affpddl.cli import main
from affpddl.evaluate.runner import prepare
from affpddl.semattach.interface import backend_for
from affpddl.sim.physcheck import PhysicsCheck, PhysicsFailure, _miss

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = ROOT / "domains" / "tooluse.pddl"
PROBLEMS = ROOT / "problems"
GOLDEN = ROOT / "tests" / "golden" / "scenarios"
CAN = ":pose (1.05 0 0.811) :mass 0.3"


def _rounded(xml: str) -> str:
    from test_scenarios import rounded

    return rounded(xml)


def _heavy(tmp_path: Path, dx: float = 0.0) -> Path:
    """push-screwdriver with the can 500 kg (moved dx along the stroke): geometry is blind to mass."""
    text = (PROBLEMS / "push-screwdriver.pddl").read_text()
    assert CAN in text
    path = tmp_path / "heavy.pddl"
    path.write_text(text.replace(CAN, f":pose ({1.05 + dx:.3f} 0 0.811) :mass 500"), encoding="utf-8")
    return path


def _search(problem: Path, physics_check: bool):
    task = affpddl.load(DOMAIN, problem)
    result, _, backend, _ = affpddl.api.search(task, physics_check=physics_check)
    return result, backend.builtin


def test_off_by_default():
    task = affpddl.load(DOMAIN, PROBLEMS / "push-screwdriver.pddl")
    backend = backend_for(task.domain, task.problem, DOMAIN, PROBLEMS / "push-screwdriver.pddl", False)
    assert backend.builtin.physics is None
    on = backend_for(task.domain, task.problem, DOMAIN, PROBLEMS / "push-screwdriver.pddl", False, physics=PhysicsCheck)
    assert isinstance(on.builtin.physics, PhysicsCheck)


@pytest.mark.parametrize("name", ["push-screwdriver", "pull-umbrella"])
def test_a_good_stroke_is_confirmed_and_the_tree_is_unchanged(name):
    seen = []
    plan = affpddl.plan(affpddl.load(DOMAIN, PROBLEMS / f"{name}.pddl"), physics_check=True,
                        on_backend=seen.append)
    assert _rounded(plan.xml()) == (GOLDEN / f"{name}.xml").read_text()
    backend = seen[0].builtin
    assert backend.physics.rollouts >= 1  # the stroke was rolled out ...
    assert not [f for f in backend.motion_failures if f["motion"] == "physics"]  # ... and confirmed
    # the kept stroke is the one physics confirmed: asked again, the memo answers (no second rollout)
    motion = backend.checked_strokes[-1]
    state = _state_of(plan, backend)
    n = backend.physics.rollouts
    assert backend.physics.check(backend, motion, state) is None
    assert backend.physics.rollouts == n


def _state_of(plan, backend):
    """The predicted state the last stroke was planned in: the initial state with every action before it applied."""
    from affpddl.model.state import State
    from affpddl.planner.expansion import Act, Expander

    model = Expander(plan.task.domain, plan.task.problem, plan.backend)
    state = State(frozenset(plan.task.problem.init))
    for name, args in plan.result.plan[:-1]:
        action = next(a for a in plan.task.domain.actions if a.name == name)
        state = model.apply(Act(action, args, 0), state)
    return state


@pytest.mark.parametrize("dx", [-0.005, 0.005])
def test_a_stroke_physics_defeats_is_rejected_and_named(tmp_path, dx):
    problem = _heavy(tmp_path, dx)
    off, _ = _search(problem, False)
    assert off.found  # geometry says yes: the stroke is collision-free and in reach
    on, backend = _search(problem, True)
    assert not on.found
    physics = [f for f in backend.motion_failures if f["motion"] == "physics"]
    assert physics and all(f["check"] == "physics" for f in physics)
    assert any(re.search(r"blocked by [^,]*\bcan\b", f["detail"]) for f in physics), physics
    assert any(str(n).startswith("physics: ") and "can" in n for n in backend.notes)


def test_explain_names_the_failed_physics_check(tmp_path):
    problem = _heavy(tmp_path)
    runner = CliRunner()
    out = runner.invoke(main, ["explain", str(DOMAIN), str(problem), "--format", "json", "--physics-check"])
    assert out.exit_code == 1, out.output
    data = json.loads(out.stdout)
    assert any(m["motion"] == "physics" and "can" in m["detail"] for m in data["motions"])
    assert any(n.startswith("physics: ") for n in data["geometry"])
    assert data["physics"]["rollouts"] >= 1
    text = runner.invoke(main, ["explain", str(DOMAIN), str(problem), "--physics-check"])
    assert text.exit_code == 1 and "physics: the stroke was stopped" in text.stdout
    plain = runner.invoke(main, ["plan", str(DOMAIN), str(problem), "--format", "plan"])
    assert plain.exit_code == 0, plain.output  # without the check the stroke is planned


def test_plan_with_and_without_the_check_on_the_command_line():
    runner = CliRunner()
    args = ["plan", str(DOMAIN), str(PROBLEMS / "push-book.pddl")]
    off, on = runner.invoke(main, args), runner.invoke(main, args + ["--physics-check"])
    assert off.exit_code == on.exit_code == 0
    assert _rounded(on.stdout) == _rounded(off.stdout) == (GOLDEN / "push-book.xml").read_text()
    for command in ("plan", "simulate", "explain", "evaluate"):
        assert "--physics-check" in runner.invoke(main, [command, "--help"]).stdout


def test_a_miss_is_told_along_and_across_the_stroke():
    class Stub:
        def target_pose(self, body, target, state):
            T = np.eye(4)
            T[:3, 3] = (1.0, 0.0, 0.8)
            return T

    class Motion:
        body, target, d = "can", "pose-1", np.array([1.0, 0.0, 0.0])

    assert _miss(Stub(), Motion(), None, np.array([0.97, 0.0, 0.8])) == "the can ended 3 cm short of pose-1"
    assert _miss(Stub(), Motion(), None, np.array([1.02, 0.02, 0.8])) == \
        "the can ended 2 cm beyond pose-1, 2 cm aside"
    failure = PhysicsFailure("physics", "push of can to pose-1", "the can ended 3 cm short of pose-1")
    assert str(failure) == "physics: the can ended 3 cm short of pose-1 (push of can to pose-1)"
    assert failure.as_dict()["check"] == "physics"


def test_evaluate_plans_every_cell_with_the_check_when_asked(tmp_path):
    grid = tmp_path / "g.toml"
    grid.write_text(f'[grid]\ndomain = "{DOMAIN.as_posix()}"\n[[family]]\nname = "s"\nkind = "stick"\n'
                    'length = [0.5]\nwidth = 0.02\n[[template]]\nname = "t"\nkind = "pull-channel"\n', encoding="utf-8")
    off = prepare(grid, tmp_path / "off")
    on = prepare(grid, tmp_path / "on", physics_check=True)
    assert off.specs and not any(s.physics_check for s in off.specs)
    assert all(s.physics_check and dict(s.meta)["physics_check"] for s in on.specs)
