"""affpddl.planner.chain: the order a plan's chain of PPAs runs its actions, without ticking the tree, is
exactly what ticking it with affpddl.bt.tick gives (`tree.tick_order`): on plans as the regression finds
them, and on step lists mutated to exercise every branch of the tick (a step repeated, whose work is then
already done and which the tree skips; steps swapped or dropped, whose preconditions then fail; a tick
limit too small)."""

from __future__ import annotations

import random

from affpddl.frontend import load
from affpddl.planner.chain import chain_order
from affpddl.planner.plan import plan_task
from affpddl.planner.tree import build_tree, tick_order
from test_deep_trees import LINE_DOMAIN, line_problem
from test_limits import drive_task
from test_plan import BLOCKS, SUSSMAN

TOWER = """(define (problem tower) (:domain bw) (:objects a b c d e)
  (:init (on e d) (on d c) (ontable c) (ontable a) (ontable b) (clear e) (clear a) (clear b) (handempty))
  (:goal (and (on a b) (on b c) (on c d) (on d e))))"""


def _tasks(tmp_path):
    tasks = {"sussman": (BLOCKS, SUSSMAN), "tower": (BLOCKS, TOWER), "line": (LINE_DOMAIN, line_problem(12)),
             "drive": drive_task(2, 5)}
    for name, (domain, problem) in tasks.items():
        d, p = tmp_path / f"{name}-domain.pddl", tmp_path / f"{name}.pddl"
        d.write_text(domain)
        p.write_text(problem)
        task = load(d, p)
        result = plan_task(task.domain, task.problem)
        assert result.found, name
        yield name, task, result


def _both(task, result, steps, max_ticks=None):
    goal = frozenset(result.steps[-1].after)
    ticked = tick_order(build_tree(task.domain, result.task, steps, goal), result.task, max_ticks)
    return ticked, chain_order(steps, goal, result.task.init, max_ticks)


def test_the_chain_order_is_the_ticked_order(tmp_path):
    rng = random.Random(5)
    outcomes = set()
    for name, task, result in _tasks(tmp_path):
        ticked, chained = _both(task, result, result.steps)
        assert ticked == chained and ticked[0] == "SUCCESS", name
        for trial in range(40):
            steps = list(result.steps)
            kind = trial % 3
            i = rng.randrange(len(steps))
            if kind == 0:
                steps.insert(i, steps[rng.randrange(len(steps))])
            elif kind == 1 and len(steps) > 1:
                j = rng.randrange(len(steps))
                steps[i], steps[j] = steps[j], steps[i]
            elif len(steps) > 1:
                del steps[i]
            limit = rng.choice([None, None, 1, 2, 3, len(steps)])
            ticked, chained = _both(task, result, steps, limit)
            assert ticked == chained, (name, trial, [s.action.name for s in steps], limit)
            outcomes.add(ticked[0])
    assert outcomes == {"SUCCESS", "FAILURE", "RUNNING"}  # every ending was exercised


def test_a_long_plans_chain_order_is_its_ticked_order(tmp_path):
    """300 steps: the tree 603 levels deep; both give the plan's 300 moves (the speed is bench/plan_format.py's)."""
    d, p = tmp_path / "line-domain.pddl", tmp_path / "line.pddl"
    d.write_text(LINE_DOMAIN)
    p.write_text(line_problem(300))
    task = load(d, p)
    result = plan_task(task.domain, task.problem)
    ticked, chained = _both(task, result, result.steps)
    assert ticked == chained and ticked[0] == "SUCCESS" and len(chained[1]) == 300
