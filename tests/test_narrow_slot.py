"""A push through a narrow slot from a start a few millimetres off its axis (tests/scenes/narrow-slot.pddl: a
0.04 m slot, the can 4 mm across the channel behind it, a 0.35 x 0.03 x 0.02 m stick on a stand).

Algorithm 1's test link (prototype.py) used to stand on the line from the can to the region, 7-9 mm off the
slot's middle there, so the width it allowed fell to 0.019 m and the stick (0.020 m at its thinnest) was
rejected, though the executor centres a held tool in the gap it stands in (motions.Strokes._centring).  The
link is now centred by the same rule: the decision does not flip with a few millimetres of the start.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from affpddl.frontend import load
from affpddl.planner.expansion import Expander
from affpddl.semattach.interface import backend_for
from affpddl.semattach.kinematics import RobotModel, coal
from affpddl.semattach.prototype import prototype
from perturbation import SEEDS, perturbed

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = ROOT / "domains" / "tooluse.pddl"
SCENE = ROOT / "tests" / "scenes" / "narrow-slot.pddl"

SLOT = 0.04
BOARDS = [("board-left", (0.01, 0.225, 0.25), (0.92, SLOT / 2 + 0.1125, 0.875)),
          ("board-right", (0.01, 0.225, 0.25), (0.92, -SLOT / 2 - 0.1125, 0.875))]
WALLS = [("wall-left", (0.165, 0.01, 0.1), (1.0075, 0.055, 0.8)),
         ("wall-right", (0.165, 0.01, 0.1), (1.0075, -0.055, 0.8))]
CONTACT = (1.09, 0.0, 0.823)  # behind the can arriving in the region, at its middle height


def _T(p, yaw=0.0):
    m = np.eye(4)
    c, s = math.cos(yaw), math.sin(yaw)
    m[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    m[:3, 3] = p
    return m


@pytest.fixture(scope="module")
def slot() -> RobotModel:
    r = RobotModel.fetch(torso=0.2)
    r.add_box("table", (1.2, 1.2, 0.75), _T((1.0, 0.0, 0.375)))
    for name, size, pose in BOARDS + WALLS:
        r.add_box(name, size, _T(pose))
    return r


def _board_gaps(r: RobotModel, p) -> list[float]:
    """Independently of the prototype: the distance from a capsule of the prototype's width along its link (at
    its arm configuration) to each board."""
    G = r.fk(p.q)
    rad = p.width / 2
    M = np.eye(4)
    M[:3, :3] = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]
    M[0, 3] = p.tip_offset + (p.needed - rad) / 2
    W = G @ M
    cap = coal.Capsule(rad, p.needed - rad)
    out = []
    for _, size, pose in BOARDS:
        Tb = _T(pose)
        out.append(coal.distance(cap, coal.Transform3s(W[:3, :3], W[:3, 3]), coal.Box(*size),
                                 coal.Transform3s(Tb[:3, :3], Tb[:3, 3]), coal.DistanceRequest(),
                                 coal.DistanceResult()))
    return out


def test_the_prototype_link_is_centred_in_the_slot_whatever_the_line_to_the_target(slot):
    """The contact 0.17 m beyond the slot's middle, on lines turned 2.2° either way from its axis (the can 4 mm
    to one side of it or the other): the test link passes the slot centred in it, clear of both boards by
    about as much, and allows the width the slot does (less the prototype's clearance), not 0.019 m."""
    found = []
    for yaw in (-2.2, 2.2):
        p = prototype(slot, [_T(CONTACT, math.radians(yaw))])
        assert p.converged, p.reasons
        assert p.q is not None and not slot.in_collision(p.q)
        assert CONTACT[0] - p.needed < 0.915  # the link reaches back through the slot
        left, right = _board_gaps(slot, p)
        assert left > 0 and right > 0 and abs(left - right) < 0.002
        assert 0.032 < p.width < SLOT
        assert abs(p.centred) > 0.005 and any("centred in its gap" in r for r in p.reasons)
        found.append(p)
    assert found[0].width == pytest.approx(found[1].width, abs=0.002)
    assert found[0].centred == pytest.approx(-found[1].centred, abs=0.002)


@pytest.mark.parametrize("seed", SEEDS)
def test_a_stick_pushes_the_can_4mm_off_the_slot_axis_through_it(seed):
    """Planned and run in PyBullet from the scene as written and from starts perturbed by tests/perturbation.py:
    the stick is accepted, taken, threaded through the slot, and the can ends in the region."""
    from affpddl.sim.execute import Executor
    from affpddl.sim.world import SimWorld

    task = perturbed(load(DOMAIN, SCENE), seed)
    backend = backend_for(task.domain, task.problem, DOMAIN, SCENE, False)
    result = Expander(task.domain, task.problem, backend).solve()
    assert result.found, result.reason
    assert result.plan[0] == ("augment", ("fetch", "stick"))
    with SimWorld.from_scene(task.problem.scene, SCENE.parent) as sim:
        outcome = Executor(task.domain, task.problem, backend.builtin, sim).execute(replans=0, first=result)
        can = sim.body_pose("can")
    assert outcome.success, outcome.reason
    (region,) = task.problem.scene.regions.values()
    assert all(abs(can[k, 3] - region.pose.position[k]) <= region.shape.size[k] / 2 for k in (0, 1))
