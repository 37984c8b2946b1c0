"""Regression search over sets of literals (the backward search of thesis ch. 4).

A search node is a subgoal: a set of literals that must hold at some point of
the plan; the root is the goal.  A node is expanded by an action that makes
at least one of its literals true and makes none of them false (conditional
effects add their conditions, or the negation of a condition literal when the
effect would destroy a subgoal); the regressed subgoal is
`(G - achieved) | pre(a) | conditions`.  A subgoal that holds in the initial
state ends the search: the actions from that node back to the root are the
plan, in order.

Guidance and pruning are computed once from the initial state, as HSPr does:
h_FF read off the best supporters of one h_add exploration from the initial
state (unit costs by default, as satisficing planners do), unreachable
literals, complementary literals, and pairs of atoms that are mutex by h^2.
A regression through action a is pruned when a literal of the subgoal is
mutex with an effect of a (it could not hold after a) or a literal that a
does not achieve is mutex with the precondition of a (it could not hold
before a).  Duplicate subgoals are generated once.

Subgoals are sets of literals held as Python ints (bit `lit` set), so that
regression, the mutex checks and duplicate detection are a few bitwise
operations; the relaxed plan of a literal is a bitset of actions, and the
h_FF value of a subgoal is the number of actions in the union of its
literals' relaxed plans.

The search is greedy best-first with two queues in alternation as in LAMA
(every successor; successors by preferred actions, those of the subgoal's
relaxed plan, favoured after progress).  Ties are broken by insertion order,
so results are deterministic.

A `deadline` (affpddl.planner.limits) given to the constructor is checked while
the guidance is computed, and the one given to `search` (or its `timeout`) at
every expansion: `SearchLimit` when the time is up.
"""

from __future__ import annotations

import dataclasses
import heapq
import itertools
import time
from dataclasses import dataclass, field

import numpy as np

from affpddl.planner.heuristics import INF, pair_reachable, supporter_closures, triple_mutexes, triple_reachable
from affpddl.planner.limits import NO_DEADLINE, Deadline, SearchLimit, SearchStats  # noqa: F401 (re-exported)
from affpddl.planner.task import GroundAction, GroundEffect, GroundTask, atom_of, is_negative


@dataclass
class Step:
    """One regression step: `action` was chosen to achieve `achieved`, leaving `before` to hold before it."""

    action: GroundAction
    achieved: frozenset[int]
    before: frozenset[int]
    after: frozenset[int]


@dataclass
class RegressionResult:
    plan: list[Step] | None  # in execution order; None when the search space was exhausted
    stats: SearchStats
    reason: str = ""
    initial_subgoal: frozenset[int] = field(default_factory=frozenset)


PREPARING = "while preparing the search (mutexes and relaxed plans)"


def bits_of(x: int) -> list[int]:
    """The indices of the bits set in x, ascending."""
    out = []
    while x:
        low = x & -x
        out.append(low.bit_length() - 1)
        x ^= low
    return out


def simplify_effects(action: GroundAction) -> GroundAction:
    """The action with conditions of its effects simplified where that changes nothing.

    `(when (and p c) (not p))` is `(when c (not p))`: when p is false, deleting it
    changes nothing (and an add of p firing too wins either way).
    `(when (and (not p) c) p)` is `(when c p)` when no effect of the action deletes p.
    Then an effect whose condition includes another's with the same literal is dropped,
    and so is a delete beside an unconditional add of the same atom."""
    if all(not e.condition for e in action.effects):
        return action
    literals = {e.literal for e in action.effects}
    found: dict[tuple[tuple[int, ...], int], None] = {}
    for e in action.effects:
        lit = e.literal
        cond = e.condition
        if (lit ^ 1) in cond and (is_negative(lit) or lit ^ 1 not in literals):
            cond = tuple(c for c in cond if c != lit ^ 1)
        found[(cond, lit)] = None
    by_lit: dict[int, list[frozenset[int]]] = {}
    for cond, lit in found:
        by_lit.setdefault(lit, []).append(frozenset(cond))
    kept = []
    for cond, lit in found:
        c = frozenset(cond)
        if any(o < c for o in by_lit[lit]):
            continue
        if is_negative(lit) and frozenset() in by_lit.get(lit ^ 1, ()):
            continue
        kept.append(GroundEffect(cond, lit))
    effects = tuple([e for e in kept if is_negative(e.literal)] + [e for e in kept if not is_negative(e.literal)])
    if effects == action.effects:
        return action
    return dataclasses.replace(action, effects=effects)


