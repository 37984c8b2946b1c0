"""Long plans give deep trees: the tree of an n-step plan is a chain of PPAs nested once per step
(affpddl/planner/tree.py), 2n + 1 nodes deep.  Everything that walks a tree -- ticking, halting,
writing the XML, the TreeNodesModel, paths, `walk`, equality, hashing, `repr`, `ascii_tree` -- does
it with an explicit stack, so that trees thousands of levels deep work (they used to end `affpddl
plan` with a RecursionError, exit 70, from about 250 steps on), and what does not need a node's
path (which is as long as the node is deep) does not make one.

BehaviorTree.CPP is another matter: its XML reader (tinyxml2) refuses elements nested more than
about 500 deep, so it cannot load the tree of a plan longer than 248 steps; it says so with an
exception, it does not crash (the last test, in a subprocess in case it ever does).
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from click.testing import CliRunner

from affpddl.bt import btcpp, tick, xml
from affpddl.bt.model import (
    Action,
    Condition,
    Fallback,
    Inverter,
    RetryUntilSuccessful,
    Sequence,
    Tree,
    child_paths,
    iter_nodes,
    label,
    ppa,
    walk,
)
from affpddl.cli import main
from affpddl.frontend import load
from affpddl.planner.plan import plan_task

ROOT = Path(__file__).resolve().parents[1]

LINE_DOMAIN = """(define (domain line)
  (:requirements :strips :typing)
  (:types cell)
  (:predicates (at-robot ?c - cell) (visited ?c - cell) (next ?a ?b - cell))
  (:action move
    :parameters (?from ?to - cell)
    :precondition (and (at-robot ?from) (next ?from ?to))
    :effect (and (at-robot ?to) (visited ?to) (not (at-robot ?from)))))
