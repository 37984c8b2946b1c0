"""Geometry timings: the tool prototype, the wrappers' overhead over the raw Pinocchio/coal calls they make, a
superquadric part fit and the tool-analysis cache.

    python bench/geometry.py [--repeat N]

Everything is measured in this one run (CPU time shared with whatever else runs: compare the ratios).

Overhead rows are (name, wrapped callable, raw callable): the raw callable makes the same Pinocchio/coal calls
(same number of DLS iterations, collision checks and distance queries, as counted by the wrapped call's
`kinematics.ik.Stats`) in a bare loop, so the ratio is the wrapper's own cost. Add rows for the geometric evaluators
to `overhead_rows()` (or append to the list it returns) in the same form; a raw of None prints the time only.

The geometric evaluators' rows (`evaluator_rows`, on problems/push-screwdriver.pddl's scene with
GeometricBackend(scene, base_dir, focus=("can",))): the wrapped call clears the backend's memo and evaluates; the
raw side replays the calls into the layer below that one such evaluation made (RobotModel and World methods,
and the Augment / shape-analysis functions the held-tool cases call), recorded with their arguments by
`Recorder`.  The table's footnote lists those calls per row.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path
from typing import Callable

import numpy as np
import pinocchio as pin
import trimesh

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from affpddl.semattach.grasps import contact_frame, grasp_poses, tip_frame  # noqa: E402
from affpddl.semattach.judge import judge  # noqa: E402
from affpddl.semattach.kinematics.frames import coal_tf, se3  # noqa: E402
from affpddl.semattach.kinematics.ik import Solver, Stats  # noqa: E402
from affpddl.semattach.prototype import LinkScene, link_shape, prototype  # noqa: E402
from affpddl.semattach.kinematics import RobotModel, coal  # noqa: E402
from affpddl.semattach.shapes import analyse_parts, clear_cache, describe_tool, fit_superquadric  # noqa: E402
from affpddl.semattach.shapes.parts import union_primitives  # noqa: E402

TORSO = 0.2


def T(x, y, z):
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


CHANNEL = [("table", (1.2, 1.2, 0.75), T(1.0, 0.0, 0.375)),
           ("wall_l", (0.6, 0.01, 0.1), T(1.25, 0.055, 0.80)),
           ("wall_r", (0.6, 0.01, 0.1), T(1.25, -0.055, 0.80))]


def robot(obstacles=()) -> RobotModel:
    r = RobotModel.fetch(torso=TORSO)
    for name, size, pose in obstacles:
        r.add_box(name, size, pose)
    return r


def cyl_x(r: float, x0: float, x1: float, sections: int = 32) -> trimesh.Trimesh:
    m = trimesh.creation.cylinder(r, x1 - x0, sections=sections)
    m.apply_transform(trimesh.geometry.align_vectors([0, 0, 1], [1, 0, 0]))
    m.apply_translation([(x0 + x1) / 2, 0, 0])
    return m


def _once(fn: Callable, min_time: float) -> float:
    n, t0 = 0, time.perf_counter()
    while True:
        fn()
        n += 1
        dt = time.perf_counter() - t0
        if dt >= min_time:
            return dt / n


def timeit(fn: Callable, repeat: int, min_time: float = 0.0) -> float:
    """Median seconds per call over `repeat` runs (each run loops until min_time)."""
    fn()  # warm-up
    return statistics.median(_once(fn, min_time) for _ in range(repeat))


def ratio(wrapped: Callable, raw: Callable, repeat: int, min_time: float = 0.02) -> tuple[float, float, float]:
    """(wrapped / raw, wrapped s, raw s): the two are timed alternately, so both see the same load; each side's
    least disturbed (minimum) run is kept."""
    wrapped(), raw()
    tw, tr = [], []
    for _ in range(repeat):
        tw.append(_once(wrapped, min_time))
        tr.append(_once(raw, min_time))
    return min(tw) / min(tr), min(tw), min(tr)


# ------------------------------------------------------------------------------------------------ raw replays
class Raw:
    """Bare Pinocchio / coal calls: one DLS iteration is what `Solver.solve` calls per iteration."""

    def __init__(self, r: RobotModel) -> None:
        self.r, self.m = r, r.model
        self.d = self.m.createData()
        self.fid = r.ee_frame
        self.gd = pin.GeometryData(r.geom)
        self.goal = pin.SE3(np.eye(3), np.array([0.9, 0.0, 0.9]))
        self.q = r.neutral()
        self.I6 = 1e-2 * np.eye(6)
        joints = [self.m.joints[j] for j in range(1, self.m.njoints)]
        self.bidx = np.array([j.idx_q for j in joints if j.nq == 1])
        self.lo, self.hi = self.m.lowerPositionLimit[self.bidx], self.m.upperPositionLimit[self.bidx]
        # distance queries: the prototype's capsule link at the channel's mouth against the robot's obstacles
        shape, M = link_shape("capsule", 0.1, 0.08, 0.3, 0.031)
        self.link, self.link_tf = shape, coal_tf(T(0.9, 0.0, 0.84) @ M)
        self.items = [(s, tf) for _, s, tf in LinkScene(r, None, (), Stats()).items] or \
            [(coal.Box(0.6, 0.01, 0.1), coal_tf(T(1.25, 0.055, 0.8)))]
        self.req, self.res = coal.DistanceRequest(), coal.DistanceResult()

    def dls(self, n: int) -> None:
        m, d, fid, goal, q = self.m, self.d, self.fid, self.goal, self.q.copy()
        for _ in range(n):
            pin.computeJointJacobians(m, d, q)
            M = pin.updateFramePlacement(m, d, fid)
            e = np.concatenate([goal.translation - M.translation, M.rotation @ pin.log3(M.rotation.T @ goal.rotation)])
            J = pin.getFrameJacobian(m, d, fid, pin.LOCAL_WORLD_ALIGNED)
            dv = J.T @ np.linalg.solve(J @ J.T + self.I6, e)
            q = pin.integrate(m, q, dv)
            q[self.bidx] = np.clip(q[self.bidx], self.lo, self.hi)

    def collisions(self, n: int) -> None:
        for _ in range(n):
            pin.computeCollisions(self.m, self.d, self.r.geom, self.gd, self.q, True)

    def distances(self, n: int, transforms: int = 0) -> None:
        R, p = np.eye(3), np.array([0.9, 0.0, 0.84])
        for _ in range(transforms):
            coal.Transform3s(R, p)
        items, k = self.items, len(self.items)
        for i in range(n):
            shape, tf = items[i % k]
            self.res.clear()
            coal.distance(self.link, self.link_tf, shape, tf, self.req, self.res)

    def full_collisions(self, n: int) -> None:
        for _ in range(n):
            pin.computeCollisions(self.m, self.d, self.r.geom, self.gd, self.q, False)

    def integrations(self, n: int) -> None:
        v = np.zeros(self.m.nv)
        for _ in range(n):
            pin.integrate(self.m, self.q, v)

    def fk(self, n: int) -> None:
        for _ in range(n):
            pin.forwardKinematics(self.m, self.d, self.q)
            pin.updateFramePlacement(self.m, self.d, self.fid)

    def replay(self, st: Stats) -> Callable[[], None]:
        def run() -> None:
            self.fk(st.fk)
            self.dls(st.iterations)
            self.collisions(st.collisions)
            self.full_collisions(st.full_collisions)
            self.integrations(st.integrations)
            self.distances(st.distances)
        return run


def counted(fn: Callable[[Stats], object]) -> Stats:
    st = Stats()
    fn(st)
    return st


# ------------------------------------------------------------------------------------------------ rows
def overhead_rows() -> list[tuple[str, Callable, Callable | None]]:
    free, chan = robot(), robot(CHANNEL)
    raw_free, raw_chan = Raw(free), Raw(chan)
    rows: list[tuple[str, Callable, Callable | None]] = []

    # the DLS core, reachable (full pose) and unreachable (axis mode, runs to its stagnation test)
    sv = Solver(free)
    reach = se3(T(0.9, 0.1, 0.9))
    far = se3(T(1.4, 0.0, 0.84))
    for name, g, mode in (("Solver.solve, reachable pose", reach, "pose"),
                          ("Solver.solve, unreachable, axis", far, "axis")):
        st = counted(lambda s, g=g, mode=mode: Solver(free, stats=s).solve(g, free.neutral(), mode))
        rows.append((name, lambda g=g, mode=mode: sv.solve(g, free.neutral(), mode), raw_free.replay(st)))

    svc = Solver(chan)
    q = chan.neutral()
    rows.append(("Solver.collides (channel scene)", lambda: svc.collides(q), lambda: raw_chan.collisions(1)))

    sc = LinkScene(chan, None, (), Stats())
    shape, M = link_shape("capsule", 0.1, 0.08, 0.3, 0.031)
    Tw = T(0.9, 0.0, 0.84) @ M
    rows.append(("LinkScene.depth, capsule vs 3 boxes", lambda: sc.depth(shape, Tw, 0.002),
                 lambda: raw_chan.distances(3, transforms=1)))

    for name, r, raw, targets in (
            ("prototype, free space, push at x = 1.40", free, raw_free, [T(1.40, 0.0, 0.84)]),
            ("prototype, channel, push the can", chan, raw_chan, [T(1.247, 0.0, 0.84)])):
        p = prototype(r, targets)
        rows.append((name, lambda r=r, t=targets: prototype(r, t), raw.replay(p.stats)))

    # judge and grasps on a 0.5 m stick lying across the table's near edge
    stick = trimesh.creation.box((0.5, 0.03, 0.03))
    stick.apply_translation([0.25, 0, 0])
    d = describe_tool(stick)
    proto = prototype(free, [T(1.40, 0.0, 0.84)])
    v = judge(d, proto, rigid=True, mesh=stick)
    use = next(u for u in v.uses if u.sign > 0)
    pose = T(0.37, 0.30, 0.765)
    table = robot(CHANNEL[:1])
    rows.append(("judge (mesh geometry cached)", lambda: judge(d, proto, rigid=True, mesh=stick), None))
    st = counted(lambda s: grasp_poses(d, stick, use, pose, robot=table, stats=s))
    rows.append(("grasp_poses, stick on the table, with IK", lambda: grasp_poses(d, stick, use, pose, robot=table),
                 Raw(table).replay(st)))
    g = grasp_poses(d, stick, use, pose)[0]
    Tc = contact_frame(np.asarray(use.point), np.asarray(use.direction))
    rows.append(("tip_frame (no Pinocchio/coal; raw = its one product)", lambda: tip_frame(g),
                 lambda: g.T_tool_in_gripper @ Tc))
    rows.extend(evaluator_rows())
    return rows


# ------------------------------------------------------------------------------------------------ evaluators
ROOT = Path(__file__).resolve().parents[1]
SCENE_DOMAIN, SCENE_PROBLEM = ROOT / "domains" / "tooluse.pddl", ROOT / "problems" / "push-screwdriver.pddl"

# The layer below the evaluators: what their overhead is measured over.  Methods of the robot model and of the
# world (and its regions), and the Augment and shape-analysis functions the held-tool evaluators call (their own
# overhead over Pinocchio/coal is the rows above).  Only outermost calls are recorded: ik's own in_collision, or
# is_slidable's own support, are part of the recorded ik / is_slidable call.
ROBOT_CALLS = ("ik", "in_collision", "can_possibly_reach", "fk", "jacobian", "set_obstacle_pose", "attach", "detach")
WORLD_CALLS = ("sweep_free", "sweep_blockers", "sweep_contact", "support", "is_slidable", "is_rollable", "collides",
               "colliding", "penetration", "distance", "lowest_z", "contact_patch", "placed_mesh", "line_poses",
               "line_target")
REGION_CALLS = ("contains", "contains_points")
MODULE_CALLS = (("affpddl.semattach.prototype", ("prototype",)), ("affpddl.semattach.judge", ("judge",)),
                ("affpddl.semattach.grasps", ("grasp_poses", "tip_frame")),
                ("affpddl.semattach.shapes.predicates", ("describe_tool",)))


class Recorder:
    """While active, records the outermost library calls an evaluation makes: (the original callable, its
    arguments, a summary of its result).  The arguments are kept as they were passed, not copied (the world's
    placement cache recognises an obstacle's own pose by identity; the evaluators do not change an array
    after passing it), so that `replay` makes exactly the same calls."""

    def __init__(self, backend) -> None:
        import importlib

        self.calls: list[tuple[Callable, tuple, dict, object]] = []
        self._depth = 0
        self._patched: list[tuple[object, str, object, bool]] = []  # (owner, name, original, is_instance)
        self._targets = [(backend.robot, ROBOT_CALLS, True), (backend.world, WORLD_CALLS, True)]
        self._targets += [(r, REGION_CALLS, True) for r in backend.world.regions.values()]
        self._targets += [(importlib.import_module(m), names, False) for m, names in MODULE_CALLS]

    def _wrap(self, original: Callable, name: str) -> Callable:
        def call(*args, **kwargs):
            if self._depth:
                return original(*args, **kwargs)
            self._depth += 1
            try:
                out = original(*args, **kwargs)
            finally:
                self._depth -= 1
            self.calls.append((original, args, kwargs, _summary(out)))
            return out
        call.__name__ = name
        return call

    def __enter__(self) -> Recorder:
        for owner, names, instance in self._targets:
            for name in names:
                original = getattr(owner, name)
                object.__setattr__(owner, name, self._wrap(original, name))  # (regions are frozen dataclasses)
                self._patched.append((owner, name, original, instance))
        return self

    def __exit__(self, *exc) -> None:
        for owner, name, original, instance in reversed(self._patched):
            if instance:
                object.__delattr__(owner, name)  # the class's method shows through again
            else:
                setattr(owner, name, original)
        self._patched.clear()

    def counts(self) -> str:
        from collections import Counter
        c = Counter(fn.__name__ for fn, *_ in self.calls)
        return ", ".join(f"{n} {k}" for k, n in c.most_common())

    def replay(self) -> Callable[[], None]:
        calls = [(fn, a, k) for fn, a, k, _ in self.calls]

        def run() -> None:
            for fn, a, k in calls:
                fn(*a, **k)
        return run

    def mismatches(self) -> int:
        """How many replayed calls answer differently from the recorded ones (0: the replay does the same work)."""
        return sum(_summary(fn(*a, **k)) != out for fn, a, k, out in self.calls)


def _summary(out) -> object:
    if hasattr(out, "success"):  # an IKResult
        return (bool(out.success), int(out.iterations))
    if isinstance(out, (bool, np.bool_, type(None), str, int, float)):
        return out
    if isinstance(out, (list, tuple)):
        return len(out)
    return type(out).__name__


EVALUATOR_CALLS: dict[str, str] = {}  # evaluator row -> the library calls its raw side replays ("ik 18, ...")


def evaluator_rows(repeat_heavy: bool = True) -> list[tuple[str, Callable, Callable | None]]:
    """The built-in evaluators on push-screwdriver's scene (GeometricBackend(scene, base_dir, focus=("can",))):
    each wrapped call clears the backend's memo first, so it does all its work; the raw side replays the library
    calls one such call made (recorded after a warm-up call, so placements already made are not counted on
    either side).  `repeat_heavy`: include the held-tool rows (each call recomputes the tool prototypes)."""
    from affpddl.frontend import load
    from affpddl.planner.expansion import Act, Expander
    from affpddl.model.state import State
    from affpddl.semattach.backend import GeometricBackend

    task = load(SCENE_DOMAIN, SCENE_PROBLEM)
    backend = GeometricBackend(task.problem.scene, SCENE_PROBLEM.parent, focus=("can",))
    s0 = State(frozenset(task.problem.init))
    ex = Expander(task.domain, task.problem, backend)
    augment_action = next(a for a in task.domain.actions if a.name == "augment")
    held = ex.apply(Act(augment_action, ("fetch", "screwdriver"), 0), s0)  # the planner's own prediction
    backend.evaluate("can-reach-object", ("can", "fetch"), s0)  # the task's state, for the prototype's targets

    cases = [("can-reach-object can (bare hand, behind the slot)", "can-reach-object", ("can", "fetch"), s0),
             ("can-reach-object screwdriver (bare hand)", "can-reach-object", ("screwdriver", "fetch"), s0),
             ("can-reach-pose beyond (bare hand)", "can-reach-pose", ("beyond", "fetch"), s0),
             ("straight-line-exists can beyond", "straight-line-exists", ("can", "beyond"), s0),
             ("is-slidable can", "is-slidable", ("can",), s0),
             ("is-slidable book (on the stand)", "is-slidable", ("book",), s0),
             ("object-free can", "object-free", ("can",), s0)]
    if repeat_heavy:
        cases += [("can-reach-pose beyond (screwdriver held)", "can-reach-pose", ("beyond", "fetch"), held),
                  ("can-reach-object can (screwdriver held)", "can-reach-object", ("can", "fetch"), held)]
    rows: list[tuple[str, Callable, Callable | None]] = []
    for name, evaluator, args, state in cases:
        def wrapped(evaluator=evaluator, args=args, state=state) -> bool:
            backend._memo.clear()
            return backend.evaluate(evaluator, args, state)
        answer = wrapped()  # warm-up: placements and attachments made, caches below the evaluators filled
        with Recorder(backend) as rec:
            assert wrapped() == answer
        bad = rec.mismatches()
        label = f"{name} = {answer}" + (f" (REPLAY DIFFERS in {bad} calls)" if bad else "")
        EVALUATOR_CALLS[label] = rec.counts() or "no library call"
        rows.append((label, wrapped, rec.replay()))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    table: list[tuple[str, str, str, str]] = []  # (name, target, measured, verdict)

    # (a) the prototype's time
    chan = robot(CHANNEL)
    t_proto = timeit(lambda: prototype(chan, [T(1.247, 0.0, 0.84)]), args.repeat)
    t_proto_811 = timeit(lambda: prototype(chan, [T(1.247, 0.0, 0.811)]), max(3, args.repeat // 2))
    free = robot()
    t_free = timeit(lambda: prototype(free, [T(1.40, 0.0, 0.84)]), args.repeat)
    table.append(("prototype, channel push (contact z 0.84)", "report", f"{t_proto * 1e3:.0f} ms", ""))
    table.append(("prototype, channel push (contact z 0.811)", "report", f"{t_proto_811 * 1e3:.0f} ms", ""))
    table.append(("prototype, free space push at x 1.40", "report", f"{t_free * 1e3:.0f} ms", ""))

    # (b) overheads
    for name, wrapped, raw in overhead_rows():
        if raw is None:
            tw = timeit(wrapped, args.repeat, min_time=0.02)
            table.append((name, "report", f"{tw * 1e3:.3f} ms", ""))
            continue
        r, tw, tr = ratio(wrapped, raw, args.repeat)
        table.append((f"{name} (overhead)", "≤ 1.5x", f"{r:.2f}x ({tw * 1e3:.3f} / {tr * 1e3:.3f} ms)",
                      "ok" if r <= 1.5 else "OVER"))

    # (c) one part fit: the screwdriver's handle part as the analysis samples it (600 points on its hull)
    sd = union_primitives([cyl_x(0.016, 0.0, 0.100), cyl_x(0.003, 0.098, 0.250)])
    part = max(analyse_parts(sd).parts, key=lambda p: float(np.ptp(p.vertices[:, 1])))
    t_fit = timeit(lambda: fit_superquadric(part.points), args.repeat)
    table.append((f"fit_superquadric, one part ({len(part.points)} points)", "≤ 30 ms", f"{t_fit * 1e3:.1f} ms",
                  "ok" if t_fit <= 0.030 else "OVER"))

    # (d) analysis cache: describe_tool on the same geometry twice (a fresh mesh object the second time)
    sd = sd.copy()
    sd.apply_translation([1e-4, 0.0, 0.0])  # geometry not analysed yet in this process
    clear_cache()
    t0 = time.perf_counter()
    describe_tool(sd)
    first = time.perf_counter() - t0
    second = timeit(lambda: describe_tool(sd.copy()), args.repeat)
    speed = first / second
    table.append(("describe_tool twice (cache speed-up)", "≥ 20x",
                  f"{speed:.0f}x ({first * 1e3:.0f} / {second * 1e3:.2f} ms)", "ok" if speed >= 20 else "UNDER"))

    w = max(len(r[0]) for r in table)
    print(f"{'measure':{w}s}  {'target':>8s}  {'measured':<34s} verdict")
    for name, target, measured, verdict in table:
        print(f"{name:{w}s}  {target:>8s}  {measured:<34s} {verdict}")
    if EVALUATOR_CALLS:
        print("\nthe library calls each evaluator row's raw side replays (one evaluation, memo cleared):")
        for name, calls in EVALUATOR_CALLS.items():
            print(f"  {name}: {calls}")


if __name__ == "__main__":
    main()
