"""Trace tests for the Python ticker (affpddl/bt/tick.py), in the py_trees style:
a tiny tree with scripted leaves, ticked, each node's status and the order of
the actions asserted.

The scenarios are functions returning a `Scenario`; tests/test_bt_btcpp.py runs
the same ones in BehaviorTree.CPP and tests/test_bt_xml.py writes
`figure_6_5()` as its golden file.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

from affpddl.bt.model import Action, Condition, Fallback, Node, Sequence, Tree, port_names, ppa
from affpddl.bt.tick import Status, ascii_tree, leaf_events, run

S, F, R, I = Status.SUCCESS, Status.FAILURE, Status.RUNNING, Status.IDLE


# --------------------------------------------------------------------------- a STRIPS world for the leaves


def key(leaf: Condition | Action) -> str:
    """`id(v1,v2)`: the fact a condition tests, the action an action does."""
    return f"{leaf.id}({','.join(v for _, v in leaf.ports)})"


class Strips(NamedTuple):
    """Facts as strings; an action applies when its preconditions hold."""

    actions: dict[str, tuple[set[str], set[str], set[str]]]  # key -> (pre, add, delete)

    def condition(self, leaf: Condition, state: frozenset[str]) -> bool:
        return key(leaf) in state

    def action(self, leaf: Action, state: frozenset[str]) -> frozenset[str] | None:
        pre, add, delete = self.actions[key(leaf)]
        return frozenset((state - delete) | add) if pre <= state else None


class Scenario(NamedTuple):
    tree: Tree
    condition_fn: Callable
    action_fn: Callable
    state: object


def strips(root: Node, state: set[str], actions: dict) -> Scenario:
    world = Strips(actions)
    return Scenario(Tree(root), world.condition, world.action, frozenset(state))


def cond(name: str, params: str, args: str, link: str | None = None) -> Condition:
    return Condition(name, tuple(zip(port_names(params.split()), args.split())), link)


def act(name: str, params: str, args: str, link: str | None = None) -> Action:
    return Action(name, tuple(zip(port_names(params.split()), args.split())), link)


# --------------------------------------------------------------------------- scenarios


def push_ppa() -> Scenario:
    """PPA(objectAtPose <- push): the postcondition becomes true after the action."""
    root = ppa(
        [cond("objectAtPose", "?o ?p", "can p1")],
        [cond("canReachObj", "?o ?r", "can fetch"), cond("hasFlatEnd", "?r", "fetch")],
        act("push", "?o ?p ?r", "can p1 fetch"),
    )
    actions = {"push(can,p1,fetch)": ({"canReachObj(can,fetch)"}, {"objectAtPose(can,p1)"}, set())}
    return strips(root, {"canReachObj(can,fetch)", "hasFlatEnd(fetch)"}, actions)


def _pick_up_tree(reactive: bool) -> Node:
    hand = cond("robotHandEmpty", "?r", "fetch")
    reach = cond("canReachObj", "?o ?r", "can fetch")
    pre = [
        ppa([hand], [cond("isHolding", "?o ?r", "umbrella fetch")], act("drop", "?o ?r", "umbrella fetch")),
        ppa([reach], [cond("canReachObj", "?o ?r", "umbrella fetch")], act("pull", "?o ?p ?r", "can p0 fetch")),
        act("pick-up", "?o ?r", "can fetch"),
    ]
    return Fallback([cond("isHolding", "?o ?r", "can fetch"), Sequence(pre, reactive=reactive)], reactive=True)


_PICK_UP_WORLD = {
    "drop(umbrella,fetch)": ({"isHolding(umbrella,fetch)"}, {"robotHandEmpty(fetch)"}, {"isHolding(umbrella,fetch)"}),
    # Pulling takes the umbrella as a tool and leaves it in the hand.
    "pull(can,p0,fetch)": (
        {"canReachObj(umbrella,fetch)", "robotHandEmpty(fetch)"},
        {"canReachObj(can,fetch)", "isHolding(umbrella,fetch)"},
        {"robotHandEmpty(fetch)"},
    ),
    "pick-up(can,fetch)": (
        {"robotHandEmpty(fetch)", "canReachObj(can,fetch)"},
        {"isHolding(can,fetch)"},
        {"robotHandEmpty(fetch)"},
    ),
}


def drop_before_pick(reactive: bool = True) -> Scenario:
    """isHolding(can) <- pick-up with preconditions [handEmpty-PPA(drop),
    canReach-PPA(pull)]: the hand is empty at first, pull fills it, so the
    earlier condition becomes false after the later action."""
    return strips(_pick_up_tree(reactive), {"robotHandEmpty(fetch)", "canReachObj(umbrella,fetch)"}, _PICK_UP_WORLD)


class Grasps(NamedTuple):
    """Augment takes the next grasp; pull fails with grasp 1 and works with grasp 2."""

    def condition(self, leaf: Condition, state: tuple[int, bool]) -> bool:
        return leaf.id == "objectAtPose" and state[1]

    def action(self, leaf: Action, state: tuple[int, bool]) -> tuple[int, bool] | None:
        grasp, moved = state
        if leaf.id == "augment":
            return grasp + 1, moved
        return (grasp, True) if grasp >= 2 else None


def retry_grasps() -> Scenario:
    """Retry(3, Sequence(ReactiveFallback(objectAtPose, augment),
    Fallback(objectAtPose, pull*))): the first alternative (grasp) fails, the
    second works."""
    root = ppa(
        [cond("objectAtPose", "?o ?p", "can p1")],
        [],
        act("augment", "?r ?t", "fetch umbrella"),
        brought_down=[act("pull", "?o ?p ?r", "can p1 fetch", link="1")],
        attempts=3,
    )
    world = Grasps()
    return Scenario(Tree(root), world.condition, world.action, (0, False))


def push_or_pull() -> Scenario:
    """Fallback over two PPAs (thesis Fig. 6.5b): push's precondition fails, pull works."""
    at = cond("objectAtPose", "?o ?p", "can p1")
    reach = cond("canReachObj", "?o ?r", "can fetch")
    root = Fallback(
        [
            ppa([at], [reach, cond("hasFlatEnd", "?r", "fetch")], act("push", "?o ?p ?r", "can p1 fetch")),
            ppa([at], [reach, cond("hasHook", "?r", "fetch")], act("pull", "?o ?p ?r", "can p1 fetch")),
        ],
        reactive=False,
    )
    actions = {"pull(can,p1,fetch)": ({"hasHook(fetch)"}, {"objectAtPose(can,p1)"}, set())}
    return strips(root, {"canReachObj(can,fetch)", "hasHook(fetch)"}, actions)


