"""The trees in the real BehaviorTree.CPP 4.8.2 (behaviortreepy 0.1.4):
what it accepts and refuses, and that it ticks every scenario of
tests/test_bt_tick.py -- and a few hundred random trees -- exactly as
affpddl/bt/tick.py does, leaf event by leaf event."""

from __future__ import annotations

import random
import re

import pytest

import behaviortreepy as btpy  # noqa: E402 - the test extra installs it; a missing wheel must fail, not skip

from test_bt_tick import SCENARIOS, figure_6_5, key

from affpddl.bt import btcpp, tick, xml
from affpddl.bt.model import (
    BUILTIN_NODE_IDS,
    Action,
    Condition,
    Fallback,
    Inverter,
    RetryUntilSuccessful,
    Sequence,
    Tree,
    leaf_ids,
)


def wrap(body: str, extra: str = "") -> str:
    return (
        '<root BTCPP_format="4" main_tree_to_execute="MainTree">'
        f'<BehaviorTree ID="MainTree">{body}</BehaviorTree>{extra}</root>'
    )


def load(text: str, conditions=(), actions=()):
    factory = btpy.BehaviorTreeFactory()
    for name in conditions:
        factory.register_simple_condition(name, lambda node: btpy.NodeStatus.SUCCESS)
    for name in actions:
        factory.register_simple_action(name, lambda node: btpy.NodeStatus.SUCCESS)
    return factory.create_tree_from_text(text)


# --------------------------------------------------------------------------- what BT.CPP accepts


def test_builtin_node_ids_are_exactly_those_of_btcpp_4_8():
    factory = btpy.BehaviorTreeFactory()
    for name in sorted(BUILTIN_NODE_IDS):
        with pytest.raises(RuntimeError, match=rf"ID \[{name}\] already registered"):
            factory.register_simple_action(name, lambda node: btpy.NodeStatus.SUCCESS)
    # Names other BT.CPP versions register (or that one might expect): free in 4.8.2.
    for name in ["Switch1", "Switch7", "TryCatch", "Finally", "LatchedSequence", "ParallelFirst",
                 "ManualSelector", "EntryUpdatedAction", "Root", "canReachObj"]:  # fmt: skip
        factory.register_simple_action(name, lambda node: btpy.NodeStatus.SUCCESS)


@pytest.mark.parametrize(
    "tag, message",
    [
        ("Action", "The tag <Action> must have the attribute [ID]"),
        ("Condition", "The tag <Condition> must have the attribute [ID]"),
        ("Decorator", "The tag <Decorator> must have the attribute [ID]"),
        ("Control", "The tag <Control> must have the attribute [ID]"),
        ("BehaviorTree", "must have exactly 1 child"),
    ],
)
def test_xml_tags_cannot_be_leaf_ids(tag, message):
    with pytest.raises(RuntimeError, match=re.escape(message)):
        load(wrap(f'<Sequence><{tag} name="x"/></Sequence>'), actions=[tag])
    renamed = leaf_ids([], [tag])[1][tag]
    assert renamed == f"{tag}_action"
    load(wrap(f"<Sequence><{renamed}/></Sequence>"), actions=[renamed]).tick_exactly_once()


def test_ports_are_refused_on_python_nodes_even_when_declared():
    text = xml.to_xml(figure_6_5().tree)
    with pytest.raises(RuntimeError, match=r"a port with name \[o\] is found in the XML .* providedPorts\(\)"):
        load(text, conditions=["objectAtPose", "canReachObj", "hasHook", "robotHandEmpty", "isSlidable",
                               "straightLineExists", "canReachPose"], actions=["augment", "pull"])  # fmt: skip


def test_no_link_attribute_but_a_name_with_a_link():
    with pytest.raises(RuntimeError, match=r"a port with name \[link\]"):
        load(wrap('<hasHook link="2"/>'), conditions=["hasHook"])
    names = ["hasHook*2", "pull*3", "canReachObj(can,fetch)*1", "a/b c.d &amp; {x}", ""]
    body = "".join(f'<hasHook name="{n}"/>' for n in names)
    assert load(wrap(f"<Sequence>{body}</Sequence>"), conditions=["hasHook"]).tick_exactly_once() == (
        btpy.NodeStatus.SUCCESS
    )


