"""A grid cell as a problem file: the template's layout, the can and the placed tool, under generated names.

Names say nothing about purpose: the two movable objects are `obj-1` and `obj-2` (which is the can is drawn
from the cell's id and seed), obstacles `obs-1` ... in layout order, regions `pose-1` ...  The text is a
pure function of the cell and k (no clock, no dictionary order): the same grid and seed give the same bytes.
A perturbed start (k >= 1) moves the can and the tool by up to ±jitter_position in x and y and turns them by
up to ±jitter_yaw degrees, uniformly, from a generator seeded by (grid seed, cell, k); a draw that would put
the can or the tool inside an obstacle is drawn again (at most 20 times, then the unperturbed pose is kept
for that object and the problem says so in a comment).
"""

from __future__ import annotations

import hashlib
import math

import numpy as np

from affpddl.evaluate import templates as tp
from affpddl.evaluate.tools import _num


def _stable_int(*parts) -> int:
    return int.from_bytes(hashlib.sha256("/".join(map(str, parts)).encode()).digest()[:8], "little")


def names(cell) -> tuple[str, str]:
    """(the can's name, the tool's name)."""
    return ("obj-1", "obj-2") if _stable_int(cell.id, cell.seed, "names") % 2 == 0 else ("obj-2", "obj-1")


def perturbation(cell, k: int, lay: tp.Layout, where: tp.Placed):
    """The k-th perturbed (can xy, tool Placed, notes) of a cell (k >= 1)."""
    grid = cell.grid
    rng = np.random.default_rng(_stable_int(cell.seed, cell.id, k))
    notes = []
    can = lay.can
    for _ in range(20):
        d = rng.uniform(-grid.jitter_position, grid.jitter_position, 2)
        trial = tp.Layout(lay.obstacles, (lay.can[0] + d[0], lay.can[1] + d[1]), lay.regions, lay.goal, lay.tool_y,
                          lay.cube)
        if tp.can_blocked(trial) is None:
            can = trial.can
            break
    else:
        notes.append("the can kept its pose: every perturbed draw put it inside an obstacle")
    placed = where
    for _ in range(20):
        d = rng.uniform(-grid.jitter_position, grid.jitter_position, 2)
        yaw = math.radians(rng.uniform(-grid.jitter_yaw, grid.jitter_yaw))
        trial = tp.Placed(where.x + d[0], where.y + d[1], where.z, where.yaw + yaw, where.stand)
        if tp.tool_blocked(cell.tool, trial, lay) is None:
            placed = trial
            break
    else:
        notes.append("the tool kept its pose: every perturbed draw put it inside an obstacle")
    can_yaw = math.radians(rng.uniform(-grid.jitter_yaw, grid.jitter_yaw))
    return can, can_yaw, placed, notes


def _box(name: str, b: tp.Box) -> str:
    return (f"    (obstacle {name} :shape (box {' '.join(_num(v) for v in b.dims)}) "
            f":pose ({' '.join(_num(v) for v in b.xyz)}))")


def problem_text(cell, k: int = 0, mesh_ref: str | None = None) -> str:
    """The problem file of the cell's start (k = 0) or its k-th perturbed start (module docstring).
    `mesh_ref`: how the problem refers to a mesh tool's file (default: its absolute path)."""
    lay = tp.layout(cell.template.kind, cell.params)
    where = tp.place(cell.tool, cell.placement, lay.tool_y)
    can, can_yaw, notes = lay.can, 0.0, []
    if k:
        can, can_yaw, where, notes = perturbation(cell, k, lay, where)
    can_name, tool_name = names(cell)
    obstacles = list(lay.obstacles) + ([where.stand] if where.stand is not None else [])
    params = ", ".join(f"{n}={_num(v)}" for n, v in cell.params.items())
    tool_params = ", ".join(f"{n}={v if isinstance(v, str) else _num(v)}" for n, v in cell.tool.params
                            if n != "file")
    lines = [f"; affpddl evaluate: grid '{cell.grid.name}', cell {cell.id}" + (f", perturbed start {k}" if k else ""),
             f"; template {cell.template.name} ({cell.template.kind}): {params}",
             f"; tool {cell.tool.label} ({tool_params or cell.tool.mesh}), placement {cell.placement}, "
             f"seed {cell.seed}",
             *(f"; {n}" for n in notes),
             f"(define (problem cell-{_stable_int(cell.id, k) % 10 ** 8:08d})",
             "  (:domain tool-use)",
             "  (:objects fetch - robot",
             f"            {' '.join(sorted((can_name, tool_name)))} - physobj"
             + (")" if not lay.regions else ""),
             ]
    if lay.regions:
        lines.append(f"            {' '.join(f'pose-{n}' for n in range(1, len(lay.regions) + 1))} - pose)")
    lines.append("  (:init (robotHandEmpty fetch))")
    goal = f"(isHolding {can_name} fetch)" if lay.goal == "held" else f"(objectAtPose {can_name} pose-1)"
    lines.append(f"  (:goal {goal})")
    lines.append("  (:scene")
    lines.append("    (robot fetch :model fetch :base (0 0 0) :joints ((torso_lift_joint 0.2)))")
    lines.extend(_box(f"obs-{n}", b) for n, b in enumerate(obstacles, start=1))
    can_pose = f"{_num(can[0])} {_num(can[1])} {_num(lay.body_z)}" + (f" 0 0 {_num(can_yaw)}" if can_yaw else "")
    shape, mass = ((f"(box {_num(lay.cube)} {_num(lay.cube)} {_num(lay.cube)})", tp.CUBE_MASS) if lay.cube else
                   (f"(cylinder {_num(tp.CAN_RADIUS)} {_num(tp.CAN_HEIGHT)})", 0.3))
    bodies = {
        can_name: (f"    (body {can_name} :shape {shape} "
                   f":pose ({can_pose}) :mass {_num(mass)}\n          :properties ((rigidity true)))"),
        tool_name: (f"    (body {tool_name}\n          :shape {cell.tool.shape_text(mesh_ref)}\n"
                    f"          :pose ({_num(where.x)} {_num(where.y)} {_num(where.z)} 0 0 {_num(where.yaw)}) "
                    f":mass {_num(cell.tool.mass)} :properties ((rigidity true)))"),
    }
    lines.extend(bodies[n] for n in sorted(bodies))
    lines.extend(f"    (region pose-{n} :shape (box {' '.join(_num(v) for v in r.dims)}) "
                 f":pose ({' '.join(_num(v) for v in r.xyz)}))" for n, r in enumerate(lay.regions, start=1))
    lines[-1] += "))"
    return "\n".join(lines) + "\n"