"""


def line_problem(steps: int) -> str:
    """A robot at the start of a line of steps + 1 cells that must visit the last: a plan of `steps`
    moves, whose regressed subgoals stay one atom (so the tree is deep, not wide)."""
    cells = " ".join(f"c{i}" for i in range(steps + 1))
    links = " ".join(f"(next c{i} c{i + 1})" for i in range(steps))
    return (f"(define (problem line-{steps}) (:domain line)\n  (:objects {cells} - cell)\n"
            f"  (:init (at-robot c0) {links})\n  (:goal (visited c{steps})))\n")


def element_depth(root: ET.Element) -> int:
    deepest, stack = 0, [(root, 1)]
    while stack:
        element, depth = stack.pop()
        deepest = max(deepest, depth)
        stack.extend((kid, depth + 1) for kid in element)
    return deepest


def plan_command(*args: str):
    return CliRunner().invoke(main, ["plan", *args])


# ------------------------------------------------------------------------------ affpddl plan --

# What writing the tree and the plan cost beyond the search is measured by bench/deep_trees.py (CPU time,
# ratios in one run), not here: a shared machine's load would make any limit here fail or mean nothing.


@pytest.mark.parametrize("steps", [500, 2000])
def test_a_long_plan_gives_its_tree_and_its_plan(tmp_path, steps):
    domain, problem = tmp_path / "line-domain.pddl", tmp_path / f"line-{steps}.pddl"
    domain.write_text(LINE_DOMAIN)
    problem.write_text(line_problem(steps))
    moves = [f"(move c{i} c{i + 1})" for i in range(steps)]

    task = load(domain, problem)
    answer = plan_task(task.domain, task.problem)
    assert [f"({name} {' '.join(args)})" for name, args in answer.actions] == moves

    out = tmp_path / "tree.xml"
    result = plan_command(str(domain), str(problem), "-o", str(out))
    assert result.exit_code == 0, result.output
    root = ET.parse(out).getroot()
    assert root.tag == "root" and root[0].tag == "BehaviorTree"
    # root, BehaviorTree, a ReactiveFallback and a ReactiveSequence per step, the deepest leaves
    assert element_depth(root) == 2 * steps + 3
    assert [f"(move {e.get('from')} {e.get('to')})" for e in root[0].iter("move")] == moves

    result = plan_command(str(domain), str(problem), "--format", "plan")
    assert result.exit_code == 0, result.output
    assert result.stdout == "".join(f"{m}\n" for m in moves) + f"; cost = {steps} (unit cost)\n"


# ------------------------------------------------------------------------------- deep models --


def at(i: int) -> Condition:
    return Condition("at", (("c", f"c{i}"),))


def move(i: int) -> Action:
    return Action("move", (("a", f"c{i}"), ("b", f"c{i + 1}")))


def chain(steps: int, last: Action | None = None) -> Tree:
    """The shape the planner builds for a plan of `steps` moves along a line."""
    below = None
    for i in range(steps):
        pre = ([below] if below is not None else []) + [at(i)]
        action = last if last is not None and i == 0 else move(i)
        below = ppa([at(i + 1)], pre, action, name="Goal" if i == steps - 1 else None)
    return Tree(below)


def line_condition(leaf: Condition, cell: int) -> bool:
    return leaf.ports[0][1] == f"c{cell}"


def line_action(leaf: Action, cell: int) -> int | None:
    return cell + 1 if leaf.ports[0][1] == f"c{cell}" else None


def unary_chain(depth: int, leaf) -> Tree:
    """`depth` decorators over one leaf, alternately Inverter and RetryUntilSuccessful(2)."""
    node = leaf
    for i in range(depth):
        node = Inverter(node) if i % 2 else RetryUntilSuccessful(node, 2)
    return Tree(node)


def test_equality_hashing_and_repr_need_no_recursion():
    deep, again = chain(3000), chain(3000)
    assert deep is not again and deep == again and deep.root == again.root
    assert hash(deep) == hash(again)
    other = chain(3000, last=Action("move", (("a", "c0"), ("b", "elsewhere"))))
    assert deep != other and deep.root != other.root
    assert len({deep, again, other}) == 2
    text = repr(deep)
    assert text.startswith("Tree(root=Fallback(children=(Condition(id='at', ports=(('c', 'c3000'),), link=None), ")
    assert text.count("Fallback(children=(") == 3000 and text.endswith("), reactive=True, name='Goal'), id='MainTree')")
    # the same text as the dataclass methods would give
    assert repr(Inverter(Condition("c"))) == "Inverter(child=Condition(id='c', ports=(), link=None), name=None)"
    assert repr(Sequence([Condition("c")], reactive=True)) == (
        "Sequence(children=(Condition(id='c', ports=(), link=None),), reactive=True, name=None)"
    )
    assert repr(Fallback([Condition("c"), Action("a")], reactive=False, name="F")) == (
        "Fallback(children=(Condition(id='c', ports=(), link=None), Action(id='a', ports=(), link=None)), "
        "reactive=False, name='F')"
    )
    assert repr(RetryUntilSuccessful(Action("a", link="2"), 3, "r")) == (
        "RetryUntilSuccessful(child=Action(id='a', ports=(), link='2'), num_attempts=3, name='r')"
    )
    assert Sequence([Condition("c")], reactive=True) != Fallback([Condition("c")], reactive=True)
    assert Sequence([Condition("c")], reactive=True) != Sequence([Condition("c")], reactive=False)
    assert Inverter(Condition("c")) != Condition("c") and Inverter(Condition("c")) == Inverter(Condition("c"))


def test_walk_and_paths_on_a_deep_tree():
    tree = unary_chain(3000, Condition("c"))
    nodes = list(iter_nodes(tree))
    walked = list(walk(tree))
    assert len(nodes) == len(walked) == 3001 and all(a is b for a, (_, b) in zip(nodes, walked))
    path, leaf = walked[-1]
    assert leaf == Condition("c") and path.count("/") == 3000 and path.endswith("/Inverter/RetryUntilSuccessful/c()")
    deep = chain(2000)
    assert sum(1 for _ in iter_nodes(deep)) == 2000 * 5  # per step: 2 composites, post, pre, action
    assert [p for p, _ in child_paths("x", deep.root)] == ["x/at(c2000)", "x/ReactiveSequence"]


def test_xml_of_a_deep_tree():
    deep = chain(2000)
    text = xml.to_xml(deep)
    root = ET.fromstring(text)
    assert element_depth(root) == 2 * 2000 + 3
    assert [e.get("a") for e in root.iter("move")] == [f"c{i}" for i in range(2000)]
    assert text.splitlines()[-11:] == [
        "  </BehaviorTree>",
        "  <TreeNodesModel>",
        '    <Action ID="move">',
        '      <input_port name="a"/>',
        '      <input_port name="b"/>',
        "    </Action>",
        '    <Condition ID="at">',
        '      <input_port name="c"/>',
        "    </Condition>",
        "  </TreeNodesModel>",
        "</root>",
    ]
    # the leaves named by their paths (what BT.CPP runs), deep but with one leaf
    decorated = unary_chain(3000, Condition("c", (("x", "1"),)))
    executable = btcpp.executable_xml(decorated)
    leaf = ET.fromstring(executable).find(".//c")
    assert leaf is not None and leaf.get("name") == list(walk(decorated))[-1][0]
    assert xml.nodes_model(decorated) == [("Condition", "c", ("x",))]


def test_a_conflict_deep_in_the_tree_names_both_paths():
    tree = chain(600, last=Action("at", (("c", "c0"),)))  # the deepest action has a condition's ID
    paths = {id(n): p for p, n in walk(tree)}
    first = paths[id(tree.root.children[0])]
    deepest = next(p for p, n in walk(tree) if isinstance(n, Action) and n.id == "at")
    with pytest.raises(ValueError) as caught:
        xml.nodes_model(tree)
    assert str(caught.value) == (
        f"node ID 'at' is a Condition with ports ['c'] at {first} but a Action with ports ['c'] at {deepest}"
    )


def test_ticking_a_deep_tree():
    steps = 600  # 1201 nodes deep: the recursive ticker needed two frames a node
    tree = chain(steps)
    quiet = tick.run(tree, line_condition, line_action, 0, 4 * steps, events=False)
    assert quiet.status == tick.Status.SUCCESS and quiet.trace[-1].state == steps
    assert quiet.executed == [move(i) for i in range(steps)]
    assert all(t.events == () for t in quiet.trace)
    loud = tick.run(tree, line_condition, line_action, 0, 4 * steps)
    assert [(t.status, t.state) for t in loud.trace] == [(t.status, t.state) for t in quiet.trace]
    assert loud.executed == quiet.executed
    paths = {p for p, _ in walk(tree)}
    assert all(p in paths for t in loud.trace for p, _ in t.events)
    first = loud.trace[0].events  # down the chain checking each postcondition, then back up
    assert len(first) == 3 * steps + 2 and first[-1] == (label(tree.root), tick.Status.RUNNING)
    assert len(tick.leaf_events(loud.trace, tree)) == len(loud.trace)
    lines = tick.ascii_tree(tree).splitlines()
    assert len(lines) == 5 * steps and lines[0] == '[o] ReactiveFallback "Goal"'
    assert tick.ascii_tree(tree, loud.trace[0].statuses).splitlines()[0] == '[o] ReactiveFallback "Goal" [RUNNING]'


def test_halting_a_deep_running_chain():
    depth = 2000
    calls = []

    def condition_fn(leaf, state):
        calls.append(leaf.id)
        return len(calls) == 1  # `ok` holds at the first tick only

    deep = unary_chain(depth, Action("a"))
    tree = Tree(Sequence([Condition("ok"), deep.root], reactive=True))
    outcome = tick.run(tree, condition_fn, lambda leaf, state: state, 0, 5)
    assert [t.status for t in outcome.trace] == [tick.Status.RUNNING, tick.Status.FAILURE]
    events = outcome.trace[1].events
    chain_paths = [p for p, _ in walk(tree)][2:]  # the decorators from the top, then the action
    assert events[0] == ("ReactiveSequence/ok()", tick.Status.FAILURE)
    # the running chain is halted from the action up, each node before its parent
    assert events[1:-1] == tuple((p, tick.Status.IDLE) for p in reversed(chain_paths))
    assert events[-1] == ("ReactiveSequence", tick.Status.FAILURE)
    assert outcome.executed == []


# ------------------------------------------------------------------------------ BT.CPP itself --

BTCPP_SCRIPT = """
import sys
sys.path.insert(0, {tests!r})
from test_deep_trees import chain, line_condition, line_action
from affpddl.bt import btcpp, tick, xml
import behaviortreepy as btpy

