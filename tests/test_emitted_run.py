"""The tree `affpddl simulate` runs is the XML `affpddl plan` writes, ports and numbers included, in BehaviorTree.CPP.

affpddl.bt.remote runs a file in the C++ runner of examples/btcpp (built once by affpddl.bt.runner), every leaf
registered with its typed ports, the leaves answered from Python: it must tick like affpddl.bt.tick (the
project's model of BT.CPP's semantics), hand each leaf the ports BT.CPP read (poses equal to the planner's to
1e-9), and `simulate` must run exactly `Plan.xml()`.  Each action leaf carries its own numbers: those of the
state the planner predicted before it (affpddl.planner.ports), so the same ground action at two places gets two.
"""

from __future__ import annotations

import random
from pathlib import Path

import numpy as np
import pytest

from test_bt_btcpp import _random_action, _random_condition, _random_node
from test_scenarios import emitted

import affpddl
from affpddl.bt import model as bt
from affpddl.bt import remote, runner, tick
from affpddl.bt.xml import to_xml
from affpddl.planner import ports

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def exe():
    return runner.executable()


def _events(trace, tree):
    """Per tick: the leaves' events as (ID, status), and the root's status."""
    leaves = {path: n for path, n in bt.walk(tree) if isinstance(n, bt.LEAVES)}
    ours = tick.leaf_events(trace, tree)
    return [[(leaves[p].id, s) for p, s in events] for events in ours]


def test_the_remote_run_ticks_random_trees_like_tick_py(exe):
    """Sequence, Fallback, their reactive kinds, Retry and Inverter at random: BT.CPP loading the written XML,
    its leaves answered over the pipe, gives tick.py's statuses, events, executed actions and states."""
    for seed in range(60):
        tree = bt.Tree(_random_node(random.Random(seed), 4))
        ours = tick.run(tree, _random_condition, _random_action, (0, 0, 0), 30)
        theirs = remote.run_emitted(to_xml(tree), _random_condition, _random_action, (0, 0, 0), 30, exe=exe)
        assert theirs.status == ours.status, seed
        assert [(a.id, dict(a.ports)) for a in theirs.executed] == [(a.id, dict(a.ports)) for a in ours.executed]
        assert [t.status for t in theirs.trace] == [t.status for t in ours.trace], seed
        assert [[(p.split("#")[0], s) for p, s in t.events] for t in theirs.trace] == _events(ours.trace, tree)
        assert [t.state for t in theirs.trace] == [t.state for t in ours.trace], seed


def test_a_callback_error_stops_the_remote_run_and_is_raised(exe):
    tree = bt.Tree(_random_node(random.Random(3), 3))

    def broken(leaf, state):
        raise KeyError("no such fact")

    with pytest.raises(KeyError, match="no such fact"):
        remote.run_emitted(to_xml(tree), broken, broken, (0, 0, 0), 30, exe=exe)


def test_a_file_btcpp_refuses_raises_its_message(exe):
    plan = emitted("push-screwdriver")
    text = plan.xml().replace('p_pose="', 'p_pose="not a pose;', 1)
    with pytest.raises(remote.RemoteError, match="can not be converted"):
        remote.run_emitted(text, lambda *a: True, lambda *a: None, None, 10, exe=exe)


