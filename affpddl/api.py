"""The Python API: load a task, plan it, simulate or explain it.  The command line is a thin layer over it.

    import affpddl
    task = affpddl.load("domains/tooluse.pddl", "problems/push-screwdriver.pddl")
    plan = affpddl.plan(task)
    plan.steps          # [Step('augment', ('fetch', 'screwdriver')), Step('push', ('can', 'beyond', 'fetch'))]
    plan.xml()          # the BehaviorTree.CPP v4 XML, ports with the geometry's numbers
    plan.geometry       # the numbers (affpddl.planner.ports.Geometry): per action its poses, per pose name its pose
    plan.stats          # times (parse, geometry, search: seconds), expansions

A bad input raises `affpddl.diagnostics.DiagnosticError` (its `diagnostics` print as FILE:LINE:COL: error:);
no plan raises `NoPlan` (with the reason), a limit `affpddl.planner.regression.SearchLimit`.

A domain whose predicates are bound to attachments is planned by Algorithm 2 (affpddl.planner.expansion);
a plain-PDDL domain by regression (affpddl.planner.regression).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from affpddl.bt import contract
from affpddl.bt import model as bt
from affpddl.bt.xml import to_xml
from affpddl.model import model as m


class NoPlan(Exception):
    """The search ended without a plan; `reason` says why, `result` holds the search's own result."""

    def __init__(self, reason: str, result=None) -> None:
        super().__init__(reason)
        self.reason = reason
        self.result = result


@dataclass(frozen=True)
class Task:
    """A checked domain and problem, with the files they came from (meshes and code are found beside them)."""

    domain: m.Domain
    problem: m.Problem
    diagnostics: tuple  # warnings
    domain_file: Path
    problem_file: Path
    parse_seconds: float


@dataclass(frozen=True)
class Step:
    action: str
    args: tuple[str, ...]

    def __str__(self) -> str:
        return f"({' '.join((self.action, *self.args))})"


@dataclass
class Plan:
    """A plan: `tree` (the BT model, ports included), `steps` (the actions in the order the tree runs them,
    sampled poses under their declared names), `geometry` (the numbers in the ports; None for a plain-PDDL
    domain), `stats` (times in seconds, expansions)."""

    task: Task
    tree: bt.Tree
    steps: list[Step]
    geometry: object | None
    stats: dict
    result: object = field(repr=False, default=None)  # the planner's own result (ExpansionResult, PlanResult)
    backend: object = field(repr=False, default=None)
    cost: float = 0.0

    @property
    def found(self) -> bool:  # a Plan is a plan found (no plan raises NoPlan)
        return True

    def xml(self) -> str:
        """The tree as BehaviorTree.CPP v4 XML, its TreeNodesModel typed and described (docs/nodes.md)."""
        return to_xml(self.tree, contract.node_specs(self.task.domain))

    def ipc(self) -> str:
        """The steps as an IPC plan; declared sampled poses as `;` comments after it (pose_1 - pose: numbers)."""
        lines = [str(s) for s in self.steps]
        kind = "general cost" if getattr(getattr(self.result, "task", None), "has_costs", False) else "unit cost"
        lines.append(f"; cost = {_num(self.cost)} ({kind})")
        return "\n".join(lines) + "\n"

    def objects(self) -> str:
        """The declared sampled poses as a PDDL (:objects ...) section, each pose's numbers in a comment;
        empty when the plan names none.  Added to the problem's objects, the plan validates."""
        if self.geometry is None or not self.geometry.names:
            return ""
        from affpddl.planner.ports import pose_text

        kind = _pose_type(self.task.domain)
        lines = ["(:objects"]
        for name in self.geometry.names.values():
            lines.append(f"  {name} - {kind}  ; {contract.FRAME} {pose_text(self.geometry.poses[name])}")
        return "\n".join(lines + [")"]) + "\n"


