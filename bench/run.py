"""Issue 6's speed targets, measured in one run: one table of target, measured, met, and the cause where missed.

    python bench/run.py [--quick]

Rows (all times wall-clock in this one run, on whatever else the machine is doing; the ratios are the point):

- e2e warm, per thesis scenario in problems/ (those of domains/tooluse.pddl): `affpddl plan DOMAIN PROBLEM -o FILE`
  run in this process through the click command itself, twice; the second run is timed (a fresh
  GeometricBackend, as every command builds, but the shape-analysis caches of the first run warm).  Target 0.2 s.
  Whether it found a plan is shown with the time.
- e2e subprocess: the same command as a child process (interpreter start-up and imports included); target
  1.5 s.  The same child gives the scenario's peak resident memory (its own ru_maxrss, from os.wait4).
- e2e subprocess cold / warm cache: the same child with the analysis cache (affpddl.cache) in a fresh folder of
  this run: cold is the first command (every shape analysed, the grammar's tables built), warm a second one
  that reads them back.  Targets 3 s cold, 1.5 s warm.  (Every child of this script has AFFPDDL_CACHE_DIR
  pointed into the run's temporary folder; the plain subprocess rows run with --no-cache.)
- import time: a fresh interpreter importing what `affpddl check`, a classical `plan` and a semantic `plan`
  import (the CLI, the parser, the classical planner; the geometric backend), in CPU seconds of the child.
- simulate: each scenario's `affpddl simulate --gif` in a child, warm cache: the child's CPU time (its own and
  its children's: the GIF renderer) over the simulated duration of the run, whole command and the execution
  alone (`--simulate` runs only these rows and the import rows).  Target <= 2x.
- planner overhead: in the warm run, time in Expander.solve outside the geometric queries (GeometricBackend.evaluate
  and .sample, timed) over the time inside them; target <= 2x.
- scaling: bench/scenes.py's push-screwdriver scene with 200 extra candidate tools against 5 (warm runs, as
  above, the faster of two for each); target <= 10x.  (--quick: 40 against 5, the target is for 200.)
- memory: each scenario's child (above) and `affpddl plan` on the largest problem file of the IPC corpus
  ($AFFPDDL_IPC or ../shared/benchmarks/ipc, read in place).
- evaluator overhead: the geometric evaluators over the library calls they make (bench/geometry.py's
  `evaluator_rows`: the memo cleared before each call, the recorded calls replayed as the raw side); <= 1.5x.
- before/after (`--before CHECKOUT`, e.g. an older commit's tree from `git worktree add`): the scenarios' warm
  plan and whole command, and the classical whole command, by that code and by this checkout's, alternately in
  this one run; ratios of CPU seconds (`--only-before`: only these rows).
- classical planning, parsing: bench/classical.py is run with --quick when its --help offers it; bench/parse.py
  likewise (otherwise a pointer to it).

Where a time target is missed, the cause column names where the time went, from timers put on a few functions
for the run (inclusive times, calls in brackets): shape analysis, the Augment prototype, tool judging and grasps,
IK, sweeps, the robot's collision model being built.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

DOMAIN = ROOT / "domains" / "tooluse.pddl"
# s, passed to `affpddl plan --timeout` (a search that runs long ends as exit 3, the run goes on): scenarios, the
# scaling scenes (their first, cold run analyses every tool)
PLAN_TIMEOUT = {"full": 30, "quick": 10}
SCALING_TIMEOUT = 180

TARGET_WARM = 0.2
TARGET_CHILD = 1.5
TARGET_OVERHEAD = 2.0
TARGET_SCALING = 10.0
TARGET_EVALUATOR = 1.5


# ------------------------------------------------------------------------------------------------ timers
# (label, module, owner attribute path, kind): inclusive wall time and calls of each while the timers are on
TIMED = [
    ("load", "affpddl.cli", "load", "function"),
    ("render", "affpddl.cli", "_render_api", "function"),
    ("backend", "affpddl.semattach.backend", "GeometricBackend.__init__", "function"),
    ("world", "affpddl.semattach.world", "World.from_scene", "classmethod"),
    ("robot model", "affpddl.semattach.kinematics", "RobotModel.__init__", "function"),
    ("add_obstacle", "affpddl.semattach.kinematics", "RobotModel.add_obstacle", "function"),
    ("solve", "affpddl.planner.expansion", "Expander.solve", "function"),
    ("evaluate", "affpddl.semattach.backend", "GeometricBackend.evaluate", "function"),
    ("sample", "affpddl.semattach.backend", "GeometricBackend.sample", "function"),
    ("tool_in_hand", "affpddl.semattach.tooluse", "ToolUse.tool_in_hand", "function"),
    ("_proto_key", "affpddl.semattach.tooluse", "ToolUse._proto_key", "function"),
    ("prototype_targets", "affpddl.semattach.tooluse", "ToolUse.prototype_targets", "function"),
    ("augment.prototype", "affpddl.semattach.prototype", "prototype", "function"),
    ("augment.judge", "affpddl.semattach.judge", "judge", "function"),
    ("augment.grasp_poses", "affpddl.semattach.grasps", "grasp_poses", "function"),
    ("describe_tool", "affpddl.semattach.shapes.predicates", "describe_tool", "function"),
    ("RobotModel.ik", "affpddl.semattach.kinematics", "RobotModel.ik", "function"),
    ("World.sweep_free", "affpddl.semattach.world", "World.sweep_free", "function"),
]
# the ones a cause names (not the containers: load/backend/solve/evaluate/tool_in_hand hold the others)
HOT = ("world", "robot model", "add_obstacle", "_proto_key", "prototype_targets", "augment.prototype", "augment.judge",
       "augment.grasp_poses", "describe_tool", "RobotModel.ik", "World.sweep_free", "render", "load")


class Timers:
    def __init__(self) -> None:
        self.t: dict[str, float] = defaultdict(float)
        self.n: dict[str, int] = defaultdict(int)
        self.last_plan: list | None = None
        self.missing: list[str] = []
        self._patched: list = []

    def _wrap(self, label: str, fn):
        depth = [0]
        timers = self

        def timed(*args, **kwargs):
            if depth[0]:
                return fn(*args, **kwargs)
            depth[0] += 1
            t0 = time.perf_counter()
            try:
                out = fn(*args, **kwargs)
            finally:
                timers.t[label] += time.perf_counter() - t0
                timers.n[label] += 1
                depth[0] -= 1
            if label == "solve":
                timers.last_plan = [(name, args) for name, args in out.plan] if out.found else None
            return out
        timed.__wrapped__ = fn
        return timed

    def __enter__(self) -> Timers:
        for label, module, path, kind in TIMED:
            owner = importlib.import_module(module)
            *outer, attr = path.split(".")
            try:
                for name in outer:
                    owner = getattr(owner, name)
                getattr(owner, attr)
            except AttributeError:  # renamed since: that label reads 0, and the run says so
                self.missing.append(f"{module}.{path}")
                continue
            original = owner.__dict__[attr] if isinstance(owner, type) else getattr(owner, attr)
            if kind == "classmethod":
                new = classmethod(self._wrap(label, original.__func__))
            else:
                new = self._wrap(label, original)
            setattr(owner, attr, new)
            self._patched.append((owner, attr, original))
        return self

    def __exit__(self, *exc) -> None:
        for owner, attr, original in reversed(self._patched):
            setattr(owner, attr, original)
        self._patched.clear()

    def snapshot(self) -> tuple[dict, dict]:
        return dict(self.t), dict(self.n)

    def since(self, snap) -> tuple[dict, dict]:
        t0, n0 = snap
        return ({k: v - t0.get(k, 0.0) for k, v in self.t.items()}, {k: v - n0.get(k, 0) for k, v in self.n.items()})


def hot_spots(times: tuple[dict, dict], k: int = 3, base: tuple[dict, dict] | None = None, exclude=()) -> str:
    """The k biggest of HOT (or of their growth over `base`), as 'name 1.23 s (n)'."""
    t, n = times
    if base is None:
        items = sorted(((t.get(h, 0.0), h) for h in HOT if h not in exclude), reverse=True)
        return ", ".join(f"{h} {v:.2f} s ({n.get(h, 0)})" for v, h in items[:k] if v >= 0.005)
    bt, bn = base
    items = sorted(((t.get(h, 0.0) - bt.get(h, 0.0), h) for h in HOT), reverse=True)
    return ", ".join(f"{h} {bt.get(h, 0.0):.2f} -> {t.get(h, 0.0):.2f} s ({bn.get(h, 0)} -> {n.get(h, 0)})"
                     for v, h in items[:k] if v >= 0.005)


# ------------------------------------------------------------------------------------------------ runs
def plan_in_process(problem: Path, timers: Timers, out_dir: Path, timeout: float) -> dict:
    """`affpddl plan DOMAIN PROBLEM -o FILE` through the click command, in this process."""
    from affpddl.cli import main

    out = out_dir / (problem.stem + ".xml")
    err = io.StringIO()
    snap = timers.snapshot()
    timers.last_plan = None
    t0 = time.perf_counter()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main.main(["plan", str(DOMAIN), str(problem), "-o", str(out), "--timeout", str(timeout)],
                         prog_name="affpddl", standalone_mode=False)
    wall = time.perf_counter() - t0
    return {"wall": wall, "code": code or 0, "times": timers.since(snap), "plan": timers.last_plan,
            "err": err.getvalue().strip()}


def affpddl_command() -> list[str]:
    exe = Path(sys.executable).with_name("affpddl")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "affpddl"]


# A child's own peak memory: ru_maxrss of a process started from this one counts this process's resident set
# (the kernel carries the pre-exec memory's high-water mark over exec, and fork or vfork alike share it), so the
# command is started by a small launcher process and its ru_maxrss read there, from os.wait4.
LAUNCHER = r"""
import json, os, subprocess, sys, time
report, cmd = sys.argv[1], sys.argv[2:]
t0 = time.perf_counter()
p = subprocess.Popen(cmd)
_, status, usage = os.wait4(p.pid, 0)
wall = time.perf_counter() - t0
p.returncode = os.waitstatus_to_exitcode(status)
with open(report, "w") as f:
    json.dump({"wall": wall, "code": p.returncode, "rss_kb": usage.ru_maxrss,
               "cpu": usage.ru_utime + usage.ru_stime}, f)
