"""The physics check's cost and effect, measured in one run (docs/physics-check.md).

    python bench/physcheck.py                                   the six thesis scenarios: CPU time with / without
    python bench/physcheck.py --cells OUT/problems/A.pddl ...   also these problems (an `affpddl evaluate` run's
                              [--domain OUT/domain.pddl]        cells): planned with and without, and with
                              [--simulate]                      --simulate each plan run in `affpddl simulate`

Cost: each scenario of problems/ (with domains/tooluse.pddl) is planned in this process through the Python API
(`affpddl.plan`: a fresh GeometricBackend each time, the analysis cache warm after the first), without and with the
check, alternately, ROUNDS times each; the rows give the fastest CPU time (time.process_time) of each, their
ratio, the rollouts run and their CPU seconds, and whether the plan and the tree (its numbers rounded as the golden
files are) stayed the same.  The total row's ratio is of the summed times.

Effect (--cells): for each problem, the plan without and with the check, the physics rejections the search met
(`motion_failures` of the motion "physics"), and with --simulate the outcome of `affpddl simulate` of each (a
child process, re-planning as the command does): does the check reject the stroke that fails in simulation, and is
the next candidate then good?
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

ROUNDS = 2
SCENARIOS = ("push-screwdriver", "push-book", "pull-skillet", "pull-umbrella", "pick-hammer", "pull-then-push")


def _plan(domain: Path, problem: Path, physics_check: bool):
    """(CPU seconds, steps or the reason there is none, rounded XML or None, backend) of one plan."""
    import affpddl
    from test_scenarios import rounded

    seen = []
    t0 = time.process_time()
    try:
        plan = affpddl.plan(affpddl.load(domain, problem), physics_check=physics_check, on_backend=seen.append)
        out = ([str(s) for s in plan.steps], rounded(plan.xml()))
    except affpddl.api.NoPlan as exc:
        out = (f"no plan: {exc.reason[:120]}", None)
    return time.process_time() - t0, out[0], out[1], seen[0].builtin


def cost(domain: Path) -> None:
    print(f"{'scenario':<18} {'off s':>7} {'on s':>7} {'ratio':>6} {'rollouts':>8} {'phys s':>7}  same plan / tree")
    total_off = total_on = 0.0
    for name in SCENARIOS:
        problem = ROOT / "problems" / f"{name}.pddl"
        off, on = [], []
        for _ in range(ROUNDS):
            off.append(_plan(domain, problem, False))
            on.append(_plan(domain, problem, True))
        t_off, t_on = min(r[0] for r in off), min(r[0] for r in on)
        total_off, total_on = total_off + t_off, total_on + t_on
        physics = on[-1][3].physics
        print(f"{name:<18} {t_off:7.2f} {t_on:7.2f} {t_on / t_off:6.2f} {physics.rollouts:8d} {physics.seconds:7.2f}"
              f"  {'yes' if on[-1][1] == off[-1][1] else 'NO'} / {'yes' if on[-1][2] == off[-1][2] else 'no'}")
    print(f"{'total':<18} {total_off:7.2f} {total_on:7.2f} {total_on / total_off:6.2f}")


def _simulate(domain: Path, problem: Path, physics_check: bool) -> str:
    """The last line `affpddl simulate` prints (success, or failure: why), and its exit code."""
    args = [sys.executable, "-m", "affpddl", "simulate", str(domain), str(problem)]
    proc = subprocess.run(args + (["--physics-check"] if physics_check else []), capture_output=True, text=True,
                          cwd=ROOT)
    lines = [l for l in proc.stdout.splitlines() if l.strip()]
    return f"{lines[-1] if lines else proc.stderr.strip()[-160:]} (exit {proc.returncode})"


def effect(domain: Path, cells: list[Path], simulate: bool) -> None:
    for problem in cells:
        print(f"\n{problem.name}")
        for on in (False, True):
            seconds, steps, _, backend = _plan(domain, problem, on)
            label = "with the check" if on else "without"
            print(f"  {label:<15} {seconds:6.1f} s CPU  {steps if isinstance(steps, str) else ' '.join(steps)}")
            if on:
                for f in backend.motion_failures:
                    if f["motion"] == "physics":
                        print(f"    rejected: physics: {f['detail']} ({f['of']})")
                print(f"    rollouts {backend.physics.rollouts}, {backend.physics.seconds:.1f} s CPU")
            if simulate:
                print(f"    simulate: {_simulate(domain, problem, on)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--domain", type=Path, default=ROOT / "domains" / "tooluse.pddl")
    ap.add_argument("--cells", type=Path, nargs="*", default=[], help="problems to plan (and simulate) both ways")
    ap.add_argument("--simulate", action="store_true", help="run affpddl simulate on each cell, both ways")
    ap.add_argument("--no-cost", action="store_true", help="skip the six scenarios' timing")
    args = ap.parse_args()
    if not args.no_cost:
        cost(ROOT / "domains" / "tooluse.pddl")
    if args.cells:
        effect(args.domain, args.cells, args.simulate)


if __name__ == "__main__":
    main()
