"""Parse + check speed on the IPC corpus: affpddl against the `pddl` package, in one run.

    python bench/parse.py [--repeat 5] [--ipc PATH]

affpddl: each domain is read, parsed and compiled once, and each problem read,
parsed and compiled against its compiled domain (what `load` does, without
parsing the domain again for every problem).  pddl: `parse_domain` once per
domain, `parse_problem` once per problem.  The files pddl rejects are counted
apart, and its time is given over all files and over only the files it accepts;
affpddl's time is given over the same two sets.  Each file is timed on its own;
a set's time is the sum over its files, and the median over the repetitions is
printed (one untimed warm-up round first: both build their lark parsers lazily).

`pddl` builds a new lark parser on every parse_domain/parse_problem call, so a
third row times its parser objects built once and reused ("pddl, parser
reused"): the cost of its parsing proper, for a comparison that does not count
that against it.

The corpus is $AFFPDDL_IPC or ../shared/benchmarks/ipc beside the checkout.
"""

from __future__ import annotations

import argparse
import gc
import os
import re
import statistics
import sys
import time
from pathlib import Path

from affpddl.diagnostics import Diagnostics, Source
from affpddl.grammar.parser import parse_source
from affpddl.model.compile import compile_domain, compile_problem


def ipc_dir() -> Path:
    env = os.environ.get("AFFPDDL_IPC")
    return Path(env) if env else Path(__file__).resolve().parents[2] / "shared" / "benchmarks" / "ipc"


def corpus(root: Path) -> list[tuple[Path, list[Path]]]:
    def natural(p: Path):
        return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", p.name)]

    out = []
    for folder in sorted(p for p in root.iterdir() if (p / "domain.pddl").is_file()):
        problems = sorted((p for p in folder.glob("*.pddl") if p.name != "domain.pddl"), key=natural)
        out.append((folder / "domain.pddl", problems))
    return out


# Each runner times every file and returns {path: seconds}, plus the set of rejected files.


def run_affpddl(tasks) -> tuple[dict[Path, float], set[Path]]:
    times: dict[Path, float] = {}
    rejected: set[Path] = set()
    clock = time.perf_counter
    for domain_path, problems in tasks:
        t0 = clock()
        diagnostics = Diagnostics()
        domain = compile_domain(parse_source(Source.read(domain_path), diagnostics), diagnostics)
        times[domain_path] = clock() - t0
        if diagnostics.has_errors:
            rejected.add(domain_path)
        for problem_path in problems:
            t0 = clock()
            diagnostics = Diagnostics()
            compile_problem(parse_source(Source.read(problem_path), diagnostics), domain, diagnostics)
            times[problem_path] = clock() - t0
            if diagnostics.has_errors:
                rejected.add(problem_path)
    return times, rejected


def _run_pddl(tasks, read_domain, read_problem) -> tuple[dict[Path, float], set[Path]]:
    times: dict[Path, float] = {}
    rejected: set[Path] = set()
    clock = time.perf_counter
    for domain_path, problems in tasks:
        for path, read in [(domain_path, read_domain)] + [(p, read_problem) for p in problems]:
            t0 = clock()
            try:
                read(path)
            except Exception:
                rejected.add(path)
            times[path] = clock() - t0
    return times, rejected


def run_pddl(tasks):
    from pddl import parse_domain, parse_problem

    return _run_pddl(tasks, parse_domain, parse_problem)


def run_pddl_reused(tasks):
    from pddl.parser.domain import DomainParser
    from pddl.parser.problem import ProblemParser

    domain_parser, problem_parser = DomainParser(), ProblemParser()
    return _run_pddl(
        tasks,
        lambda p: domain_parser(Path(p).read_text()),
        lambda p: problem_parser(Path(p).read_text()),
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5, help="timed repetitions (default 5); the median is reported")
    ap.add_argument("--ipc", type=Path, default=None, help="the corpus folder (default: $AFFPDDL_IPC or ../shared/benchmarks/ipc)")
    args = ap.parse_args()
    root = args.ipc or ipc_dir()
    if not root.is_dir():
        print(f"IPC corpus not found at {root} (set AFFPDDL_IPC or pass --ipc)", file=sys.stderr)
        return 2
    tasks = corpus(root)
    files = [d for d, _ in tasks] + [p for _, ps in tasks for p in ps]
    runners = {"affpddl": run_affpddl, "pddl": run_pddl, "pddl, parser reused": run_pddl_reused}

    for run in runners.values():  # warm-up: lark grammars, imports, file cache
        run(tasks)
    rounds: dict[str, list[dict[Path, float]]] = {name: [] for name in runners}
    rejected: dict[str, set[Path]] = {}
    for _ in range(args.repeat):
        for name, run in runners.items():  # interleaved, so a slow spell hits all alike
            gc.collect()
            times, bad = run(tasks)
            rounds[name].append(times)
            rejected[name] = bad

    accepted = [f for f in files if f not in rejected["pddl"]]

    def median_total(name: str, subset) -> float:
        return statistics.median(sum(r[f] for f in subset) for r in rounds[name])

    n_dom, n_prob = len(tasks), len(files) - len(tasks)
    print(f"IPC corpus {root}: {n_dom} domains, {n_prob} problems ({len(files)} files); median of {args.repeat} runs")
    print(f"pddl rejects {len(rejected['pddl'])} files: " + _describe(rejected["pddl"], root))
    if rejected["affpddl"]:
        print(f"affpddl rejects {len(rejected['affpddl'])} files: " + _describe(rejected["affpddl"], root))
    print()
    header = f"{'reader':<22}{'all files':>12}{'pddl-accepted':>16}{'per file':>12}"
    print(header)
    print("-" * len(header))
    for name in runners:
        all_s, acc_s = median_total(name, files), median_total(name, accepted)
        print(f"{name:<22}{all_s * 1e3:>10.1f}ms{acc_s * 1e3:>14.1f}ms{all_s / len(files) * 1e3:>10.2f}ms")
    print()
    ours_all, ours_acc = median_total("affpddl", files), median_total("affpddl", accepted)
    print(f"affpddl per-file mean: {ours_all / len(files) * 1e3:.2f} ms "
          f"(domains {median_total('affpddl', [d for d, _ in tasks]) / n_dom * 1e3:.2f} ms, "
          f"problems {median_total('affpddl', [p for _, ps in tasks for p in ps]) / n_prob * 1e3:.2f} ms)")
    print(f"affpddl is {median_total('pddl', files) / ours_all:.1f}x faster than pddl (all files)")
    print(f"affpddl is {median_total('pddl', accepted) / ours_acc:.1f}x faster than pddl (files pddl accepts)")
    print(f"affpddl is {median_total('pddl, parser reused', accepted) / ours_acc:.1f}x faster than pddl "
          f"with its parsers reused (files pddl accepts)")
    return 0


def _describe(paths, root: Path) -> str:
    by_domain: dict[str, list[str]] = {}
    for p in sorted(paths):
        by_domain.setdefault(p.parent.name, []).append(p.name)
    return "; ".join(
        f"{d}: {', '.join(names) if len(names) <= 2 else f'{len(names)} files'}" for d, names in by_domain.items()
    )


if __name__ == "__main__":
    sys.exit(main())
