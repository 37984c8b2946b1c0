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
`model.walk`'s.  `run(..., events=False)` records none (each `Tick` has the
status and the state only): a path is as long as its node is deep, and the
planner ticks trees thousands of levels deep (a long plan's chain of PPAs), so
the ticker walks them with explicit stacks and makes a path only for an event.
`ascii_tree` draws the tree with the statuses of a tick, like py_trees'
`display.ascii_tree`.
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


_IDLE, _RUNNING, _SUCCESS, _FAILURE = Status.IDLE, Status.RUNNING, Status.SUCCESS, Status.FAILURE


def done(status: Status) -> bool:
    return status in (Status.SUCCESS, Status.FAILURE)


class _Context:
    def __init__(self, condition_fn: ConditionFn, action_fn: ActionFn, state: Any, record: bool = True) -> None:
        self.condition_fn = condition_fn
        self.action_fn = action_fn
        self.state = state
        self.executed: list[m.Action] = []
        self.events: list[Event] | None = [] if record else None  # None: no events are recorded


# Ticking and halting walk the tree with explicit stacks, never by recursion: a
# long plan's tree is a chain of PPAs thousands of levels deep.  A node's tick
# is a small state machine: `begin()` starts it and `resume(status)` hands it
# the status of the child it asked for; each returns the next child to tick
# (a `_Node`) or the node's own status (a `Status`).  The loops of the
# composites below are those of BT.CPP 4.8.2, cut at each child's tick.


class _Node:
    """A node of the tree being ticked: the model node, its path and its status.

    The path is made when first asked for (an event names it) and kept: it is
    as long as the node is deep, and a run without events never needs one."""

    def __init__(self, node: m.Node, ctx: _Context, parent: _Node | None, suffix: str) -> None:
        self.node, self.ctx = node, ctx
        self.parent, self.suffix = parent, suffix  # path = parent's path + suffix
        self._path: str | None = None
        self.status = Status.IDLE
        self.children: list[_Node] = []

    @property
    def path(self) -> str:
        if self._path is None:
            chain: list[_Node] = []
            node: _Node | None = self
            while node is not None and node._path is None:
                chain.append(node)
                node = node.parent
            path = node._path if node is not None else ""
            for n in reversed(chain):
                path = n._path = path + n.suffix
        return self._path

    def tick(self) -> Status:
        """Tick this node and, as it asks, its descendants; its status."""
        events = self.ctx.events
        stack: list[_Node] = []  # the nodes waiting for a child's status, root first
        node = self
        while True:
            result = node.begin()
            while result.__class__ is Status:  # `node` is done ticking
                node.status = result
                if events is not None:
                    events.append((node.path, result))
                if not stack:
                    return result
                node = stack.pop()
                result = node.resume(result)
            stack.append(node)
            node = result

    def begin(self) -> _Node | Status:
        raise NotImplementedError

    def resume(self, status: Status) -> _Node | Status:
        raise NotImplementedError

    def halt(self) -> None:
        """Halt a RUNNING node (BT.CPP's haltNode + resetStatus): its RUNNING
        descendants first, each before its parent, then the node itself."""
        events = self.ctx.events
        stack: list[tuple[_Node, int]] = [(self, 0)]  # (node, its next child to look at)
        while stack:
            node, i = stack[-1]
            kids = node.children
            while i < len(kids):
                child = kids[i]
                i += 1
                if child.status == Status.RUNNING:
                    stack[-1] = (node, i)
                    stack.append((child, 0))
                    break
                child.status = Status.IDLE
            else:
                stack.pop()
                node._halted()
                node.status = Status.IDLE
                if events is not None:
                    events.append((node.path, Status.IDLE))

    def _halted(self) -> None:
        """Reset what the node keeps between ticks, when it is halted."""

    def halt_child(self, child: _Node) -> None:
        if child.status == Status.RUNNING:
            child.halt()
        child.status = Status.IDLE

    def reset_children(self) -> None:
        for child in self.children:
            self.halt_child(child)


class _Condition(_Node):
    def begin(self) -> Status:
        return Status.SUCCESS if self.ctx.condition_fn(self.node, self.ctx.state) else Status.FAILURE

    def tick_in_place(self) -> Status:
        """What `tick` does for a condition (it never returns RUNNING), for a
        parent that ticks its condition children itself: a long plan's tree
        is ticked from the root at every tick, and most of its leaves are
        conditions."""
        ctx = self.ctx
        status = Status.SUCCESS if ctx.condition_fn(self.node, ctx.state) else Status.FAILURE
        self.status = status
        if ctx.events is not None:
            ctx.events.append((self.path, status))
        return status


class _Action(_Node):
    def begin(self) -> Status:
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


class _Sequence(_Node):
    """Sequence (resumes at the running child) or Fallback, with `stop_on` the
    status that ends it early: FAILURE for a Sequence, SUCCESS for a Fallback."""

    def __init__(self, node: m.Node, ctx: _Context, parent: _Node | None, suffix: str, stop_on: Status) -> None:
        super().__init__(node, ctx, parent, suffix)
        self.stop_on = stop_on
        self.current = 0

    def begin(self) -> _Node | Status:
        children = self.children
        while self.current < len(children):
            child = children[self.current]
            if child.__class__ is not _Condition:
                return child
            if child.tick_in_place() is self.stop_on:  # as `resume` would do with its status
                self.reset_children()
                self.current = 0
                return self.stop_on
            self.current += 1
        self.reset_children()
        self.current = 0
        return Status.SUCCESS if self.stop_on == Status.FAILURE else Status.FAILURE

    def resume(self, status: Status) -> _Node | Status:
        if status == Status.RUNNING:
            return status
        if status == self.stop_on:
            self.reset_children()
            self.current = 0
            return status
        self.current += 1
        return self.begin()

    def _halted(self) -> None:
        self.current = 0


class _Reactive(_Node):
    """ReactiveSequence (`stop_on` FAILURE) or ReactiveFallback (`stop_on` SUCCESS)."""

    def __init__(self, node: m.Node, ctx: _Context, parent: _Node | None, suffix: str, stop_on: Status) -> None:
        super().__init__(node, ctx, parent, suffix)
        self.stop_on = stop_on
        self.end_status = Status.SUCCESS if stop_on == Status.FAILURE else Status.FAILURE  # when no child stops it
        self.index = 0  # the child being ticked, within a tick

    def begin(self, index: int = 0) -> _Node | Status:
        """Tick the children from `index` on (BT.CPP's loop over them).  A
        condition child is ticked here, as `tick` would (this is the hot loop
        of a long plan's tree: it is ticked from the root at every tick)."""
        children, stop_on, ctx = self.children, self.stop_on, self.ctx
        while index < len(children):
            child = children[index]
            if child.__class__ is not _Condition:
                self.index = index
                return child
            status = _SUCCESS if ctx.condition_fn(child.node, ctx.state) else _FAILURE
            child.status = status
            if ctx.events is not None:
                ctx.events.append((child.path, status))
            if status is stop_on:  # what `resume` does with a child's status
                self.reset_children()
                return status
            index += 1
        self.reset_children()
        return self.end_status

    def resume(self, status: Status) -> _Node | Status:
        if status is _RUNNING:
            child = self.children[self.index]
            for other in self.children:
                if other is not child:  # self.halt_child(other), inline
                    if other.status is _RUNNING:
                        other.halt()
                    other.status = _IDLE
            return status
        if status is self.stop_on:
            self.reset_children()
            return status
        return self.begin(self.index + 1)


class _Retry(_Node):
    def __init__(self, node: m.RetryUntilSuccessful, ctx: _Context, parent: _Node | None, suffix: str) -> None:
        super().__init__(node, ctx, parent, suffix)
        self.attempts = node.num_attempts
        self.tries = 0
        self.before = Status.IDLE  # the child's status before this attempt's tick

    def _more(self) -> bool:
        return self.attempts == -1 or self.tries < self.attempts

    def begin(self) -> _Node | Status:
        if self._more():
            (child,) = self.children
            self.before = child.status
            return child
        self.tries = 0
        return Status.FAILURE

    def resume(self, status: Status) -> _Node | Status:
        (child,) = self.children
        if status == Status.RUNNING:
            return status
        self.halt_child(child)
        if status == Status.SUCCESS:
            self.tries = 0
            return status
        self.tries += 1
        if self.before == Status.IDLE and self._more():
            return Status.RUNNING  # a synchronous failure: retry at the next tick
        return self.begin()

    def _halted(self) -> None:
        self.tries = 0


class _Inverter(_Node):
    def begin(self) -> _Node:
        (child,) = self.children
        return child

    def resume(self, status: Status) -> Status:
        if status == Status.RUNNING:
            return status
        (child,) = self.children
        self.halt_child(child)
        return Status.FAILURE if status == Status.SUCCESS else Status.SUCCESS


def _make(node: m.Node, ctx: _Context, parent: _Node | None, suffix: str) -> _Node:
    if isinstance(node, m.Condition):
        return _Condition(node, ctx, parent, suffix)
    if isinstance(node, m.Action):
        return _Action(node, ctx, parent, suffix)
    if isinstance(node, (m.Sequence, m.Fallback)):
        stop_on = Status.FAILURE if isinstance(node, m.Sequence) else Status.SUCCESS
        return (_Reactive if node.reactive else _Sequence)(node, ctx, parent, suffix, stop_on)
    if isinstance(node, m.RetryUntilSuccessful):
        return _Retry(node, ctx, parent, suffix)
    if isinstance(node, m.Inverter):
        return _Inverter(node, ctx, parent, suffix)
    raise TypeError(f"not a BT model node: {node!r}")


def _build(root: m.Node, ctx: _Context) -> _Node:
    """The tickable tree for the model tree under `root`."""
    top = _make(root, ctx, None, m.label(root))
    stack = [top]
    while stack:
        parent = stack.pop()
        for suffix, kid in m.child_paths("", parent.node):  # suffix: '/label' or '/label[i]'
            node = _make(kid, ctx, parent, suffix)
            parent.children.append(node)
            stack.append(node)
    return top


def run(
    tree: m.Tree,
    condition_fn: ConditionFn,
    action_fn: ActionFn,
    state: Any,
    max_ticks: int = 1000,
    *,
    events: bool = True,
) -> Outcome:
    """Tick `tree` from `state` until the root returns SUCCESS or FAILURE, at
    most `max_ticks` times.  Neither callable may change `state` in place:
    `action_fn` returns the new state.  With `events=False` every `Tick` of the
    trace has no events (the status and the state only): what the planner
    needs of a long plan's tree, whose paths are long."""
    ctx = _Context(condition_fn, action_fn, state, record=events)
    root = _build(tree.root, ctx)
    trace: list[Tick] = []
    status = Status.IDLE
    for _ in range(max_ticks):
        if events:
            ctx.events = []
        status = root.tick()
        trace.append(Tick(status, tuple(ctx.events) if events else (), ctx.state))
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
    # An explicit stack (a long plan's tree is thousands of levels deep); the
    # paths, as long as the tree is deep, are made only to look statuses up.
    stack: list[tuple[str, m.Node, int]] = [(m.label(tree.root), tree.root, 0)]
    while stack:
        path, node, depth = stack.pop()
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
        kids = m.child_paths(path, node) if statuses else [("", kid) for kid in m.children(node)]
        stack.extend((child_path, child, depth + 1) for child_path, child in reversed(kids))
    return "\n".join(lines) + "\n"
