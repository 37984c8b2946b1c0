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
h_add over literals (the sum of a subgoal's literal costs), unreachable
literals, complementary literals, and pairs of atoms that are mutex by h^2.
Duplicate subgoals are expanded once.  Greedy best-first; ties broken by the
cost so far and then by insertion order, so results are deterministic.
"""

from __future__ import annotations

import heapq
import itertools
import time
from dataclasses import dataclass, field

from affpddl.planner.heuristics import INF, RelaxedPlans, pair_mutexes
from affpddl.planner.task import GroundAction, GroundTask, atom_of, is_negative


class SearchLimit(Exception):
    """The time or expansion limit ended the search before an answer."""

    def __init__(self, reason: str, stats: "SearchStats") -> None:
        super().__init__(reason)
        self.reason = reason
        self.stats = stats


@dataclass
class SearchStats:
    expanded: int = 0
    generated: int = 0
    pruned_mutex: int = 0
    pruned_duplicate: int = 0
    seconds: float = 0.0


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


class _Node:
    __slots__ = ("subgoal", "parent", "step", "g")

    def __init__(self, subgoal: frozenset[int], parent: "_Node | None", step: Step | None, g: float) -> None:
        self.subgoal = subgoal
        self.parent = parent
        self.step = step
        self.g = g


class _ActionInfo:
    """What regression needs of an action, computed once: for an action without
    conditional effects, regression is three set operations."""

    __slots__ = ("action", "simple", "effects", "destroys", "pre")

    def __init__(self, action: GroundAction) -> None:
        self.action = action
        self.simple = all(not e.condition for e in action.effects)
        lits = {e.literal for e in action.effects}
        # An unconditional add beside a delete of the same atom wins (deletes come first).
        lits -= {l for l in lits if is_negative(l) and (l ^ 1) in lits}
        self.effects = frozenset(lits)
        self.destroys = frozenset(l ^ 1 for l in lits)
        self.pre = frozenset(action.precondition)


class Regression:
    def __init__(self, task: GroundTask, *, use_mutexes: bool = True) -> None:
        self.task = task
        self.relaxed = RelaxedPlans(task)
        self.costs = self.relaxed.costs
        matrix = pair_mutexes(task) if use_mutexes else None
        # For each positive literal, the positive literals it can never hold with.
        self.mutex: list[frozenset[int]] | None = None
        if matrix is not None and matrix.any():
            self.mutex = [frozenset()] * (2 * len(task.atoms))
            for atom in range(len(task.atoms)):
                row = matrix[atom].nonzero()[0]
                if len(row):
                    self.mutex[2 * atom] = frozenset(int(q) * 2 for q in row)
        self.achievers: dict[int, list[tuple[int, int]]] = {}
        for ai, action in enumerate(task.actions):
            for ei, effect in enumerate(action.effects):
                self.achievers.setdefault(effect.literal, []).append((ai, ei))
        self.info = [_ActionInfo(a) for a in task.actions]
        self.init = task.init

    # ------------------------------------------------------------ pieces --
    def holds_initially(self, subgoal: frozenset[int]) -> bool:
        init = self.init
        for lit in subgoal:
            if (atom_of(lit) in init) == is_negative(lit):
                return False
        return True

    def h(self, subgoal: frozenset[int]) -> float:
        return self.relaxed.value(subgoal)

    def spurious(self, subgoal: frozenset[int]) -> bool:
        """The subgoal holds in no state: it has complementary or mutex literals."""
        mutex = self.mutex
        for lit in subgoal:
            if lit ^ 1 in subgoal:
                return True
            if mutex is not None and not lit & 1 and not mutex[lit].isdisjoint(subgoal):
                return True
        return False

    def regress_simple(self, subgoal: frozenset[int], info: _ActionInfo) -> frozenset[int] | None:
        """Regression through an action without conditional effects (None: it does not help)."""
        if info.destroys & subgoal or info.effects.isdisjoint(subgoal):
            return None
        return (subgoal - info.effects) | info.pre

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
        for lit in subgoal:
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
               max_expansions: int | None = None) -> RegressionResult:
        stats = SearchStats()
        start = time.monotonic()
        deadline = start + timeout if timeout else None
        counter = itertools.count()
        frontier: list[tuple[float, float, int, _Node]] = []
        seen: set[frozenset[int]] = set()
        for goal in goals:
            root = frozenset(goal)
            hv = self.h(root)
            if hv < INF and not self.spurious(root):
                heapq.heappush(frontier, (hv, 0.0, next(counter), _Node(root, None, None, 0.0)))
        actions = self.task.actions
        while frontier:
            _, _, _, node = heapq.heappop(frontier)
            if node.subgoal in seen:
                stats.pruned_duplicate += 1
                continue
            seen.add(node.subgoal)
            if self.holds_initially(node.subgoal):
                stats.seconds = time.monotonic() - start
                return RegressionResult(self._plan(node), stats, initial_subgoal=node.subgoal)
            stats.expanded += 1
            if max_expansions is not None and stats.expanded > max_expansions:
                stats.seconds = time.monotonic() - start
                raise SearchLimit(f"the expansion limit ({max_expansions}) was reached", stats)
            if deadline is not None and stats.expanded % 64 == 0 and time.monotonic() > deadline:
                stats.seconds = time.monotonic() - start
                raise SearchLimit(f"the time limit ({timeout:g} s) was reached", stats)
            tried: set[int] = set()
            for lit in sorted(node.subgoal):
                for ai, _ in self.achievers.get(lit, ()):
                    if ai in tried:
                        continue
                    tried.add(ai)
                    action = actions[ai]
                    info = self.info[ai]
                    if info.simple:
                        before = self.regress_simple(node.subgoal, info)
                        options = [] if before is None else [(before, info.effects & node.subgoal)]
                    else:
                        options = self.regress(node.subgoal, action)
                    for before, achieved in options:
                        stats.generated += 1
                        if before in seen:
                            continue
                        if self.spurious(before):
                            stats.pruned_mutex += 1
                            continue
                        hv = self.h(before)
                        if hv == INF:
                            continue
                        step = Step(action, achieved, before, node.subgoal)
                        g = node.g + action.cost
                        heapq.heappush(frontier, (hv, g, next(counter), _Node(before, node, step, g)))
        stats.seconds = time.monotonic() - start
        return RegressionResult(None, stats, reason="every subgoal set reachable from the goal was explored")

    @staticmethod
    def _plan(node: _Node) -> list[Step]:
        steps = []
        while node.step is not None:
            steps.append(node.step)
            node = node.parent
        return steps  # the node nearest the initial state comes first: execution order