def figure_6_5() -> Scenario:
    """Thesis Figure 6.5: objectAtPose(can,p1) <- pull, whose failed
    precondition canReachObj(can,fetch) <- Augment(fetch, umbrella) with the
    dependent siblings as a PostConditionTree (links 1, 2) and pull brought
    down after Augment (link 3), the grasps retried."""
    pull_args = ("?o ?p ?r", "can p1 fetch")
    reach = cond("canReachObj", "?o ?r", "can fetch", link="1")
    hook = cond("hasHook", "?r", "fetch", link="2")
    augment = ppa(
        [reach, hook],
        [cond("robotHandEmpty", "?r", "fetch"), cond("canReachObj", "?o ?r", "umbrella fetch")],
        act("augment", "?r ?t", "fetch umbrella"),
        brought_down=[act("pull", *pull_args, link="3")],
        attempts=3,
    )
    pull = ppa(
        [cond("objectAtPose", "?o ?p", "can p1")],
        [
            augment,
            hook,
            cond("isSlidable", "?o", "can"),
            cond("straightLineExists", "?o ?p", "can p1"),
            cond("canReachPose", "?p ?r", "p1 fetch"),
        ],
        act("pull", *pull_args, link="3"),
    )
    actions = {
        "augment(fetch,umbrella)": (
            {"robotHandEmpty(fetch)", "canReachObj(umbrella,fetch)"},
            {"canReachObj(can,fetch)", "hasHook(fetch)", "isHolding(umbrella,fetch)"},
            {"robotHandEmpty(fetch)"},
        ),
        "pull(can,p1,fetch)": ({"hasHook(fetch)", "canReachObj(can,fetch)"}, {"objectAtPose(can,p1)"}, set()),
    }
    state = {
        "robotHandEmpty(fetch)",
        "canReachObj(umbrella,fetch)",
        "isSlidable(can)",
        "straightLineExists(can,p1)",
        "canReachPose(p1,fetch)",
    }
    return strips(Sequence([pull], reactive=True, name="Goal"), state, actions)


def two_actions_in_a_reactive_sequence() -> Scenario:
    """The shape ppa() avoids: ReactiveSequence(pre, augment, pull)."""
    root = Sequence(
        [cond("robotHandEmpty", "?r", "fetch"), act("augment", "?r ?t", "fetch umbrella"), act("pull", "?r", "fetch")],
        reactive=True,
    )
    actions = {"augment(fetch,umbrella)": (set(), set(), set()), "pull(fetch)": (set(), set(), set())}
    return strips(root, {"robotHandEmpty(fetch)"}, actions)


