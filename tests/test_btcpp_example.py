"""The emitted XML is what runs: every scenario's tree, exactly as `affpddl plan` writes it (ports included),
loaded and ticked by BehaviorTree.CPP 4.8.2 from C++ (examples/btcpp/, built once by affpddl.bt.runner).

Each leaf is registered from the file's TreeNodesModel with its typed ports; the stub robot logs each
action's numeric ports as BT.CPP parsed them (%.17g) and finishes the action after three ticks; its
conditions answer what the planner predicted (`affpddl.planner.predicted.world_script`).  So the run must succeed, start the
plan's actions in the plan's order, each once, halt nothing, and every pose BT.CPP read must be the
planner's to 1e-9.
"""

from __future__ import annotations

import numpy as np
import pytest

from test_scenarios import PLANNED, emitted

from affpddl.bt import runner
from affpddl.planner import ports
from affpddl.planner.predicted import world_script
from affpddl.bt import model as bt


@pytest.fixture(scope="module")
def exe():
    return runner.build()


@pytest.mark.parametrize("name", sorted(PLANNED))
def test_the_emitted_tree_runs_in_cpp_with_its_ports(exe, tmp_path, name):
    plan = emitted(name)
    xml_file, world_file = tmp_path / "tree.xml", tmp_path / "world.txt"
    xml_file.write_text(plan.xml())
    world_file.write_text(world_script(plan))
    result = runner.run(exe, xml_file, world_file, action_ticks=3)
    assert result.status == "SUCCESS", result.output
    action_ids = bt.leaf_ids([], [a.name for a in plan.task.domain.actions])[1]
    starts = [node_id for _, kind, node_id in result.events if kind == "start"]
    assert starts == [action_ids[s.action] for s in plan.steps], result.output
    assert not [e for e in result.events if e[1] == "halted"], result.output
    # every numeric port BT.CPP parsed is the planner's number (one action per step here)
    logged = {}
    for node_id, port, numbers in result.poses:
        logged.setdefault(node_id, {}).setdefault(port, []).append(numbers)
    checked = 0
    for step in plan.steps:
        values = plan.geometry.actions[(step.action, step.args)]
        for port, value in values.items():
            if isinstance(value, str):
                continue
            wanted = [ports.pose_numbers(T) for T in (value if isinstance(value, list) else [value])]
            got = logged[action_ids[step.action]][port][: len(wanted)]
            assert np.allclose(np.array(got), np.array(wanted), atol=1e-9, rtol=0), (step, port)
            checked += 1
    assert checked >= 5


def test_a_bad_port_value_is_refused_by_btcpp(exe, tmp_path):
    plan = emitted("push-screwdriver")
    text = plan.xml()
    start = text.index('engage="') + len('engage="')
    broken = text[:start] + "1;2;3" + text[text.index('"', start):]
    (tmp_path / "tree.xml").write_text(broken)
    # BT.CPP converts a constant port value when it loads the tree: refused before anything moves
    with pytest.raises(RuntimeError, match='port with name "engage" and value "1;2;3" can not be converted to affpddl::Pose'):
        runner.run(exe, tmp_path / "tree.xml")
