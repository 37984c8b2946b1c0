"""Evaluation throughput: cells per minute of `affpddl evaluate` on N workers, local processes vs Ray.

    python bench/evaluate.py [--cells 6] [--jobs 2] [--grid bench/grids/tooluse.toml] [--no-ray]

Runs the grid's first `--cells` cells (every trial of each: the nominal start, its forced run if rejected,
its perturbed starts) into a fresh folder on the local engine, then again on a local Ray (`ray.init` with
`--jobs` CPUs) when Ray is installed, and prints cells per minute of each, Ray's relative to local (its
overhead as a ratio, measured in this one run), and the cost of the extra runs: the mean wall time of a
nominal trial, of a perturbed one and of a forced run (planning + simulation).  Wall-clock figures of one
machine: compare the ratio, not the numbers, across machines.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from affpddl.evaluate.runner import evaluate, read_trials  # noqa: E402


def run(grid: Path, cells: int, jobs: int, engine=None) -> tuple[float, list[dict]]:
    with tempfile.TemporaryDirectory(prefix="affpddl-bench-eval-") as folder:
        t0 = time.perf_counter()
        evaluate(grid, Path(folder) / "out", jobs=jobs, max_cells=cells, engine=engine)
        elapsed = time.perf_counter() - t0
        return elapsed, read_trials(Path(folder) / "out" / "trials.jsonl")


def costs(records: list[dict]) -> str:
    nominal = [r["times"]["total"] - r["times"].get("forced_plan", 0) - r["times"].get("forced_simulate", 0)
               for r in records if r["k"] == 0 and "total" in r["times"]]
    perturbed = [r["times"]["total"] for r in records if r["k"] > 0 and "total" in r["times"]]
    forced = [r["times"].get("forced_plan", 0) + r["times"].get("forced_simulate", 0)
              for r in records if r.get("forced") and r["forced"].get("tried")]

    def mean(xs):
        return f"{statistics.mean(xs):.1f} s (n={len(xs)})" if xs else "–"

    return f"per nominal trial {mean(nominal)}, per perturbed trial {mean(perturbed)}, per forced run {mean(forced)}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=Path, default=ROOT / "bench" / "grids" / "tooluse.toml")
    ap.add_argument("--cells", type=int, default=6)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--no-ray", action="store_true")
    args = ap.parse_args()
    local, records = run(args.grid, args.cells, args.jobs)
    print(f"local, {args.jobs} workers: {args.cells} cells in {local:.0f} s = {args.cells / local * 60:.2f} cells/min")
    print("  " + costs(records))
    if args.no_ray:
        return
    try:
        import ray
    except ImportError:
        print("ray: not installed (pip install 'affpddl[ray]'), not measured")
        return
    from affpddl.evaluate.engines import RayEngine

    ray.init(num_cpus=args.jobs, include_dashboard=False, log_to_driver=False)
    try:
        remote, records = run(args.grid, args.cells, args.jobs, engine=RayEngine(None, args.jobs))
    finally:
        ray.shutdown()
    print(f"ray local, {args.jobs} CPUs: {args.cells} cells in {remote:.0f} s = "
          f"{args.cells / remote * 60:.2f} cells/min "
          f"(Ray start-up included)")
    print("  " + costs(records))
    print(f"ray / local wall time: {remote / local:.2f}")


if __name__ == "__main__":
    main()
