"""A small ticker for the BT model, with BehaviorTree.CPP 4.8.2's semantics.

It answers "in which order do the tree's actions run?" against a predicted
state, without BT.CPP: `run(tree, condition_fn, action_fn, state, max_ticks)`
ticks the root until it returns SUCCESS or FAILURE (or `max_ticks` run out)
and gives the final status, the actions that completed, in order, and a trace.
`btcpp.run_in_btcpp` does the same in the real BT.CPP with the same callbacks,
and the tests check that both give the same leaf-by-leaf trace.

Leaves are scripted by two callables:

* `condition_fn(leaf, state) -> bool`: a condition is synchronous (BT.CPP's
  SimpleConditionNode): SUCCESS when true, FAILURE when false, in the tick
  that ticks it.
* `action_fn(leaf, state) -> new state | None`: an action is asynchronous and
  takes exactly one tick to run, like BT.CPP's StatefulActionNode: the tick
  that starts it returns RUNNING (`onStart`), the next tick that reaches it
  calls `action_fn` and returns SUCCESS with the new state, or FAILURE when it
  returns None (`onRunning`).  An action halted while RUNNING (`onHalted`)
  has no effect.

Why that timing: it is the smallest model in which reactivity shows.  With
actions that complete in the tick that starts them, a ReactiveSequence goes
from a finished action straight on to the next sibling in the same tick,
without re-checking the conditions before it, so e.g. the drop-before-pick
shape ([handEmpty-PPA(drop), canReach-PPA(pull), pick]) would pick with a full
hand; real robot actions are asynchronous.  And it is exact for a predicted
state: only actions change the state, and at most one leaf is RUNNING at a
time (no Parallel), so the state when an action completes is the state when it
started -- calling `action_fn` at the end loses nothing.

The composites follow BT.CPP 4.8.2 (src/controls, src/decorators), checked
against it leaf by leaf in tests/test_bt_btcpp.py:

* Sequence / Fallback remember the running child and resume there; they reset
  their children when they finish.
* ReactiveSequence / ReactiveFallback tick every child from the first at every
  tick; when a child returns RUNNING every other child is halted.
* RetryUntilSuccessful(n) re-ticks its child after a FAILURE, up to n attempts
  in all (-1: for ever).  As in BT.CPP, a child that fails in the same tick it
  started (synchronously) is retried at the next tick (the node returns
  RUNNING), a child that was RUNNING and then fails is retried at once.
* Inverter swaps SUCCESS and FAILURE.

The trace is one `Tick` per tick: the root's status, the state after the tick,
and the events in the order they happened -- (path, status) each time a node
returns a status, and (path, IDLE) when a RUNNING node is halted.  Paths are
`model.walk`'s.  `ascii_tree` draws the tree with the statuses of a tick, like
py_trees' `display.ascii_tree`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from enum import Enum
from typing import Any, NamedTuple

from affpddl.bt import model as m


class Status(str, Enum):
    IDLE = "IDLE"
    RUNNING = "RUNNING"
    SUCCESS = "SUCCESS"
    FAILURE = "FAILURE"

    def __str__(self) -> str:
        return self.value


ConditionFn = Callable[[m.Condition, Any], bool]
ActionFn = Callable[[m.Action, Any], Any]
Event = tuple[str, Status]


class Tick(NamedTuple):
    status: Status  # the root's, at the end of the tick
    events: tuple[Event, ...]
    state: Any  # after the tick

    @property
    def statuses(self) -> dict[str, Status]:
        """The last status of every node that this tick reached, by path."""
        return dict(self.events)


class Outcome(NamedTuple):
    """What a run gives; the final state is `trace[-1].state`."""

    status: Status  # SUCCESS or FAILURE, or RUNNING when max_ticks ran out
    executed: list[m.Action]  # the actions that completed with SUCCESS, in order
    trace: list[Tick]


def done(status: Status) -> bool:
    return status in (Status.SUCCESS, Status.FAILURE)


class _Context:
    def __init__(self, condition_fn: ConditionFn, action_fn: ActionFn, state: Any) -> None:
        self.condition_fn = condition_fn
        self.action_fn = action_fn
        self.state = state
        self.executed: list[m.Action] = []
        self.events: list[Event] = []


class _Node:
    """A node of the tree being ticked: the model node, its path and its status."""

    def __init__(self, path: str, node: m.Node, ctx: _Context) -> None:
        self.path, self.node, self.ctx = path, node, ctx
        self.status = Status.IDLE
        self.children = [_build(p, c, ctx) for p, c in m.child_paths(path, node)]

    def tick(self) -> Status:
        status = self._tick()
        self.status = status
        self.ctx.events.append((self.path, status))
        return status

    def _tick(self) -> Status:
        raise NotImplementedError

    def halt(self) -> None:
        """Halt a RUNNING node (BT.CPP's haltNode + resetStatus)."""
        self._halt()
        self.status = Status.IDLE
        self.ctx.events.append((self.path, Status.IDLE))

    def _halt(self) -> None:
        self.reset_children()

    def halt_child(self, child: _Node) -> None:
        if child.status == Status.RUNNING:
            child.halt()
        child.status = Status.IDLE

    def reset_children(self) -> None:
        for child in self.children:
            self.halt_child(child)


class _Condition(_Node):
    def _tick(self) -> Status:
        return Status.SUCCESS if self.ctx.condition_fn(self.node, self.ctx.state) else Status.FAILURE


class _Action(_Node):
    def _tick(self) -> Status:
        if self.status == Status.IDLE:
            return Status.RUNNING
        if self.status != Status.RUNNING:  # finished and not reset: BT.CPP returns the old status
            return self.status
        new_state = self.ctx.action_fn(self.node, self.ctx.state)
        if new_state is None:
            return Status.FAILURE
        self.ctx.state = new_state
        self.ctx.executed.append(self.node)
        return Status.SUCCESS

    def _halt(self) -> None:
        pass


class _Sequence(_Node):
    """Sequence (resumes at the running child) or Fallback, with `stop_on` the
    status that ends it early: FAILURE for a Sequence, SUCCESS for a Fallback."""

    def __init__(self, path: str, node: m.Node, ctx: _Context, stop_on: Status) -> None:
        super().__init__(path, node, ctx)
        self.stop_on = stop_on
        self.current = 0

    def _tick(self) -> Status:
        while self.current < len(self.children):
            status = self.children[self.current].tick()
            if status == Status.RUNNING:
                return status
            if status == self.stop_on:
                self.reset_children()
                self.current = 0
                return status
            self.current += 1
        self.reset_children()
        self.current = 0
        return Status.SUCCESS if self.stop_on == Status.FAILURE else Status.FAILURE

    def _halt(self) -> None:
        self.reset_children()
        self.current = 0


class _Reactive(_Node):
    """ReactiveSequence (`stop_on` FAILURE) or ReactiveFallback (`stop_on` SUCCESS)."""

    def __init__(self, path: str, node: m.Node, ctx: _Context, stop_on: Status) -> None:
        super().__init__(path, node, ctx)
        self.stop_on = stop_on

    def _tick(self) -> Status:
        for child in self.children:
            status = child.tick()
            if status == Status.RUNNING:
                for other in self.children:
                    if other is not child:
                        self.halt_child(other)
                return status
            if status == self.stop_on:
                self.reset_children()
                return status
        self.reset_children()
        return Status.SUCCESS if self.stop_on == Status.FAILURE else Status.FAILURE


class _Retry(_Node):
    def __init__(self, path: str, node: m.RetryUntilSuccessful, ctx: _Context) -> None:
        super().__init__(path, node, ctx)
        self.attempts = node.num_attempts
        self.tries = 0

    def _more(self) -> bool:
        return self.attempts == -1 or self.tries < self.attempts

    def _tick(self) -> Status:
        (child,) = self.children
        while self._more():
            before = child.status
            status = child.tick()
            if status == Status.RUNNING:
                return status
            self.halt_child(child)
            if status == Status.SUCCESS:
                self.tries = 0
                return status
            self.tries += 1
            if before == Status.IDLE and self._more():
                return Status.RUNNING  # a synchronous failure: retry at the next tick
        self.tries = 0
        return Status.FAILURE

    def _halt(self) -> None:
        self.tries = 0
        self.reset_children()


class _Inverter(_Node):
    def _tick(self) -> Status:
        (child,) = self.children
        status = child.tick()
        if status == Status.RUNNING:
            return status
        self.halt_child(child)
        return Status.FAILURE if status == Status.SUCCESS else Status.SUCCESS


def _build(path: str, node: m.Node, ctx: _Context) -> _Node:
    if isinstance(node, m.Condition):
        return _Condition(path, node, ctx)
    if isinstance(node, m.Action):
        return _Action(path, node, ctx)
    if isinstance(node, (m.Sequence, m.Fallback)):
        stop_on = Status.FAILURE if isinstance(node, m.Sequence) else Status.SUCCESS
        return (_Reactive if node.reactive else _Sequence)(path, node, ctx, stop_on)
    if isinstance(node, m.RetryUntilSuccessful):
        return _Retry(path, node, ctx)
    if isinstance(node, m.Inverter):
        return _Inverter(path, node, ctx)
    raise TypeError(f"not a BT model node: {node!r}")


def run(
    tree: m.Tree,
    condition_fn: ConditionFn,
    action_fn: ActionFn,
    state: Any,
    max_ticks: int = 1000,
) -> Outcome:
    """Tick `tree` from `state` until the root returns SUCCESS or FAILURE, at
    most `max_ticks` times.  Neither callable may change `state` in place:
    `action_fn` returns the new state."""
    ctx = _Context(condition_fn, action_fn, state)
    root = _build(m.label(tree.root), tree.root, ctx)
    trace: list[Tick] = []
    status = Status.IDLE
    for _ in range(max_ticks):
        ctx.events = []
        status = root.tick()
        trace.append(Tick(status, tuple(ctx.events), ctx.state))
        if done(status):
            break
    return Outcome(status, ctx.executed, trace)


def leaf_events(trace: list[Tick], tree: m.Tree) -> list[tuple[Event, ...]]:
    """The trace with only the leaves' events: what BT.CPP's callbacks see."""
    leaves = {path for path, node in m.walk(tree) if isinstance(node, m.LEAVES)}
    return [tuple(e for e in tick.events if e[0] in leaves) for tick in trace]


_SYMBOLS = {
    (m.Sequence, False): "{-}",  # py_trees: a sequence with memory
    (m.Sequence, True): "[-]",
    (m.Fallback, False): "{o}",
    (m.Fallback, True): "[o]",
}


def ascii_tree(tree: m.Tree, statuses: Mapping[str, Status] | None = None) -> str:
    """The tree as indented text, one node a line, with each node's status from
    `statuses` (e.g. `trace[-1].statuses`) where it has one:

        [o] ReactiveFallback [RUNNING]
            --? objectAtPose(can,p1) [FAILURE]
            [-] ReactiveSequence [RUNNING]
                --> pull(can,p1,fetch) [RUNNING]

    `{-}`/`{o}` are Sequence/Fallback (with memory), `[-]`/`[o]` their
    reactive kinds, `-^-` a decorator, `--?` a condition, `-->` an action.
    """
    statuses = statuses or {}
    lines: list[str] = []

    def draw(path: str, node: m.Node, depth: int) -> None:
        if isinstance(node, m.Condition):
            head = "--? " + m.label(node)
        elif isinstance(node, m.Action):
            head = "--> " + m.label(node)
        elif isinstance(node, (m.Sequence, m.Fallback)):
            head = f"{_SYMBOLS[type(node), node.reactive]} {m.type_name(node)}"
        else:
            head = f"-^- {m.type_name(node)}"
            if isinstance(node, m.RetryUntilSuccessful):
                head += f"({node.num_attempts})"
        if not isinstance(node, m.LEAVES) and node.name is not None:
            head += f' "{node.name}"'
        status = statuses.get(path)
        lines.append("    " * depth + head + (f" [{status}]" if status is not None else ""))
        for child_path, child in m.child_paths(path, node):
            draw(child_path, child, depth + 1)

    draw(m.label(tree.root), tree.root, 0)
    return "\n".join(lines) + "\n"
