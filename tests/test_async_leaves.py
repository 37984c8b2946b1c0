"""No spurious halts: the planner's trees ticked in BehaviorTree.CPP with asynchronous leaves.

A robot's action is a StatefulActionNode that stays RUNNING for many ticks while it moves.  Here every
action takes ACTION_TICKS ticks after the one that starts it, and the (predicted) state changes only when an
action finishes.  Only one action runs at a time, so while it runs no condition can change: a halt can only
come from a condition that was not checked again after the previous action finished -- a spurious halt,
which on a robot cancels a motion (and, in the shape written before, sent it again from the upper level:
`push*3 start, push*3 HALTED, push*3 start` in push-screwdriver).  So each run must halt nothing, start each
action exactly once, and run the plan the planner found.  Checked on every scenario (problems/), on the
symbolic test domains of tests/test_expansion.py, and on the regression trees of random STRIPS tasks.
"""

from __future__ import annotations

import random

import pytest

from affpddl.bt import btcpp
from affpddl.bt import model as bt
from affpddl.bt.tick import Status
from affpddl.frontend import load
from affpddl.planner.expansion import Expander
from affpddl.planner.plan import plan_task
from affpddl.planner.task import atom_of, is_negative
from affpddl.planner.tree import build_tree

SCENARIOS = ["pick-hammer", "pull-skillet", "pull-then-push", "pull-umbrella", "push-book", "push-screwdriver"]
ACTION_TICKS = 4


def check_no_spurious_halts(outcome, tree: bt.Tree) -> None:
    """Nothing halted, every action started once and finished, the root succeeded."""
    assert outcome.status is Status.SUCCESS, outcome.status
    kinds = {path: node for path, node in bt.walk(tree) if isinstance(node, bt.LEAVES)}
    halted = [(i, path) for i, t in enumerate(outcome.trace) for path, s in t.events if s is Status.IDLE]
    assert not halted, f"halted (tick, leaf): {halted}"
    starts = [path for t in outcome.trace for path, s in t.events
              if s is Status.RUNNING and isinstance(kinds[path], bt.Action)]
    assert len(starts) == len(outcome.executed), starts


def run_search_tree(expander: Expander, result):
    """The found tree, ticked in BT.CPP with asynchronous actions against the predicted state (conditions
    asked in the context of their action, as the planner asks them)."""
    outcomes = []

    def engine(tree, condition_fn, action_fn, state, max_ticks):
        outcomes.append((tree, btcpp.run_in_btcpp(tree, condition_fn, action_fn, state, max_ticks * ACTION_TICKS,
                                                  action_ticks=ACTION_TICKS)))
        return outcomes[-1][1]

    status, executed, _, _ = expander.run(result.search_tree, engine=engine)
    tree, outcome = outcomes[-1]
    # The tree ticked is the emitted one but for the links on every leaf.
    strip = lambda t: [(type(n).__name__, getattr(n, "id", None), getattr(n, "ports", None),  # noqa: E731
                        getattr(n, "reactive", None)) for n in bt.iter_nodes(t)]
    assert strip(tree) == strip(result.tree)
    return outcome, tree, [(a.action.name, a.args) for a in executed]


@pytest.mark.parametrize("name", SCENARIOS)
def test_scenario_trees_halt_nothing_with_asynchronous_leaves(name):
    from test_scenarios import emitted  # planned once per test process

    plan = emitted(name)
    expander = Expander(plan.task.domain, plan.task.problem, plan.backend)
    outcome, ticked, executed = run_search_tree(expander, plan.result)
    check_no_spurious_halts(outcome, ticked)
    assert executed == plan.result.plan


