"""Heuristics computed once from the initial state, as regression planners do (HSPr).

`literal_costs` is h_add over literals (both polarities): the cost of making a
literal true from the initial state under delete relaxation, conditions of
conditional effects counted like preconditions.  A regression state (a set of
literals) is then estimated by the sum of its literals' costs, which costs one
lookup per literal.

`pair_mutexes` finds pairs of atoms that can never be true together (h^2 on
positive atoms, computed over reachable pairs); regression states containing
one are spurious and pruned.  It over-approximates the reachable pairs (an
action's conditional effects may all fire together, only unconditional deletes
are counted), so it never prunes a reachable state.
"""

from __future__ import annotations

import heapq
import math
import time

import numpy as np

from affpddl.planner.task import GroundTask, atom_of, is_negative, neg, pos

INF = math.inf


def literal_costs(task: GroundTask, unit_costs: bool = False) -> list[float]:
    """h_add cost of every literal (index = literal), INF if unreachable."""
    return relaxed_exploration(task, unit_costs)[0]


class RelaxedPlans:
    """h_FF for regression: the relaxed plan from the initial state to a subgoal,
    read off the best supporters of the one h_add exploration from the initial
    state; its value is the summed cost of its distinct actions."""

    def __init__(self, task: GroundTask, unit_costs: bool = False) -> None:
        self.costs, self.support = relaxed_exploration(task, unit_costs)
        self.action_cost = [1.0 if unit_costs else a.cost for a in task.actions]

    def value(self, subgoal) -> float:
        costs = self.costs
        support = self.support
        used: set[int] = set()
        seen: set[int] = set()
        stack = []
        for lit in subgoal:
            c = costs[lit]
            if c == INF:
                return INF
            if c > 0:
                stack.append(lit)
        total = 0.0
        while stack:
            lit = stack.pop()
            if lit in seen:
                continue
            seen.add(lit)
            action, needs = support[lit]
            if action not in used:
                used.add(action)
                total += self.action_cost[action]
            for q in needs:
                if costs[q] > 0 and q not in seen:
                    stack.append(q)
        return total


def relaxed_exploration(task: GroundTask, unit_costs: bool = False):
    """h_add costs of all literals and, for each literal with a positive cost,
    its best supporter: (action index, the literals that supporter needs)."""
    n_lits = 2 * len(task.atoms)
    cost = [INF] * n_lits
    for atom in range(len(task.atoms)):
        cost[pos(atom) if atom in task.init else neg(atom)] = 0.0

    # One unit per (action, effect): its conditions are the precondition plus the effect's condition.
    units_pre: list[tuple[int, ...]] = []
    units_out: list[int] = []
    units_cost: list[float] = []
    units_action: list[int] = []
    for ai, action in enumerate(task.actions):
        c = 1.0 if unit_costs else action.cost
        for effect in action.effects:
            units_pre.append(tuple(set(action.precondition) | set(effect.condition)))
            units_out.append(effect.literal)
            units_cost.append(c)
            units_action.append(ai)
    support: list[tuple[int, tuple[int, ...]] | None] = [None] * n_lits
    waiting = [len(pre) for pre in units_pre]
    acc = [0.0] * len(units_pre)
    watchers: list[list[int]] = [[] for _ in range(n_lits)]
    for u, pre in enumerate(units_pre):
        for lit in pre:
            watchers[lit].append(u)

    heap = [(0.0, lit) for lit in range(n_lits) if cost[lit] == 0.0]
    heapq.heapify(heap)
    def offer(u: int, value: float) -> None:
        lit = units_out[u]
        if value < cost[lit]:
            cost[lit] = value
            support[lit] = (units_action[u], units_pre[u])
            heapq.heappush(heap, (value, lit))

    for u, pre in enumerate(units_pre):
        if not pre:
            offer(u, units_cost[u])
    done = [False] * n_lits
    while heap:
        c, lit = heapq.heappop(heap)
        if done[lit] or c > cost[lit]:
            continue
        done[lit] = True
        for u in watchers[lit]:
            acc[u] += c
            waiting[u] -= 1
            if waiting[u] == 0:
                offer(u, units_cost[u] + acc[u])
    return cost, support


def pair_mutexes(task: GroundTask, time_limit: float = 5.0, max_atoms: int = 3000) -> np.ndarray | None:
    """A boolean matrix M with M[p, q] true when atoms p and q are never true together,
    or None when the task is too large or the time ran out (then nothing is pruned)."""
    n = len(task.atoms)
    if n == 0 or n > max_atoms:
        return None
    deadline = time.monotonic() + time_limit
    reach = np.zeros((n, n), dtype=bool)  # reach[p, q]: p and q may hold together (reach[p, p]: p reachable)
    init = sorted(task.init)
    reach[np.ix_(init, init)] = True

    actions = []
    for action in task.actions:
        pre = np.array(sorted({atom_of(l) for l in action.precondition if not is_negative(l)}), dtype=np.int64)
        adds = sorted({atom_of(e.literal) for e in action.effects if not is_negative(e.literal)})
        dels = {atom_of(e.literal) for e in action.effects if is_negative(e.literal) and not e.condition}
        if not adds:
            continue
        keep = np.ones(n, dtype=bool)
        if dels:
            keep[sorted(dels)] = False
        actions.append((pre, np.array(adds, dtype=np.int64), keep))

    changed = True
    while changed:
        changed = False
        for pre, adds, keep in actions:
            if time.monotonic() > deadline:
                return None
            if len(pre) and not reach[np.ix_(pre, pre)].all():
                continue
            # Atoms that can hold together with the whole precondition and survive the action.
            together = reach[:, pre].all(axis=1) if len(pre) else reach.diagonal().copy()
            together &= keep
            rows = reach[adds] | together[None, :]
            rows[:, adds] = True  # what the action adds holds together
            if (rows != reach[adds]).any():
                reach[adds] = rows
                reach[:, adds] |= rows.T
                changed = True
    mutex = ~reach
    reachable = reach.diagonal()
    mutex[~reachable, :] = False  # unreachable atoms are pruned by their cost, not here
    mutex[:, ~reachable] = False
    return mutex
