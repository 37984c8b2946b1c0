"""Planning a loaded task: ground it, regress from the goal, check the plan forward.

`plan_task` is what `affpddl plan` calls.  The answer is a `PlanResult`
holding the regression steps in execution order (each with the literals it
achieves and the subgoals before and after it), from which the tree is built;
or a reason why no plan exists; a limit raises `SearchLimit`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from affpddl.model import model as m
from affpddl.planner.ground import ground
from affpddl.planner.limits import Deadline
from affpddl.planner.regression import Regression, RegressionResult, SearchLimit, SearchStats, Step
from affpddl.planner.task import GroundTask, atom_of, is_negative

__all__ = ["PlanResult", "SearchLimit", "plan_task", "simulate_steps"]


@dataclass
class PlanResult:
    task: GroundTask
    steps: list[Step] | None  # None: no plan exists
    stats: SearchStats
    reason: str = ""
    initial_subgoal: frozenset[int] = field(default_factory=frozenset)

    @property
    def found(self) -> bool:
        return self.steps is not None

    @property
    def actions(self) -> list[tuple[str, tuple[str, ...]]]:
        return [(s.action.schema, s.action.args) for s in self.steps or ()]

    @property
    def cost(self) -> float:
        return sum(s.action.cost for s in self.steps or ())


def plan_task(domain: m.Domain, problem: m.Problem, *, timeout: float | None = None,
              max_expansions: int | None = None, deadline: Deadline | None = None) -> PlanResult:
    """Plan; `timeout` (seconds) counts from here, or `deadline` (a `Deadline` made earlier, to count
    the reading of the files too), and covers grounding, the precomputation of the guidance and the
    search: when it is reached, or `max_expansions`, `SearchLimit` is raised."""
    if deadline is None:
        deadline = Deadline(timeout)
    task = ground(domain, problem, deadline=deadline)
    if not task.goals:
        return PlanResult(task, None, SearchStats(), reason=_false_goal_reason(problem, task))
    search = Regression(task, deadline=deadline)
    unreachable = _unreachable_goals(task, search)
    if unreachable:
        return PlanResult(task, None, SearchStats(), reason=unreachable)
    result: RegressionResult = search.search(task.goals, max_expansions=max_expansions, deadline=deadline)
    if result.plan is None:
        return PlanResult(task, None, result.stats, reason=result.reason)
    simulate_steps(task, result.plan)
    return PlanResult(task, result.plan, result.stats, initial_subgoal=result.initial_subgoal)


def _false_goal_reason(problem: m.Problem, task: GroundTask) -> str:
    """Why the goal is false whatever the actions do: the ground atoms it needs
    that the initial state does not give and no reachable action adds."""
    init = set(problem.init)
    missing: list[str] = []

    def visit(c: m.Condition, positive: bool) -> None:
        if isinstance(c, m.Atom):
            if positive and c not in init and c not in task.atom_index and not any(x.startswith("?") for x in c.args):
                missing.append(str(c))
        elif isinstance(c, m.Not):
            visit(c.part, not positive)
        elif isinstance(c, (m.And, m.Or)):
            for part in c.parts:
                visit(part, positive)

    visit(problem.goal, True)
    if missing:
        return (f"no action sequence can make {', '.join(missing)} true, even ignoring what actions delete "
                f"(the initial state does not give it and no reachable action adds it)")
    return "the goal is false in every state: it contradicts facts that no action changes"


def _unreachable_goals(task: GroundTask, search: Regression) -> str:
    """Why no disjunct of the goal can be reached even ignoring deletes, or ''."""
    reasons = []
    for goal in task.goals:
        bad = sorted(task.literal_text(l) for l in goal if search.costs[l] == float("inf"))
        if not bad:
            return ""
        reasons.append(", ".join(bad))
    if not reasons:
        return ""
    what = "; or ".join(reasons)
    return f"no action sequence can make {what} true, even ignoring what actions delete"


def simulate_steps(task: GroundTask, steps: list[Step]) -> frozenset[int]:
    """Apply the plan to the initial state; an AssertionError means a bug in the search."""
    state = set(task.init)

    def holds(lit: int) -> bool:
        return (atom_of(lit) in state) != is_negative(lit)

    for step in steps:
        action = step.action
        assert all(holds(l) for l in action.precondition), f"{action.name} is not applicable"
        fired = [e for e in action.effects if all(holds(c) for c in e.condition)]
        for e in fired:
            if is_negative(e.literal):
                state.discard(atom_of(e.literal))
        for e in fired:
            if not is_negative(e.literal):
                state.add(atom_of(e.literal))
        assert all(holds(l) for l in step.after), f"after {action.name} the subgoal does not hold"
    assert any(all(holds(l) for l in goal) for goal in task.goals), "the plan does not reach the goal"
    return frozenset(state)
