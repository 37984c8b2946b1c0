"""Running a tree in the real BehaviorTree.CPP, through `behaviortreepy`.

behaviortreepy 0.1.4 (BT.CPP 4.8.2) registers Python callbacks as nodes but
cannot declare their ports, and BT.CPP refuses a port attribute that the
registered node does not declare -- even when the XML's TreeNodesModel
declares it (measured: "a port with name [o] is found in the XML (<C>, line 1)
but not in the providedPorts() of its registered node type").  So the emitted
tree, which keeps its ports for C++ users, cannot be loaded as it is from
Python.  `executable_xml` writes a copy whose custom leaves carry only a
`name`: the leaf's path in the tree (`model.walk`; BT.CPP accepts any
characters in a name), and no TreeNodesModel (BT.CPP does not need one; it
would load -- it ignores the model of a registered leaf).  Each custom ID is
registered once; the callback finds the leaf, ports and link included, by the
node's name.  (The file itself, ports included, is run from C++ by
examples/btcpp -- affpddl.bt.runner -- which declares every port; `affpddl simulate` runs
its trees so, the leaves answered from Python: affpddl.bt.remote.)

`run_in_btcpp` has `tick.run`'s signature and result: conditions are
SimpleConditions calling `condition_fn(leaf, state)`; actions are
StatefulActions whose `onStart` returns RUNNING and whose `onRunning` calls
`action_fn(leaf, state)` (None: FAILURE), so an action takes one tick, as in
tick.py -- or, with `action_ticks=n`, returns RUNNING from `onRunning` n-1
times first, as a robot's action stays RUNNING while it moves (the state
changes when it finishes; a halted action changes nothing).  The tree is ticked with `tick_exactly_once` (BT.CPP's
EXACTLY_ONCE: no extra tick when a node asks to be woken up, which is what
makes a tick here one tick of tick.py).  The trace has the leaves' events only
(the binding shows no other node's status): each condition's result, an
action's RUNNING at its start and result at its end, and (path, IDLE) when an
action is halted; the root's status per tick.  An exception in a callback,
which BT.CPP would turn into a FAILURE, is raised again after the tick.
"""

from __future__ import annotations

from typing import Any

import behaviortreepy as btpy

from affpddl.bt import model as m
from affpddl.bt import xml
from affpddl.bt.tick import ActionFn, ConditionFn, Event, Outcome, Status, Tick, done


def executable_xml(tree: m.Tree) -> str:
    """`tree` as XML that behaviortreepy can load: each custom leaf with only
    `name` = its path, no ports, no TreeNodesModel."""
    return xml.render(tree, leaf_attrs=lambda path, _leaf: [("name", path)], with_nodes_model=False)


def _status(value: btpy.NodeStatus) -> Status:
    return Status[value.name]


def run_in_btcpp(
    tree: m.Tree,
    condition_fn: ConditionFn,
    action_fn: ActionFn,
    state: Any,
    max_ticks: int = 1000,
    action_ticks: int = 1,
) -> Outcome:
    """Tick `tree` in BT.CPP from `state` until the root returns SUCCESS or
    FAILURE, at most `max_ticks` times; see `tick.run`.  Each action takes
    `action_ticks` ticks after the one that starts it."""
    if action_ticks < 1:
        raise ValueError(f"action_ticks must be >= 1, not {action_ticks}")
    leaves: dict[str, m.Leaf] = {path: n for path, n in m.walk(tree) if isinstance(n, m.LEAVES)}
    box: dict[str, Any] = {"state": state, "error": None}
    executed: list[m.Action] = []
    events: list[Event] = []

    def guarded(fn):
        def callback(node: btpy.TreeNode):
            try:
                return fn(node.name())
            except Exception as exc:  # noqa: BLE001 -- kept and raised after the tick, not a silent FAILURE
                if box["error"] is None:
                    box["error"] = exc
                return btpy.NodeStatus.FAILURE

        return callback

    def condition(path: str):
        ok = condition_fn(leaves[path], box["state"])
        events.append((path, Status.SUCCESS if ok else Status.FAILURE))
        return btpy.NodeStatus.SUCCESS if ok else btpy.NodeStatus.FAILURE

    running: dict[str, int] = {}  # path -> the ticks an action has run since its start

    def start(path: str):
        events.append((path, Status.RUNNING))
        running[path] = 0
        return btpy.NodeStatus.RUNNING

    def finish(path: str):
        running[path] += 1
        if running[path] < action_ticks:
            return btpy.NodeStatus.RUNNING
        leaf = leaves[path]
        new_state = action_fn(leaf, box["state"])
        if new_state is None:
            events.append((path, Status.FAILURE))
            return btpy.NodeStatus.FAILURE
        box["state"] = new_state
        executed.append(leaf)
        events.append((path, Status.SUCCESS))
        return btpy.NodeStatus.SUCCESS

    def halted(path: str):
        events.append((path, Status.IDLE))

    factory = btpy.BehaviorTreeFactory()
    for kind, node_id, _ports in xml.nodes_model(tree):
        if kind == "Condition":
            factory.register_simple_condition(node_id, guarded(condition))
        else:
            factory.register_simple_stateful_action(node_id, guarded(start), guarded(finish), guarded(halted))
    bt = factory.create_tree_from_text(executable_xml(tree))

    trace: list[Tick] = []
    status = Status.IDLE
    for _ in range(max_ticks):
        events.clear()
        status = _status(bt.tick_exactly_once())
        if box["error"] is not None:
            bt.halt_tree()
            raise box["error"]
        trace.append(Tick(status, tuple(events), box["state"]))
        if done(status):
            break
    else:
        bt.halt_tree()
    return Outcome(status, executed, trace)
