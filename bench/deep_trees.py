"""What `affpddl plan` costs beyond the search for a long plan, per output format, measured in one run.

    python bench/deep_trees.py [--steps 500 2000]

The task is tests/test_deep_trees.py's line of cells (a plan of n moves, its tree 2n + 3 elements deep). For
each n: the search (load + plan_task), then `render_plan` for `--format bt` (writing the XML) and for
`--format plan` (the order the tree runs the actions in: affpddl.planner.chain), CPU time of this process,
the best of three; and, for comparison, the generic ticker (`tree.tick_order`, what `--format plan` used
before, about n^2/2 node visits) once. The ratios are the point: plan / bt should stay near 1.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_deep_trees import LINE_DOMAIN, line_problem  # noqa: E402

from affpddl.frontend import load  # noqa: E402
from affpddl.planner.output import render_plan  # noqa: E402
from affpddl.planner.plan import plan_task  # noqa: E402
from affpddl.planner.tree import build_tree, tick_order  # noqa: E402


def cpu(fn, repeat: int = 3) -> float:
    best = float("inf")
    for _ in range(repeat):
        start = time.process_time()
        fn()
        best = min(best, time.process_time() - start)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, nargs="+", default=[500, 2000])
    args = parser.parse_args()
    print(f"{'steps':>6} {'search s':>9} {'bt s':>7} {'plan s':>7} {'plan/bt':>8} {'ticked s':>9} {'ticked/bt':>10}")
    with tempfile.TemporaryDirectory() as folder:
        domain = Path(folder) / "line-domain.pddl"
        domain.write_text(LINE_DOMAIN)
        for steps in args.steps:
            problem = Path(folder) / f"line-{steps}.pddl"
            problem.write_text(line_problem(steps))
            start = time.process_time()
            task = load(domain, problem)
            result = plan_task(task.domain, task.problem)
            search = time.process_time() - start
            bt = cpu(lambda: render_plan(task.domain, task.problem, result, "bt"))
            plan = cpu(lambda: render_plan(task.domain, task.problem, result, "plan"))
            goal = frozenset(result.steps[-1].after)
            ticked = cpu(lambda: tick_order(build_tree(task.domain, result.task, result.steps, goal), result.task), 1)
            print(f"{steps:>6} {search:>9.2f} {bt:>7.3f} {plan:>7.3f} {plan / bt:>8.2f} {ticked:>9.2f} {ticked / bt:>10.1f}")


if __name__ == "__main__":
    main()