SCENARIOS = {
    "push_ppa": push_ppa,
    "drop_before_pick": drop_before_pick,
    "drop_before_pick_non_reactive": lambda: drop_before_pick(reactive=False),
    "retry_grasps": retry_grasps,
    "push_or_pull": push_or_pull,
    "figure_6_5": figure_6_5,
    "two_actions_in_a_reactive_sequence": two_actions_in_a_reactive_sequence,
}


def run_scenario(s: Scenario, max_ticks: int = 50):
    return run(s.tree, s.condition_fn, s.action_fn, s.state, max_ticks)


# --------------------------------------------------------------------------- tests


def test_ppa_postcondition_true_after_the_action():
    status, executed, trace = run_scenario(push_ppa())
    assert status == S
    assert [key(a) for a in executed] == ["push(can,p1,fetch)"]
    post = "ReactiveFallback/objectAtPose(can,p1)"
    seq = "ReactiveFallback/ReactiveSequence"
    push = f"{seq}/push(can,p1,fetch)"
    assert [t.status for t in trace] == [R, S]
    # Tick 1: the postcondition fails, the preconditions hold, push starts.
    assert trace[0].events == (
        (post, F),
        (f"{seq}/canReachObj(can,fetch)", S),
        (f"{seq}/hasFlatEnd(fetch)", S),
        (push, R),
        (seq, R),
        ("ReactiveFallback", R),
    )
    # Tick 2: preconditions re-checked (reactive), push completes, the PPA succeeds.
    assert trace[1].statuses == {
        post: F,
        f"{seq}/canReachObj(can,fetch)": S,
        f"{seq}/hasFlatEnd(fetch)": S,
        push: S,
        seq: S,
        "ReactiveFallback": S,
    }
    assert "objectAtPose(can,p1)" in trace[-1].state
    # Ticked again, the satisfied postcondition short-circuits the PPA: nothing runs.
    again = run(push_ppa().tree, push_ppa().condition_fn, push_ppa().action_fn, trace[-1].state)
    assert again.executed == [] and again.trace[0].events == ((post, S), ("ReactiveFallback", S))


def test_reactive_sequence_orders_pull_drop_pick():
    status, executed, trace = run_scenario(drop_before_pick())
    assert status == S
    assert [key(a) for a in executed] == ["pull(can,p0,fetch)", "drop(umbrella,fetch)", "pick-up(can,fetch)"]
    seq = "ReactiveFallback/ReactiveSequence"
    hand = f"{seq}/ReactiveFallback[0]/robotHandEmpty(fetch)"
    drop = f"{seq}/ReactiveFallback[0]/ReactiveSequence/drop(umbrella,fetch)"
    pull = f"{seq}/ReactiveFallback[1]/ReactiveSequence/pull(can,p0,fetch)"
    pick = f"{seq}/pick-up(can,fetch)"
    assert [t.status for t in trace] == [R, R, R, R, S]
    assert [
        (t.statuses.get(hand), t.statuses.get(pull), t.statuses.get(drop), t.statuses.get(pick)) for t in trace
    ] == [
        (S, R, None, None),  # the hand is empty; pull starts
        (S, S, None, R),  # pull done (the umbrella is in the hand), pick-up starts
        (F, None, R, I),  # handEmpty re-checked: false; drop starts and pick-up is halted
        (F, None, S, R),  # drop done, the hand is empty again; pick-up starts afresh
        (S, None, None, S),  # pick-up done
    ]
    assert (pick, I) in trace[2].events
    assert ascii_tree(drop_before_pick().tree, trace[2].statuses) == (
        "[o] ReactiveFallback [RUNNING]\n"
        "    --? isHolding(can,fetch) [FAILURE]\n"
        "    [-] ReactiveSequence [RUNNING]\n"
        "        [o] ReactiveFallback [RUNNING]\n"
        "            --? robotHandEmpty(fetch) [FAILURE]\n"
        "            [-] ReactiveSequence [RUNNING]\n"
        "                --? isHolding(umbrella,fetch) [SUCCESS]\n"
        "                --> drop(umbrella,fetch) [RUNNING]\n"
        "        [o] ReactiveFallback\n"
        "            --? canReachObj(can,fetch)\n"
        "            [-] ReactiveSequence\n"
        "                --? canReachObj(umbrella,fetch)\n"
        "                --> pull(can,p0,fetch)\n"
        "        --> pick-up(can,fetch) [IDLE]\n"
    )


