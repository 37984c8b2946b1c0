"""A planned tree loaded in BehaviorTree.CPP (behaviortreepy) with every leaf a stub that succeeds: what the
tests that only ask "does BT.CPP accept this tree, and tick it through" need."""

from __future__ import annotations

import behaviortreepy as btpy

from affpddl.bt.btcpp import executable_xml
from affpddl.bt.xml import nodes_model


def load_succeeding(tree):
    """The BT.CPP tree of `tree`'s executable XML, each condition and action registered to return SUCCESS."""
    factory = btpy.BehaviorTreeFactory()
    for kind, node_id, _ports in nodes_model(tree):
        register = factory.register_simple_condition if kind == "Condition" else factory.register_simple_action
        register(node_id, lambda node: btpy.NodeStatus.SUCCESS)
    return factory.create_tree_from_text(executable_xml(tree))
