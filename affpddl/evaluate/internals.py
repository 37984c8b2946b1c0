"""Everything the evaluation needs from the planner, the geometric backend and the simulator, in one place.

The trial runner (affpddl.evaluate.trial) calls only what is here, so that it can move onto a public API
when there is one.  What it uses of the rest of affpddl:

- planning as `affpddl plan` / `simulate` do (`frontend.load`, `interface.backend_for`, `Expander.solve`),
  with the time spent inside the geometric evaluators measured (`Planned.times`);
- the backend's Augment pieces, read-only: `prototype(mode)`, `describe(tool)`, `tool_in_hand(tool, state)`
  and `judge.judge`, to say *which* criterion rejected a tool by judging it again with one criterion
  relaxed at a time (`judge_tool`): structured answers, not the notes' prose;
- a forced planner (`forced_backend`): the backend of `simulate --ignore-collisions` (the held tool left
  out of the collision model; physics decides) whose prototype has the criteria that rejected the tool
  relaxed, so that the executor takes the rejected tool anyway with the grasps and uses it knows;
- execution as `affpddl simulate` does (`SimWorld.from_scene`, `Executor.execute`) in a `WatchedWorld`, a
  SimWorld that records each failed motion as a structured event (blocked, touching which obstacles or
  bodies; no IK at which waypoint of a line; a line rejected in the model at which waypoint) and, every 0.1 s
  of simulated time, the can's tilt and whether the tool touches it; and a `WatchedExecutor`, which notes
  each action that could not be carried out with the events it caused.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

PUSH, PULL = "push", "pull"
TIPPED = math.radians(45.0)  # a can tilted more than this has fallen over


@dataclass
class Planned:
    task: object
    backend: object  # the geometric backend (GeometricBackend)
    result: object | None  # ExpansionResult; None on a search limit
    limit: str = ""  # the limit's reason
    times: dict = field(default_factory=dict)  # parse, geometry, search (s)


def use_shape_cache(folder: str) -> None:
    """Keep the analysis cache (affpddl.cache: the tools' convex parts and superquadrics) in `folder` for the
    rest of this worker process: shared by the workers (each entry is written whole, then renamed) and by a
    resumed run, and independent of the user's own cache."""
    import os

    from affpddl import cache

    os.environ[cache.ENV] = str(folder)


def _timed(backend, clock: list) -> None:
    """Wrap the backend's evaluate and sample so the time spent in them is added to clock[0]."""
    for name in ("evaluate", "sample"):
        inner = getattr(backend, name)

        def wrapped(*args, _inner=inner, **kwargs):
            t0 = time.perf_counter()
            try:
                return _inner(*args, **kwargs)
            finally:
                clock[0] += time.perf_counter() - t0

        setattr(backend, name, wrapped)


def plan(domain_file: str, problem_file: str, *, timeout: float | None, backend_class=None,
         physics_check: bool = False) -> Planned:
    """Load and plan as `affpddl plan` does; `backend_class` replaces the geometric backend's class;
    `physics_check`: as `affpddl plan --physics-check` (the built-in backend only)."""
    from affpddl.frontend import load
    from affpddl.model import model as m
    from affpddl.planner.expansion import Expander
    from affpddl.planner.regression import SearchLimit
    from affpddl.semattach.interface import CompositeBackend, backend_for, python_backend

    t0 = time.perf_counter()
    task = load(domain_file, problem_file)
    t1 = time.perf_counter()
    if backend_class is None:
        from affpddl.sim.physcheck import factory

        backend = backend_for(task.domain, task.problem, domain_file, problem_file, False,
                              physics=factory(physics_check))
    else:
        focus = tuple(dict.fromkeys(a for atom in m.atoms_of(task.problem.goal) for a in atom.args))
        geometric = backend_class(task.problem.scene, Path(problem_file).resolve().parent, focus=focus)
        backend = CompositeBackend(python_backend(task.domain, domain_file, False), geometric)
    t2 = time.perf_counter()
    clock = [0.0]
    _timed(backend.builtin, clock)
    expander = Expander(task.domain, task.problem, backend, timeout=timeout)
    out = Planned(task, backend.builtin, None)
    try:
        out.result = expander.solve()
    except SearchLimit as exc:
        out.limit = f"{exc.reason} after {exc.stats.expanded} expansions"
    t3 = time.perf_counter()
    out.times = {"parse": t1 - t0, "geometry": (t2 - t1) + clock[0], "search": max(0.0, (t3 - t2) - clock[0])}
    return out


def initial_state(planned: Planned):
    from affpddl.model.state import State

    return State(frozenset(planned.task.problem.init))


def chosen(planned: Planned) -> dict | None:
    """The tool the plan takes (the argument its Augment-like action, the one that makes the end effector
    inherit an object's affordances, binds), and how it is held for each stroke: grasp, use, lever."""
    domain = planned.task.domain
    for name, args in planned.result.plan:
        action = next(a for a in domain.actions if a.name == name)
        binding = dict(zip((p.name.lower() for p in action.params), args))
        for t in action.semantics:
            if t.relation.lower() == "affinh" and t.params:
                tool = binding.get(str(t.params[0]).lower())
                held = planned.backend.tool_in_hand(tool, initial_state(planned))
                uses = {}
                for mode, g in (held.grasps.items() if held is not None else ()):
                    uses[mode] = {"grasp": g.approach, "hold": g.hold, "contact": g.use.contact,
                                  "lever": round(float(g.lever), 4),
                                  "grasp_point": [round(float(v), 4) for v in g.grasp_point]}
                return {"tool": tool, "uses": uses}
    return None


def _relaxed(proto, width: bool, length: bool):
    d_l, d_w, d_h = proto.directions
    return dataclasses.replace(proto, directions=(0 if length else d_l, 0 if width else d_w, d_h),
                               side_lever=None if length else proto.side_lever)


def judge_tool(backend, tool: str, state) -> dict[str, str]:
    """For each stroke with a prototype: "ok" (accepted with a reachable grasp) or the rejection's code:
    shape:no-hook, shape:no-flat-end, shape:too-wide, shape:too-short, shape:too-wide-and-short,
    grasp:too-thick, grasp:none-reachable, shape:other — found by judging the tool again with one
    criterion relaxed at a time (the first relaxation that makes it accepted names the cause)."""
    from affpddl.semattach.judge import judge
    from affpddl.semattach.shapes.parts import oriented_extents

    solid = backend.world.solids[tool]
    rigid = {"true": True, "false": False}.get(str(solid.properties.get("rigidity", "")).lower())
    extent = max(oriented_extents(solid.mesh))
    held = backend.tool_in_hand(tool, state)
    out: dict[str, str] = {}
    for mode in (PUSH, PULL):
        proto = backend.prototype(mode)
        if proto is None:
            continue
        descriptor = backend.describe(tool)

        def accepts(p, **kw) -> bool:
            return judge(descriptor, p, rigid=rigid, mesh=solid.mesh, **kw).accepted

        if rigid is False:
            out[mode] = "shape:not-rigid"
        elif held is not None and mode in held.grasps:
            out[mode] = "ok"
        elif proto.contact == "hook" and not descriptor.hooks:
            out[mode] = "shape:no-hook"
        elif proto.contact == "flat-end" and not any(e.flat for e in descriptor.ends):
            out[mode] = "shape:no-flat-end"
        elif extent >= proto.lever and accepts(proto):
            out[mode] = "grasp:none-reachable"
        elif accepts(_relaxed(proto, width=True, length=False)):
            out[mode] = "shape:too-wide"
        elif accepts(_relaxed(proto, width=False, length=True)):
            out[mode] = "shape:too-short"
        elif accepts(_relaxed(proto, width=True, length=True)):
            out[mode] = "shape:too-wide-and-short"
        elif accepts(_relaxed(proto, True, True), gripper=dataclasses.replace(proto.gripper, opening=1.0)):
            out[mode] = "grasp:too-thick"
        else:
            out[mode] = "shape:other"
    return out


def _evaluators(domain, action) -> set[str]:
    from affpddl.model import model as m

    return {domain.attachments[a.predicate.lower()].evaluator for a in m.atoms_of(action.precondition)
            if a.predicate.lower() in domain.attachments}


def stroke_failure(planned: Planned, tool: str, body: str, region: str | None, mode: str) -> str:
    """With `tool` taken (the domain's action whose RelationTuples make the end effector inherit an object's
    affordances, applied to the initial state), the evaluator of the first precondition of the `mode` stroke
    of `body` to `region` that is false ('' when all hold).  The stroke is the action whose preconditions
    bind has-hook (pull) or has-flat-end (push); with no region (a pick), the conditions on a pose are left
    out.  The same evaluators the planner asked, in the same context."""
    from affpddl.planner.expansion import Act, Expander

    domain, problem = planned.task.domain, planned.task.problem
    robot = planned.backend.robot_name
    ex = Expander(domain, problem, planned.backend)
    state = initial_state(planned)
    for action in domain.actions:
        tuples = [t for t in action.semantics if t.relation.lower() == "affinh" and t.params]
        if tuples:
            t = tuples[0]
            values = {str(t.entity).lower(): robot, str(t.params[0]).lower(): tool}
            args = tuple(values.get(p.name.lower(), robot) for p in action.params)
            state = ex.apply(Act(action, args, 0), state)
            break
    wanted = "has-hook" if mode == PULL else "has-flat-end"
    for action in domain.actions:
        if wanted not in _evaluators(domain, action):
            continue
        kinds = {"robot": robot, "pose": region, "physobj": body}
        args = tuple(kinds.get(p.types[0].lower(), body) for p in action.params)
        act = Act(action, args, 0)
        here = ex.in_context(state, act)
        for atom, negated in ex.preconditions(act):
            if None in atom.args:
                continue
            if ex.holds(atom, here) == negated:
                att = domain.attachments.get(atom.predicate.lower())
                return att.evaluator if att is not None else atom.predicate
        return ""
    return ""


def forced_backend(width: bool, length: bool):
    """The geometric backend's class for a forced run: `simulate --ignore-collisions`'s (the held tool out of
    the collision model) with the prototype's width and/or length criteria relaxed."""
    from affpddl.semattach.backend import GeometricBackend

    class Forced(GeometricBackend):
        def __init__(self, *args, **kwargs) -> None:
            super().__init__(*args, **dict(kwargs, tool_collisions=False))

        def prototype(self, mode):
            proto = super().prototype(mode)
            return proto if proto is None else _relaxed(proto, width, length)

    return Forced


# ----------------------------------------------------------------------------------------------- execution --
def watched_world_class():
    from affpddl.sim.world import SimWorld

    class WatchedWorld(SimWorld):
        """A SimWorld that records failed motions as structured events (module docstring)."""

        events: list

        def move_arm(self, waypoints, *args, **kwargs) -> bool:
            ok = super().move_arm(waypoints, *args, **kwargs)
            if not ok:
                touching = set()
                held = self.held()
                for who in (self.robot_name, held):
                    if who is not None:
                        touching.update(c.b for c in self.contacts(who)
                                        if c.b != held and (c.b in self.obstacles or c.b in self.bodies))
                self.events.append({"kind": "blocked", "by": sorted(touching), "t": round(self.time, 3)})
            return ok

        def linear_path(self, robot_model, *args, **kwargs):
            counter = _CountingModel(robot_model)
            path = super().linear_path(counter, *args, **kwargs)
            if path is None:
                kind = "no-ik" if counter.last_failed else "line-rejected"
                self.events.append({"kind": kind, "waypoint": counter.solved + (1 if counter.last_failed else 0),
                                    "t": round(self.time, 3)})
            return path

    return WatchedWorld


class _CountingModel:
    """A robot model whose IK calls are counted: waypoints solved, and whether the last call failed."""

    def __init__(self, model) -> None:
        self._model = model
        self.solved = 0
        self.last_failed = False

    def ik(self, *args, **kwargs):
        res = self._model.ik(*args, **kwargs)
        self.last_failed = not res.success
        self.solved += bool(res.success)
        return res

    def __getattr__(self, name):
        return getattr(self._model, name)


def tilt(T: np.ndarray) -> float:
    """The angle between a body's z axis and the vertical (rad)."""
    return float(math.acos(max(-1.0, min(1.0, float(T[2, 2])))))


def watched_executor_class():
    from affpddl.sim.execute import Executor

    class WatchedExecutor(Executor):
        """An Executor that notes each action that could not be carried out, with the events it caused."""

        def run_action(self, leaf, state, following):
            mark = len(self.sim.events)
            new = super().run_action(leaf, state, following)
            if new is None:
                self.sim.failed_actions.append({"action": self.action_of.get(leaf.id, leaf.id),
                                                "events": self.sim.events[mark:]})
            return new

    return WatchedExecutor


def simulate(planned: Planned, problem_file: str, *, replans: int, timeout: float | None, can: str, tool: str):
    """Run the planned tree as `affpddl simulate` does; (ExecutionResult, events, failed actions, watch, final
    can pose)."""
    Executor = watched_executor_class()

    scene = planned.task.problem.scene
    world = watched_world_class()
    with world.from_scene(scene, Path(problem_file).resolve().parent) as sim:
        sim.events = []
        sim.failed_actions = []
        watch = {"max_tilt": 0.0, "touched": False}

        def look(s) -> None:
            if s.steps % 24:
                return
            watch["max_tilt"] = max(watch["max_tilt"], tilt(s.body_pose(can)))
            if not watch["touched"] and tool in s.bodies and s.contacts(tool, can):
                watch["touched"] = True

        sim.add_step_hook(look)
        executor = Executor(planned.task.domain, planned.task.problem, planned.backend, sim, timeout=timeout)
        outcome = executor.execute(replans=replans, first=planned.result)
        return outcome, list(sim.events), list(sim.failed_actions), watch, sim.body_pose(can)


def region_box(planned: Planned, name: str):
    """(centre, half extents) of a region of the scene, axis-aligned (the templates' regions are)."""
    region = planned.task.problem.scene.regions[name]
    return np.asarray(region.pose.position, float), np.asarray(region.shape.size, float) / 2.0