"""


def child(cmd: list[str], timeout: float, env: dict | None = None, cwd: Path = ROOT) -> dict:
    """Run a command in a child: its wall time, exit code, peak resident memory (MiB), CPU seconds (its own and
    its children's), stdout and stderr.  `env`: variables set for it (over this process's); `cwd` its folder
    (`python -c` and `-m` put it first on sys.path, before PYTHONPATH)."""
    import json
    import signal

    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err, \
            tempfile.NamedTemporaryFile(suffix=".json") as report:
        p = subprocess.Popen([sys.executable, "-c", LAUNCHER, report.name] + cmd, stdout=out, stderr=err, cwd=cwd,
                             start_new_session=True, env={**os.environ, **(env or {})})
        try:
            p.wait(timeout)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)  # the launcher's own session: it and the command
            p.wait()
        err.seek(0)
        out.seek(0)
        try:
            data = json.loads(Path(report.name).read_text())
        except ValueError:
            data = {"wall": float(timeout), "code": -9, "rss_kb": 0, "cpu": float("nan")}
        return {"wall": data["wall"], "code": data["code"], "rss": data["rss_kb"] / 1024.0, "cpu": data["cpu"],
                "err": err.read().decode(errors="replace").strip(), "out": out.read().decode(errors="replace")}


def scenarios() -> list[Path]:
    return sorted(p for p in (ROOT / "problems").glob("*.pddl") if "(:domain tool-use)" in p.read_text())


def ipc_dir() -> Path:
    env = os.environ.get("AFFPDDL_IPC")
    return Path(env) if env else ROOT.parent / "shared" / "benchmarks" / "ipc"


def largest_ipc_task() -> tuple[Path, Path] | None:
    root = ipc_dir()
    if not root.is_dir():
        return None
    problems = [p for p in root.rglob("*.pddl")
                if not p.name.startswith("domain") and (p.parent / "domain.pddl").is_file()]
    if not problems:
        return None
    biggest = max(problems, key=lambda p: (p.stat().st_size, str(p)))
    return biggest.parent / "domain.pddl", biggest


def _ms(seconds: float) -> str:
    ms = seconds * 1e3
    return f"{ms:.0f}" if ms >= 100 else f"{ms:.3g}"


def plan_text(plan: list | None) -> str:
    if plan is None:
        return "no plan"
    return "plan: " + ", ".join(f"{name} {args[1] if name == 'augment' else args[0]}" for name, args in plan)


def outcome(run: dict, limit: float) -> str:
    if run["code"] == 0:
        return plan_text(run["plan"])
    if run["code"] == 3:
        return f"time limit ({limit:g} s) reached"
    return f"no plan (exit {run['code']})"


def no_plan_reason(err: str) -> str:
    m = re.search(r"no plan (?:exists|yet): (.*)", err)
    text = m.group(1) if m else err.splitlines()[-1] if err else ""
    return text[:150] + ("..." if len(text) > 150 else "")


PLAN_MODULES = ("affpddl.cli", "affpddl.planner.expansion", "affpddl.semattach.interface",
                "affpddl.semattach.backend", "affpddl.semattach.prototype", "affpddl.semattach.judge",
                "affpddl.semattach.grasps", "affpddl.semattach.shapes.predicates",
                "affpddl.bt.xml")


def instrumented_child(problem: str, limit: float, report: str) -> None:
    """`--child`: in a fresh process, the imports `affpddl plan` makes, then the command with the timers on; the
    breakdown to `report` (JSON).  Where the whole command's time goes, for the subprocess rows' cause."""
    import json

    t0 = time.perf_counter()
    for name in PLAN_MODULES:
        importlib.import_module(name)
    imports = time.perf_counter() - t0
    with Timers() as timers, tempfile.TemporaryDirectory() as tmp:
        r = plan_in_process(Path(problem), timers, Path(tmp), limit)
    Path(report).write_text(json.dumps({"imports": imports, "wall": r["wall"], "code": r["code"],
                                        "times": r["times"][0], "calls": r["times"][1]}))


def child_breakdown(problem: Path, limit: float, bare: float) -> str:
    """The cause of a slow child: start-up, imports, and the command's own parts, measured in a fresh process."""
    import json

    with tempfile.NamedTemporaryFile(suffix=".json") as report:
        run = child([sys.executable, str(Path(__file__).resolve()), "--child", str(problem), str(limit), report.name],
                    limit + 60)
        try:
            d = json.loads(Path(report.name).read_text())
        except ValueError:
            return f"(the instrumented child failed: exit {run['code']})"
    t, n = d["times"], d["calls"]
    return (f"python start-up {bare:.2f} s, imports {d['imports']:.2f} s, then load {t.get('load', 0):.2f} s, backend "
            f"{t.get('backend', 0):.2f} s (world {t.get('world', 0):.2f}, robot model {t.get('robot model', 0):.2f}), "
            f"solve {t.get('solve', 0):.2f} s (shape analysis, cold: describe_tool {t.get('describe_tool', 0):.2f} s "
            f"({n.get('describe_tool', 0)}); hot: {hot_spots((t, n), exclude=('describe_tool',))})")


