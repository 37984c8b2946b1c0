"""`--timeout` is honoured in every phase of planning, and `--max-expansions` in the search.

Each timed test writes a task that is small to read but long to plan in one phase: grounding (an
action whose parameters no static atom constrains: trucks x locations^2 instances), the mutex
computation (h^2 on a long line of cells: its pairs spread one cell per round), the regression
search (pigeonhole: n + 1 pigeons, n holes; unsolvable, and only exhaustion shows it).  `affpddl plan
--timeout 1` must exit 3 naming the phase it interrupted, after 1 s and at most 1.5 s (1 s and 50 %);
and the test shows, by measuring a smaller version or the phase itself, that the work would have gone
on far longer.

The limit is wall-clock time, and a loaded 2-core machine (six test processes and other engineers'
jobs) stretches every phase's wall-clock time: a deadline meant for the mutexes would fall in the
grounding.  So the phase tests run with the deadline's clock made this process's CPU time (the
`cpu_clock` fixture: `time.monotonic` is `time.process_time` for the test), which the load does not
stretch: the phases take the same CPU time on a busy machine as on an idle one, and the bounds are
CPU time.  One test keeps the wall clock: the command ends with exit 3 not before 1 s of wall-clock
time, having used at most 1.5 s of CPU time (whatever it runs after the deadline is its own CPU
time, however long it waited for a core).

The semantic planner (Algorithm 2, affpddl/planner/expansion.py) checks its deadline before every
predicate it evaluates, not only once per expansion: an expansion may evaluate dozens of geometric
predicates.  With predicates of 50 ms (slept, so counted, not timed), a 0.3 s limit ends it after at
most 0.3 / 0.05 + 1 = 7 predicates however slow the machine; checked once per expansion it went on
to 17.
"""

from __future__ import annotations

import re
import sys
import time
from pathlib import Path
from typing import NamedTuple

import pytest
from click.testing import CliRunner
from test_deep_trees import LINE_DOMAIN

from affpddl import exitcodes
from affpddl.cli import main
from affpddl.frontend import load
from affpddl.planner import heuristics
from affpddl.planner.expansion import Expander
from affpddl.planner.ground import ground
from affpddl.planner.limits import Deadline, SearchLimit
from affpddl.planner.plan import plan_task
from affpddl.semattach.interface import FunctionBackend

import affpddl.planner.output  # noqa: F401  (imported by `plan`; imported here so that no import is timed)

LIMIT = 1.0
ALLOWED = 1.5  # s of CPU time: 1 s + 50 %


# ------------------------------------------------------------------------------------- tasks --

def drive_task(trucks: int, locations: int) -> tuple[str, str]:
    """Trucks that drive between any two locations: trucks x locations^2 ground actions."""
    domain = """(define (domain drive)
  (:requirements :strips :typing)
  (:types truck location)
  (:predicates (at ?t - truck ?l - location) (visited ?l - location))
  (:action drive
    :parameters (?t - truck ?from ?to - location)
    :precondition (at ?t ?from)
    :effect (and (at ?t ?to) (visited ?to) (not (at ?t ?from)))))
"""
    ts = " ".join(f"t{i}" for i in range(trucks))
    ls = " ".join(f"l{i}" for i in range(locations))
    init = " ".join(f"(at t{i} l0)" for i in range(trucks))
    goal = " ".join(f"(visited l{i})" for i in range(locations))
    problem = (f"(define (problem drive-{trucks}-{locations}) (:domain drive)\n"
               f"  (:objects {ts} - truck {ls} - location)\n  (:init {init})\n  (:goal (and {goal})))\n")
    return domain, problem


def line_task(cells: int) -> tuple[str, str]:
    """A robot on a line of cells that must visit the last one."""
    domain = LINE_DOMAIN
    cs = " ".join(f"c{i}" for i in range(cells))
    links = " ".join(f"(next c{i} c{i + 1}) (next c{i + 1} c{i})" for i in range(cells - 1))
    problem = (f"(define (problem line-{cells}) (:domain line)\n  (:objects {cs} - cell)\n"
               f"  (:init (at-robot c0) {links})\n  (:goal (visited c{cells - 1})))\n")
    return domain, problem


