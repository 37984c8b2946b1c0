"""Issue 16's compiled kinematics and fail-fast IK, measured in one run: ratios, compiled against Python.

    python bench/ik.py [--quick]

Rows (CPU time of this process, the ratios are the point; target: compiled vs Python per solve >= 10x):

- per solve: the DLS loop itself (kinematics.dls.dls) on random targets around the built-in Fetch (torso 0.2), half
  reachable (FK of random configurations), half random poses, from random starts: the reach loop
  (RobotModel.ik's rules) and the Solver's ('pose', 'axis', 'zaxis'); and through the entry points
  (RobotModel.ik with its seeded starts, no collisions; kinematics.ik.Solver.solve).  Python: AFFPDDL_NO_NATIVE=1.
- the reach loop's stagnation exit on the same random targets: calls whose verdict it changes, iterations saved.
- warm planning of each thesis scenario (problems/ on domains/tooluse.pddl; planned once first to warm the
  shape-analysis caches, then each variant with a fresh backend, the faster of two runs): before (the Python
  loops, no stagnation exit in the reach IK, no memo of repeated solves), compiled only, and after (compiled,
  stagnation exit, memo); whether each variant's tree is byte-identical to the golden one.
- what a reachability screen could save: the reach IK's calls in the scenarios that fail, split into those that
  reached the pose in collision (reachable: no screen rejects them) and those that did not converge (the most a
  screen, such as a capability map, could save is their time).
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

from affpddl.semattach.kinematics import RobotModel, ik  # noqa: E402
from affpddl.semattach.kinematics import chain as kchain  # noqa: E402
from affpddl.semattach.kinematics import dls as kdls  # noqa: E402

DOMAIN = ROOT / "domains" / "tooluse.pddl"
GOLDEN = ROOT / "tests" / "golden" / "scenarios"
SCENARIOS = ["push-screwdriver", "push-book", "pull-skillet", "pull-umbrella", "pick-hammer", "pull-then-push"]


def python_path(on: bool = True):
    return kdls.python_path(on)


@contextlib.contextmanager
def before(on: bool = True):
    """The state before issue 16's fail-fast: no stagnation exit in the reach IK, no memo of the Solver's runs."""
    reach, memo = RobotModel.ik, kdls.Memo.dls
    if on:
        RobotModel.ik = lambda self, *a, **kw: reach(self, *a, **{**kw, "stall": False})
        kdls.Memo.dls = lambda self, *a, **kw: kdls.dls(*a, **kw)
    try:
        yield
    finally:
        RobotModel.ik, kdls.Memo.dls = reach, memo


def targets(robot: RobotModel, n: int, seed: int = 1):
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        if k % 2 == 0:
            T = robot.fk(robot.random_configuration(rng))
        else:
            T = np.eye(4)
            T[:3, :3] = pin.exp3(rng.normal(size=3))
            T[:3, 3] = robot.base[:3, 3] + rng.uniform([-0.2, -1.0, 0.2], [1.3, 1.0, 1.6])
        out.append((pin.SE3(T[:3, :3].copy(), T[:3, 3].copy()), T, robot.random_configuration(rng)))
    return out


def cpu(fn, repeat: int = 1) -> float:
    best = float("inf")
    for _ in range(repeat):
        t = time.process_time()
        fn()
        best = min(best, time.process_time() - t)
    return best


def per_solve(n: int) -> list[tuple[str, float, float, str]]:
    robot = RobotModel.fetch(torso=0.2)
    tg = targets(robot, n)
    data = robot.model.createData()
    fid = robot.ee_frame
    rows = []
    reach = dict(mode="pose", iters=100, stall=True, limits="angles", jacobian="frame")  # RobotModel.ik's rules
    loops = [("reach loop (pose, 100 it.)", reach)] + [
        (f"Solver loop ({m})", dict(mode=m, w_rot=3.0, iters=300, stall=True, limits="entries"))
        for m in ("pose", "axis", "zaxis")]
    for label, rules in loops:
        def run():
            for goal, _, q0 in tg:
                kdls.dls(robot.model, data, fid, q0, goal.translation, goal.rotation, **rules)
        iters = sum(kdls.dls(robot.model, data, fid, q0, goal.translation, goal.rotation, **rules).iterations
                    for goal, _, q0 in tg)
        t_native = cpu(run, 2)
        with python_path():
            t_python = cpu(run, 1)
        rows.append((label, t_python / n, t_native / n, f"{iters / n:.0f} iterations a solve"))

    def reach_calls():
        for _, T, _ in tg:
            robot.ik(T, starts=6)

    t_native = cpu(reach_calls, 2)
    with python_path():
        t_python = cpu(reach_calls, 1)
    rows.append(("RobotModel.ik (6 starts)", t_python / n, t_native / n, "the entry point, no collisions"))
    sv = ik.solver(robot, seed=0)

    def solver_calls():
        for goal, _, q0 in tg:
            sv.memo = kdls.Memo()  # every solve computed
            sv.solve(goal, q0, "axis")

    t_native = cpu(solver_calls, 2)
    with python_path():
        t_python = cpu(solver_calls, 1)
    rows.append(("Solver.solve (axis)", t_python / n, t_native / n, "the entry point"))
    return rows


def stagnation(n: int) -> str:
    robot = RobotModel.fetch(torso=0.2)
    tg = targets(robot, n, seed=2)
    changed, it_off, it_on, solved = 0, 0, 0, 0
    for _, T, _ in tg:
        with before():
            a = robot.ik(T, starts=6)
        b = robot.ik(T, starts=6)
        changed += a.success != b.success
        solved += a.success
        it_off, it_on = it_off + a.iterations, it_on + b.iterations
    return (f"reach-IK stagnation exit on {n} random targets ({solved} solvable): {changed} verdicts changed, "
            f"iterations {it_off} -> {it_on} ({it_off / max(it_on, 1):.2f}x fewer)")


def plan(name: str):
    from affpddl.bt.xml import to_xml
    from affpddl.frontend import load
    from affpddl.planner.expansion import Expander
    from affpddl.semattach.interface import backend_for

    problem = ROOT / "problems" / f"{name}.pddl"
    task = load(DOMAIN, problem)
    backend = backend_for(task.domain, task.problem, DOMAIN, problem, False)
    result = Expander(task.domain, task.problem, backend).solve()
    return result.found and to_xml(result.tree) == (GOLDEN / f"{name}.xml").read_text()


def warm_plans(names: list[str], repeat: int) -> list[tuple]:
    rows = []
    for name in names:
        plan(name)  # shape analyses cached
        out = {}
        for variant, py, old in (("before", True, True), ("compiled", False, True), ("after", False, False)):
            same = []
            with python_path(py), before(old):
                t = cpu(lambda: same.append(plan(name)), repeat)
            out[variant] = (t, all(same))
        rows.append((name, out))
    return rows


def screen_share(names: list[str]) -> str:
    """How much of the reach IK's time goes to calls that fail, and why they fail."""
    from affpddl.semattach.kinematics import robot as robot_mod

    stats = {"calls": 0, "fail": 0, "t": 0.0, "t_fail": 0.0, "collision": 0, "t_collision": 0.0}
    original = robot_mod.RobotModel.ik

    def ik(self, *a, **kw):
        t = time.process_time()
        r = original(self, *a, **kw)
        dt = time.process_time() - t
        stats["calls"] += 1
        stats["t"] += dt
        if not r.success:
            stats["fail"] += 1
            stats["t_fail"] += dt
            if r.reason == "in collision":
                stats["collision"] += 1
                stats["t_collision"] += dt
        return r

    robot_mod.RobotModel.ik = ik
    try:
        for name in names:
            plan(name)
    finally:
        robot_mod.RobotModel.ik = original
    unreached = stats["fail"] - stats["collision"]
    t_unreached = stats["t_fail"] - stats["t_collision"]
    return (f"reach IK in {len(names)} scenarios (one plan each): {stats['calls']} calls in {stats['t']:.3f} s; "
            f"{stats['collision']} failed in collision ({stats['t_collision']:.3f} s: the pose is reachable, no "
            f"reachability screen rejects them), {unreached} did not converge ({t_unreached:.3f} s, "
            f"{t_unreached / len(names) * 1e3:.1f} ms a plan: the most a screen could save)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer targets, three scenarios, one run of each")
    args = ap.parse_args()
    if kchain._ik is None:
        sys.exit("the compiled kinematics are not built: pip install -e . (or python setup.py build_ext --inplace)")
    n = 60 if args.quick else 300
    print(f"{'per solve (CPU)':32s} {'Python':>10s} {'compiled':>10s} {'ratio':>7s}  (target >= 10x)")
    for label, tp, tn, note in per_solve(n):
        print(f"{label:32s} {tp * 1e6:8.0f}µs {tn * 1e6:8.1f}µs {tp / tn:6.1f}x  {note}")
    print()
    print(stagnation(n))
    print()
    names = SCENARIOS[:3] if args.quick else SCENARIOS
    print(f"{'warm plan (CPU, s)':20s} {'before':>8s} {'compiled':>9s} {'after':>8s} {'before/after':>13s}  "
          f"trees golden (before, compiled, after)")
    for name, out in warm_plans(names, 1 if args.quick else 2):
        (tb, sb), (tc, sc), (ta, sa) = out["before"], out["compiled"], out["after"]
        print(f"{name:20s} {tb:8.3f} {tc:9.3f} {ta:8.3f} {tb / ta:12.2f}x  {sb}, {sc}, {sa}")
    print()
    print(screen_share(names))


if __name__ == "__main__":
    main()