@pytest.mark.parametrize("name", ["pick-hammer", "push-screwdriver"])
def test_the_leaves_get_the_planners_numbers_from_btcpp(exe, name):
    """The emitted file run by BT.CPP, conditions answered as the planner predicted them (in order), actions
    succeeding: every action leaf is handed its ID, its arguments and its numeric ports, each pose equal to the
    planner's number for that leaf to 1e-9."""
    plan = emitted(name)
    tree = plan.tree
    wanted = {}  # (ID, args) -> the numbers its leaves carry in the tree
    params = {a.name: bt.port_names([p.name for p in a.params]) for a in plan.task.domain.actions}
    ids = bt.leaf_ids([], [a.name for a in plan.task.domain.actions])[1]
    for node in bt.iter_nodes(tree):
        if isinstance(node, bt.Action):
            wanted.setdefault(node.id, []).append(dict(node.ports))
    steps = iter(plan.steps)
    handed = []

    def action_fn(leaf, state):
        step = next(steps)
        got = dict(leaf.ports)
        assert leaf.id == ids[step.action]
        assert tuple(got[p] for p in params[step.action]) == step.args
        handed.append((leaf.id, got))
        return state + 1

    # the conditions answer what the planner predicted once `state` actions have finished (its own run)
    from affpddl.planner.predicted import world_script

    answers = {}
    for line in world_script(plan).splitlines():
        head, _, value = line.rpartition(" -> ")
        k, _, key = head.partition(" ")
        answers.setdefault(key, []).append((int(k), value == "1"))

    def condition_fn(leaf, state):
        key = " ".join([leaf.id] + [f"{p}={v}" for p, v in sorted(leaf.ports) if not p.endswith("_pose")])
        known = [v for k, v in sorted(answers.get(key, [])) if k <= state]
        return known[-1] if known else True

    def same(written: dict, got: dict) -> bool:
        if set(written) != set(got):
            return False
        for port, value in written.items():
            if _is_pose(value):
                a, b = np.array(ports.parse_poses(got[port])), np.array(ports.parse_poses(value))
                if a.shape != b.shape or not np.allclose(a, b, atol=1e-9, rtol=0):
                    return False
            elif got[port] != value:
                return False
        return True

    outcome = remote.run_emitted(plan.xml(), condition_fn, action_fn, 0, 400, exe=exe)
    assert outcome.status == tick.Status.SUCCESS
    assert len(handed) == len(plan.steps)
    for leaf_id, got in handed:
        assert any(same(w, got) for w in wanted[leaf_id]), (leaf_id, got)
    assert sum(_is_pose(v) for _, got in handed for v in got.values()) >= 5


def _is_pose(value: str) -> bool:
    return value.count(";") >= 6


def test_simulate_runs_the_xml_plan_writes(monkeypatch):
    """`affpddl.simulate` hands BT.CPP `Plan.xml()` itself, and its augment leaf reads its grasp from its ports."""
    task = affpddl.load(ROOT / "domains" / "tooluse.pddl", ROOT / "problems" / "push-screwdriver.pddl")
    plan = affpddl.plan(task)
    run = remote.run_emitted
    seen = []

    def spy(xml_text, condition_fn, action_fn, state, max_ticks=1000, **options):
        seen.append(xml_text)
        return run(xml_text, condition_fn, action_fn, state, max_ticks, **options)

    from affpddl.sim import execute

    monkeypatch.setattr(execute, "run_emitted", spy)
    read = []
    port_pose = execute.Executor.port_pose

    def watched(self, name):
        value = port_pose(self, name)
        read.append((name, value is not None))
        return value

    monkeypatch.setattr(execute.Executor, "port_pose", watched)
    outcome = affpddl.simulate(task, plan=plan, replans=0)
    assert seen and seen[0] == plan.xml()
    assert ("tool_in_gripper", True) in read
    assert outcome.runs[0].executed == ["augment", "push"], outcome.reason


def test_a_leaf_without_a_port_its_id_declares_gets_the_ports_it_has(exe):
    """Two leaves of one action ID, one without the stroke the other carries (no numbers found for it): BT.CPP
    loads the file and hands each leaf the ports it has."""
    tree = bt.Tree(bt.Sequence([bt.Action("push", (("o", "a"), ("stroke", "1.0;2.0;3.0;0.0;0.0;0.0;1.0"))),
                                bt.Action("push", (("o", "b"),))], reactive=False))
    outcome = remote.run_emitted(to_xml(tree), lambda *a: True, lambda leaf, s: s + [dict(leaf.ports)], [], 10,
                                 exe=exe)
    assert outcome.status == tick.Status.SUCCESS
    assert outcome.trace[-1].state == [{"o": "a", "stroke": "1.0;2.0;3.0;0.0;0.0;0.0;1.0"}, {"o": "b"}]