def pigeon_task(holes: int) -> tuple[str, str]:
    """holes + 1 pigeons to place, one per hole: unsolvable."""
    domain = """(define (domain pigeonhole)
  (:requirements :strips :typing)
  (:types pigeon hole)
  (:predicates (free ?h - hole) (unplaced ?p - pigeon) (placed ?p - pigeon))
  (:action put
    :parameters (?p - pigeon ?h - hole)
    :precondition (and (free ?h) (unplaced ?p))
    :effect (and (placed ?p) (not (free ?h)) (not (unplaced ?p)))))
"""
    ps = " ".join(f"p{i}" for i in range(holes + 1))
    hs = " ".join(f"h{i}" for i in range(holes))
    init = " ".join(f"(free h{i})" for i in range(holes)) + " " + " ".join(f"(unplaced p{i})" for i in range(holes + 1))
    goal = " ".join(f"(placed p{i})" for i in range(holes + 1))
    problem = (f"(define (problem pigeons-{holes}) (:domain pigeonhole)\n  (:objects {ps} - pigeon {hs} - hole)\n"
               f"  (:init {init})\n  (:goal (and {goal})))\n")
    return domain, problem


@pytest.fixture
def write(tmp_path):
    def write(task: tuple[str, str], name: str) -> tuple[str, str]:
        d, p = tmp_path / f"{name}-domain.pddl", tmp_path / f"{name}.pddl"
        d.write_text(task[0], encoding="utf-8")
        p.write_text(task[1], encoding="utf-8")
        return str(d), str(p)

    return write


class Took(NamedTuple):
    wall: float  # s, wall-clock
    cpu: float  # s, this process's CPU time (every thread)


def timed_plan(*args: str):
    """`affpddl plan ARGS` in-process, and the time it took (wall-clock, CPU)."""
    wall, cpu = time.perf_counter(), time.process_time()
    result = CliRunner().invoke(main, ["plan", *args])
    return result, Took(time.perf_counter() - wall, time.process_time() - cpu)


@pytest.fixture
def cpu_clock(monkeypatch):
    """The deadline's clock (time.monotonic, read by affpddl.planner.limits and heuristics) made this
    process's CPU time for the test."""
    monkeypatch.setattr(time, "monotonic", time.process_time)


def assert_stopped_on_cpu_time(result, took: Took, phase: str) -> None:
    assert result.exit_code == exitcodes.LIMIT, result.output
    assert "Traceback" not in result.output
    assert f"affpddl: no plan yet: the time limit ({LIMIT:g} s) was reached {phase}" in result.stderr, result.stderr
    assert LIMIT <= took.cpu <= ALLOWED, f"--timeout {LIMIT:g} ended the command after {took.cpu:.2f} s of CPU time"


# ------------------------------------------------------------------------------------- tests --

def test_timeout_on_the_wall_clock_ends_the_command(write):
    result, took = timed_plan(*write(pigeon_task(14), "pigeons"), "--timeout", str(LIMIT))
    assert result.exit_code == exitcodes.LIMIT, result.output
    assert "Traceback" not in result.output
    assert f"affpddl: no plan yet: the time limit ({LIMIT:g} s) was reached" in result.stderr, result.stderr
    assert took.wall >= LIMIT, f"--timeout {LIMIT:g} ended the command after {took.wall:.2f} s"
    assert took.cpu <= ALLOWED, f"--timeout {LIMIT:g}: the command used {took.cpu:.2f} s of CPU time"


def test_timeout_is_honoured_while_grounding(write, cpu_clock):
    trucks, locations = 16, 150
    files = write(drive_task(trucks, locations), "drive")
    result, took = timed_plan(*files, "--timeout", str(LIMIT))
    assert_stopped_on_cpu_time(result, took, "while grounding the task")

    # Without the limit: grounding alone takes far longer.  It is at least linear in the number of
    # instances, so a small version (1 truck, 40 locations) measures a lower bound.
    small = load(*write(drive_task(1, 40), "drive-small"))
    start = time.process_time()
    task = ground(small.domain, small.problem)
    per_instance = (time.process_time() - start) / len(task.actions)
    assert len(task.actions) == 40 * 40  # (drive t0 l0 l0) too: nothing says ?from and ?to differ
    estimate = per_instance * trucks * locations ** 2
    assert estimate > 3 * ALLOWED, f"grounding would take only about {estimate:.1f} s: make the task larger"


def test_timeout_is_honoured_while_computing_the_mutexes(write, cpu_clock):
    files = write(line_task(800), "line")
    loaded = load(*files)
    start = time.process_time()
    task = ground(loaded.domain, loaded.problem)
    assert time.process_time() - start < 0.5 * LIMIT  # the time goes to the mutexes, not to grounding

    result, took = timed_plan(*files, "--timeout", str(LIMIT))
    assert_stopped_on_cpu_time(result, took, "while computing the mutexes")

    # Without the limit, h^2 alone runs for more than 2 s (then gives up at its own 5 s budget).
    assert heuristics.pair_reachable(task, time_limit=2.0) is None