def load(tree, text):
    factory = btpy.BehaviorTreeFactory()
    for kind, node_id, _ in xml.nodes_model(tree):
        factory.register_simple_condition(node_id, lambda node: btpy.NodeStatus.SUCCESS)
    return factory.create_tree_from_text(text)

tree = chain(248)
theirs = btcpp.run_in_btcpp(tree, line_condition, line_action, 0, 1000)
ours = tick.run(tree, line_condition, line_action, 0, 1000)
print("248", theirs.status.name, theirs.executed == ours.executed, len(theirs.executed))
for steps in (249, 2000):
    tree = chain(steps)
    try:
        load(tree, btcpp.executable_xml(tree) if steps < 1000 else xml.to_xml(tree))
        print(steps, "loaded")
    except RuntimeError as exc:
        print(steps, "refused", "XML_ELEMENT_DEPTH_EXCEEDED" in str(exc))
"""


def test_btcpp_loads_plans_up_to_248_steps_and_refuses_longer_ones_without_crashing():
    """tinyxml2 (BT.CPP 4.8.2's XML reader) allows 500 nested elements: root, BehaviorTree, and a
    tree 2 * 248 + 1 deep.  In a subprocess, in case a deeper tree ever crashes it."""
    script = BTCPP_SCRIPT.format(tests=str(Path(__file__).parent))
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(script)], capture_output=True, text=True,
                          cwd=ROOT, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == ["248 SUCCESS True 248", "249 refused True", "2000 refused True"]