def test_symbolic_trees_halt_nothing_with_asynchronous_leaves(tmp_path):
    from test_expansion import plan, world

    reach = {"far", "mid1", "mid2", "mid3", "beyond", "near", "table"}
    cases = [  # the goal, the world and the objects of tests/test_expansion.py's golden trees
        ("(objectAtPose can beyond)", world(), {}),
        ("(objectAtPose can near)", world(lines={("far", "near")}, flat_ends=set()), {}),
        ("(isHolding can fetch)", world(), {}),
        ("(objectAtPose can beyond)", world(lines={("far", "mid"), ("mid", "beyond")},
                                            places={"can": "far", "hammer": "table"}),
         dict(physobj=("can", "hammer"), poses=("far", "mid", "beyond"))),
        ("(objectAtPose can beyond)", world(lines={("mid1", "beyond"), ("mid2", "beyond"), ("mid3", "mid2"),
                                                   ("far", "mid3")},
                                            places={"can": "far", "hammer": "table"}, tool_reach={"hammer": reach}),
         dict(physobj=("can", "hammer"), poses=("far", "mid1", "mid2", "mid3", "beyond"))),
    ]
    for goal, w, objects in cases:
        expander, result = plan(tmp_path, goal, w, **objects)
        assert result.found, (goal, result.reason)
        outcome, ticked, executed = run_search_tree(expander, result)
        check_no_spurious_halts(outcome, ticked)
        assert executed == result.plan


def random_strips(rng: random.Random, n_atoms: int, n_actions: int) -> str:
    """A random STRIPS domain and problem (PDDL text) over propositions a0..a(n-1)."""
    atoms = [f"a{i}" for i in range(n_atoms)]
    actions = []
    for k in range(n_actions):
        pre = rng.sample(atoms, rng.randint(0, 2))
        add = rng.sample(atoms, rng.randint(1, 2))
        delete = [a for a in rng.sample(atoms, rng.randint(0, 2)) if a not in add]
        effect = " ".join([f"({a})" for a in add] + [f"(not ({a}))" for a in delete])
        actions.append(f"(:action act{k} :parameters () :precondition (and {' '.join(f'({a})' for a in pre)})"
                       f" :effect (and {effect}))")
    domain = (f"(define (domain rnd) (:requirements :strips) (:predicates {' '.join(f'({a})' for a in atoms)})"
              f" {' '.join(actions)})")
    init = rng.sample(atoms, rng.randint(1, 3))
    goal = rng.sample([a for a in atoms if a not in init], min(rng.randint(1, 3), n_atoms - len(init)))
    problem = (f"(define (problem p) (:domain rnd) (:init {' '.join(f'({a})' for a in init)})"
               f" (:goal (and {' '.join(f'({a})' for a in goal)})))")
    return domain, problem


def test_random_regression_trees_halt_nothing_with_asynchronous_leaves(tmp_path):
    rng = random.Random(15)
    planned = 0
    for _ in range(150):
        domain, problem = random_strips(rng, rng.randint(3, 7), rng.randint(2, 8))
        (tmp_path / "d.pddl").write_text(domain)
        (tmp_path / "p.pddl").write_text(problem)
        task = load(tmp_path / "d.pddl", tmp_path / "p.pddl")
        result = plan_task(task.domain, task.problem)
        if not result.found or not result.steps:
            continue
        planned += 1
        ground_task = result.task
        plan_tree = build_tree(task.domain, ground_task, result.steps, frozenset(result.steps[-1].after))

        def condition_fn(leaf, state):
            return atom_of(plan_tree.conditions[(leaf.id, leaf.ports)]) in state

        def action_fn(leaf, state):
            action = plan_tree.actions[(leaf.id, leaf.ports)]
            holds = lambda lit: (atom_of(lit) in state) != is_negative(lit)  # noqa: E731
            if not all(holds(l) for l in action.precondition):
                return None
            fired = [e.literal for e in action.effects if all(holds(c) for c in e.condition)]
            return frozenset(state - {atom_of(l) for l in fired if is_negative(l)}
                             | {atom_of(l) for l in fired if not is_negative(l)})

        outcome = btcpp.run_in_btcpp(plan_tree.tree, condition_fn, action_fn, frozenset(ground_task.init),
                                     max_ticks=(len(result.steps) + 2) * (ACTION_TICKS + 2),
                                     action_ticks=ACTION_TICKS)
        check_no_spurious_halts(outcome, plan_tree.tree)
    assert planned >= 50, planned