def cache_rows(problem: Path, limit: float, work: Path, row, imports: float, warm: float) -> None:
    """The whole command with the analysis cache cold (a fresh folder) and then warm (the same folder again)."""
    folder = work / f"cache-{problem.stem}"
    cmd = affpddl_command() + ["plan", str(DOMAIN), str(problem), "-o", str(work / "child.xml"),
                               "--timeout", str(limit)]
    env = os.environ.get("AFFPDDL_CACHE_DIR")
    os.environ["AFFPDDL_CACHE_DIR"] = str(folder)
    try:
        cold = child(cmd, limit + 60)
        kid = child(cmd, limit + 60)
    finally:
        os.environ["AFFPDDL_CACHE_DIR"] = env if env is not None else str(work / "cache")
    entries = len(list(folder.glob("*-*")))
    row(f"e2e subprocess, cold cache: {problem.stem}", "<= 3 s", f"{cold['wall']:.2f} s ({cold['cpu']:.2f} s CPU), "
        f"exit {cold['code']}", cold["wall"] <= 3.0, "" if cold["wall"] <= 3.0 else "every tool's shape analysed")
    row(f"e2e subprocess, warm cache: {problem.stem}", f"<= {TARGET_CHILD:g} s",
        f"{kid['wall']:.2f} s ({kid['cpu']:.2f} s CPU), exit {kid['code']} ({entries} entries read)",
        kid["wall"] <= TARGET_CHILD,
        "" if kid["wall"] <= TARGET_CHILD else f"interpreter + imports {imports:.2f} s, then planning with the "
        f"shapes known ({warm:.2f} s warm in this process)")


