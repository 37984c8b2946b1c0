"""In which order the tree of a regression plan runs its actions, in time linear in the plan's length.

The tree `tree.build_tree` makes of an n-step plan is a chain of PPAs (tree.py's docstring):

    T_i = ReactiveFallback(post(G_i), ReactiveSequence(T_{i-1}, pre(a_i)..., a_i)),  T_n the root, G_n the goal.

Ticking it with `affpddl.bt.tick` (BehaviorTree.CPP's semantics, an action RUNNING for one tick and
completing at the next tick that reaches it) walks from the root down to the running action at every tick:
about n^2/2 nodes for the whole plan, which made `affpddl plan --format plan` of a 2000-step plan take ~9
times as long as writing its tree.  `chain_order` computes the same ticks from the chain's structure:

* a tick reaches T_i's action where i - 1 is the highest index whose subgoal G_{i-1} holds (scanning down
  from the root, T_j answers SUCCESS at its postcondition as soon as G_j holds; 0 when none does);
* there the preconditions of a_i are checked in order (a false one: the sequence, and every PPA above it,
  fails: the root's FAILURE); the action then starts (RUNNING: the tick ends), or, when it was started by the
  previous tick (the state has not changed since, so the same scan reaches it), completes: its effects apply,
  T_i succeeds, and T_{i+1}'s sequence goes on with a_{i+1}'s preconditions in the same tick;
* the root succeeds when G_n holds at the scan, or when a_n completes.

Which subgoals hold is kept up to date incrementally (per subgoal, the number of its literals that are
false; per atom, the subgoals it occurs in), so a tick costs the atoms an action changes, not the whole
chain.  tests/test_deep_trees.py checks that the result is the generic ticker's on plans of every shape the
test corpus has.
"""

from __future__ import annotations

from collections import defaultdict

from affpddl.planner.regression import Step
from affpddl.planner.task import GroundAction, atom_of, is_negative


def apply_action(action: GroundAction, state: set[int] | frozenset[int]) -> set[int] | None:
    """The state after `action` (its conditional effects read in the state before), None when a precondition
    is false: the one definition `tree.tick_order`'s action callback and the chain's order both use."""
    holds = lambda lit: (atom_of(lit) in state) != is_negative(lit)  # noqa: E731
    if not all(holds(l) for l in action.precondition):
        return None
    fired = [e for e in action.effects if all(holds(c) for c in e.condition)]
    new = set(state)
    new.difference_update(atom_of(e.literal) for e in fired if is_negative(e.literal))
    new.update(atom_of(e.literal) for e in fired if not is_negative(e.literal))
    return new


def chain_order(steps: list[Step], goal: frozenset[int], init, max_ticks: int | None = None,
                ) -> tuple[str, list[GroundAction]]:
    """The root's final status ("SUCCESS", "FAILURE", or "RUNNING" when `max_ticks` ran out; by default
    4 n + 8, as `tick_order`'s) and the actions completed, in order, of the chain of PPAs built from
    `steps` with `goal` at the root, ticked from the state `init` (a set of atoms)."""
    state = set(init)
    holds = lambda lit: (atom_of(lit) in state) != is_negative(lit)  # noqa: E731
    if not steps:
        return ("SUCCESS" if all(holds(l) for l in goal) else "FAILURE"), []
    n = len(steps)
    # subgoals[i - 1] is G_i, i = 1..n
    subgoals = [frozenset(goal if i == n - 1 else step.after) for i, step in enumerate(steps)]
    where: dict[int, list[tuple[int, int]]] = defaultdict(list)  # atom -> (subgoal index, literal)
    false = [0] * n
    for k, literals in enumerate(subgoals):
        for lit in literals:
            where[atom_of(lit)].append((k, lit))
            false[k] += not holds(lit)
    satisfied = {k for k in range(n) if false[k] == 0}

    def change(before: set[int]) -> None:
        for atom in before ^ state:
            for k, lit in where.get(atom, ()):
                was = (atom in before) != is_negative(lit)
                false[k] += 1 if was else -1
                if false[k] == 0:
                    satisfied.add(k)
                else:
                    satisfied.discard(k)

    executed: list[GroundAction] = []
    running: int | None = None
    limit = max_ticks if max_ticks is not None else 4 * n + 8
    for _ in range(limit):
        if n - 1 in satisfied:
            return "SUCCESS", executed
        i = max(satisfied) + 1 if satisfied else 0  # the index (0-based) of the action this tick reaches
        while True:
            action = steps[i].action
            if not all(holds(l) for l in action.precondition):
                return "FAILURE", executed
            if running != i:
                running = i  # started: RUNNING up to the root
                break
            after = apply_action(action, state)
            if after is None:  # pragma: no cover - the preconditions were just checked
                return "FAILURE", executed
            before, running = set(state), None
            state.clear()
            state.update(after)
            change(before)
            executed.append(action)
            if i == n - 1:
                return "SUCCESS", executed
            i += 1
    return "RUNNING", executed
