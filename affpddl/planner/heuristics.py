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

Each function takes an optional `deadline` (affpddl.planner.limits), the run's
time limit, checked at loop granularity: `SearchLimit` when it is reached.  The
h^2 and h^3 computations also have a time budget of their own, after which
they give up (None: nothing is pruned) and the run goes on.
"""

from __future__ import annotations

import heapq
import math
import time

import numpy as np

from affpddl.planner.limits import NO_DEADLINE, Deadline
from affpddl.planner.task import GroundTask, atom_of, is_negative, neg, pos

INF = math.inf
PHASE = "while computing the heuristic"
PHASE_MUTEX = "while computing the mutexes"


def literal_costs(task: GroundTask, unit_costs: bool = False, deadline: Deadline = NO_DEADLINE) -> list[float]:
    """h_add cost of every literal (index = literal), INF if unreachable."""
    return relaxed_exploration(task, unit_costs, deadline)[0]


class RelaxedPlans:
    """h_FF for regression: the relaxed plan from the initial state to a subgoal,
    read off the best supporters of the one h_add exploration from the initial
    state; its value is the summed cost of its distinct actions."""

    def __init__(self, task: GroundTask, unit_costs: bool = False, deadline: Deadline = NO_DEADLINE) -> None:
        self.costs, self.support = relaxed_exploration(task, unit_costs, deadline)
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


def relaxed_exploration(task: GroundTask, unit_costs: bool = False, deadline: Deadline = NO_DEADLINE):
    """h_add costs of all literals and, for each literal with a positive cost,
    its best supporter: (action index, the literals that supporter needs)."""
    cost, support, _ = _explore(task, unit_costs, deadline)
    return cost, support


def supporter_closures(task: GroundTask, unit_costs: bool = True, deadline: Deadline = NO_DEADLINE):
    """The relaxed plans of single literals as bitsets, for a fast h_FF of regression states.

    Returns (costs, support, closure, rank): `closure[lit]` is an int whose bit
    `rank[a]` is set for every action `a` of the relaxed plan of `lit` read off
    the best supporters (0 for literals true initially or unreachable).  The
    relaxed plan of a set of literals is the union (bitwise or) of theirs, and
    with unit costs its h_FF value is the number of bits set.  Actions are
    ranked in the order their first supported literal was settled, so the
    closures of cheap literals are small ints."""
    cost, support, order = _explore(task, unit_costs, deadline)
    rank = [-1] * len(task.actions)
    closure = [0] * len(cost)
    next_rank = 0
    for k, lit in enumerate(order):
        if not k & 1023:
            deadline.check(PHASE)
        s = support[lit]
        if s is None:
            continue
        action, needs = s
        r = rank[action]
        if r < 0:
            r = rank[action] = next_rank
            next_rank += 1
        c = 1 << r
        for q in needs:
            c |= closure[q]
        closure[lit] = c
    for a in range(len(rank)):  # actions that support nothing, after the others
        if rank[a] < 0:
            rank[a] = next_rank
            next_rank += 1
    return cost, support, closure, rank


def _explore(task: GroundTask, unit_costs: bool = False, deadline: Deadline = NO_DEADLINE):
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
        if not ai & 1023:
            deadline.check(PHASE)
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
    order: list[int] = []  # literals in the order they were settled
    while heap:
        c, lit = heapq.heappop(heap)
        if done[lit] or c > cost[lit]:
            continue
        done[lit] = True
        if not len(order) & 255:
            deadline.check(PHASE)
        order.append(lit)
        for u in watchers[lit]:
            acc[u] += c
            waiting[u] -= 1
            if waiting[u] == 0:
                offer(u, units_cost[u] + acc[u])
    return cost, support, order


def pair_mutexes(task: GroundTask, time_limit: float = 5.0, max_atoms: int = 3000,
                 deadline: Deadline = NO_DEADLINE) -> np.ndarray | None:
    """A boolean matrix M with M[p, q] true when atoms p and q are never true together,
    or None when the task is too large or the time ran out (then nothing is pruned).
    Atoms that h^2 finds unreachable have no mutexes here (see `pair_reachable`)."""
    reach = pair_reachable(task, time_limit, max_atoms, deadline)
    if reach is None:
        return None
    mutex = ~reach
    reachable = reach.diagonal()
    mutex[~reachable, :] = False
    mutex[:, ~reachable] = False
    return mutex


def _stop_time(time_limit: float, deadline: Deadline) -> float:
    """When a computation with a budget of its own stops: at its budget, or at the run's deadline if sooner."""
    own = time.monotonic() + time_limit
    return own if deadline.end is None else min(own, deadline.end)