def test_timeout_is_honoured_in_the_search(write, cpu_clock):
    # The search proves pigeonhole unsolvable only by exhausting it; count that on small sizes.
    counts = []
    for holes in (6, 7):
        small = load(*write(pigeon_task(holes), f"pigeons-{holes}"))
        answer = plan_task(small.domain, small.problem)
        assert not answer.found
        counts.append(answer.stats.expanded)
    growth = counts[1] / counts[0]
    assert growth > 3

    holes = 14
    result, took = timed_plan(*write(pigeon_task(holes), "pigeons"), "--timeout", str(LIMIT))
    assert_stopped_on_cpu_time(result, took, "after")
    expanded = int(result.stderr.split(" after ")[1].split()[0])
    assert expanded > 1000
    needed = counts[1] * growth ** (holes - 7)  # subgoals to exhaust the search, at least
    assert needed / (expanded / LIMIT) > 60 * LIMIT, "the search would not take far longer than the limit"


def test_max_expansions_ends_the_search_after_exactly_that_many(write):
    files = write(pigeon_task(14), "pigeons")
    result = CliRunner().invoke(main, ["plan", *files, "--max-expansions", "500"])
    assert result.exit_code == exitcodes.LIMIT, result.output
    assert result.stderr.strip() == "affpddl: no plan yet: the expansion limit (500) was reached after 500 expansions"

    task = load(*files)
    with pytest.raises(SearchLimit) as caught:
        plan_task(task.domain, task.problem, max_expansions=500)
    assert caught.value.stats.expanded == 500


def test_max_expansions_above_what_a_plan_needs_changes_nothing():
    root = Path(__file__).resolve().parents[1]
    files = [str(root / "domains" / "blocks.pddl"), str(root / "problems" / "sussman.pddl")]
    free = CliRunner().invoke(main, ["plan", *files, "--format", "plan"])
    limited = CliRunner().invoke(main, ["plan", *files, "--format", "plan", "--max-expansions", "1000",
                                        "--timeout", "60"])
    assert free.exit_code == limited.exit_code == 0
    assert limited.stdout == free.stdout


def test_a_deadline_is_shared_by_the_phases(write):
    """One Deadline handed to grounding counts from when it was made, not from when grounding starts."""
    task = load(*write(drive_task(8, 150), "drive"))
    deadline = Deadline(0.3)
    time.sleep(0.2)
    start = time.process_time()
    with pytest.raises(SearchLimit) as caught:
        ground(task.domain, task.problem, deadline=deadline)
    assert time.process_time() - start < 0.1 + 0.15  # CPU time: at most what 0.1 s of wall-clock time allows
    assert "the time limit (0.3 s) was reached while grounding the task" == caught.value.reason
    assert Deadline(None).remaining() is None and not Deadline(None).expired()
    with pytest.raises(SearchLimit):
        plan_task(task.domain, task.problem, deadline=Deadline(0.05))


# ------------------------------------------------------------------------ the semantic planner --

TOOLUSE = Path(__file__).resolve().parents[1] / "domains" / "tooluse.pddl"
SLOW = 0.05  # seconds per predicate: a geometric one takes up to ~0.1 s
SEMANTIC_LIMIT = 0.3
# Predicates that may start before the limit: each takes at least SLOW of wall-clock time, whatever the load
SEMANTIC_CALLS = round(SEMANTIC_LIMIT / SLOW) + 1


def tooluse_problem(goal: str, scene: bool = True) -> str:
    """The tool-use world of tests/test_expansion.py; the scene only for the built-in evaluators
    (their backend answers from it), none with Python attachments."""
    objects = "can stick skillet".split()
    poses = "far near beyond".split()
    bodies = "".join(f"\n    (body {o} :shape (box 0.1 0.1 0.1) :pose (0.6 0 0.8))" for o in objects)
    regions = "".join(f"\n    (region {p} :shape (box 0.1 0.1 0.1) :pose (1 0 0.8))" for p in poses)
    return ("(define (problem scenario) (:domain tool-use)\n"
            f"  (:objects fetch - robot {' '.join(objects)} - physobj {' '.join(poses)} - pose)\n"
            f"  (:init (robotHandEmpty fetch))\n  (:goal {goal})"
            + (f"\n  (:scene (robot fetch :model fetch){bodies}{regions})" if scene else "") + ")\n")