IMPORTS = {
    "check": "import affpddl.cli, affpddl.frontend; affpddl.frontend.load  # parser, compile",
    "classical plan": "import affpddl.cli, affpddl.planner.plan, affpddl.planner.output",
    "semantic plan": "import " + ", ".join(PLAN_MODULES),
}


def import_rows(row) -> None:
    """CPU seconds of a fresh interpreter importing each command's modules (the median of three)."""
    base = sorted(child([sys.executable, "-c", "pass"], 60)["cpu"] for _ in range(3))[1]
    row("import time: python alone", "report", f"{base:.3f} s CPU", None)
    for name, code in IMPORTS.items():
        cpu = sorted(child([sys.executable, "-c", code], 120)["cpu"] for _ in range(3))[1]
        row(f"import time: {name}", "report", f"{cpu:.3f} s CPU ({cpu - base:.3f} s beyond python)", None)
    for name, args in (("check", ["check", str(DOMAIN), str(ROOT / "problems" / "push-screwdriver.pddl")]),
                       ("classical plan", ["plan", str(ROOT / "domains" / "blocks.pddl"),
                                           str(ROOT / "problems" / "sussman.pddl")])):
        cpu = sorted(child(affpddl_command() + args, 120)["cpu"] for _ in range(3))[1]
        row(f"whole command: {name}", "report", f"{cpu:.3f} s CPU (the grammar's tables from the cache)", None)


