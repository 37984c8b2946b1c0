"""What `affpddl plan` writes: the tree as BT.CPP XML, an IPC plan, or JSON.

Every format is byte-stable: the same input gives the same bytes (no times, no
addresses, stable order).
"""

from __future__ import annotations

import json

from affpddl.bt.xml import to_xml
from affpddl.model import model as m
from affpddl.planner.chain import chain_order
from affpddl.planner.plan import PlanResult
from affpddl.planner.tree import build_tree


def _num(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else repr(x)


def render_plan(domain: m.Domain, problem: m.Problem, result: PlanResult, fmt: str) -> str:
    task = result.task
    goal = frozenset(result.steps[-1].after) if result.steps else next(
        (frozenset(g) for g in task.goals), frozenset()
    )
    if fmt == "bt":
        return to_xml(build_tree(domain, task, result.steps, goal).tree)
    # the order the tree's ticks run the actions in (affpddl.planner.chain: the same as ticking the tree
    # with affpddl.bt.tick, in time linear in the plan's length)
    status, executed = chain_order(result.steps, goal, task.init)
    if status != "SUCCESS":  # the construction guarantees success: this is a bug
        raise AssertionError(f"the tree ticks to {status} against the model")
    cost = sum(a.cost for a in executed)
    if fmt == "plan":
        lines = [a.name for a in executed]
        kind = "general cost" if task.has_costs else "unit cost"
        lines.append(f"; cost = {_num(cost)} ({kind})")
        return "\n".join(lines) + "\n"
    data = {
        "domain": domain.name,
        "problem": problem.name,
        "plan": [{"action": a.schema, "args": list(a.args)} for a in executed],
        "cost": cost,
        "length": len(executed),
        "search": {
            "expanded": result.stats.expanded,
            "generated": result.stats.generated,
            "pruned_mutex": result.stats.pruned_mutex,
        },
        "regression": [
            {
                "action": step.action.name,
                "achieves": sorted(task.literal_text(l) for l in step.achieved),
                "subgoal_before": sorted(task.literal_text(l) for l in step.before),
            }
            for step in result.steps
        ],
    }
    return json.dumps(data, indent=2) + "\n"
