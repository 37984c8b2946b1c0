"""Classical planning coverage on the IPC corpus: affpddl against pyperplan and Fast Downward.

    python bench/classical.py [--timeout 30] [--memory 4096] [--jobs 1] [--planners affpddl,pyperplan,fd]
                              [--domains gripper,blocks] [--quick] [--ipc PATH] [--json results.json]

Every (domain, problem) pair of the corpus is given to each planner in its own
process, with a wall-clock limit (`--timeout`, seconds) and an address-space
limit (`--memory`, MiB, set with setrlimit in the child; 0 for none):

- affpddl:   `python -m affpddl plan D P --format plan -o PLAN --timeout T`
- pyperplan: greedy best-first search with hFF (its API, in a child process, so
             that it writes its plan where it is told and not beside the problem)
- fd:        Fast Downward `--alias lama-first`: the driver shipped in the
             `up-fast-downward` package, else $FAST_DOWNWARD, else
             `fast-downward.py` on PATH; skipped (and said so) when none is found.

Every plan produced is checked with `affpddl.validate` against the original
domain and problem: a run counts as solved only if its plan is valid; an
invalid plan is a reported failure.  A non-zero exit, a missing plan, a
timeout or a memory-out is unsolved, with the reason shown.

The table gives, per domain, the solved count of each planner, the coverage
ratios affpddl/pyperplan and affpddl/FD, and the median wall time of each
planner over the tasks that every planner run solved.  Each run's time is the
child's wall time, Python start-up included.

The corpus is $AFFPDDL_IPC or ../shared/benchmarks/ipc beside the checkout.
The planners are not dependencies of affpddl: `pip install pyperplan up-fast-downward`.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import re
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from affpddl.diagnostics import DiagnosticError  # noqa: E402
from affpddl.frontend import load  # noqa: E402
from affpddl.validate import read_plan, validate  # noqa: E402

PLANNERS = ("affpddl", "pyperplan", "fd")
LABELS = {"affpddl": "affpddl", "pyperplan": "pyperplan", "fd": "FD"}

PYPERPLAN = """
import sys
from pyperplan.heuristics.relaxation import hFFHeuristic
from pyperplan.planner import SEARCHES, search_plan, write_solution
domain, problem, out = sys.argv[1:4]
solution = search_plan(domain, problem, SEARCHES["gbf"], hFFHeuristic)
if solution is None:
    print("pyperplan: no solution found", file=sys.stderr)
    sys.exit(1)
write_solution(solution, out)
"""


def ipc_dir() -> Path:
    env = os.environ.get("AFFPDDL_IPC")
    return Path(env) if env else ROOT.parent / "shared" / "benchmarks" / "ipc"


def corpus(root: Path) -> list[tuple[str, Path, list[Path]]]:
    def natural(p: Path):
        return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", p.name)]

    out = []
    for folder in sorted(p for p in root.iterdir() if (p / "domain.pddl").is_file()):
        problems = sorted((p for p in folder.glob("*.pddl") if p.name != "domain.pddl"), key=natural)
        out.append((folder.name, folder / "domain.pddl", problems))
    return out


# ---------------------------------------------------------------- planners --


def find_fast_downward() -> tuple[list[str] | None, str]:
    """The command that runs FD's driver, and where it was found (or why not)."""
    env = os.environ.get("FAST_DOWNWARD")
    if env:
        path = Path(env)
        if path.is_file():
            return ([sys.executable, str(path)] if path.suffix == ".py" else [str(path)]), f"$FAST_DOWNWARD={env}"
        return None, f"$FAST_DOWNWARD={env} is not a file"
    spec = importlib.util.find_spec("up_fast_downward")  # found without importing (that needs unified_planning)
    if spec is not None and spec.submodule_search_locations:
        driver = Path(list(spec.submodule_search_locations)[0]) / "downward" / "fast-downward.py"
        if driver.is_file():
            return [sys.executable, str(driver)], f"up-fast-downward ({driver})"
    for name in ("fast-downward.py", "fast-downward"):
        found = shutil.which(name)
        if found:
            return [found], found
    return None, "no up-fast-downward package, no $FAST_DOWNWARD, no fast-downward.py on PATH"


