"""The node contract (affpddl/bt/contract.py) and the numbers in the ports (affpddl/planner/ports.py).

docs/nodes.md is the contract generated and current; every leaf of every scenario's emitted XML has the
ports the contract gives its kind, each declared in the TreeNodesModel with its type and description; a
port value parsed back from the XML equals the planner's geometry to 1e-9; `--format plan` names sampled
poses by declared names and passes the validator with the companion objects.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner

from test_scenarios import DOMAIN, PLANNED, ROOT, emitted

from affpddl.bt import contract
from affpddl.planner import ports
from affpddl.bt import model as bt
from affpddl.cli import main
from affpddl.frontend import load
from affpddl.model import model as m
from affpddl.planner.expansion import Act
from affpddl.validate import read_plan, validate


def test_the_document_is_current():
    expected = contract.document(load(DOMAIN).domain)
    assert (ROOT / "docs" / "nodes.md").read_text() == expected, "run: python -m affpddl.bt.contract > docs/nodes.md"


def test_every_node_and_port_of_the_domain_is_in_the_document():
    domain = load(DOMAIN).domain
    text = (ROOT / "docs" / "nodes.md").read_text()
    for spec in contract.node_specs(domain):
        assert f"### `{spec.id}` ({spec.kind})" in text
        assert "RUNNING" in spec.does or spec.kind == "Condition"
        for port in spec.ports:
            assert f"| `{port.name}` | `{port.type}` |" in text


def test_motions_are_read_from_the_semantics_not_the_names():
    domain = load(DOMAIN).domain
    kinds = {a.name: contract.motion_of(domain, a) for a in domain.actions}
    assert kinds == {"push": "push", "pull": "pull", "poke": "push", "pick-up": "pick", "drop": "release",
                     "augment": "tool"}
    renamed = replace(domain, actions=tuple(replace(a, name=f"x{i}") for i, a in enumerate(domain.actions)))
    assert [contract.motion_of(renamed, a) for a in renamed.actions] == list(kinds.values())


@pytest.mark.parametrize("text", ["0;0;0;0;0;0;1", "1.5;-2;3e-3;0.5;0.5;0.5;0.5"])
def test_a_pose_parses_back(text):
    numbers = ports.parse_pose(text)
    T = np.eye(4)
    x, y, z, qx, qy, qz, qw = numbers
    T[:3, 3] = (x, y, z)
    T[:3, :3] = _rotation(qx, qy, qz, qw)
    assert ports.parse_pose(ports.pose_text(T)) == pytest.approx(numbers, abs=1e-12)


@pytest.mark.parametrize("text", ["1;2;3", "a;b;c;d;e;f;g", ""])
def test_a_bad_pose_is_refused(text):
    with pytest.raises(ValueError):
        ports.parse_pose(text)


def _rotation(qx, qy, qz, qw) -> np.ndarray:
    return np.array([
        [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
        [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
        [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)],
    ])


def _leaves(xml_text: str):
    root = ET.fromstring(xml_text)
    model = root.find("TreeNodesModel")
    declared = {(e.tag, e.get("ID")): {p.get("name"): p for p in e.findall("input_port")} for e in model}
    kinds = {node_id: kind for kind, node_id in declared}
    leaves = [e for e in root.find("BehaviorTree").iter() if e.tag in kinds]
    return declared, kinds, leaves


@pytest.mark.parametrize("name", sorted(PLANNED))
def test_every_port_is_declared_typed_and_described(name):
    plan = emitted(name)
    declared, kinds, leaves = _leaves(plan.xml())
    specs = {s.id: s for s in contract.node_specs(plan.task.domain)}
    for leaf in leaves:
        entry = declared[(kinds[leaf.tag], leaf.tag)]
        names = set(leaf.attrib) - {"name"}
        assert names == set(entry), (leaf.tag, names ^ set(entry))
        # an action has every port its kind of motion has: the numbers were all found
        assert names == {p.name for p in specs[leaf.tag].ports}, (leaf.tag, names ^ {p.name for p in specs[leaf.tag].ports})
        for port in entry.values():
            assert port.get("type") in (contract.NAME, contract.POSE, contract.POSE_LIST)
            assert port.text and len(port.text) > 10


@pytest.mark.parametrize("name", sorted(PLANNED))
def test_port_values_parse_back_to_the_planners_numbers(name):
    plan = emitted(name)
    _, kinds, leaves = _leaves(plan.xml())
    geometry = plan.geometry
    actions = {a.name: a for a in plan.task.domain.actions}
    checked = 0
    for leaf in leaves:
        if kinds[leaf.tag] != "Action":
            continue
        schema = actions[leaf.tag]
        args = tuple(leaf.get(p) for p in bt.port_names([q.name for q in schema.params]))
        for key, value in geometry.actions[(schema.name, args)].items():
            text = leaf.get(key)
            if isinstance(value, str):
                assert text == value
                continue
            wanted = value if isinstance(value, list) else [value]
            got = ports.parse_poses(text)
            assert len(got) == len(wanted)
            for numbers, T in zip(got, wanted):
                assert np.allclose(numbers[:3], T[:3, 3], atol=1e-9, rtol=0)
                assert np.allclose(_rotation(*numbers[3:]), T[:3, :3], atol=1e-9, rtol=0)
                checked += 1
    assert checked >= 5
    # the sampled poses: declared names, their numbers in the conditions' and actions' <port>_pose
    for leaf in leaves:
        for key, value in leaf.attrib.items():
            if key.endswith("_pose"):
                T = geometry.poses[leaf.get(key[: -len("_pose")])]
                assert np.allclose(ports.parse_pose(value)[:3], T[:3, 3], atol=1e-9, rtol=0)
            assert "@" not in value


def test_a_stroke_moves_in_a_straight_line_along_its_contact():
    """The push's stroke: two gripper poses of the same orientation, displaced along the contact's x."""
    plan = emitted("push-screwdriver")
    push = plan.geometry.actions[("push", ("can", "beyond", "fetch"))]
    start, end = push["stroke"]
    assert np.allclose(start[:3, :3], end[:3, :3], atol=1e-9)
    way = end[:3, 3] - start[:3, 3]
    x = push["contact"][:3, 0]
    assert float(np.linalg.norm(np.cross(way, x))) < 1e-6 * float(np.linalg.norm(way))
    assert float(way @ x) > 0.05  # forward, by the can's way to the region
    assert np.allclose(push["engage"], push["contact"] @ np.linalg.inv(push["contact_in_gripper"]), atol=1e-9)


@pytest.mark.parametrize("name", ["pick-hammer", "pull-then-push"])
def test_format_plan_declares_sampled_poses_and_validates(tmp_path, name):
    out = tmp_path / "plan.txt"
    problem = ROOT / "problems" / f"{name}.pddl"
    result = CliRunner().invoke(main, ["plan", str(DOMAIN), str(problem), "--format", "plan", "-o", str(out)])
    assert result.exit_code == 0, result.output
    companion = tmp_path / "plan.objects.pddl"
    assert companion.is_file()
    steps = read_plan(out.read_text())
    assert all("@" not in a for _, args in steps for a in args)
    declared = {line.split()[0]: line.split()[2] for line in companion.read_text().splitlines()[1:-1]}
    assert declared and all(k.startswith("pose_") and v == "pose" for k, v in declared.items())
    plan = emitted(name)
    task = plan.task
    problem_model = replace(task.problem, objects={**task.problem.objects, **{k: (v,) for k, v in declared.items()}})
    # without the companion objects, the plan names an object the problem lacks
    bare = validate(task.domain, task.problem, steps, oracle=lambda step, atom: True)
    assert not bare.ok and "is not an object of the problem" in bare.message
    assert validate(task.domain, problem_model, steps, oracle=_oracle(plan, steps)).ok


def _oracle(plan, steps):
    """The attached predicates' truth before each step: the geometry's answer in the state the planner
    predicted there (the sampled poses under their internal names)."""
    from affpddl.planner.expansion import Expander

    expander = Expander(plan.task.domain, plan.task.problem, plan.backend)
    internal = {v: k for k, v in plan.geometry.names.items()}
    actions = {a.name: a for a in plan.task.domain.actions}
    states = [expander.initial]
    for name, args in steps:
        act = Act(actions[name], tuple(internal.get(a, a) for a in args), 0)
        states.append(expander.apply(act, states[-1]))

    def oracle(step: int, atom: m.Atom) -> bool:
        state = states[step - 1]
        if step <= len(steps):
            state = expander.context(state, actions[steps[step - 1][0]])
        return expander.holds(m.Atom(atom.predicate, tuple(internal.get(a, a) for a in atom.args)), state)

    return oracle


def test_json_has_the_times_the_expansions_and_the_ports_numbers():
    import json

    from affpddl.cli import _render_api

    plan = emitted("pick-hammer")
    data = json.loads(_render_api(plan, "json"))
    assert set(data["stats"]["times"]) == {"parse", "geometry", "search"}
    assert data["stats"]["expansions"] == plan.result.stats.expanded > 0
    assert [step["args"] for step in data["plan"]][1] == ["can", "pose_1", "fetch"]
    _, kinds, leaves = _leaves(plan.xml())
    def leaf_of(entry):  # the action's leaf: its ID and its name ports (the first ones) the step's arguments
        return next(leaf for leaf in leaves if leaf.tag == entry["action"] and kinds[leaf.tag] == "Action"
                    and [v for k, v in leaf.attrib.items() if k != "name"][:len(entry["args"])] == entry["args"])

    by_id = {leaf.tag: leaf for leaf in leaves if kinds[leaf.tag] == "Action"}
    for entry in data["geometry"]["actions"]:
        leaf = leaf_of(entry)
        for port, value in entry["ports"].items():
            if isinstance(value, str):
                assert leaf.get(port) == value
            else:  # the same doubles as the port's text
                rows = value if isinstance(value[0], list) else [value]
                assert [list(p) for p in ports.parse_poses(leaf.get(port))] == rows
    assert data["geometry"]["poses"]["pose_1"] == list(ports.parse_pose(by_id["pull"].get("p_pose")))
