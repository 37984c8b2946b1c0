"""What `affpddl render` draws over the scene: the planner's geometric decisions.

- every region of the scene (blue wireframe);
- each tool prototype the Augment operator computed (Algorithm 1): a segment of
  its added length Δl ending at its hardest target, labelled with Δl and the
  maximum width (orange);
- each tool the plan picks up as a tool: its contact point (red) and grasp
  point (green) where the tool lies, labelled (a grasp that serves several
  uses once, with every use).

`task_focus` and `task_regions` say what a picture of the task frames,
`plan_caption` what it says under it.
"""

from __future__ import annotations

import numpy as np

from affpddl.model.state import substitute
from affpddl.sim.render import Box, Label, Point, Segment

BLUE, ORANGE, RED, GREEN = (40, 110, 230), (240, 140, 20), (220, 30, 30), (20, 170, 60)


KEY = ((BLUE, "a goal region"), (ORANGE, "the tool prototype (Algorithm 1): its added length Δl ending at the hardest "
        "target, and the largest width that passes"), (RED, "the chosen tool's contact, where it lies"),
       (GREEN, "the chosen tool's grasp, where it lies"))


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
        grasps: dict[tuple, list[str]] = {}  # one grasp serving several uses is one point, one label
        contacts: dict[tuple, list[str]] = {}
        for mode, grasp in held.grasps.items():
            grasp_w = (pose @ np.append(np.asarray(grasp.grasp_point, dtype=float), 1.0))[:3]
            contact_w = (pose @ np.append(np.asarray(grasp.use.point, dtype=float), 1.0))[:3]
            grasps.setdefault(tuple(np.round(grasp_w, 4)), []).append(mode)
            contacts.setdefault(tuple(np.round(contact_w, 4)), []).append(f"{grasp.use.contact} ({mode})")
        for point, modes in grasps.items():
            items.append(Point(point, GREEN, 6))
            items.append(Label(point, f"{tool}: grasp ({', '.join(modes)})", GREEN))
        for point, uses in contacts.items():
            items.append(Point(point, RED, 6))
            items.append(Label(point, f"contact: {', '.join(uses)}", RED))
    return items


def task_focus(problem, domain, result) -> list[str]:
    """What a picture of the task frames: the scene bodies the goal names and the tools the plan takes up."""
    from affpddl.model import model as m

    scene = problem.scene
    named = [a for atom in m.atoms_of(problem.goal) for a in atom.args if a in scene.bodies]
    tools = chosen_tools(domain, result.plan) if result is not None and result.found else []
    return list(dict.fromkeys(named + tools))


def task_regions(backend, problem) -> list[tuple[np.ndarray, np.ndarray]]:
    """The bounding boxes (lo, hi) of the regions the goal names (every region when it names none)."""
    from affpddl.model import model as m

    names = [a for atom in m.atoms_of(problem.goal) for a in atom.args if a in backend.world.regions]
    out = []
    for name in names or list(backend.world.regions):
        V = np.asarray(backend.world.regions[name].mesh.vertices)
        out.append((V.min(axis=0), V.max(axis=0)))
    return out


def plan_caption(problem, result) -> str:
    """The picture's caption: the problem and its plan, or why there is none."""
    if result is None or not result.found:
        return f"{problem.name}: no plan: {result.reason if result is not None else 'not planned'}"
    steps = " → ".join(f"{name}({', '.join(args)})" for name, args in result.plan)
    return f"{problem.name}: {steps}"
