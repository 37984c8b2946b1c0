"""Each action leaf of a tree carries its own numbers: those of the state the planner predicted before it.

affpddl.planner.ports reads the states off the planner's own run of the tree (`Expander.run`), so the same ground
action at two places of a tree, in two different predicted states, gets two sets of numbers in its ports.
"""

from __future__ import annotations

import numpy as np

from test_scenarios import emitted

from affpddl.bt import model as bt
from affpddl.planner import ports


def test_each_action_leaf_carries_the_numbers_of_its_own_state(monkeypatch):
    """The same ground action run at two points of a tree, in two predicted states, gets two sets of numbers.
    The planner's run is replaced by one in which the pull runs twice: once in the state before the tool is
    taken (the hand empty) and once after; each leaf instance of the pull carries the ports computed for the
    state of its own run."""
    plan = emitted("pick-hammer")
    builtin = plan.backend.builtin
    from affpddl.planner.expansion import Expander

    expander = Expander(plan.task.domain, plan.task.problem, builtin)
    real = ports._run_states(expander, plan.result)
    run_tree, nodes, ran, final = real
    pulls = [uid for uid, _ in ran if nodes[uid].action.name == "pull"]
    assert len(pulls) == 1
    augment = next(uid for uid, _ in ran if nodes[uid].action.name == "augment")
    # the pull leaves of the run's tree: one ran (uid), the other is its linked counterpart; give the
    # counterpart its own run, in the state before the augment (nothing in the hand)
    pull_leaves = [n.link for n in bt.iter_nodes(run_tree) if isinstance(n, bt.Action) and n.id == "pull"]
    other = next(u for u in pull_leaves if u != pulls[0])
    before_augment = dict(ran)[augment]
    fake = list(ran) + [(other, before_augment)]
    monkeypatch.setattr(ports, "_run_states", lambda e, r: (run_tree, nodes, fake, final))
    geometry = ports.geometry_of(expander, plan.result, builtin)
    by_uid = {}
    for leaf, own in zip([n for n in bt.iter_nodes(run_tree) if isinstance(n, bt.Action)], geometry.leaves):
        by_uid[leaf.link] = own[1]
    held = by_uid[pulls[0]]
    bare = by_uid[other]
    # with the hammer in the hand the contact is the hammer's; with the hand empty there is no hook: the
    # stroke's numbers differ (or are absent), and each equals the numbers computed in its own state
    assert not np.allclose(held.get("contact_in_gripper"), bare.get("contact_in_gripper", np.zeros((4, 4))))
    assert [g for g, _ in geometry.steps].count(("pull", plan.steps[1].args)) == 2
    tree = ports.with_ports(plan.result.tree, plan.task.domain, geometry)
    written = [dict(n.ports) for n in bt.iter_nodes(tree) if isinstance(n, bt.Action) and n.id == "pull"]
    assert len({w.get("contact_in_gripper") for w in written}) == 2


def test_every_action_leaf_has_the_numbers_of_the_state_before_it():
    """On the planner's own run of pick-hammer's tree: each leaf's ports are computed in the state before it
    ran (the linked counterpart of a brought-down action shares its numbers)."""
    plan = emitted("pick-hammer")
    leaves = [n for n in bt.iter_nodes(plan.tree) if isinstance(n, bt.Action)]
    assert len(plan.geometry.leaves) == len(leaves)
    assert all(own is not None for own in plan.geometry.leaves)
    for leaf, (ground, own) in zip(leaves, plan.geometry.leaves):
        written = dict(leaf.ports)
        for port, value in ports.Geometry().port_values(ground, own).items():
            assert written[port] == value