def _num(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else repr(x)


def _pose_type(domain: m.Domain) -> str:
    """The type of the parameters the evaluators read as poses (pose in the tool-use domain)."""
    for action in domain.actions:
        for i in contract.region_params(domain, action.params):
            return action.params[i].types[0]
    return "object"


def load(domain: str | Path, problem: str | Path) -> Task:
    """Read and check DOMAIN and PROBLEM; raises DiagnosticError on a fault."""
    from affpddl.frontend import load as read

    start = time.perf_counter()
    task = read(domain, problem)
    return Task(task.domain, task.problem, task.diagnostics, Path(domain), Path(problem),
                time.perf_counter() - start)


def search(task: Task, *, timeout: float | None = None, max_expansions: int | None = None,
           allow_code: bool = False, ignore_collisions: bool = False, on_backend=None, alternatives: int | None = None,
           physics_check: bool = False):
    """Algorithm 2 on a domain with attachments: (ExpansionResult, expander, backend, stats); no exception
    for no plan (explain wants the trace).  `on_backend(backend)` is called once the geometry is built;
    `alternatives`: at most this many verified actions per condition in the tree (default
    `expansion.DEFAULT_ALTERNATIVES`; 1: no alternatives); `physics_check`: every stroke confirmed in PyBullet
    first (`--physics-check`, affpddl.sim.physcheck)."""
    from affpddl.planner.expansion import DEFAULT_ALTERNATIVES, Expander
    from affpddl.semattach.interface import backend_for
    from affpddl.sim.physcheck import factory

    stats = {"parse_seconds": task.parse_seconds}
    start = time.perf_counter()
    backend = backend_for(task.domain, task.problem, task.domain_file, task.problem_file, allow_code,
                          ignore_collisions=ignore_collisions, physics=factory(physics_check))
    stats["geometry_seconds"] = time.perf_counter() - start
    if on_backend is not None:
        on_backend(backend)
    expander = Expander(task.domain, task.problem, backend, timeout=timeout, max_expansions=max_expansions,
                        alternatives=DEFAULT_ALTERNATIVES if alternatives is None else alternatives)
    start = time.perf_counter()
    result = expander.solve()
    stats["search_seconds"] = time.perf_counter() - start
    stats["expansions"] = result.stats.expanded
    return result, expander, backend, stats


def plan(task: Task, *, timeout: float | None = None, max_expansions: int | None = None, allow_code: bool = False,
         ignore_collisions: bool = False, on_backend=None, alternatives: int | None = None,
         physics_check: bool = False) -> Plan:
    """Plan the task; raises NoPlan when there is none, SearchLimit on a limit.  `on_backend`: see `search`.
    The tools' shape analyses are kept in the analysis cache (affpddl.cache; `affpddl.cache.disable()` turns
    it off for the process)."""
    if task.domain.attachments:
        result, expander, backend, stats = search(task, timeout=timeout, max_expansions=max_expansions,
                                                  allow_code=allow_code, ignore_collisions=ignore_collisions,
                                                  on_backend=on_backend, alternatives=alternatives,
                                                  physics_check=physics_check)
        return finish(task, result, expander, backend, stats)
    return _plan_regression(task, timeout, max_expansions)


def finish(task: Task, result, expander, backend, stats: dict) -> Plan:
    """The Plan of a semantic search's result (`search`, or the command line's own search with its deadline):
    the tree with the geometry's numbers in its ports, the steps named as the ports name them; NoPlan when the
    search found none."""
    if not result.found:
        raise NoPlan(result.reason, result)
    stats = dict(stats)
    builtin = getattr(backend, "builtin", None)
    tree, geometry = result.tree, None
    if builtin is not None:
        from affpddl.planner import ports

        start = time.perf_counter()
        geometry = ports.geometry_of(expander, result, builtin)
        tree = ports.with_ports(result.tree, task.domain, geometry)
        stats["geometry_seconds"] = stats.get("geometry_seconds", 0.0) + time.perf_counter() - start
    names = geometry.names if geometry is not None else {}
    steps = [Step(a, tuple(names.get(x, x) for x in args)) for a, args in result.plan]
    return Plan(task, tree, steps, geometry, stats, result, backend, cost=float(len(steps)))


_plan = plan  # `simulate` has a parameter named plan


def _plan_regression(task: Task, timeout, max_expansions) -> Plan:
    from affpddl.planner.plan import plan_task
    from affpddl.planner.tree import build_tree, tick_order

    start = time.perf_counter()
    result = plan_task(task.domain, task.problem, timeout=timeout, max_expansions=max_expansions)
    seconds = time.perf_counter() - start
    if not result.found:
        raise NoPlan(result.reason, result)
    goal = frozenset(result.steps[-1].after) if result.steps else next(
        (frozenset(g) for g in result.task.goals), frozenset())
    plan_tree = build_tree(task.domain, result.task, result.steps, goal)
    status, executed = tick_order(plan_tree, result.task)
    if status != "SUCCESS":  # the construction guarantees success: this is a bug
        raise AssertionError(f"the tree ticks to {status} against the model")
    stats = {"parse_seconds": task.parse_seconds, "geometry_seconds": 0.0, "search_seconds": seconds,
             "expansions": result.stats.expanded, "generated": result.stats.generated,
             "pruned_mutex": result.stats.pruned_mutex}
    steps = [Step(a.schema, tuple(a.args)) for a in executed]
    return Plan(task, plan_tree.tree, steps, None, stats, result, None, cost=sum(a.cost for a in executed))


def explain(task: Task, *, timeout: float | None = None, max_expansions: int | None = None,
            allow_code: bool = False) -> str:
    """The semantic planner's reasoning, step by step (the text `affpddl explain` prints), whether or not a
    plan was found."""
    from affpddl.planner.explain import explain_text

    result, _, backend, _ = search(task, timeout=timeout, max_expansions=max_expansions, allow_code=allow_code)
    return explain_text(result, getattr(getattr(backend, "builtin", None), "notes", []))


def simulate(task: Task, *, plan: Plan | None = None, gif: str | Path | None = None, replans: int = 2,
             timeout: float | None = None, allow_code: bool = False):
    """Plan (unless `plan` is given), run the tree in BehaviorTree.CPP against a PyBullet world of the scene,
    re-plan from the observed state when it fails; the `affpddl.sim.execute.ExecutionResult` (`.success`,
    `.goals`, `.runs`)."""
    from affpddl.sim.execute import Executor
    from affpddl.sim.gif import GifRecorder
    from affpddl.sim.world import SimWorld

    planned = plan if plan is not None else _plan(task, timeout=timeout, allow_code=allow_code)
    if getattr(planned.backend, "builtin", None) is None:
        raise ValueError("simulate needs a domain bound to the built-in geometric evaluators")
    with SimWorld.from_scene(task.problem.scene, task.problem_file.resolve().parent) as sim:
        executor = Executor(task.domain, task.problem, planned.backend.builtin, sim, timeout=timeout)
        recorder = GifRecorder(sim, str(gif)) if gif else None
        try:
            return executor.execute(replans=replans, first=planned)
        finally:
            if recorder is not None:
                recorder.save()