def commands(available: dict[str, list[str]], planner: str, domain: Path, problem: Path, plan: Path, timeout: float):
    if planner == "affpddl":
        return [sys.executable, "-m", "affpddl", "plan", str(domain), str(problem), "--format", "plan",
                "-o", str(plan), "--timeout", f"{timeout:g}"]
    if planner == "pyperplan":
        return [sys.executable, "-c", PYPERPLAN, str(domain), str(problem), str(plan)]
    return [*available["fd"], "--alias", "lama-first", "--plan-file", str(plan), str(domain), str(problem)]


# --------------------------------------------------------------------- runs --


@dataclass
class Run:
    domain: str
    problem: str
    planner: str
    status: str  # solved, invalid, timeout, memout, unsolved, error
    time: float  # wall seconds
    cost: float | None = None
    length: int | None = None
    reason: str = ""


# Sets the address-space limit, then becomes the planner: a launcher rather than a preexec_fn,
# which is not safe in a program with threads (--jobs).
LAUNCHER = (
    "import os, resource, sys; limit = int(sys.argv[1]) * 1024 * 1024; "
    "limit > 0 and resource.setrlimit(resource.RLIMIT_AS, (limit, limit)); os.execv(sys.argv[2], sys.argv[2:])"
)


def limited(cmd: list[str], memory_mib: int) -> list[str]:
    executable = cmd[0] if os.path.isabs(cmd[0]) else (shutil.which(cmd[0]) or cmd[0])
    return [sys.executable, "-c", LAUNCHER, str(memory_mib), executable, *cmd[1:]]


def _last_line(text: str) -> str:
    lines = [l.strip() for l in text.splitlines() if l.strip()]
    return lines[-1][:200] if lines else ""


def run_one(planner: str, name: str, domain: Path, problem: Path, args, available, tasks) -> Run:
    with tempfile.TemporaryDirectory(prefix=f"bench-{planner}-") as tmp:
        plan_path = Path(tmp) / "plan"
        cmd = commands(available, planner, domain, problem, plan_path, args.timeout)
        t0 = time.perf_counter()
        try:
            proc = subprocess.Popen(
                limited(cmd, args.memory), cwd=tmp, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                start_new_session=True, env={**os.environ, "PYTHONPATH": str(ROOT)},
            )
        except OSError as exc:
            return Run(name, problem.name, planner, "error", 0.0, reason=f"cannot start: {exc}")
        try:
            out, err = proc.communicate(timeout=args.timeout)
            timed_out = False
        except subprocess.TimeoutExpired:
            timed_out = True
            _kill(proc)
            out, err = proc.communicate()
        elapsed = time.perf_counter() - t0
        code = proc.returncode
        plans = sorted(Path(tmp).glob("plan*"), key=lambda p: (len(p.name), p.name))  # plan, or plan.1 plan.2 ...
        plan_text = plans[-1].read_text(errors="replace") if plans else None
        everything = (out or "") + "\n" + (err or "")

    if timed_out and plan_text is None:
        return Run(name, problem.name, planner, "timeout", elapsed, reason=f"over {args.timeout:g} s")
    if plan_text is None:
        if "MemoryError" in everything or (planner == "fd" and code == 22) or code == -signal.SIGKILL:
            return Run(name, problem.name, planner, "memout", elapsed, reason=f"exit {code}: {_last_line(err or out)}")
        why = _last_line(err) or _last_line(out) or "no output"
        crashed = "Traceback (most recent call last)" in everything or code not in (0, 1, 3, 12, 23)
        status = "error" if crashed else "unsolved"
        return Run(name, problem.name, planner, status, elapsed, reason=f"exit {code}, no plan: {why}")
    try:
        steps = read_plan(plan_text)
    except ValueError as exc:
        return Run(name, problem.name, planner, "invalid", elapsed, reason=f"unreadable plan: {exc}")
    task = tasks(domain, problem)
    if isinstance(task, str):
        return Run(name, problem.name, planner, "error", elapsed, reason=f"cannot validate: {task}")
    result = validate(task.domain, task.problem, steps)
    if not result.ok:
        return Run(name, problem.name, planner, "invalid", elapsed, len(steps), len(steps), reason=result.message)
    return Run(name, problem.name, planner, "solved", elapsed, result.cost, len(steps))