SIM_PROBE = r"""
import json, resource, sys, time
import affpddl.sim.world as W
import affpddl.sim.execute as E
from affpddl.cli import main
seen = {}
enter = W.SimWorld.__exit__
def leave(self, *a):
    seen["simulated"] = self.time
    return enter(self, *a)
W.SimWorld.__exit__ = leave
execute = E.Executor.execute
def timed(self, *a, **k):
    c = time.process_time()
    try:
        return execute(self, *a, **k)
    finally:
        seen["execute"] = time.process_time() - c
E.Executor.execute = timed
try:
    main(sys.argv[2:])
except SystemExit as exc:
    seen["code"] = exc.code
kids = resource.getrusage(resource.RUSAGE_CHILDREN)
seen["children"] = kids.ru_utime + kids.ru_stime
json.dump(seen, open(sys.argv[1], "w"))
"""


def simulate_rows(row, work: Path) -> None:
    """`affpddl simulate --gif` per scenario, warm cache: CPU over the simulated duration."""
    import json

    for problem in scenarios():
        print(f"simulate {problem.name} ...", file=sys.stderr, flush=True)
        cmd = affpddl_command() + ["plan", str(DOMAIN), str(problem), "-o", str(work / "warm.xml")]
        child(cmd, 300)  # the cache filled
        report = work / "sim.json"
        kid = child([sys.executable, "-c", SIM_PROBE, str(report), "simulate", str(DOMAIN), str(problem), "--gif",
                     str(work / "run.gif")], 600)
        try:
            d = json.loads(report.read_text())
        except (OSError, ValueError):
            row(f"simulate: {problem.stem}", "<= 2x", f"no report (exit {kid['code']})", False)
            continue
        sim = d.get("simulated") or float("nan")
        ratio = kid["cpu"] / sim
        row(f"simulate: {problem.stem}", "<= 2x", f"{ratio:.2f}x ({kid['cpu']:.1f} s CPU / {sim:.1f} s simulated; "
            f"execution {d.get('execute', float('nan')):.1f} s in the main process, {d['children']:.1f} s in the "
            f"GIF renderer; {kid['wall']:.1f} s wall; exit {d.get('code')})", ratio <= 2.0)


# ------------------------------------------------------------------------------------------------ before / after
WARM_PROBE = r"""
import contextlib, io, json, sys, time
from affpddl.cli import main
report, args = sys.argv[1], sys.argv[2:]
def once():
    t, c = time.perf_counter(), time.process_time()
    with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main.main(args, prog_name="affpddl", standalone_mode=False)
        except SystemExit as exc:
            code = exc.code
    return {"wall": time.perf_counter() - t, "cpu": time.process_time() - c, "code": code or 0}
first = once()
json.dump({"first": first, "warm": once()}, open(report, "w"))
"""


