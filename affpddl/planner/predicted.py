"""What the planner predicted each condition leaf of a plan's tree answers, as the C++ example's stub world reads it.

`world_script(plan)` replays the planner's own run of the tree (affpddl.planner.expansion) and writes, for each
condition leaf and each number k of finished actions at which that run asked it, one line
`k ID port=value ... -> 0|1`: the world the stub leaves of examples/btcpp/ answer from (tests/test_btcpp_example.py).
"""

from __future__ import annotations


def world_script(plan) -> str:
    """For each condition leaf of the plan's tree (ID and name ports, sampled poses by their declared names)
    and each number k of finished actions at which the planner's own run of the tree asked it: `k ID
    port=value ... -> 0|1`, its answer then (affpddl.planner.expansion's predicted state)."""
    from affpddl.bt import model as bt
    from affpddl.planner.expansion import Cond, Expander, PPA

    result = plan.result
    expander = Expander(plan.task.domain, plan.task.problem, plan.backend)
    _, _, evaluations, _ = expander.run(result.search_tree)
    conds: dict[int, Cond] = {}
    stack = list(result.search_tree.children)
    while stack:
        node = stack.pop()
        if isinstance(node, Cond):
            conds[node.uid] = node
        elif isinstance(node, PPA):
            stack.extend(node.post)
            stack.extend(node.pre)
            stack.extend(node.alternatives)
    names = plan.geometry.names if plan.geometry is not None else {}
    condition_ids, _ = bt.leaf_ids([p.name for p in plan.task.domain.predicates.values()],
                                   [a.name for a in plan.task.domain.actions])
    lines: dict[tuple[int, str], bool] = {}
    for uid, value, k in evaluations:
        cond = conds[uid]
        pred = plan.task.domain.predicate(cond.atom.predicate)
        ports = sorted(zip(bt.port_names([p.name for p in pred.params]), cond.atom.args))
        key = " ".join([condition_ids[pred.name]] + [f"{p}={names.get(v, v)}" for p, v in ports])
        lines.setdefault((k, key), value != cond.negated)  # the leaf's own answer (an Inverter above it negates)
    return "".join(f"{k} {key} -> {int(v)}\n" for (k, key), v in sorted(lines.items()))