def _kill(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)  # the child leads its own session: FD's translate and search die too
    except ProcessLookupError:
        pass


class Tasks:
    """Loaded (domain, problem) models for validation, each read once."""

    def __init__(self) -> None:
        self._cache: dict[tuple[Path, Path], object] = {}
        self._lock = threading.Lock()

    def __call__(self, domain: Path, problem: Path):
        key = (domain, problem)
        with self._lock:
            if key not in self._cache:
                try:
                    self._cache[key] = load(domain, problem)
                except DiagnosticError as exc:
                    self._cache[key] = exc.diagnostics[0].headline() if exc.diagnostics else str(exc)
            return self._cache[key]


# ------------------------------------------------------------------ report --


def _ratio(a: int, b: int) -> str:
    return f"{a / b:.2f}" if b else "-"


def report(runs: list[Run], planners: list[str], domains: list[str], counts: dict[str, int]) -> None:
    by = {(r.domain, r.problem, r.planner): r for r in runs}
    head = f"{'domain':<24}{'tasks':>6}" + "".join(f"{LABELS[p]:>10}" for p in planners)
    ratios = [(a, b) for a, b in (("affpddl", "pyperplan"), ("affpddl", "fd")) if a in planners and b in planners]
    head += "".join(f"{'aff/' + LABELS[b][:3]:>9}" for _, b in ratios)
    head += f"{'common':>8}" + "".join(f"{'med ' + LABELS[p][:5]:>11}" for p in planners)
    print()
    print(head)
    print("-" * len(head))
    totals = {p: 0 for p in planners}
    all_common: dict[str, list[float]] = {p: [] for p in planners}
    for d in domains:
        problems = sorted({r.problem for r in runs if r.domain == d})
        def ok(q: str, p: str) -> bool:
            run = by.get((d, q, p))
            return run is not None and run.status == "solved"

        solved = {p: sum(1 for q in problems if ok(q, p)) for p in planners}
        common = [q for q in problems if all(ok(q, p) for p in planners)]
        line = f"{d:<24}{counts[d]:>6}" + "".join(f"{solved[p]:>10}" for p in planners)
        line += "".join(f"{_ratio(solved[a], solved[b]):>9}" for a, b in ratios)
        line += f"{len(common):>8}"
        for p in planners:
            times = [by[(d, q, p)].time for q in common]
            all_common[p].extend(times)
            line += f"{statistics.median(times):>10.2f}s" if times else f"{'-':>11}"
        print(line)
        for p in planners:
            totals[p] += solved[p]
    print("-" * len(head))
    n = sum(counts[d] for d in domains)
    line = f"{'total':<24}{n:>6}" + "".join(f"{totals[p]:>10}" for p in planners)
    line += "".join(f"{_ratio(totals[a], totals[b]):>9}" for a, b in ratios)
    line += f"{len(all_common[planners[0]]) if planners else 0:>8}"
    line += "".join(
        f"{statistics.median(all_common[p]):>10.2f}s" if all_common[p] else f"{'-':>11}" for p in planners
    )
    print(line)

    failures = [r for r in runs if r.status == "invalid"]
    if failures:
        print(f"\nINVALID PLANS ({len(failures)}):")
        for r in failures:
            print(f"  {LABELS[r.planner]:<10}{r.domain}/{r.problem}: {r.reason}")
    for p in planners:
        kinds: dict[str, int] = {}
        for r in runs:
            if r.planner == p and r.status != "solved":
                kinds[r.status] = kinds.get(r.status, 0) + 1
        if kinds:
            print(f"{LABELS[p]} unsolved: " + ", ".join(f"{k} {v}" for k, v in sorted(kinds.items())))
        reasons: dict[str, int] = {}
        for r in runs:
            if r.planner == p and r.status in ("error", "unsolved", "memout"):
                reasons[r.reason] = reasons.get(r.reason, 0) + 1
        for why, k in sorted(reasons.items(), key=lambda kv: -kv[1])[:5]:
            print(f"    {k} x {why}")


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--timeout", type=float, default=30.0, help="wall-clock seconds per task and planner (default 30)")
    ap.add_argument("--memory", type=int, default=4096,
                    help="address-space limit per run in MiB (default 4096; 0: none)")
    ap.add_argument("--jobs", type=int, default=1, help="runs at the same time (default 1; the machine has 2 cores)")
    ap.add_argument("--planners", default=",".join(PLANNERS),
                    help="comma-separated, of affpddl,pyperplan,fd (default all)")
    ap.add_argument("--domains", default="", help="comma-separated corpus domains (default all)")
    ap.add_argument("--quick", action="store_true", help="only the first 3 problems of each domain")
    ap.add_argument("--ipc", type=Path, default=None,
                    help="the corpus folder (default $AFFPDDL_IPC or ../shared/benchmarks/ipc)")
    ap.add_argument("--json", type=Path, default=None, help="also write every run to this JSON file")
    args = ap.parse_args()

    root = args.ipc or ipc_dir()
    if not root.is_dir():
        print(f"IPC corpus not found at {root} (set AFFPDDL_IPC or pass --ipc)", file=sys.stderr)
        return 2
    items = corpus(root)
    if args.domains:
        wanted = [d.strip() for d in args.domains.split(",") if d.strip()]
        unknown = [d for d in wanted if d not in {name for name, _, _ in items}]
        if unknown:
            print(f"unknown domain(s): {', '.join(unknown)}; the corpus has {', '.join(n for n, _, _ in items)}",
                  file=sys.stderr)
            return 2
        items = [it for it in items if it[0] in wanted]
    if args.quick:
        items = [(n, d, ps[:3]) for n, d, ps in items]

    planners = [p.strip().lower() for p in args.planners.split(",") if p.strip()]
    bad = [p for p in planners if p not in PLANNERS]
    if bad:
        print(f"unknown planner(s): {', '.join(bad)} (choose from {', '.join(PLANNERS)})", file=sys.stderr)
        return 2
    available: dict[str, list[str]] = {}
    if "pyperplan" in planners and importlib.util.find_spec("pyperplan") is None:
        print("pyperplan skipped: not installed (pip install pyperplan)")
        planners.remove("pyperplan")
    if "fd" in planners:
        cmd, where = find_fast_downward()
        if cmd is None:
            print(f"FD skipped: {where}")
            planners.remove("fd")
        else:
            available["fd"] = cmd
            print(f"FD: {where}")
    if not planners:
        print("no planner to run", file=sys.stderr)
        return 2

    jobs = [(p, n, d, q) for n, d, ps in items for q in ps for p in planners]
    print(f"{len(jobs)} runs: {len(items)} domains, {sum(len(ps) for _, _, ps in items)} tasks, "
          f"planners {', '.join(LABELS[p] for p in planners)}; timeout {args.timeout:g} s, "
          f"memory {args.memory} MiB, {args.jobs} job(s)", flush=True)
    tasks = Tasks()
    runs: list[Run] = []
    lock = threading.Lock()

    def work(job):
        planner, name, domain, problem = job
        r = run_one(planner, name, domain, problem, args, available, tasks)
        with lock:
            runs.append(r)
            extra = f" cost {r.cost:g}" if r.status == "solved" else f" ({r.reason})"
            print(f"[{len(runs)}/{len(jobs)}] {LABELS[planner]:<10}{name}/{problem.name}: {r.status} "
                  f"{r.time:.2f}s{extra}", flush=True)
        return r

    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        list(pool.map(work, jobs))

    report(runs, planners, [n for n, _, _ in items], {n: len(ps) for n, _, ps in items})
    if args.json:
        args.json.write_text(json.dumps([asdict(r) for r in runs], indent=1), encoding="utf-8")
    return 1 if any(r.status == "invalid" for r in runs) else 0


if __name__ == "__main__":
    sys.exit(main())