def symbolic_world():
    sys.path.insert(0, str(Path(__file__).parent))
    from symbolic.world import World

    return World(
        places={"can": "far", "stick": "table", "skillet": "table", "hammer": "table"},
        near={"table", "near"},
        tool_reach={"stick": {"far", "beyond", "near", "table"}, "skillet": {"far", "near", "table"}},
        hooks={"skillet"},
        flat_ends={"stick"},
        lines={("far", "beyond"), ("far", "near"), ("near", "beyond")},
        slidable={"can"},
    )


def slow_backend(counter: list[int]) -> FunctionBackend:
    """The symbolic world's evaluators, each taking SLOW seconds, like geometry."""
    base = symbolic_world().backend()

    def slow(fn):
        def evaluate(args, state):
            counter.append(1)
            time.sleep(SLOW)
            return fn(args, state)

        return evaluate

    return FunctionBackend({name: slow(fn) for name, fn in base.predicates.items()}, base.relations)


class OncePerExpansion(Expander):
    """The semantic planner as it was: the deadline checked once per expansion, not in `holds`."""

    def holds(self, atom, state):
        att = self.domain.attachments.get(atom.predicate.lower())
        if att is not None:
            return self.backend.evaluate(att.evaluator, atom.args, state)
        return atom in state.facts


def test_the_semantic_planner_checks_the_deadline_before_each_predicate(write):
    """One expansion of Algorithm 2 may evaluate dozens of geometric predicates; checked only between
    expansions, a 0.3 s limit ended the run after 0.86 s (17 predicates).  Checked before each
    predicate, it ends it within one predicate of the limit: counted in predicates (each sleeps SLOW),
    not timed."""
    files = write((TOOLUSE.read_text(), tooluse_problem("(objectAtPose can near)")), "tooluse")
    task = load(*files)

    calls: list[int] = []
    start = time.perf_counter()
    expander = Expander(task.domain, task.problem, slow_backend(calls), timeout=SEMANTIC_LIMIT)
    with pytest.raises(SearchLimit) as caught:
        expander.solve()
    assert time.perf_counter() - start >= SEMANTIC_LIMIT
    assert caught.value.reason == f"the time limit ({SEMANTIC_LIMIT:g} s) was reached"
    assert 1 <= len(calls) <= SEMANTIC_CALLS, f"{len(calls)} predicates evaluated"

    # The same search checked once per expansion goes on well past the limit: the test would see it.
    calls_before = len(calls)
    with pytest.raises(SearchLimit):
        OncePerExpansion(task.domain, task.problem, slow_backend(calls), timeout=SEMANTIC_LIMIT).solve()
    assert len(calls) - calls_before > 2 * SEMANTIC_CALLS


def test_the_semantic_planner_timeout_ends_the_command_with_exit_3(write, tmp_path):
    """The same through `affpddl plan --timeout`, the attachments being Python functions."""
    module = f"slow_tooluse_{tmp_path.name.replace('-', '_')}"
    names = sorted(symbolic_world().backend().predicates)
    (tmp_path / f"{module}.py").write_text(
        f"import sys, time\nsys.path.insert(0, {str(Path(__file__).parent)!r})\n"
        "from test_limits import symbolic_world\n"
        "_b = symbolic_world().backend()\nCALLS = []\n"
        + "".join(f"def {n.replace('-', '_')}(args, state):\n    CALLS.append(1)\n    time.sleep({SLOW})\n"
                  f"    return _b.evaluate({n!r}, args, state)\n" for n in names)
        + "".join(f"def {n.replace('-', '_')}(entity, params, state):\n"
                  f"    return _b.sample({n!r}, entity, params, state)\n" for n in ("straight-line-poses", "reachable-poses"))
    )
    text = TOOLUSE.read_text()
    head, _, rest = text.partition("(:attachments")
    section, _, tail = rest.partition("\n\n")
    section = re.sub(r"\((\w+) ([a-z-]+)\)",
                     lambda m: f'({m.group(1)} "python:{module}:{m.group(2).replace("-", "_")}")', section)
    files = write((head + "(:attachments" + section + "\n\n" + tail,
                   tooluse_problem("(objectAtPose can near)", scene=False)), "slow-tooluse")

    result, took = timed_plan(*files, "--allow-code", "--timeout", str(SEMANTIC_LIMIT))
    assert result.exit_code == exitcodes.LIMIT, result.output
    assert "Traceback" not in result.output
    assert result.stderr.startswith(f"affpddl: no plan yet: the time limit ({SEMANTIC_LIMIT:g} s) was reached after ")
    assert took.wall >= SEMANTIC_LIMIT
    calls = sys.modules[module].CALLS  # the module the command imported (--allow-code)
    assert 1 <= len(calls) <= SEMANTIC_CALLS, f"{len(calls)} predicates evaluated"
