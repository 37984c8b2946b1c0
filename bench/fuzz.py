"""The front end under a grammar-aware mutation fuzzer: counts of outcomes, and the time.

    python bench/fuzz.py [--cases 10000] [--seed 0] [--jobs 2] [--cli-every 5] [--keep DIR] [--ipc PATH]
                         [--only project|ipc]

Each case mutates one file of a real (domain, problem) pair (the project's own domains and
problems, and the IPC corpus read in place) and reads it with `affpddl.frontend.load`; every
`--cli-every`-th case also runs `affpddl check` through click's CliRunner.  A case passes when the
files load, or are rejected with every diagnostic at a FILE:LINE:COL inside the files and the
command exits 2 with positioned headlines.  The mutations and the checks are in tests/fuzzing.py
(shared with tests/test_fuzz.py); every failure is printed with the mutations that made it, and
`--keep DIR` writes its files there.  Exit status 1 when any case failed.
"""

from __future__ import annotations

import argparse
import collections
import multiprocessing
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import fuzzing  # noqa: E402


def _pairs(only: str | None) -> list[fuzzing.Pair]:
    pairs = []
    if only in (None, "project"):
        pairs += fuzzing.project_pairs()
    if only in (None, "ipc"):
        pairs += fuzzing.ipc_pairs()
    return pairs


def _work(job):
    only, seed, indices, cli_every, keep = job
    pairs = _pairs(only)
    out = []
    for o in fuzzing.run_cases(pairs, seed, indices, cli_every=cli_every, keep=keep):
        out.append((o.case.index, o.status, o.detail, o.seconds, o.cli, [k for k, _ in o.case.mutations],
                    o.report() if not o.ok else ""))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=10000, help="how many cases (numbered from 0)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--cli-every", type=int, default=5, help="run `affpddl check` on every N-th case (0: never)")
    ap.add_argument("--keep", type=Path, help="write the files of failing cases here")
    ap.add_argument("--ipc", type=Path, help="the IPC corpus (default: $AFFPDDL_IPC or ../shared/benchmarks/ipc)")
    ap.add_argument("--only", choices=("project", "ipc"), help="fuzz only the project's files or only the corpus")
    ap.add_argument("--case", type=int, action="append", help="run only this case (repeatable), to reproduce a failure")
    args = ap.parse_args()
    if args.ipc is not None:
        os.environ["AFFPDDL_IPC"] = str(args.ipc)
    pairs = _pairs(args.only)
    if not pairs:
        print("no inputs found", file=sys.stderr)
        return 2
    n_ipc = len(fuzzing.ipc_pairs()) if args.only != "project" else 0
    print(f"{len(pairs)} inputs ({len(pairs) - n_ipc} of the project, {n_ipc} of the IPC corpus"
          f"{'' if n_ipc or args.only == 'project' else ': not found at ' + str(fuzzing.ipc_dir())}); "
          f"{args.cases} cases, seed {args.seed}, {args.jobs} jobs")
    if args.keep:
        args.keep.mkdir(parents=True, exist_ok=True)
    chunk = 100
    jobs = [(args.only, args.seed, range(i, min(i + chunk, args.cases)), args.cli_every, args.keep)
            for i in range(0, args.cases, chunk)]
    if args.case:
        jobs = [(args.only, args.seed, sorted(args.case), args.cli_every, args.keep)]
    start = time.perf_counter()
    results = []
    if args.jobs > 1:
        with multiprocessing.get_context("spawn").Pool(args.jobs) as pool:
            for part in pool.imap_unordered(_work, jobs):
                results.extend(part)
    else:
        for job in jobs:
            results.extend(_work(job))
    wall = time.perf_counter() - start
    results.sort()

    status = collections.Counter(r[1] for r in results)
    by_kind: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
    for _, st, _, _, _, kinds, _ in results:
        for k in set(kinds):
            by_kind[k][st] += 1
    messages = collections.Counter(_shape(r[2]) for r in results if r[1] == "rejected")
    times = sorted(r[3] for r in results)
    slowest = max(results, key=lambda r: r[3])
    failures = [r for r in results if r[1] == "failed"]

    print(f"\n{'outcome':<10} {'cases':>7}")
    for st in ("loaded", "rejected", "failed"):
        print(f"{st:<10} {status[st]:>7}")
    print(f"{'total':<10} {len(results):>7}   (affpddl check run on {sum(1 for r in results if r[4])})")
    print(f"\n{'mutation':<16} {'cases':>6} {'loaded':>7} {'rejected':>9} {'failed':>7}")
    for k in sorted(by_kind):
        c = by_kind[k]
        print(f"{k:<16} {sum(c.values()):>6} {c['loaded']:>7} {c['rejected']:>9} {c['failed']:>7}")
    print("\nmost frequent first errors of rejected cases:")
    for message, n in messages.most_common(12):
        print(f"  {n:>6}  {message}")
    print(f"\ntime: {wall:.1f} s wall for {len(results)} cases ({len(results) / wall:.0f} cases/s with {args.jobs} jobs); "
          f"per case median {1000 * times[len(times) // 2]:.1f} ms, 99th percentile "
          f"{1000 * times[int(0.99 * (len(times) - 1))]:.1f} ms, slowest {1000 * slowest[3]:.0f} ms (case {slowest[0]})")
    if failures:
        print(f"\n{len(failures)} FAILED:")
        for r in failures:
            print(r[6])
        return 1
    print("\nno failures")
    return 0


def _shape(message: str) -> str:
    """A message with its names and numbers blanked, to count kinds of errors."""
    import re

    message = re.sub(r"'[^']*'", "'…'", message)
    message = re.sub(r"\d+(:\d+)?", "N", message)
    return message[:100]


if __name__ == "__main__":
    sys.exit(main())
