"""Determinism (issue 6): 20 runs of each scenario give byte-identical answers.

Every problem under problems/ written for domains/tooluse.pddl is planned 20 times by `affpddl plan`: in 4
fresh Python processes with different PYTHONHASHSEED values (set and dict orders of strings differ between
them), 5 times in each, in-process through the click command (each run loads the files again and builds a
fresh backend by `backend_for`: a new world, robot model and geometric backend).  The first run of a process
is cold (nothing cached in the process); the other 4 run with the process's content-keyed caches warm, which
is how a long-lived caller plans.  All 20 answers must be the same bytes: the exit code, the tree (standard
output) and standard error.  A scenario that plans must write a BT.CPP tree with an empty standard error;
one that does not must exit 1 with the same "no plan exists" reason each time (a crash, even a repeatable
one, fails the test).

The 4 processes run one after another (side by side, on two cores, they starved the suite's timing
tests).  A run costs seconds of real geometry (a cold one ~4-7 s of CPU, a warm one ~1-4 s), so a scenario
costs about 40-100 s.
"""

from __future__ import annotations

import difflib
import json
import os
import re
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from affpddl import exitcodes

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = ROOT / "domains" / "tooluse.pddl"
SCENARIOS = sorted(p.stem for p in (ROOT / "problems").glob("*.pddl")
                   if re.search(r"\(:domain\s+tool-use\s*\)", p.read_text(encoding="utf-8"), re.IGNORECASE))
HASH_SEEDS = ("0", "1", "31337", "4000000000")
RUNS_EACH = 5
RUNS = len(HASH_SEEDS) * RUNS_EACH

# Plans the problem RUNS_EACH times through the `plan` command and writes every answer (and its CPU time).
PLANNER = textwrap.dedent('''
    import json, resource, sys, time
    from click.testing import CliRunner
    from affpddl.cli import main
    domain, problem, runs, out = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
    answers = []
    for _ in range(runs):
        start = time.process_time()
        result = CliRunner().invoke(main, ["plan", domain, problem])
        answers.append({"code": result.exit_code, "stdout": result.stdout, "stderr": result.stderr,
                        "cpu": time.process_time() - start})
    usage = resource.getrusage(resource.RUSAGE_SELF)
    json.dump({"answers": answers, "cpu": usage.ru_utime + usage.ru_stime}, open(out, "w"))
''')


def test_every_tool_use_scenario_is_covered():
    assert len(SCENARIOS) >= 6 and {"push-screwdriver", "pull-skillet", "pull-umbrella"} <= set(SCENARIOS)
    assert RUNS == 20


def _diff(a: str, b: str) -> str:
    return "\n".join(list(difflib.unified_diff(a.splitlines(), b.splitlines(), "run 1", "this run", lineterm=""))[:40])


@pytest.mark.parametrize("name", SCENARIOS)
def test_twenty_runs_give_byte_identical_answers(name, tmp_path):
    script = tmp_path / "plan_n_times.py"
    script.write_text(PLANNER, encoding="utf-8")
    problem = ROOT / "problems" / f"{name}.pddl"
    start = time.monotonic()
    runs, cpu = [], 0.0
    for seed in HASH_SEEDS:  # one after another: side by side they would crowd the suite's timing tests
        out = tmp_path / f"answers-{seed}.json"
        env = dict(os.environ, PYTHONHASHSEED=seed)
        proc = subprocess.run([sys.executable, str(script), str(DOMAIN), str(problem), str(RUNS_EACH), str(out)],
                              cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
        assert proc.returncode == 0 and out.is_file(), \
            f"PYTHONHASHSEED={seed}: the planner died:\n{proc.stderr[-3000:]}"
        report = json.loads(out.read_text(encoding="utf-8"))
        cpu += report["cpu"]
        runs += [(seed, k + 1, answer) for k, answer in enumerate(report["answers"])]
    wall = time.monotonic() - start
    print(f"{name}: {len(runs)} runs, {cpu:.1f} s CPU, {wall:.1f} s wall; per run (s): "
          + " ".join(f"{a['cpu']:.1f}" for _, _, a in runs))
    assert len(runs) == RUNS

    _, _, first = runs[0]
    if first["code"] == exitcodes.OK:
        assert first["stdout"].startswith('<?xml version="1.0" encoding="UTF-8"?>\n<root BTCPP_format="4"')
        assert first["stderr"] == ""
    else:
        assert first["code"] == exitcodes.NO_PLAN, first["stderr"]
        assert first["stdout"] == "" and first["stderr"].startswith("affpddl: no plan exists: ")
    for seed, k, answer in runs[1:]:
        where = f"PYTHONHASHSEED={seed}, run {k} of its process"
        assert answer["code"] == first["code"], f"{where}: exit {answer['code']}, not {first['code']}"
        assert answer["stdout"] == first["stdout"], f"{where}: another tree\n{_diff(first['stdout'], answer['stdout'])}"
        assert answer["stderr"] == first["stderr"], f"{where}: another message\n{_diff(first['stderr'], answer['stderr'])}"
