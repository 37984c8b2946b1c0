"""What `affpddl render` draws over the scene: the planner's geometric decisions.

- every region of the scene (blue wireframe);
- each tool prototype the Augment operator computed (Algorithm 1): a segment of
  its added length Δl ending at its hardest target, labelled with Δl and the
  maximum width (orange);
- each tool the plan picks up as a tool: its contact point (red) and grasp
  point (green) where the tool lies, labelled.
"""

from __future__ import annotations

import numpy as np

from affpddl.model.state import substitute
from affpddl.sim.render import Box, Label, Point, Segment

BLUE, ORANGE, RED, GREEN = (40, 110, 230), (240, 140, 20), (220, 30, 30), (20, 170, 60)


def _region_box(region) -> Box:
    V = np.asarray(region.mesh.vertices)
    lo, hi = V.min(axis=0), V.max(axis=0)
    T = np.eye(4)
    T[:3, 3] = (lo + hi) / 2
    return Box(T, tuple(hi - lo), BLUE, 2)


def chosen_tools(domain, plan) -> list[str]:
    """The bodies the plan's actions take as tools: the value of an affordance-inheritance tuple."""
    out = []
    for name, args in plan:
        action = next(a for a in domain.actions if a.name == name)
        binding = {p.name.lower(): v for p, v in zip(action.params, args)}
        for t in action.semantics:
            if t.relation.lower() == "affinh" and t.params:
                tool = substitute(t.params[0], binding)
                if tool not in out:
                    out.append(tool)
    return out


def planning_overlays(backend, result, domain) -> list:
    items: list = []
    for name, region in backend.world.regions.items():
        items.append(_region_box(region))
        items.append(Label(region.centre, name, BLUE))
    for proto in backend.prototypes():
        T = np.asarray(proto.farthest.target, dtype=float)
        tip = T[:3, 3]
        start = tip - T[:3, 0] * proto.needed
        items.append(Segment(start, tip, ORANGE, 4))
        items.append(Label(start, f"prototype ({proto.contact}): Δl {proto.needed:.2f} m, width ≤ {proto.width:.3f} m",
                           ORANGE))
    tools = chosen_tools(domain, result.plan) if result is not None else []
    for tool in tools:
        held = backend.tool_in_hand(tool, None)
        if held is None:
            continue
        pose = backend.base_poses[tool]
        for mode, grasp in held.grasps.items():
            grasp_w = pose @ np.append(np.asarray(grasp.grasp_point, dtype=float), 1.0)
            contact_w = pose @ np.append(np.asarray(grasp.use.point, dtype=float), 1.0)
            items.append(Point(grasp_w[:3], GREEN, 6))
            items.append(Label(grasp_w[:3], f"{tool}: grasp ({mode})", GREEN))
            items.append(Point(contact_w[:3], RED, 6))
            items.append(Label(contact_w[:3], f"contact: {grasp.use.contact}", RED))
    return items