def test_sequence_with_memory_does_not_see_the_conflict():
    status, executed, trace = run_scenario(drop_before_pick(reactive=False))
    # The Sequence resumes at pick-up without re-checking handEmpty: pick-up fails.
    assert status == F
    assert [key(a) for a in executed] == ["pull(can,p0,fetch)"]
    assert trace[-1].statuses["ReactiveFallback/Sequence/pick-up(can,fetch)"] == F


def test_retry_over_grasps_whose_first_fails():
    status, executed, trace = run_scenario(retry_grasps())
    assert status == S
    assert [a.id for a in executed] == ["augment", "augment", "pull"]
    retry = "RetryUntilSuccessful"
    augment = f"{retry}/Sequence/ReactiveFallback/augment(fetch,umbrella)"
    pull = f"{retry}/Sequence/Fallback/pull(can,p1,fetch)*1"
    assert [t.status for t in trace] == [R, R, R, R, S]
    assert [(t.statuses.get(augment), t.statuses.get(pull), t.statuses.get(retry)) for t in trace] == [
        (R, None, R),
        (S, R, R),  # grasp 1
        (R, F, R),  # pull fails with grasp 1; the retry restarts augment in the same tick
        (S, R, R),  # grasp 2
        (None, S, S),
    ]
    assert trace[-1].state == (2, True)


def test_retry_gives_up_after_num_attempts():
    s = retry_grasps()
    never = lambda leaf, state: (state[0] + 1, False) if leaf.id == "augment" else None
    status, executed, _ = run(s.tree, s.condition_fn, never, s.state)
    assert status == F
    assert [a.id for a in executed] == ["augment"] * 3


def test_fallback_over_alternatives():
    status, executed, trace = run_scenario(push_or_pull())
    assert status == S
    assert [key(a) for a in executed] == ["pull(can,p1,fetch)"]
    first = trace[0].statuses
    assert first["Fallback/ReactiveFallback[0]/ReactiveSequence/hasFlatEnd(fetch)"] == F
    assert first["Fallback/ReactiveFallback[0]"] == F
    assert first["Fallback/ReactiveFallback[1]/ReactiveSequence/pull(can,p1,fetch)"] == R
    # The Fallback has memory: at the next tick it resumes at the pull PPA.
    assert "Fallback/ReactiveFallback[0]/objectAtPose(can,p1)" not in trace[1].statuses


def test_figure_6_5_runs_augment_then_pull():
    s = figure_6_5()
    status, executed, trace = run_scenario(s)
    assert status == S
    assert [key(a) for a in executed] == ["augment(fetch,umbrella)", "pull(can,p1,fetch)"]
    upper = "Goal/ReactiveFallback/ReactiveSequence"
    down = f"{upper}/RetryUntilSuccessful/Sequence/Fallback/pull(can,p1,fetch)*3"
    after = f"{upper}/RetryUntilSuccessful/Sequence/Fallback/PostConditionTree"
    # Augment finishes in tick 1; the PPA's postconditions are checked again at
    # once and hold, so the brought-down pull is not started: its linked
    # counterpart in the upper level runs, once, and nothing is ever halted.
    assert trace[1].statuses[after] == S
    assert all(t.statuses.get(down) is None for t in trace)
    assert trace[1].statuses[f"{upper}/pull(can,p1,fetch)*3"] == R
    assert all(status != I for t in trace for status in t.statuses.values())
    assert len(trace) == 3


def test_an_action_before_another_in_a_reactive_sequence_never_ends():
    status, executed, trace = run_scenario(two_actions_in_a_reactive_sequence(), max_ticks=9)
    assert status == R  # max_ticks ran out
    # augment, done, is restarted at every other tick, and pull halted.
    assert [a.id for a in executed] == ["augment"] * 4
    pull = "ReactiveSequence/pull(fetch)"
    assert [t.statuses.get(pull) for t in trace[:5]] == [None, R, I, R, I]


def test_leaf_events_keep_only_the_leaves():
    s = push_ppa()
    _, _, trace = run_scenario(s)
    assert leaf_events(trace, s.tree)[0] == (
        ("ReactiveFallback/objectAtPose(can,p1)", F),
        ("ReactiveFallback/ReactiveSequence/canReachObj(can,fetch)", S),
        ("ReactiveFallback/ReactiveSequence/hasFlatEnd(fetch)", S),
        ("ReactiveFallback/ReactiveSequence/push(can,p1,fetch)", R),
    )
