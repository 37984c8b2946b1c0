"""`affpddl check --geometry`: every geometric fault of a problem's scene, found without planning.

`scene_faults(scene, base_dir, problem_span)` builds the geometry the planner would build (the robot model,
`world.World`) and returns one error `Diagnostic` per fault, each at the scene entry at fault, in the order
of the file; [] for a sound scene.  The faults:

1. Units.  Scenes are in metres.  A movable body with an extent over `BODY_LIMIT` (2 m: more than the robot
   could handle), any entry larger than `POSITION_LIMIT` (50 m) or placed farther than that from the origin
   is taken for a scene
   written in millimetres (the number is 50 or more: it is read as value / 1000 m) or in inches (value ×
   0.0254 m), and the message says so with the number converted.
2. The robot: each joint the scene fixes (`:joints`) that the robot does not have, or that is outside its
   limits; a robot that cannot be built at all (a URDF fault) is one fault.
3. What building the world refuses (`world.GeometryError`: a degenerate size, a missing or broken mesh, a body
   inside an obstacle, a region entirely inside an obstacle).  The world stops at its first fault, so the
   entry at fault is set aside and the world built again without it, until it builds: every such fault is
   reported, not only the first.
4. A body floating: no solid supports it (`World.support`, 5 mm) and its lowest point is more than
   `FLOAT_TOL` above the highest surface under it (or above the floor, z = 0, when there is none).

A scene that gives no diagnostic here can still give no plan; a scene with one of these faults gives, from
`plan`, either the same error (3) or a misleading "would still be false after it" (1, 4).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from affpddl.diagnostics import Diagnostic, Severity, Span
from affpddl.model import scene as sc

BODY_LIMIT = 2.0  # m: the largest extent of a movable body in a metre scene
POSITION_LIMIT = 50.0  # m: the farthest an entry may be from the origin in a metre scene
FLOAT_TOL = 0.005  # m: a gap under a body larger than this is floating (World.support's tolerance)


def _extent(shape) -> float | None:
    """The largest extent (m) of a primitive or compound shape about its frame; None for a mesh (its size is
    known only once it is read)."""
    if isinstance(shape, sc.Box):
        return max(shape.size)
    if isinstance(shape, (sc.Cylinder, sc.Capsule)):
        return max(2 * shape.radius, shape.length + (2 * shape.radius if isinstance(shape, sc.Capsule) else 0))
    if isinstance(shape, sc.Sphere):
        return 2 * shape.radius
    if isinstance(shape, sc.Compound):
        sizes = [(_extent(p.shape), p.pose.position) for p in shape.parts]
        known = [e + 2 * max(abs(v) for v in pos) for e, pos in sizes if e is not None]
        return max(known) if known else None
    return None


def _unit(value: float) -> str:
    """What a length `value` that is too large for metres was probably written in, converted."""
    if abs(value) >= 50:
        return f"millimetres ({value / 1000:g} m)"
    return f"inches ({value * 0.0254:.3g} m)"


def _units(scene) -> list[tuple[str, Span | None, str]]:
    faults = []
    entries = [("body", b) for b in scene.bodies.values()] + [("obstacle", o) for o in scene.obstacles.values()] \
        + [("region", r) for r in scene.regions.values()]
    for kind, entry in entries:
        extent = _extent(entry.shape)
        far = max((abs(v) for v in entry.pose.position), default=0.0)
        if kind == "body" and extent is not None and extent > BODY_LIMIT:
            faults.append((entry.name, entry.span,
                           f"{kind} '{entry.name}' is {extent:g} m across, too large for a body a robot handles: "
                           f"the scene is read in metres; this looks like {_unit(extent)}"))
        elif extent is not None and extent > POSITION_LIMIT:
            faults.append((entry.name, entry.span,
                           f"{kind} '{entry.name}' is {extent:g} m across: the scene is read in metres; this looks "
                           f"like {_unit(extent)}"))
        elif far > POSITION_LIMIT:
            faults.append((entry.name, entry.span,
                           f"{kind} '{entry.name}' is placed {far:g} m from the origin: the scene is read in "
                           f"metres; this looks like {_unit(far)}"))
    return faults


def _robot(robot, base_dir) -> list[tuple[str, Span | None, str]]:
    from affpddl.semattach.kinematics import RobotModel
    from affpddl.semattach.world import GeometryError

    try:
        RobotModel.from_scene(robot, base_dir)
        return []
    except GeometryError as exc:
        whole = exc
    try:
        RobotModel.from_scene(dataclasses.replace(robot, joints=()), base_dir)
    except GeometryError as exc:  # the robot itself cannot be built: one fault
        return [(robot.name, exc.span or robot.span, exc.message)]
    faults = []
    for joint in robot.joints:
        try:
            RobotModel.from_scene(dataclasses.replace(robot, joints=(joint,)), base_dir)
        except GeometryError as exc:
            faults.append((robot.name, exc.span or robot.span, exc.message))
    return faults or [(robot.name, whole.span or robot.span, whole.message)]


def _without(scene, name: str):
    return dataclasses.replace(scene, bodies={k: v for k, v in scene.bodies.items() if k != name},
                               obstacles={k: v for k, v in scene.obstacles.items() if k != name},
                               regions={k: v for k, v in scene.regions.items() if k != name})


def _entry_at(scene, span) -> str | None:
    for group in (scene.bodies, scene.obstacles, scene.regions):
        for name, entry in group.items():
            if entry.span is not None and entry.span == span:
                return name
    return None


def _world(scene, base_dir) -> tuple[object | None, list[tuple[str, Span | None, str]]]:
    """The world of the scene without its faulty entries, and the faults (World's own messages)."""
    from affpddl.semattach.world import GeometryError, World

    faults = []
    while True:
        try:
            return World.from_scene(scene, base_dir), faults
        except GeometryError as exc:
            name = _entry_at(scene, exc.span)
            faults.append((name or "", exc.span, exc.message))
            if name is None:  # not an entry's fault: nothing to set aside
                return None, faults
            scene = _without(scene, name)


def _floating(world) -> list[tuple[str, Span | None, str]]:
    faults = []
    boxes = {}
    for name, solid in world.solids.items():
        verts = solid.mesh.vertices @ solid.pose[:3, :3].T + solid.pose[:3, 3]
        boxes[name] = (verts.min(axis=0), verts.max(axis=0))
    for name in world.bodies:
        solid = world.solids[name]
        if world.support(name, solid.pose) is not None:
            continue
        low = world.lowest_z(name, solid.pose)
        lo, hi = boxes[name]
        under = [(b[1][2], other) for other, b in boxes.items() if other != name
                 and b[0][0] <= hi[0] and b[1][0] >= lo[0] and b[0][1] <= hi[1] and b[1][1] >= lo[1]
                 and b[1][2] <= low + FLOAT_TOL]
        top, what = max(under, default=(0.0, None))
        gap = low - top
        if gap <= FLOAT_TOL:
            continue
        below = (f"{world.solids[what].kind} '{what}'" if what is not None else "the floor (z = 0; nothing is "
                 "under it)")
        faults.append((name, solid.span, f"body '{name}' floats {gap:.3f} m above {below}: its lowest point is at "
                                         f"z = {low:.3f} m and nothing supports it"))
    return faults


def scene_faults(scene, base_dir: str | Path | None, problem_span: Span | None) -> list[Diagnostic]:
    """Every geometric fault of `scene` (the module docstring lists them), as error diagnostics."""
    faults = _units(scene)
    if scene.robot is not None:
        faults += _robot(scene.robot, base_dir)
    world, built = _world(scene, base_dir)
    faults += built
    if world is not None:
        faults += _floating(world)
    seen, out = set(), []
    # in the order of the file (a stable sort: one entry's faults in the order found)
    faults.sort(key=lambda f: (f[1].line, f[1].column) if f[1] is not None else (0, 0))
    for _, span, message in faults:
        key = (str(span) if span is not None else "", message)
        if key in seen:
            continue
        seen.add(key)
        out.append(Diagnostic(Severity.ERROR, span or problem_span, message))
    return out


__all__ = ["scene_faults", "BODY_LIMIT", "POSITION_LIMIT", "FLOAT_TOL"]
