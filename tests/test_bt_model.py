"""The BT model: node validation, the PPA shape, paths, and the naming rules
for ports and leaf IDs (affpddl/bt/model.py)."""

from __future__ import annotations

import pytest

from affpddl.bt.model import (
    BUILTIN_NODE_IDS,
    RESERVED_IDS,
    Action,
    Condition,
    Fallback,
    Inverter,
    RetryUntilSuccessful,
    Sequence,
    Tree,
    is_leaf_id,
    is_port_name,
    leaf_ids,
    port_names,
    ppa,
    walk,
)

HAND = Condition("robotHandEmpty", (("r", "fetch"),))
REACH = Condition("canReachObj", (("o", "can"), ("r", "fetch")))
HOOK = Condition("hasHook", (("r", "fetch"),))
AT = Condition("objectAtPose", (("o", "can"), ("p", "p1")))
PULL = Action("pull", (("o", "can"), ("p", "p1"), ("r", "fetch")))
AUGMENT = Action("augment", (("r", "fetch"), ("t", "umbrella")))


# --------------------------------------------------------------------------- port names


@pytest.mark.parametrize(
    "params, expected",
    [
        (["?obj", "?r"], ["obj", "r"]),
        (["obj"], ["obj"]),  # no '?': taken as it is
        (["?name", "?ID"], ["p_name", "p_ID"]),  # BT.CPP's reserved attributes
        (["?_x", "?1st", "?"], ["p__x", "p_1st", "p_"]),  # must start with a letter
        (["?a.b", "?a-b", "?ü"], ["a_b", "a_b_2", "p__"]),  # only [A-Za-z0-9_]; Groot2 refuses dots
        (["?x", "?x", "?x_2", "?x"], ["x", "x_2", "x_2_2", "x_3"]),  # duplicates: first free _k
        (["?_autoremap", "?_skipIf"], ["p__autoremap", "p__skipIf"]),
    ],
)
def test_port_names(params, expected):
    assert port_names(params) == expected
    assert all(is_port_name(p) for p in expected)
    assert len(set(expected)) == len(expected)


def test_port_name_validity():
    assert is_port_name("obj") and is_port_name("o2") and is_port_name("Robot_1")
    for bad in ["", "_x", "2x", "a.b", "a-b", "a b", "name", "ID", "_autoremap"]:
        assert not is_port_name(bad), bad


# --------------------------------------------------------------------------- leaf IDs


def test_leaf_ids_keep_plain_names():
    preds, acts = leaf_ids(["canReachObj", "robotHandEmpty"], ["pull", "pick-up"])
    assert preds == {"canReachObj": "canReachObj", "robotHandEmpty": "robotHandEmpty"}
    assert acts == {"pull": "pull", "pick-up": "pick-up"}  # BT.CPP accepts '-' in an ID


def test_leaf_ids_rename_builtin_nodes_and_xml_tags():
    preds, acts = leaf_ids(["Sequence", "Timeout", "Condition"], ["Delay", "Sleep", "Action", "SubTree"])
    assert preds == {
        "Sequence": "Sequence_condition",
        "Timeout": "Timeout_condition",
        "Condition": "Condition_condition",
    }
    assert acts == {
        "Delay": "Delay_action",
        "Sleep": "Sleep_action",
        "Action": "Action_action",
        "SubTree": "SubTree_action",
    }


def test_leaf_ids_action_named_like_a_predicate():
    preds, acts = leaf_ids(["at", "at_action"], ["at", "move"])
    # The predicate keeps its name; the action's suffix is taken too, so _2.
    assert preds == {"at": "at", "at_action": "at_action"}
    assert acts == {"at": "at_action_2", "move": "move"}


def test_leaf_ids_sanitise_and_are_deterministic():
    preds, acts = leaf_ids(["a.b", "a_b", "1x"], ["go!"])
    assert preds == {"1x": "n_1x", "a.b": "a_b", "a_b": "a_b_condition"}  # sorted: "a.b" comes first
    assert acts == {"go!": "go_"}
    assert leaf_ids(["a_b", "1x", "a.b"], ["go!"]) == (preds, acts)  # input order does not matter
    assert all(is_leaf_id(x) for x in [*preds.values(), *acts.values()])


def test_reserved_ids_cover_the_usual_builtins():
    for name in ["Sequence", "Fallback", "ReactiveSequence", "ReactiveFallback", "Parallel", "Inverter",
                 "RetryUntilSuccessful", "Repeat", "ForceSuccess", "ForceFailure", "AlwaysSuccess",
                 "AlwaysFailure", "SubTree", "Script", "ScriptCondition", "Sleep", "SetBlackboard",
                 "Switch2", "Switch6", "IfThenElse", "WhileDoElse", "KeepRunningUntilFailure", "Timeout",
                 "Delay", "RunOnce", "Precondition"]:  # fmt: skip
        assert name in BUILTIN_NODE_IDS, name
    assert {"Action", "Condition", "Decorator", "Control", "BehaviorTree", "root"} <= RESERVED_IDS