def mask_of(lits) -> int:
    m = 0
    for lit in lits:
        m |= 1 << lit
    return m


class Regression:
    def __init__(self, task: GroundTask, *, use_mutexes: bool = True, unit_costs: bool = True,
                 preferred: bool = True, boost: int = 1000, use_triples: bool = True,
                 triple_atoms: int = 300, triple_seconds: float = 5.0, heuristic: str = "ff",
                 lifo: bool = False, novelty: bool = False, deadline: Deadline = NO_DEADLINE) -> None:
        self.task = task
        self.deadline = deadline
        check = deadline.check
        self.preferred = preferred
        self.boost = boost
        self.heuristic = heuristic
        self.lifo = lifo
        self.novelty = novelty
        self.novelty_mode = ""
        # The actions with their effects simplified (same semantics): what the search regresses
        # through and what the heuristics read; the plan's steps name the task's own actions.
        self.actions = [simplify_effects(a) for a in task.actions]
        task = dataclasses.replace(task, actions=self.actions)
        check(PREPARING)
        costs, _, closure, rank = supporter_closures(task, unit_costs, deadline)
        self.h_costs = costs
        self.closure = closure
        self.costs = costs  # h_add of each literal (INF: unreachable even ignoring deletes)
        n_lits = 2 * len(task.atoms)
        self.unreachable = mask_of(l for l in range(n_lits) if costs[l] == INF)
        self.init_mask = mask_of(2 * a + (a not in task.init) for a in range(len(task.atoms)))
        self.not_init = mask_of(2 * a + (a in task.init) for a in range(len(task.atoms)))

        # mutex[lit]: the literals that can never hold together with lit (its complement included).
        # Pairs from h^2, or from h^3 when the task is small enough for it; atoms that these
        # find unreachable are unreachable literals.
        mutex = [1 << (l ^ 1) for l in range(n_lits)]
        self.triples = None  # h^3: for a positive literal, the literals it forms a mutex triple with
        reach = pair_reachable(task, deadline=deadline) if use_mutexes else None
        if reach is not None:
            triple = triple_reachable(task, triple_seconds, triple_atoms, deadline) if use_triples else None
            if triple is not None:
                idx = np.arange(len(task.atoms))
                reach &= triple[idx[:, None], idx[None, :], idx[None, :]]
                self.triples = triple_mutexes(triple, reach, deadline) or None
            reachable = reach.diagonal()
            self.unreachable |= mask_of(2 * int(a) for a in np.nonzero(~reachable)[0])
            for k, atom in enumerate(np.nonzero(reachable)[0]):
                if not k & 63:
                    check(PREPARING)
                row = np.nonzero(~reach[atom] & reachable)[0]
                if len(row):
                    mutex[2 * int(atom)] |= mask_of(int(q) * 2 for q in row)
        self.has_mutexes = any(m & (m - 1) for m in mutex)
        self.mutex = mutex

        actions = self.actions
        n = len(actions)
        self.rank = rank
        self.simple = [all(not e.condition for e in a.effects) for a in actions]
        self.eff = [0] * n  # the literals an action without conditional effects makes true
        self.keep = [0] * n  # ~eff
        self.pre = [mask_of(a.precondition) for a in actions]
        self.pre_mutex = [0] * n  # what cannot hold with the precondition
        self.eff_mutex = [0] * n  # what cannot hold after the action
        self.pre_closure = [0] * n  # the relaxed plan of the precondition
        usable = [True] * n
        for ai, action in enumerate(actions):
            if not ai & 255:
                check(PREPARING)
            pm = 0
            pc = 0
            for lit in action.precondition:
                pm |= mutex[lit]
                pc |= closure[lit]
            self.pre_mutex[ai] = pm
            self.pre_closure[ai] = pc
            if pm & self.pre[ai] or self.pre[ai] & self.unreachable:
                usable[ai] = False  # the precondition holds in no state
            lits = {e.literal for e in action.effects}
            # An unconditional add beside a delete of the same atom wins (deletes come first).
            lits -= {l for l in lits if is_negative(l) and (l ^ 1) in lits}
            if self.simple[ai]:
                em = mask_of(lits)
                self.eff[ai] = em
                self.keep[ai] = ~em
                fm = 0
                for lit in lits:
                    fm |= mutex[lit]
                self.eff_mutex[ai] = fm
        # achievers[lit]: the actions with an effect making lit true, each once, in task order.
        achievers: dict[int, list[int]] = {}
        for ai, action in enumerate(actions):
            if not ai & 1023:
                check(PREPARING)
            if not usable[ai]:
                continue
            for effect in action.effects:
                lst = achievers.setdefault(effect.literal, [])
                if not lst or lst[-1] != ai:
                    lst.append(ai)
        self.achievers = [achievers.get(l, []) for l in range(n_lits)]
        # For the actions without conditional effects, as bitsets over action indices:
        # simple_achievers[lit]: those that make lit true; excluded[lit]: those that cannot
        # regress a subgoal containing lit (lit cannot hold after them, or it is not achieved
        # and cannot hold together with their precondition).
        # cond_achievers[lit]: the actions with conditional effects that may make lit true.
        self.simple_achievers = [0] * n_lits
        self.cond_achievers: list[list[int]] = [[] for _ in range(n_lits)]
        excluded = [0] * n_lits
        for lit in range(n_lits):
            if not lit & 255:
                check(PREPARING)
            for ai in self.achievers[lit]:
                if self.simple[ai]:
                    if self.eff[ai] >> lit & 1:
                        self.simple_achievers[lit] |= 1 << ai
                else:
                    self.cond_achievers[lit].append(ai)
        for ai in range(n):
            if not ai & 255:
                check(PREPARING)
            if not self.simple[ai] or not usable[ai]:
                continue
            bit = 1 << ai
            for lit in bits_of(self.eff_mutex[ai] | (self.pre_mutex[ai] & self.keep[ai])):
                excluded[lit] |= bit
        self.excluded = excluded
        self.init = task.init
        self.trace = None  # a debugging hook: called with (expanded, h, subgoal) on each new best h

    # ------------------------------------------------------------ pieces --
    def holds_initially(self, subgoal) -> bool:
        return not mask_of(subgoal) & self.not_init

    def h(self, subgoal) -> float:
        """h_FF of a subgoal (a set of literals): the size of its relaxed plan from the initial state."""
        m = mask_of(subgoal)
        if m & self.unreachable:
            return INF
        rp = 0
        closure = self.closure
        for lit in subgoal:
            rp |= closure[lit]
        return rp.bit_count()

    def spurious(self, subgoal) -> bool:
        """The subgoal holds in no state: it has complementary or mutex literals."""
        m = mask_of(subgoal)
        return self._spurious_mask(m)

    def _spurious_mask(self, m: int) -> bool:
        mutex = self.mutex
        for lit in bits_of(m):
            if mutex[lit] & m:
                return True
        return False

    def _in_triple(self, m: int, new: int) -> bool:
        """Whether the literals of m include a mutex triple with a literal of new."""
        triples = self.triples
        use_add = self.heuristic == "add"
        hcost = self.h_costs
        for lit in bits_of(new):
            found = triples.get(lit)
            if found is None:
                continue
            mask, partners = found
            for q in bits_of(mask & m):
                if partners[q] & m:
                    return True
        return False

    def regress(self, subgoal: frozenset[int], action: GroundAction) -> list[tuple[frozenset[int], frozenset[int]]]:
        """The subgoals that must hold before `action` for `subgoal` to hold after it,
        each with the literals the action achieves; [] if the action does not help.

        PDDL applies deletes before adds, so an atom is true after the action iff
        an add of it fires, or it was true and no delete of it fires.  Each
        subgoal literal is either achieved (an achieving effect fires) or
        persists (it held before); either way no effect that would make it
        false may fire: the negation of one literal of such an effect's
        condition is required (an unconditional one rules the action out).
        """
        by_literal: dict[int, list] = {}
        for effect in action.effects:
            by_literal.setdefault(effect.literal, []).append(effect)
        fixed: set[int] = set(action.precondition)
        achieved_fixed: set[int] = set()
        choices: list[list[tuple[frozenset[int], bool, int]]] = []  # per literal: (required, achieves, literal)
        for lit in sorted(subgoal):
            makers = by_literal.get(lit, ())
            breakers = by_literal.get(lit ^ 1, ())
            positive = not is_negative(lit)
            if positive and any(not e.condition for e in makers):
                achieved_fixed.add(lit)  # an unconditional add wins over every delete
                continue
            # Breakers must not fire; a delete is also overridden by a firing add (positive literals).
            block_options: list[list[int]] = []
            impossible = False
            for e in breakers:
                if not e.condition:
                    impossible = True
                    break
                block_options.append([c ^ 1 for c in e.condition])
            options: list[tuple[frozenset[int], bool, int]] = []
            if positive:  # a firing add makes the atom true whatever deletes fire
                options.extend((frozenset(e.condition), True, lit) for e in makers)
            if not impossible:
                for blocks in itertools.product(*block_options) if block_options else [()]:
                    base = frozenset(blocks)
                    if not positive:
                        options.extend((base | frozenset(e.condition), True, lit) for e in makers)
                    options.append((base | {lit}, False, lit))
            if not options:
                return []
            if len(options) == 1:
                required, achieves, _ = options[0]
                fixed |= required
                if achieves:
                    achieved_fixed.add(lit)
            else:
                choices.append(options)
        out = []
        combos = itertools.product(*choices) if choices else [()]
        for combo in itertools.islice(combos, 64):
            before = set(fixed)
            achieved = set(achieved_fixed)
            for required, achieves, lit in combo:
                before |= required
                if achieves:
                    achieved.add(lit)
            if achieved:
                out.append((frozenset(before), frozenset(achieved)))
        return out

    # ------------------------------------------------------------ search --
    def search(self, goals: tuple[tuple[int, ...], ...], *, timeout: float | None = None,
               max_expansions: int | None = None, deadline: Deadline | None = None) -> RegressionResult:
        """Search from `goals`; the time limit is `deadline` (shared with the phases before the search)
        or else `timeout` seconds from now."""
        stats = SearchStats()
        start = time.monotonic()
        if deadline is None:
            deadline = Deadline(timeout)
        timeout = deadline.seconds
        deadline = deadline.end
        counter = itertools.count(0, -1) if self.lifo else itertools.count()
        # Nodes are tuples (subgoal, parent node, action index, achieved literals or None).
        # The open lists, taken in turn by priority: every successor by h; the successors by
        # preferred actions by h; every successor by (novelty, h).
        regular: list = []
        preferred_q: list = []
        novelty_q: list = []
        use_preferred = self.preferred
        use_novelty = self.novelty
        mode = self.novelty_mode
        queues = [] if mode == "noreg" else [regular]
        if use_preferred:
            queues.append(preferred_q)
        if use_novelty:
            queues.append(novelty_q)
        pref_index = queues.index(preferred_q) if use_preferred else -1
        priority = [0] * len(queues)
        generated: set[int] = set()
        closed: set[int] = set()
        closure = self.closure
        unreachable = self.unreachable
        seen_at: dict[int, int] = {}  # h value -> the literals of the subgoals generated with it
        seen2: dict = {}
        n_lits = 2 * len(self.task.atoms)
        best_h = INF
        boost = self.boost
        trace = self.trace
        use_add = self.heuristic == "add"
        hcost = self.h_costs
        heappush, heappop = heapq.heappush, heapq.heappop

        def add(h_child: int, child, preferred: bool) -> None:
            nonlocal best_h
            entry = (h_child, next(counter), child)
            heappush(regular, entry)
            if preferred:
                heappush(preferred_q, entry)
            if use_novelty:
                new = child[0]
                key = h_child if mode != "hsize" else (h_child, new.bit_count())
                seen = seen_at.get(key, 0)
                if mode == "count":
                    w = -(new & ~seen).bit_count()
                elif mode == "pair" or mode == "pair_new":
                    w = 0 if new & ~seen else 2
                    table = seen2.get(key)
                    if table is None:
                        table = seen2[key] = [0] * n_lits
                    for l in bits_of(new if mode == "pair" or child[1] is None else new & ~child[1][0]):
                        old = table[l]
                        if w == 2 and new & ~old:
                            w = 1
                        table[l] = old | new
                else:
                    w = 0 if new & ~seen else 1
                heappush(novelty_q, (w, h_child, entry[1], child))
                seen_at[key] = seen | new
            if h_child < best_h:
                best_h = h_child
                if trace is not None:
                    trace(stats.expanded, h_child, child[0])
                if use_preferred:
                    priority[pref_index] -= boost

        for goal in goals:
            root = mask_of(goal)
            if root in generated or root & unreachable or self._spurious_mask(root):
                continue
            generated.add(root)
            rp = 0
            for lit in goal:
                rp |= closure[lit]
            add(rp.bit_count(), (root, None, -1, None), use_preferred)

        actions = self.actions
        simple_achievers, excluded, cond_achievers = self.simple_achievers, self.excluded, self.cond_achievers
        has_conditional = not all(self.simple)
        keep, pre, pre_closure = self.keep, self.pre, self.pre_closure
        rank = self.rank
        not_init = self.not_init
        triples = self.triples
        while True:
            # Pick the non-empty queue of lowest priority (the first on ties).
            qi = -1
            for i, q in enumerate(queues):
                if q and (qi < 0 or priority[i] < priority[qi]):
                    qi = i
            if qi < 0:
                break
            priority[qi] += 1
            node = heappop(queues[qi])[-1]
            S = node[0]
            if S in closed:
                stats.pruned_duplicate += 1
                continue
            closed.add(S)
            if not S & not_init:
                stats.seconds = time.monotonic() - start
                return RegressionResult(self._plan(node), stats, initial_subgoal=frozenset(bits_of(S)))
            if triples is not None and node[1] is not None and self._in_triple(S, S & ~node[1][0]):
                stats.pruned_mutex += 1
                continue
            if max_expansions is not None and stats.expanded >= max_expansions:
                stats.seconds = time.monotonic() - start
                raise SearchLimit(f"the expansion limit ({max_expansions}) was reached", stats)
            stats.expanded += 1
            if deadline is not None and time.monotonic() > deadline:
                stats.seconds = time.monotonic() - start
                raise SearchLimit(f"the time limit ({timeout:g} s) was reached", stats)

            lits = bits_of(S)
            k = len(lits)
            # prefix[i]: the relaxed plan of lits[:i]; suffix[i]: of lits[i:].
            prefix = [0] * (k + 1)
            acc = 0
            for i, lit in enumerate(lits):
                prefix[i] = acc
                acc |= closure[lit]
            prefix[k] = acc
            node_rp = acc  # the relaxed plan of the subgoal: its actions are the preferred ones
            index = {lit: i for i, lit in enumerate(lits)}
            suffix = [0] * (k + 1)
            acc = 0
            for i in range(k - 1, -1, -1):
                acc |= closure[lits[i]]
                suffix[i] = acc
            candidates = 0
            barred = 0
            for lit in lits:
                candidates |= simple_achievers[lit]
                barred |= excluded[lit]
            stats.pruned_mutex += (candidates & barred).bit_count()
            candidates &= ~barred
            while candidates:
                low = candidates & -candidates
                ai = low.bit_length() - 1
                candidates ^= low
                rest = S & keep[ai]
                new = rest | pre[ai]
                stats.generated += 1
                if new in generated:
                    stats.pruned_duplicate += 1
                    continue
                generated.add(new)
                achieved_lits = S ^ rest
                if not achieved_lits & (achieved_lits - 1):
                    i = index[achieved_lits.bit_length() - 1]
                    rp = prefix[i] | suffix[i + 1] | pre_closure[ai]
                else:
                    rp = pre_closure[ai]
                    for other in lits:
                        if not achieved_lits >> other & 1:
                            rp |= closure[other]
                h_child = rp.bit_count() if not use_add else sum(hcost[l] for l in bits_of(new))
                add(h_child, (new, node, ai, None), use_preferred and node_rp >> rank[ai] & 1)
            if not has_conditional:
                continue
            tried: set[int] = set()
            subgoal = None
            for lit in lits:
                for ai in cond_achievers[lit]:
                    if ai in tried:
                        continue
                    tried.add(ai)
                    if deadline is not None and not len(tried) & 63 and time.monotonic() > deadline:
                        stats.seconds = time.monotonic() - start
                        raise SearchLimit(f"the time limit ({timeout:g} s) was reached", stats)
                    if subgoal is None:
                        subgoal = frozenset(lits)
                    for before, achieved in self.regress(subgoal, actions[ai]):
                        new = mask_of(before)
                        stats.generated += 1
                        if new in generated:
                            stats.pruned_duplicate += 1
                            continue
                        if new & unreachable:
                            continue
                        if self._spurious_mask(new):
                            stats.pruned_mutex += 1
                            continue
                        generated.add(new)
                        rp = 0
                        for other in before:
                            rp |= closure[other]
                        h_child = rp.bit_count() if not use_add else sum(hcost[l] for l in before)
                        add(h_child, (new, node, ai, achieved), use_preferred and node_rp >> rank[ai] & 1)
        stats.seconds = time.monotonic() - start
        return RegressionResult(None, stats, reason="every subgoal set reachable from the goal was explored")

    def _plan(self, node) -> list[Step]:
        steps = []
        actions = self.task.actions
        while node[1] is not None:
            S, parent, ai, achieved = node
            after = parent[0]
            if achieved is None:
                achieved = frozenset(bits_of(after & self.eff[ai]))
            steps.append(Step(actions[ai], achieved, frozenset(bits_of(S)), frozenset(bits_of(after))))
            node = parent
        return steps  # the node nearest the initial state comes first: execution order
