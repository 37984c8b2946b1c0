"""From a regression plan to a behaviour tree, and the order in which it ticks.

Each regression step (action a_i, the subgoal G_{i-1} before it, G_i after)
becomes a PPA (thesis §6):

    T_i = ReactiveFallback(PostConditionTree(G_i), ReactiveSequence(T_{i-1}, pre(a_i)..., a_i))

with G_n the goal.  T_i succeeds as soon as the subgoal G_i holds, so at
every tick the tree runs the action after the latest subgoal that holds:
ticked against the model from the initial state, it runs the plan's actions
in order (skipping any whose work is already done) and its root succeeds.
The postconditions are the whole regressed subgoal, not only the literals the
action achieves: a literal achieved by a later action may hold early by
coincidence, and a postcondition that held without the rest of its subgoal
would jump ahead to an action that cannot run.

`tick_order` runs the tree with affpddl.bt.tick against the ground model; its
executed actions are the plan `--format plan` writes.
"""

from __future__ import annotations

from dataclasses import dataclass

from affpddl.bt import tick
from affpddl.bt.model import Action, Condition, Inverter, Node, Sequence, Tree, iter_nodes, leaf_ids, port_names, ppa
from affpddl.model import model as m
from affpddl.planner.chain import apply_action
from affpddl.planner.regression import Step
from affpddl.planner.task import GroundAction, GroundTask, atom_of, is_negative


@dataclass
class PlanTree:
    tree: Tree
    conditions: dict[tuple[str, tuple], int]  # (leaf id, ports) -> literal
    actions: dict[tuple[str, tuple], GroundAction]  # (leaf id, ports) -> ground action


class TreeBuilder:
    def __init__(self, domain: m.Domain, task: GroundTask) -> None:
        self.domain = domain
        self.task = task
        self.condition_ids, self.action_ids = leaf_ids(
            [p.name for p in domain.predicates.values()], [a.name for a in domain.actions]
        )
        self.schemas = {a.name: a for a in domain.actions}
        self.conditions: dict[tuple[str, tuple], int] = {}
        self.actions: dict[tuple[str, tuple], GroundAction] = {}

    def literal(self, lit: int) -> Node:
        atom = self.task.atoms[atom_of(lit)]
        pred = self.domain.predicate(atom.predicate)
        ports = tuple(zip(port_names([p.name for p in pred.params]), atom.args))
        leaf = Condition(self.condition_ids[pred.name], ports)
        self.conditions[(leaf.id, leaf.ports)] = lit & ~1
        return Inverter(leaf) if is_negative(lit) else leaf

    def action(self, action: GroundAction) -> Action:
        schema = self.schemas[action.schema]
        ports = tuple(zip(port_names([p.name for p in schema.params]), action.args))
        leaf = Action(self.action_ids[schema.name], ports)
        self.actions[(leaf.id, leaf.ports)] = action
        return leaf

    def conjunction(self, literals) -> list[Node]:
        return [self.literal(l) for l in sorted(literals, key=self._literal_order)]

    def _literal_order(self, lit: int):
        return (str(self.task.atoms[atom_of(lit)]), lit & 1)

    def build(self, steps: list[Step], goal: frozenset[int]) -> PlanTree:
        if not steps:
            root: Node = Sequence(self.conjunction(goal) or [], reactive=True, name="Goal") if goal else None
            if root is None:
                raise ValueError("an empty goal has no tree")
        else:
            below: Node | None = None
            for i, step in enumerate(steps):
                last = i == len(steps) - 1
                post = self.conjunction(goal if last else step.after)
                pre = ([below] if below is not None else []) + self.conjunction(step.action.precondition)
                below = ppa(post, pre, self.action(step.action), name="Goal" if last else None)
            root = below
        return PlanTree(Tree(root), self.conditions, self.actions)


def build_tree(domain: m.Domain, task: GroundTask, steps: list[Step], goal: frozenset[int]) -> PlanTree:
    return TreeBuilder(domain, task).build(steps, goal)


def tick_order(plan_tree: PlanTree, task: GroundTask, max_ticks: int | None = None) -> tuple[str, list[GroundAction]]:
    """Tick the tree against the model from the initial state: the root's final
    status and the ground actions in the order they ran."""

    # id(leaf) -> its atom, for every condition leaf of the tree: the ticker asks about n^2/2 times
    # for an n-step plan (every tick checks the postconditions from the root down).
    atoms = {
        id(leaf): atom_of(plan_tree.conditions[(leaf.id, leaf.ports)])
        for leaf in iter_nodes(plan_tree.tree)
        if isinstance(leaf, Condition) and (leaf.id, leaf.ports) in plan_tree.conditions
    }

    def condition_fn(leaf: Condition, state: frozenset[int]) -> bool:
        return atoms[id(leaf)] in state

    def action_fn(leaf: Action, state: frozenset[int]):
        new = apply_action(plan_tree.actions[(leaf.id, leaf.ports)], state)
        return None if new is None else frozenset(new)

    limit = max_ticks if max_ticks is not None else 4 * len(plan_tree.actions) + 8
    # No events: only the order of the actions is wanted, and a long plan's tree is deep (long paths).
    outcome = tick.run(plan_tree.tree, condition_fn, action_fn, frozenset(task.init), limit, events=False)
    executed = [plan_tree.actions[(leaf.id, leaf.ports)] for leaf in outcome.executed]
    return outcome.status.name, executed