def pair_reachable(task: GroundTask, time_limit: float = 5.0, max_atoms: int = 3000,
                   deadline: Deadline = NO_DEADLINE) -> np.ndarray | None:
    """h^2 on positive atoms: a symmetric boolean matrix R with R[p, q] true when atoms p and q
    may hold together (R[p, p]: p may hold), or None when the task is too large or the time
    ran out.  It over-approximates the reachable pairs (an action's conditional effects may
    all fire together, only unconditional deletes are counted, negative preconditions are
    ignored).  Semi-naive: an action is looked at again only when a pair with one of its
    precondition atoms was added since."""
    n = len(task.atoms)
    if n == 0 or n > max_atoms:
        return None
    stop = _stop_time(time_limit, deadline)
    reach = np.zeros((n, n), dtype=bool)  # reach[p, q]: p and q may hold together (reach[p, p]: p reachable)
    init = sorted(task.init)
    reach[np.ix_(init, init)] = True

    actions = []
    for ai, action in enumerate(task.actions):
        if not ai & 255:
            deadline.check(PHASE_MUTEX)
        pre = np.array(sorted({atom_of(l) for l in action.precondition if not is_negative(l)}), dtype=np.int64)
        adds = sorted({atom_of(e.literal) for e in action.effects if not is_negative(e.literal)})
        dels = {atom_of(e.literal) for e in action.effects if is_negative(e.literal) and not e.condition}
        if not adds:
            continue
        keep = np.ones(n, dtype=bool)
        if dels:
            keep[sorted(dels)] = False
        adds_a = np.array(adds, dtype=np.int64)
        actions.append((pre, adds_a, keep))

    version = np.ones(n, dtype=np.int64)  # when a pair with this atom was last added
    clock = 1
    last = [0] * len(actions)
    changed = True
    while changed:
        changed = False
        for ai, (pre, adds, keep) in enumerate(actions):
            if len(pre):
                if version[pre].max() <= last[ai]:
                    continue
                if time.monotonic() > stop:
                    deadline.check(PHASE_MUTEX)  # the run's time is up, or only this computation's
                    return None
                last[ai] = clock
                if not reach[pre][:, pre].all():
                    continue
                # Atoms that can hold together with the whole precondition and survive the action.
                together = np.logical_and.reduce(reach[pre], axis=0)
            else:
                last[ai] = clock
                together = reach.diagonal().copy()
            together &= keep
            together[adds] = True  # what the action adds holds together
            rows = reach[adds] | together
            new = rows != reach[adds]
            if new.any():
                reach[adds] = rows
                reach[:, adds] = rows.T
                clock += 1
                version[new.any(axis=0)] = clock
                version[adds] = clock
                changed = True
            clock += 1
    return reach