# --------------------------------------------------------------------------- nodes


def test_nodes_are_frozen_and_compare_by_value():
    assert Condition("hasHook", [("r", "fetch")]) == HOOK  # lists are kept as tuples
    assert hash(Sequence([HOOK], reactive=True)) == hash(Sequence((HOOK,), reactive=True))
    with pytest.raises(AttributeError):
        HOOK.id = "x"  # type: ignore[misc]
    assert Condition("hasHook", HOOK.ports, link="1") != HOOK


@pytest.mark.parametrize(
    "build, message",
    [
        (lambda: Condition("Sequence"), "not a valid custom node ID"),
        (lambda: Action("pick up"), "not a valid custom node ID"),
        (lambda: Condition("at", (("name", "x"),)), "not a valid BT.CPP port name"),
        (lambda: Condition("at", (("o.x", "x"),)), "not a valid BT.CPP port name"),
        (lambda: Condition("at", (("o", "a"), ("o", "b"))), "duplicate port names"),
        (lambda: Condition("at", link=""), "empty link"),
        (lambda: Sequence([], reactive=False), "at least one child"),
        (lambda: Fallback((), reactive=True), "at least one child"),
        (lambda: RetryUntilSuccessful(HOOK, 0), "num_attempts"),
        (lambda: Tree(HOOK, id="root"), "tree ID"),
        (lambda: ppa([], [HAND], PULL), "at least one postcondition"),
    ],
)
def test_invalid_nodes_are_refused(build, message):
    with pytest.raises(ValueError, match=message):
        build()


# --------------------------------------------------------------------------- PPA


def test_ppa_one_postcondition():
    assert ppa([AT], [REACH, HOOK], PULL) == Fallback([AT, Sequence([REACH, HOOK, PULL], reactive=True)], reactive=True)


def test_ppa_several_postconditions_are_a_post_condition_tree():
    tree = ppa([REACH, HOOK], [HAND], AUGMENT, name="augment PPA")
    assert tree == Fallback(
        [Sequence([REACH, HOOK], reactive=False, name="PostConditionTree"), Sequence([HAND, AUGMENT], reactive=True)],
        reactive=True,
        name="augment PPA",
    )


def test_ppa_without_preconditions():
    assert ppa([AT], [], PULL) == Fallback([AT, PULL], reactive=True)


def test_ppa_brought_down_and_alternatives():
    linked = Action("pull", PULL.ports, link="3")
    tree = ppa([REACH], [HAND], AUGMENT, brought_down=[linked], attempts=3)
    # The brought-down action runs only when the postconditions do not hold after the action, in a
    # non-reactive Fallback: nothing halts it once started (and nothing starts it when they hold).
    chain = Sequence(
        [Fallback([REACH, Sequence([HAND, AUGMENT], reactive=True)], reactive=True),
         Fallback([REACH, linked], reactive=False)],
        reactive=False,
    )
    assert tree == RetryUntilSuccessful(chain, 3)
    assert ppa([REACH], [HAND], AUGMENT, brought_down=[linked], name="n") == Sequence(chain.children, reactive=False, name="n")
    # Alternatives without anything brought down retry the reactive sequence.
    assert ppa([REACH], [HAND], AUGMENT, attempts=-1) == Fallback(
        [REACH, RetryUntilSuccessful(Sequence([HAND, AUGMENT], reactive=True), -1)], reactive=True
    )


# --------------------------------------------------------------------------- paths


def test_walk_gives_every_node_a_path_of_its_own():
    root = Sequence([HOOK, Inverter(HAND), HOOK, Fallback([AT, PULL], reactive=False, name="goal")], reactive=True)
    assert [path for path, _ in walk(Tree(root))] == [
        "ReactiveSequence",
        "ReactiveSequence/hasHook(fetch)[0]",
        "ReactiveSequence/Inverter",
        "ReactiveSequence/Inverter/robotHandEmpty(fetch)",
        "ReactiveSequence/hasHook(fetch)[2]",
        "ReactiveSequence/goal",
        "ReactiveSequence/goal/objectAtPose(can,p1)",
        "ReactiveSequence/goal/pull(can,p1,fetch)",
    ]
    linked = Condition("hasHook", HOOK.ports, link="2")
    assert [p for p, _ in walk(Sequence([HOOK, linked], reactive=False))] == [
        "Sequence",
        "Sequence/hasHook(fetch)",
        "Sequence/hasHook(fetch)*2",
    ]
