"""BT.CPP v4 XML (affpddl/bt/xml.py): the golden file of thesis Figure 6.5,
byte-stability, escaping, the TreeNodesModel and the link encoding."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from test_bt_tick import SCENARIOS, figure_6_5

from affpddl.bt import xml
from affpddl.bt.model import LEAVES, Action, Condition, Fallback, Inverter, RetryUntilSuccessful, Sequence, Tree, walk

GOLDEN = Path(__file__).parent / "golden" / "bt"


def test_figure_6_5_golden():
    """Reviewed by eye against BT.CPP 4's rules (notes/btcpp.md): one child
    under <BehaviorTree>, num_attempts on the Retry, one asynchronous action
    last in each ReactiveSequence, the links in `name`, every leaf declared."""
    expected = (GOLDEN / "figure-6.5.xml").read_bytes()
    assert xml.to_xml(figure_6_5().tree).encode("utf-8") == expected


def test_same_tree_same_bytes():
    first = xml.to_xml(figure_6_5().tree)
    assert xml.to_xml(figure_6_5().tree) == first  # built again from scratch
    assert xml.to_xml(figure_6_5().tree) == xml.to_xml(figure_6_5().tree)
    assert "\r" not in first and first.endswith("</root>\n") and "\t" not in first


def test_layout():
    tree = Tree(
        Fallback(
            [
                Inverter(Condition("hasHook", (("r", "fetch"),))),
                RetryUntilSuccessful(Action("pull", (("o", "can"), ("p", "p1"))), 2, name="grasps"),
            ],
            reactive=False,
            name="try",
        ),
        id="Pull",
    )
    assert xml.to_xml(tree) == (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<root BTCPP_format="4" main_tree_to_execute="Pull">\n'
        '  <BehaviorTree ID="Pull">\n'
        '    <Fallback name="try">\n'
        "      <Inverter>\n"
        '        <hasHook r="fetch"/>\n'
        "      </Inverter>\n"
        '      <RetryUntilSuccessful name="grasps" num_attempts="2">\n'
        '        <pull o="can" p="p1"/>\n'
        "      </RetryUntilSuccessful>\n"
        "    </Fallback>\n"
        "  </BehaviorTree>\n"
        "  <TreeNodesModel>\n"
        '    <Action ID="pull">\n'
        '      <input_port name="o"/>\n'
        '      <input_port name="p"/>\n'
        "    </Action>\n"
        '    <Condition ID="hasHook">\n'
        '      <input_port name="r"/>\n'
        "    </Condition>\n"
        "  </TreeNodesModel>\n"
        "</root>\n"
    )


def test_ports_keep_their_order_and_the_model_sorts_them():
    leaf = Condition("between", (("z", "1"), ("a", "2"), ("m", "3")))
    text = xml.to_xml(Tree(leaf))
    assert '<between z="1" a="2" m="3"/>' in text
    assert '<input_port name="a"/>\n      <input_port name="m"/>\n      <input_port name="z"/>' in text


def test_a_leaf_without_ports():
    text = xml.to_xml(Tree(Sequence([Action("wait")], reactive=True)))
    assert "      <wait/>\n" in text and '    <Action ID="wait"/>\n' in text


def test_values_are_escaped():
    leaf = Condition("said", (("text", 'a<b & "c" > d\n\te'),))
    text = xml.to_xml(Tree(Sequence([leaf], reactive=False, name='x "y" & <z>')))
    assert '<Sequence name="x &quot;y&quot; &amp; &lt;z&gt;">' in text
    assert '<said text="a&lt;b &amp; &quot;c&quot; &gt; d&#10;&#9;e"/>' in text
    root = ET.fromstring(text.encode())
    assert root.find("BehaviorTree/Sequence").get("name") == 'x "y" & <z>'
    assert root.find("BehaviorTree/Sequence/said").get("text") == 'a<b & "c" > d\n\te'


def test_link_is_written_in_the_name():
    linked = Condition("canReachObj", (("o", "can"), ("r", "fetch")), link="7")
    assert xml.leaf_attributes(linked) == [("name", "canReachObj*7"), ("o", "can"), ("r", "fetch")]
    assert xml.leaf_attributes(Condition("canReachObj", linked.ports)) == [("o", "can"), ("r", "fetch")]
    assert xml.parse_link("canReachObj*7") == "7"
    assert xml.parse_link("pull*a*b") == "a*b"
    assert xml.parse_link("canReachObj") is None
    text = xml.to_xml(Tree(Sequence([linked, linked], reactive=True)))
    assert text.count('<canReachObj name="canReachObj*7" o="can" r="fetch"/>') == 2


def test_every_custom_leaf_is_declared_once_with_its_ports():
    for name, scenario in SCENARIOS.items():
        tree = scenario().tree
        root = ET.fromstring(xml.to_xml(tree).encode())  # well-formed
        assert root.tag == "root" and root.attrib == {"BTCPP_format": "4", "main_tree_to_execute": "MainTree"}
        (bt,) = root.findall("BehaviorTree")
        (model,) = root.findall("TreeNodesModel")
        declared = {}
        for entry in model:
            assert entry.tag in ("Action", "Condition")
            assert entry.get("ID") not in declared, f"{name}: {entry.get('ID')} declared twice"
            ports = [p.get("name") for p in entry]
            assert ports == sorted(ports) and all(p.tag == "input_port" for p in entry)
            declared[entry.get("ID")] = (entry.tag, set(ports))
        used = {}
        for element in bt.iter():
            if element.tag in declared:
                used[element.tag] = set(element.attrib) - {"name"}
        assert used == {k: v[1] for k, v in declared.items()}, name
        kinds = {n.id: type(n).__name__ for _, n in walk(tree) if isinstance(n, LEAVES)}
        assert kinds == {k: v[0] for k, v in declared.items()}, name


def test_an_id_with_two_meanings_is_refused():
    with pytest.raises(ValueError, match="is a Condition with ports \\['o'\\]"):
        xml.to_xml(Tree(Sequence([Condition("at", (("o", "a"),)), Action("at", (("o", "a"),))], reactive=True)))
    with pytest.raises(ValueError, match="but a Condition with ports \\['o', 'p'\\]"):
        xml.to_xml(
            Tree(Sequence([Condition("at", (("o", "a"),)), Condition("at", (("o", "a"), ("p", "b")))], reactive=True))
        )


def test_an_actions_ports_are_declared_as_the_union_over_its_leaves():
    """A leaf the planner computed no motion numbers for has fewer ports than another of the same ID: the
    TreeNodesModel declares them all (a leaf leaves out what it has no value for)."""
    tree = Tree(Sequence([Action("push", (("o", "a"), ("stroke", "1;2;3;0;0;0;1"))), Action("push", (("o", "b"),))],
                         reactive=False))
    assert xml.nodes_model(tree) == [("Action", "push", ("o", "stroke"))]