def before_after_rows(row, before: Path, work: Path, limit: float) -> None:
    """The same commands on the same files run by the code at `before` and by this checkout, alternately in
    children of this one run (PYTHONPATH picks the code), the less disturbed of two runs each; ratios of CPU
    seconds (a loaded machine stretches wall time, and the ratio is the point):

    - warm plan: the plan's second run in one process (a fresh backend, the process's memos warm), as the
      e2e warm rows;
    - whole command: `python -m affpddl plan` in a fresh process, its analysis cache filled by a first run (a
      before with the opt-in --cache-dir instead: with no cache, what it did by default, and with that folder
      filled);
    - the classical whole command (blocks, the Sussman anomaly)."""
    import json

    trees = (("before", before), ("after", ROOT))

    def env(tree: Path) -> dict:
        return {"PYTHONPATH": str(tree), "AFFPDDL_CACHE_DIR": str(work / f"ba-cache-{tree.name}")}

    for name, tree in trees:  # each child must run the code it is meant to (not a checkout on its path first)
        ran = child([sys.executable, "-c", "import affpddl; print(affpddl.__file__)"], 60, env(tree), work)["out"]
        if not Path(ran.strip()).resolve().is_relative_to(tree):
            raise SystemExit(f"bench: the {name} children import affpddl from {ran.strip()}, not from {tree}")

    def warm(tree: Path, problem: Path) -> dict:
        report = work / "ba-warm.json"
        report.unlink(missing_ok=True)
        args = ["plan", str(DOMAIN), str(problem), "-o", str(work / "ba.xml"), "--timeout", str(limit)]
        kid = child([sys.executable, "-c", WARM_PROBE, str(report)] + args, 2 * limit + 60, env(tree), work)
        try:
            return json.loads(report.read_text())["warm"]
        except (OSError, ValueError, KeyError):
            return {"wall": float("nan"), "cpu": float("nan"), "code": kid["code"]}

    def whole(tree: Path, args: list[str]) -> dict:
        return child([sys.executable, "-m", "affpddl"] + args, limit + 60, env(tree), work)

    def best(runs: list[dict]) -> dict:
        return min(runs, key=lambda r: (r["cpu"] != r["cpu"], r["cpu"]))

    def ratio_text(b: dict, a: dict) -> str:
        r = b["cpu"] / a["cpu"] if a["cpu"] > 0 else float("nan")
        return (f"{r:.2f}x faster ({b['cpu']:.2f} -> {a['cpu']:.2f} s CPU; wall {b['wall']:.2f} -> {a['wall']:.2f} s; "
                f"exit {b['code']} -> {a['code']})")

    # a before with the opt-in --cache-dir (before the default analysis cache) is also run with it filled
    opt_in = "--cache-dir" in child([sys.executable, "-m", "affpddl", "plan", "--help"], 60, env(before), work)["out"]
    for problem in scenarios():
        print(f"before/after: {problem.name} ...", file=sys.stderr, flush=True)
        out = {name: [] for name, _ in trees}
        for _ in range(2):
            for name, tree in trees:
                out[name].append(warm(tree, problem))
        row(f"before/after, warm plan: {problem.stem}", "report", ratio_text(best(out["before"]), best(out["after"])),
            None)
        args = ["plan", str(DOMAIN), str(problem), "-o", str(work / "ba.xml"), "--timeout", str(limit)]
        cached_before = args + ["--cache-dir", str(work / "ba-cache-dir")]
        whole(ROOT, args)  # the analysis cache filled (after)
        whole(before, cached_before if opt_in else args)  # its cache filled (before)
        runs = {"bare": [], "cached": [], "after": []}
        for _ in range(2):
            runs["bare"].append(whole(before, args))
            if opt_in:
                runs["cached"].append(whole(before, cached_before))
            runs["after"].append(whole(ROOT, args))
        row(f"before/after, whole command: {problem.stem}", "report",
            ratio_text(best(runs["bare"]), best(runs["after"])) + ("; before with its --cache-dir filled: "
            + ratio_text(best(runs["cached"]), best(runs["after"])).split(" (")[0] if opt_in else ""), None)
    args = ["plan", str(ROOT / "domains" / "blocks.pddl"), str(ROOT / "problems" / "sussman.pddl"),
            "-o", str(work / "ba-blocks.xml")]
    runs = {name: [whole(tree, args) for _ in range(3)] for name, tree in trees}
    row("before/after, whole command: classical plan (blocks, sussman)", "not slower",
        ratio_text(best(runs["before"]), best(runs["after"])),
        best(runs["after"])["cpu"] <= 1.1 * best(runs["before"])["cpu"])