def triple_reachable(task: GroundTask, time_limit: float = 5.0, max_atoms: int = 300,
                     deadline: Deadline = NO_DEADLINE) -> np.ndarray | None:
    """h^3 over positive atoms: a symmetric boolean array R with R[p, q, r] true when atoms
    p, q and r may hold together (repeated indices: pairs and single atoms), or None when
    the task is too large or the time ran out.  Like `pair_mutexes` it over-approximates
    the reachable sets (only unconditional deletes are counted).

    An action adds the triples of one added atom and a pair that may hold with its
    whole precondition (R[p] for each precondition atom p, anded) and that it does
    not delete.  The fixpoint is semi-naive: an action is looked at again only
    when a triple with one of its precondition atoms was added since."""
    n = len(task.atoms)
    if n == 0 or n > max_atoms:
        return None
    stop = _stop_time(time_limit, deadline)
    R = np.zeros((n, n, n), dtype=bool)
    init = sorted(task.init)
    if init:
        R[np.ix_(init, init, init)] = True
    diag = np.arange(n)
    actions = []
    for ai, action in enumerate(task.actions):
        if not ai & 255:
            deadline.check(PHASE_MUTEX)
        pre = sorted({atom_of(l) for l in action.precondition if not is_negative(l)})
        adds = sorted({atom_of(e.literal) for e in action.effects if not is_negative(e.literal)})
        dels = {atom_of(e.literal) for e in action.effects if is_negative(e.literal) and not e.condition}
        dels -= set(adds)
        if not adds:
            continue
        keep = np.ones(n, dtype=bool)
        if dels:
            keep[sorted(dels)] = False
        adds_a = np.array(adds, dtype=np.int64)
        actions.append((np.array(pre, dtype=np.int64), adds, adds_a, (adds_a[:, None], adds_a[None, :]), keep))
    version = np.ones(n, dtype=np.int64)  # when a triple with this atom was last added
    clock = 1
    last = [0] * len(actions)  # when each action was last looked at
    land = np.logical_and.reduce
    changed = True
    while changed:
        changed = False
        for ai, (pre_a, adds, adds_a, grid, keep) in enumerate(actions):
            if pre_a.size:
                if version[pre_a].max() <= last[ai]:
                    continue
                if time.monotonic() > stop:
                    deadline.check(PHASE_MUTEX)
                    return None
                last[ai] = clock
                c2 = land(R[pre_a], axis=0)  # pairs x, y that may hold with each precondition atom
                c1 = land(c2[pre_a], axis=0)  # atoms that may hold with the whole precondition
                if not c1[pre_a].all():
                    continue  # the precondition is not reachable (yet)
                c1 &= keep
            else:
                last[ai] = clock
                c1 = R[diag, diag, diag] & keep
                c2 = R[diag[:, None], diag[None, :], diag[None, :]]
            c2 &= c1[:, None] & c1
            c2[adds_a, :] = c1
            c2[:, adds_a] = c1[:, None]
            c2[grid] = True
            for a in adds:
                delta = np.greater(c2, R[a])
                if delta.any():
                    R[a] |= c2
                    R[:, a, :] |= c2
                    R[:, :, a] |= c2
                    clock += 1
                    version[delta.any(axis=0)] = clock
                    version[a] = clock
                    changed = True
            clock += 1
    return R


def triple_mutexes(triple: np.ndarray, pair: np.ndarray,
                   deadline: Deadline = NO_DEADLINE) -> dict[int, tuple[int, dict[int, int]]]:
    """The triples of atoms that can never hold together although each pair of them can:
    `triple` from `triple_reachable`, `pair` the pairs that may hold together.

    found[2p] = (mask, partners): for each atom q such that p, q and some r are such a
    triple, partners[2q] is the bitset of the literals 2r, and mask has bit 2q set."""
    n = pair.shape[0]
    found: dict[int, tuple[int, dict[int, int]]] = {}
    for p in range(n):
        deadline.check(PHASE_MUTEX)
        if not pair[p, p]:
            continue
        # q, r with p, q, r pairwise possible but not together
        bad = ~triple[p] & pair & pair[p][:, None] & pair[p][None, :]
        qs, rs = np.nonzero(bad)
        if not len(qs):
            continue
        partners: dict[int, int] = {}
        mask = 0
        for q, r in zip(qs.tolist(), rs.tolist()):
            if q == p or r == p or q == r:
                continue
            partners[2 * q] = partners.get(2 * q, 0) | (1 << (2 * r))
            mask |= 1 << (2 * q)
        if mask:
            found[2 * p] = (mask, partners)
    return found