def test_the_executable_copy_loads_with_or_without_the_nodes_model():
    tree = figure_6_5().tree
    copy = btcpp.executable_xml(tree)
    assert "<TreeNodesModel" not in copy and ' o="' not in copy
    assert '<pull name="Goal/ReactiveFallback/ReactiveSequence/pull(can,p1,fetch)*3"/>' in copy
    model = xml.to_xml(tree)
    model = model[model.index("  <TreeNodesModel>") : model.index("</root>")]
    with_model = copy.replace("</root>", model + "</root>")
    conditions = [n for k, n, _ in xml.nodes_model(tree) if k == "Condition"]
    actions = [n for k, n, _ in xml.nodes_model(tree) if k == "Action"]
    for text in (copy, with_model):
        load(text, conditions=conditions, actions=actions).tick_exactly_once()


# --------------------------------------------------------------------------- the same run as tick.py


def same_run(tree, condition_fn, action_fn, state, max_ticks=50):
    ours = tick.run(tree, condition_fn, action_fn, state, max_ticks)
    theirs = btcpp.run_in_btcpp(tree, condition_fn, action_fn, state, max_ticks)
    assert theirs.status == ours.status
    assert theirs.executed == ours.executed
    assert [t.status for t in theirs.trace] == [t.status for t in ours.trace]
    assert [t.events for t in theirs.trace] == tick.leaf_events(ours.trace, tree)
    assert [t.state for t in theirs.trace] == [t.state for t in ours.trace]
    return theirs


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_btcpp_ticks_each_scenario_like_tick_py(name):
    same_run(*SCENARIOS[name](), max_ticks=12)


def test_btcpp_orders_pull_drop_pick():
    status, executed, _ = same_run(*SCENARIOS["drop_before_pick"]())
    assert status == tick.Status.SUCCESS
    assert [key(a) for a in executed] == ["pull(can,p0,fetch)", "drop(umbrella,fetch)", "pick-up(can,fetch)"]


def _random_node(rng: random.Random, depth: int):
    if depth == 0 or rng.random() < 0.3:
        leaf = Condition if rng.random() < 0.5 else Action
        prefix = "c" if leaf is Condition else "a"
        return leaf(f"{prefix}{rng.randrange(3)}", (("v", str(rng.randrange(3))), ("k", str(rng.randrange(3)))))
    r = rng.random()
    if r < 0.15:
        return RetryUntilSuccessful(_random_node(rng, depth - 1), rng.choice([1, 2, 3, -1]))
    if r < 0.25:
        return Inverter(_random_node(rng, depth - 1))
    kids = [_random_node(rng, depth - 1) for _ in range(rng.randint(1, 4))]
    return rng.choice([Sequence, Fallback])(kids, reactive=rng.random() < 0.5)


def _random_condition(leaf, state):
    p = dict(leaf.ports)
    return (state[int(p["v"])] + int(p["k"]) + int(leaf.id[1])) % 3 != 0


def _random_action(leaf, state):
    p = dict(leaf.ports)
    v = int(p["v"])
    if (state[v] * 7 + int(p["k"]) + sum(state)) % 4 == 0:
        return None
    new = list(state)
    new[v] += 1 + int(leaf.id[1])
    return tuple(new)


def test_btcpp_ticks_random_trees_like_tick_py():
    """Sequence, Fallback, their reactive kinds, Retry and Inverter, nested at
    random over scripted leaves: halts, retries and preemptions included."""
    for seed in range(400):
        tree = Tree(_random_node(random.Random(seed), 4))
        same_run(tree, _random_condition, _random_action, (0, 0, 0), max_ticks=30)


def test_a_callback_error_is_raised_not_turned_into_failure():
    s = SCENARIOS["push_ppa"]()

    def broken(leaf, state):
        raise KeyError("no such fact")

    with pytest.raises(KeyError, match="no such fact"):
        btcpp.run_in_btcpp(s.tree, broken, s.action_fn, s.state)