# ------------------------------------------------------------------------------------------------ main
def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true",
                    help="scaling 40 vs 5 tools, bare-hand evaluator rows only, no classical run, the subprocess "
                         "rows' cause estimated from this process (about 2 minutes)")
    ap.add_argument("--simulate", action="store_true", help="only the import-time and simulate rows")
    ap.add_argument("--before", type=Path, metavar="CHECKOUT",
                    help="also run the scenarios' commands with the code of another checkout (an older commit's "
                         "tree) beside this one's, alternately in this run, and give the ratios")
    ap.add_argument("--only-before", action="store_true", help="with --before: only the before/after rows")
    ap.add_argument("--child", nargs=3, metavar=("PROBLEM", "LIMIT", "REPORT"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        instrumented_child(args.child[0], float(args.child[1]), args.child[2])
        return
    start = time.perf_counter()
    table: list[tuple[str, str, str, str, str]] = []  # measure, target, measured, met, cause
    notes: list[str] = []
    work = Path(tempfile.mkdtemp(prefix="affpddl-bench-"))
    os.environ["AFFPDDL_CACHE_DIR"] = str(work / "cache")  # this run's own analysis cache, never the user's

    def row(measure, target, measured, met: bool | None, cause: str = "") -> None:
        verdict = "-" if met is None else ("yes" if met else "no")
        table.append((measure, target, measured, verdict, cause))
        print(f"  {measure}: {measured}" + (f"  [{verdict}]" if met is not None else ""), file=sys.stderr, flush=True)

    limit = PLAN_TIMEOUT["quick" if args.quick else "full"]
    try:
        if args.before is not None:
            before_after_rows(row, args.before.resolve(), work, limit)
            if args.only_before:
                shutil.rmtree(work, ignore_errors=True)
                print_table(table, notes, args.quick, start)
                return
        # start-up: what a child pays before planning anything
        print("start-up and imports ...", file=sys.stderr, flush=True)
        import_rows(row)
        if args.simulate:
            simulate_rows(row, work)
            shutil.rmtree(work, ignore_errors=True)
            print_table(table, notes, args.quick, start)
            return
        imports = child([sys.executable, "-c", "import " + ", ".join(PLAN_MODULES)], 120)
        bare = child([sys.executable, "-c", "pass"], 60)

        # evaluator overhead first, before any timers are on (bench/geometry.py's rows)
        print("evaluator overhead ...", file=sys.stderr, flush=True)
        import geometry
        for name, wrapped, raw in geometry.evaluator_rows(repeat_heavy=not args.quick):
            r, tw, tr = geometry.ratio(wrapped, raw, 3 if args.quick else 5)
            row(f"evaluator overhead: {name}", f"<= {TARGET_EVALUATOR:g}x",
                f"{r:.2f}x ({_ms(tw)} / {_ms(tr)} ms)", r <= TARGET_EVALUATOR,
                "" if r <= TARGET_EVALUATOR else "the evaluator's own Python (state reads, memo keys, frames) beside "
                f"library calls this short: {geometry.EVALUATOR_CALLS.get(name, '?')}")

        with Timers() as timers:
            if timers.missing:
                notes.append("not timed (no such function in this code): " + ", ".join(timers.missing))
            # end to end, per scenario
            for problem in scenarios():
                print(f"{problem.name} ...", file=sys.stderr, flush=True)
                cold = plan_in_process(problem, timers, work, limit)
                warm = plan_in_process(problem, timers, work, limit)
                found = warm["code"] == 0
                what = outcome(warm, limit)
                t, n = warm["times"]
                cause = ""
                if warm["wall"] > TARGET_WARM:
                    geometric = t.get("evaluate", 0) + t.get("sample", 0)
                    cause = (f"load {t.get('load', 0):.2f} s, backend {t.get('backend', 0):.2f} s, solve "
                             f"{t.get('solve', 0):.2f} s of which geometric {geometric:.2f} s; "
                             f"hot: {hot_spots(warm['times'])}")
                row(f"e2e warm: {problem.stem}", f"<= {TARGET_WARM:g} s", f"{warm['wall']:.2f} s, {what}",
                    warm["wall"] <= TARGET_WARM, cause)
                if warm["code"] == 1:
                    notes.append(f"{problem.stem}: no plan: {no_plan_reason(warm['err'])}")
                inside = t.get("evaluate", 0.0) + t.get("sample", 0.0)
                outside = t.get("solve", 0.0) - inside
                ratio = outside / inside if inside > 0 else float("inf")
                row(f"planner overhead: {problem.stem}", f"<= {TARGET_OVERHEAD:g}x",
                    f"{ratio:.3f}x ({outside * 1e3:.0f} ms outside / {inside * 1e3:.0f} ms in "
                    f"{n.get('evaluate', 0)} queries, {n.get('sample', 0)} samples)", ratio <= TARGET_OVERHEAD,
                    "" if ratio <= TARGET_OVERHEAD else "tree copies and ticking between queries")
                kid = child(affpddl_command() + ["plan", str(DOMAIN), str(problem), "-o", str(work / "child.xml"),
                                                "--timeout", str(limit), "--no-cache"], limit + 60)
                cause = ""
                if kid["wall"] > TARGET_CHILD and not args.quick:
                    cause = child_breakdown(problem, limit, bare["wall"])
                elif kid["wall"] > TARGET_CHILD:
                    cause = (f"interpreter + imports {imports['wall']:.2f} s (python alone {bare['wall']:.2f} s), "
                             f"then planning: {cold['wall']:.2f} s in this process's first run, {warm['wall']:.2f} s "
                             f"warm (run without --quick for a fresh process's breakdown)")
                row(f"e2e subprocess: {problem.stem}", f"<= {TARGET_CHILD:g} s",
                    f"{kid['wall']:.2f} s, exit {kid['code']}", kid["wall"] <= TARGET_CHILD, cause)
                row(f"peak memory: {problem.stem}", "report", f"{kid['rss']:.0f} MiB "
                    f"(imports alone {imports['rss']:.0f} MiB)", None)
                cache_rows(problem, limit, work, row, imports["wall"], warm["wall"])

            # scaling
            n_big = 40 if args.quick else 200
            print(f"scaling: 5 and {n_big} extra tools ...", file=sys.stderr, flush=True)
            from scenes import clutter
            runs = {}
            for n_tools in (5, n_big):
                path = clutter(n_tools, work / "scenes")
                plan_in_process(path, timers, work, SCALING_TIMEOUT)  # cold: this scene's tools analysed
                warm = [plan_in_process(path, timers, work, SCALING_TIMEOUT) for _ in range(2)]
                runs[n_tools] = min(warm, key=lambda r: r["wall"])  # the less disturbed of two warm runs
            small, big = runs[5], runs[n_big]
            ratio = big["wall"] / small["wall"]
            met = ratio <= TARGET_SCALING
            cause = "" if met else f"growth: {hot_spots(big['times'], 4, base=small['times'])}"
            found = " / ".join(outcome(r, SCALING_TIMEOUT) for r in (small, big))
            row(f"scaling: {n_big} vs 5 candidate tools (warm)",
                f"<= {TARGET_SCALING:g}x" + (" (200)" if args.quick else ""),
                f"{ratio:.1f}x ({big['wall']:.2f} / {small['wall']:.2f} s; {found})", met if not args.quick else None,
                cause)

        # the largest competition task
        task = largest_ipc_task()
        if task is None:
            row("peak memory: largest IPC task", "report", f"no corpus at {ipc_dir()}", None)
        else:
            dom, prob = task
            print(f"IPC {prob.parent.name}/{prob.name} ...", file=sys.stderr, flush=True)
            kid = child(affpddl_command() + ["plan", str(dom), str(prob), "--format", "plan",
                                            "-o", str(work / "ipc.plan"), "--timeout", str(SCALING_TIMEOUT)],
                        SCALING_TIMEOUT + 60)
            row(f"peak memory: largest IPC task ({prob.parent.name}/{prob.name}, {prob.stat().st_size} B)", "report",
                f"{kid['rss']:.0f} MiB, {kid['wall']:.2f} s, exit {kid['code']}", None)

        # classical planning, parsing: only through their quick modes
        for script, quick_args in (("classical.py", ["--quick", "--timeout", "10"]), ("parse.py", ["--quick"])):
            helptext = child([sys.executable, str(ROOT / "bench" / script), "--help"], timeout=60)["out"]
            if "--quick" not in helptext or (args.quick and script == "classical.py"):
                why = "--quick run skipped" if "--quick" in helptext else "it has no quick mode"
                row(f"{script[:-3]}: see bench/{script}", "-", f"not run here ({why}): python bench/{script}", None)
                continue
            print(f"bench/{script} {' '.join(quick_args)} ...", file=sys.stderr, flush=True)
            kid = child([sys.executable, str(ROOT / "bench" / script)] + quick_args, timeout=900)
            lines = kid["out"].splitlines()
            total = next((ln for ln in reversed(lines) if ln.startswith("total")), "")
            header = next((ln for ln in lines if ln.startswith("domain")), "")
            skipped = [ln.split(":")[0] for ln in lines if "skipped" in ln]
            cells = ", ".join(f"{h} {v}" for h, v in zip(re.split(r"\s{2,}", header.strip())[1:],
                                                         re.split(r"\s{2,}", total.strip())[1:]))
            row(f"{script[:-3]} (bench/{script} {' '.join(quick_args)})", "report",
                f"{cells or 'no total line (exit ' + str(kid['code']) + ')'}; in {kid['wall']:.0f} s"
                + (f"; {', '.join(skipped)}" if skipped else ""), None)
    finally:
        shutil.rmtree(work, ignore_errors=True)

    print_table(table, notes, args.quick, start)


def print_table(table, notes, quick: bool, start: float) -> None:
    wm = max(len(r[0]) for r in table)
    wt = max(len(r[1]) for r in table)
    print(f"{'measure':{wm}s}  {'target':{wt}s}  met  measured  (cause where missed)")
    for measure, target, measured, met, cause in table:
        print(f"{measure:{wm}s}  {target:{wt}s}  {met:3s}  {measured}")
        if cause:
            print(f"{'':{wm + wt + 9}s}cause: {cause}")
    for note in notes:
        print(note)
    print(f"({'quick, ' if quick else ''}{time.perf_counter() - start:.0f} s in all)")


if __name__ == "__main__":
    main()
