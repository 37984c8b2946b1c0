"""The `affpddl` command line: click commands over the library, nothing more.

Every command reads its files through `affpddl.frontend.load`; a fault in the
user's input is printed as `FILE:LINE:COL: error: message` with the source
line and a caret, and ends with exit code 2 (see affpddl.exitcodes).
"""

from __future__ import annotations

import sys
import time
import traceback
from functools import wraps
from pathlib import Path

import click

from affpddl import __version__, exitcodes
from affpddl.diagnostics import Diagnostic, DiagnosticError, Severity
from affpddl.export import domain_text, plain_domain, plain_problem, problem_text
from affpddl.frontend import Task, load
from affpddl.progress import STARTED, Progress, process_start


class _Exit(Exception):
    def __init__(self, code: int) -> None:
        self.code = code


def _print_diagnostics(items) -> None:
    for d in items:
        click.echo(d.render(), err=True)


def _command(fn):
    """Run a command body, turning diagnostics into exit 2 and bugs into exit 70."""

    @wraps(fn)
    def run(*args, **kwargs):
        ctx = click.get_current_context()
        debug = ctx.find_root().params.get("debug", False)
        _progress[0] = Progress.for_stderr()
        try:
            try:
                fn(*args, **kwargs)
            finally:
                _progress[0].done()
        except DiagnosticError as exc:
            _print_diagnostics(exc.diagnostics)
            errors = sum(1 for d in exc.diagnostics if d.is_error)
            if errors > 1:
                click.echo(f"{errors} errors", err=True)
            ctx.exit(exitcodes.BAD_INPUT)
        except _Exit as exc:
            ctx.exit(exc.code)
        except (click.exceptions.Exit, click.ClickException, click.Abort):
            raise
        except KeyboardInterrupt:
            click.echo("affpddl: interrupted", err=True)
            ctx.exit(130)
        except Exception as exc:  # a bug: never a user's fault
            if debug:
                traceback.print_exc()
            else:
                click.echo(
                    f"affpddl: internal error: {type(exc).__name__}: {exc} (run with --debug for a traceback)",
                    err=True,
                )
            ctx.exit(exitcodes.INTERNAL)

    return run


_progress = [Progress()]  # the running command's (affpddl.progress: shown only on a terminal)


def _stage(label: str, detail=None) -> None:
    _progress[0].stage(label, detail)


def _load(domain: str, problem: str | None) -> Task:
    _stage("parsing")
    task = load(domain, problem)
    _print_diagnostics(task.diagnostics)
    return task


def _cache_option(fn):
    """`--no-cache` on a command that builds geometry: the analysis cache (affpddl.cache) off while it runs."""

    @click.option("--no-cache", "no_cache", is_flag=True,
                  help="Neither read nor write the analysis cache (shape analyses kept by geometry in "
                       "$AFFPDDL_CACHE_DIR, else $XDG_CACHE_HOME/affpddl or ~/.cache/affpddl; "
                       "AFFPDDL_CACHE_DIR=off turns it off for good).")
    @wraps(fn)
    def run(*args, no_cache: bool = False, **kwargs):
        from affpddl import cache

        cache.disable(no_cache)
        try:
            return fn(*args, **kwargs)
        finally:
            cache.disable(False)

    return run


class _Program(click.Group):
    """The command group; records when the run started: the process's start when it is the program (called with
    the process's own arguments), else when the call began (a command run in-process, as tests and the benchmarks
    do)."""

    def main(self, args=None, *rest, **kwargs):
        _run_start[0] = process_start() if args is None else time.monotonic()
        return super().main(args, *rest, **kwargs)


_run_start = [STARTED]


def started() -> float:
    """When this run started (time.monotonic()): `--timeout` counts from there."""
    return _run_start[0]


@click.group(cls=_Program, context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(__version__, prog_name="affpddl")
@click.option("--debug", is_flag=True, help="Show a traceback when affpddl itself fails (exit code 70).")
def main(debug: bool) -> None:
    """affpddl: affordance-based planning for robot tool use.

    Reads PDDL (STRIPS to ADL, with action costs) extended with :semantics
    RelationTuples, properties, attachments and a :scene.  See docs/language.md.

    \b
    Exit codes:
      0   success (check passed, file written)
      1   no plan exists / search exhausted
      2   bad usage or bad input (FILE:LINE:COL: error: ...)
      3   a time or size limit was reached
      70  internal error (use --debug for a traceback)
    """


@main.command()
@click.argument("domain", type=click.Path(dir_okay=False))
@click.argument("problem", type=click.Path(dir_okay=False), required=False)
@click.option("--geometry", is_flag=True,
              help="Also build the problem's scene and report every geometric fault, without planning.")
@_command
def check(domain: str, problem: str | None, geometry: bool) -> None:
    """Parse and check DOMAIN (and PROBLEM against it).

    Prints a one-line summary, or every error found as FILE:LINE:COL: error:
    with the source line and a caret (exit code 2).  Warnings (a requirement
    used but not declared, say) are printed and do not fail the check.

    With --geometry the scene is built as the planner builds it and every fault
    is reported at its entry: bodies inside obstacles or floating above any
    support, the robot's joints unknown or outside their limits, regions inside
    walls, sizes that look like millimetres or inches in a metre scene.

    \b
    Example:
      affpddl check domains/tooluse.pddl problems/push-screwdriver.pddl --geometry
    """
    task = _load(domain, problem)
    if geometry:
        if task.problem is None or task.problem.scene is None:
            raise click.UsageError("--geometry needs a PROBLEM with a (:scene ...)")
        from affpddl.semattach.scenecheck import scene_faults

        faults = scene_faults(task.problem.scene, Path(problem).resolve().parent, task.problem.span)
        if faults:
            raise DiagnosticError(faults)
    click.echo(summary(task) + ("; the scene's geometry is sound" if geometry else ""))


def summary(task: Task) -> str:
    d = task.domain
    n_types = len(d.types.types) - 1
    n_tuples = sum(len(p.semantics) for p in d.predicates.values()) + sum(len(a.semantics) for a in d.actions)
    parts = [
        f"domain {d.name}: {_n(n_types, 'type')}, {_n(len(d.predicates), 'predicate')}, "
        f"{_n(len(d.actions), 'action')}, {_n(n_tuples, 'RelationTuple')}"
    ]
    if d.properties:
        parts[0] += f", {_n(len(d.properties), 'property', 'properties')}"
    p = task.problem
    if p is not None:
        text = f"problem {p.name}: {_n(len(p.objects), 'object')}, {_n(len(p.init), 'initial fact')}"
        if p.scene is not None:
            scene = p.scene
            text += (
                f", {_n(len(scene.bodies), 'scene body', 'scene bodies')}, {_n(len(scene.obstacles), 'obstacle')}, "
                f"{_n(len(scene.regions), 'region')}, {'a robot' if scene.robot else 'no robot'}"
            )
        parts.append(text)
    return "ok: " + "; ".join(parts)


def _n(n: int, word: str, plural: str | None = None) -> str:
    return f"{n} {word if n == 1 else (plural or word + 's')}"


@main.command()
@click.argument("domain", type=click.Path(dir_okay=False))
@click.argument("problem", type=click.Path(dir_okay=False), required=False)
@click.option("--pddl", "fmt", flag_value="pddl", default=True, help="Write plain PDDL (the default and only format).")
@click.option(
    "-o", "--output", "out_dir", type=click.Path(file_okay=False),
    help="Folder for the exported files (named like the inputs); without it the domain goes to standard output.",
)
@_command
def export(domain: str, problem: str | None, fmt: str, out_dir: str | None) -> None:
    """Write DOMAIN (and PROBLEM) as plain PDDL for other planners.

    Semantics, properties, relations, attachments and the scene are removed;
    everything else is kept, and the requirements the files really use are
    declared.  Fast Downward's translator reads the result; so does the `pddl`
    package, but for two places where it is stricter than the IPC definitions
    (docs/language.md, "Exporting plain PDDL").

    \b
    Example:
      affpddl export domains/tooluse.pddl problems/push-screwdriver.pddl --pddl -o plain/
    """
    task = _load(domain, problem)
    texts = [(Path(domain), domain_text(plain_domain(task.domain)))]
    if task.problem is not None:
        texts.append((Path(problem), problem_text(plain_problem(task.problem, task.domain))))
    if out_dir is None:
        if len(texts) > 1:
            raise click.UsageError("exporting a problem needs -o DIR (two files are written)")
        click.echo(texts[0][1], nl=False)
        return
    folder = Path(out_dir)
    targets = [(folder / source.name, text) for source, text in texts]
    if len(targets) == 2 and targets[0][0].name == targets[1][0].name:
        targets[1] = (folder / ("problem-" + targets[1][0].name), targets[1][1])
    for (source, _), (target, _) in zip(texts, targets):
        if target.exists() and target.resolve() == source.resolve():
            raise DiagnosticError([Diagnostic.at_file(str(target), "refusing to overwrite an input file; choose another -o folder")])
    try:
        folder.mkdir(parents=True, exist_ok=True)
        for target, text in targets:
            target.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise DiagnosticError([Diagnostic.at_file(str(exc.filename or folder), f"cannot write: {exc.strerror}")]) from None
    for target, _ in targets:
        click.echo(f"wrote {target}")


def _write(text: str, output: str | None) -> None:
    if output is None or output == "-":
        click.echo(text, nl=False)
        return
    try:
        Path(output).write_text(text, encoding="utf-8")
    except OSError as exc:
        raise DiagnosticError([Diagnostic.at_file(output, f"cannot write: {exc.strerror}")]) from None


@main.command()
@click.argument("domain", type=click.Path(dir_okay=False))
@click.argument("problem", type=click.Path(dir_okay=False))
@click.option("-o", "--output", type=click.Path(dir_okay=False), help="Write here instead of standard output.")
@click.option(
    "--format", "fmt", type=click.Choice(["bt", "plan", "json"]), default="bt", show_default=True,
    help="bt: BehaviorTree.CPP v4 XML; plan: an IPC plan (the order the tree's actions tick); json: plan and statistics.",
)
@click.option("--timeout", type=click.FloatRange(min=0, min_open=True), help="Give up after this many seconds from the start of the run (exit 3).")
@click.option("--max-expansions", type=click.IntRange(min=1), help="Give up after expanding this many subgoals (exit 3).")
@click.option("--allow-code", is_flag=True, help="Let the domain's 'python:module:function' attachments be imported and run.")
@click.option("--alternatives", type=click.IntRange(min=1), default=2, show_default=True,
              help="Keep at most this many verified actions per condition in the tree, in the search's order, so "
                   "that execution falls back to the next when one fails (1: the first only; domains with "
                   "attachments).")
@click.option("--physics-check", is_flag=True,
              help="Roll out every stroke the planner keeps in PyBullet (a fresh headless world of the predicted "
                   "state) and accept it only when the object ends where the action puts it and nothing jams or "
                   "tips; a rejected stroke gives way to the next candidate.  Off by default: it costs planning "
                   "time (docs/physics-check.md).")
@_command
@_cache_option
def plan(domain: str, problem: str, output: str | None, fmt: str, timeout: float | None, max_expansions: int | None,
         allow_code: bool, alternatives: int, physics_check: bool = False) -> None:
    """Plan for PROBLEM in DOMAIN by regression from the goal, and write the behaviour tree.

    Exit 0 with a plan; 1 when no plan exists (the reason is printed); 3 when
    --timeout or --max-expansions ended the search first.

    \b
    Examples:
      affpddl plan domain.pddl problem.pddl -o tree.xml
      affpddl plan domain.pddl problem.pddl --format plan --timeout 30
    """
    import json
    import time

    from affpddl.planner.output import render_plan
    from affpddl.planner.plan import plan_task

    start = time.perf_counter()
    task = _load(domain, problem)
    parse_seconds = time.perf_counter() - start
    if task.domain.attachments:
        plan = _planned(task, domain, problem, parse_seconds, allow_code, timeout, max_expansions,
                        alternatives=alternatives, physics_check=physics_check)
        _write(_render_api(plan, fmt), output)
        if fmt == "plan" and plan.objects() and output not in (None, "-"):
            companion = str(Path(output).with_suffix(".objects.pddl"))
            _write(plan.objects(), companion)
            click.echo(f"wrote {companion}", err=True)
        if output not in (None, "-"):
            click.echo(f"wrote {output}", err=True)
        return
    from affpddl.planner.limits import Deadline

    _stage("planning")
    start = time.perf_counter()
    result = _search(lambda: plan_task(task.domain, task.problem, max_expansions=max_expansions,
                                       deadline=Deadline(timeout, start=started())), problem)
    search_seconds = time.perf_counter() - start
    _progress[0].done()
    text = render_plan(task.domain, task.problem, result, fmt)
    if fmt == "json":  # the one part of any format that is not byte-stable: the times
        data = json.loads(text)
        data["stats"] = {"times": {"parse": parse_seconds, "geometry": 0.0, "search": search_seconds},
                         "expansions": result.stats.expanded}
        text = json.dumps(data, indent=2) + "\n"
    _write(text, output)
    if output not in (None, "-"):
        click.echo(f"wrote {output}", err=True)


def _planned(task: Task, domain: str, problem: str, parse_seconds: float, allow_code: bool, timeout,
             max_expansions, ignore_collisions: bool = False, alternatives: int | None = None,
             physics_check: bool = False):
    """The plan of a domain with attachments as affpddl.api gives it (`api.finish`: the tree with its ports, the
    steps, the geometry's numbers, the times), searched as `_semantic` does (the command line's deadline,
    progress and endings: no plan exit 1, a limit exit 3)."""
    from affpddl import api

    result, backend, expander, stats = _semantic(task, domain, problem, allow_code, timeout, max_expansions,
                                                 ignore_collisions=ignore_collisions, alternatives=alternatives,
                                                 physics_check=physics_check)
    loaded = api.Task(task.domain, task.problem, task.diagnostics, Path(domain), Path(problem), parse_seconds)
    return api.finish(loaded, result, expander, backend, dict(stats, parse_seconds=parse_seconds))


def _render_api(plan, fmt: str) -> str:
    """What `plan` writes for a domain with attachments: the tree with its ports, an IPC plan (the sampled poses
    declared after it as comments), or JSON with the same numbers, the times and the reasoning."""
    import json

    from affpddl.planner.explain import trace_data

    if fmt == "bt":
        return plan.xml()
    if fmt == "plan":
        objects = plan.objects()
        return plan.ipc() + "".join(f"; {line}\n" for line in objects.splitlines())
    times = {"parse": plan.stats["parse_seconds"], "geometry": plan.stats["geometry_seconds"],
             "search": plan.stats["search_seconds"]}
    data = {"domain": plan.task.domain.name, "problem": plan.task.problem.name,
            "plan": [{"action": s.action, "args": list(s.args)} for s in plan.steps], "length": len(plan.steps),
            "stats": {"times": times, "expansions": plan.stats["expansions"]},
            "geometry": plan.geometry.as_data() if plan.geometry is not None else None,
            "trace": trace_data(plan.result.trace)}
    return json.dumps(data, indent=2) + "\n"


def _search(run, file: str, allow_none: bool = False):
    """Run a planner: a limit is exit 3, no plan exit 1 (with the reason; returned instead with
    `allow_none`), a task that cannot be grounded a diagnostic on `file`; otherwise the result."""
    from affpddl.planner.ground import GroundingError
    from affpddl.planner.regression import SearchLimit

    try:
        result = run()
    except SearchLimit as exc:
        _progress[0].done()
        click.echo(f"affpddl: no plan yet: {exc.reason} after {exc.stats.expanded} expansions", err=True)
        raise _Exit(exitcodes.LIMIT) from None
    except GroundingError as exc:
        raise DiagnosticError([Diagnostic.at_file(file, str(exc))]) from None
    _progress[0].done()
    if not result.found and not allow_none:
        click.echo(f"affpddl: no plan exists: {result.reason}", err=True)
        raise _Exit(exitcodes.NO_PLAN)
    return result


def _semantic(task: Task, domain_file: str, problem_file: str, allow_code: bool, timeout, max_expansions,
              explain: bool = False, ignore_collisions: bool = False, alternatives: int | None = None,
              physics_check: bool = False):
    """Plan a domain with attachments by Algorithm 2 (affpddl.planner.expansion): the result, the backend that
    answered its attachments (its notes explain the geometric decisions), the expander and the times
    (geometry_seconds, search_seconds, expansions). With `explain`, a search that finds no plan returns its
    result (the trace says why) instead of ending the command."""
    import time

    from affpddl.planner.limits import Deadline

    # --timeout counts from the process's start (imports and geometry included), as the user's clock does
    deadline = Deadline(timeout, start=started())
    built, expanders, stats = [], [], {}

    def run():
        deadline.check("before the scene's geometry was built")
        _stage("geometry: the scene and the robot")
        t0 = time.perf_counter()
        from affpddl.planner.expansion import Expander
        from affpddl.semattach.interface import backend_for
        from affpddl.sim.physcheck import factory

        backend = backend_for(task.domain, task.problem, domain_file, problem_file, allow_code,
                              ignore_collisions=ignore_collisions, physics=factory(physics_check))
        built.append(backend)
        world = getattr(getattr(backend, "builtin", None), "world", None)
        _progress[0].done()
        _print_diagnostics(Diagnostic(Severity.WARNING, span, message)
                           for message, span in getattr(world, "repairs", ()))
        deadline.check("while the scene's geometry was built")
        expander = Expander(task.domain, task.problem, backend, timeout=timeout, max_expansions=max_expansions,
                            started=started(), **({} if alternatives is None else {"alternatives": alternatives}))
        expanders.append(expander)
        _stage("planning", lambda: f"{expander.stats.expanded} expansions")
        t1 = time.perf_counter()
        stats["geometry_seconds"] = t1 - t0
        found = expander.solve()
        stats["search_seconds"] = time.perf_counter() - t1
        stats["expansions"] = found.stats.expanded
        return found

    result = _search(lambda: _within(deadline, run, lambda: expanders[0].stats if expanders else None),
                     domain_file, allow_none=explain)
    return result, built[0], expanders[0], stats


class _Overrun(BaseException):
    """The time limit, raised by the alarm in whatever was running (a BaseException: no `except Exception` in
    the geometry code can take it for a failed query)."""


def _within(deadline, run, stats):
    """`run()`, interrupted by an alarm shortly after `deadline` (`--timeout`) when the cooperative checks (before
    each predicate, between expansions) come too late: inside a long geometric query or the scene's geometry
    being built.  A call into compiled code is interrupted when it returns, an import when it is done.  Only in
    the main thread of a system with `setitimer`; elsewhere the cooperative checks alone."""
    import signal
    import threading

    from affpddl.planner.limits import SearchLimit, SearchStats

    remaining = deadline.remaining()
    if remaining is None or not hasattr(signal, "setitimer") or threading.current_thread() is not threading.main_thread():
        return run()

    armed = [True]

    def alarm(signum, frame):
        # never inside an import (a half-imported module would stay broken in sys.modules; trimesh's optional
        # imports even take any BaseException for a missing library): the timer fires again every 20 ms, so
        # the limit lands when the import is done, or after code that swallowed it
        if not armed[0]:
            return
        f = frame
        while f is not None:
            if f.f_code.co_filename.startswith("<frozen importlib"):
                return
            f = f.f_back
        raise _Overrun()

    previous = signal.signal(signal.SIGALRM, alarm)
    try:
        try:
            signal.setitimer(signal.ITIMER_REAL, remaining + 0.05 + 0.02 * deadline.seconds, 0.02)
            return run()
        finally:
            armed[0] = False
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, previous)
    except _Overrun:
        signal.signal(signal.SIGALRM, previous)
        raise SearchLimit(f"the time limit ({deadline.seconds:g} s) was reached", stats() or SearchStats()) from None


@main.command()
@click.argument("domain", type=click.Path(dir_okay=False))
@click.argument("problem", type=click.Path(dir_okay=False))
@click.option("--format", "fmt", type=click.Choice(["text", "json"]), default="text", show_default=True)
@click.option("--timeout", type=click.FloatRange(min=0, min_open=True), help="Give up after this many seconds from the start of the run (exit 3).")
@click.option("--max-expansions", type=click.IntRange(min=1), help="Give up after this many expansions (exit 3).")
@click.option("--allow-code", is_flag=True, help="Let the domain's 'python:module:function' attachments be imported and run.")
@click.option("--physics-check", is_flag=True,
              help="Roll out every stroke the planner keeps in PyBullet (a fresh headless world of the predicted "
                   "state) and accept it only when the object ends where the action puts it and nothing jams or "
                   "tips; a rejected stroke gives way to the next candidate.  Off by default: it costs planning "
                   "time (docs/physics-check.md).")
@_command
@_cache_option
def explain(domain: str, problem: str, fmt: str, timeout, max_expansions, allow_code: bool,
            physics_check: bool = False) -> None:
    """Plan, and print the reasoning step by step as the thesis lists it: which
    condition failed, its RelationTuples, which dispositions can change, which
    actions are relevant and why others were rejected, which siblings are
    dependent, what was brought down.  For a plain-PDDL domain: the regression
    steps, from the goal back to the initial state."""
    import json

    from affpddl.planner.explain import explain_text, trace_data

    task = _load(domain, problem)
    if not task.domain.attachments:
        click.echo(_explain_regression(task, timeout, max_expansions), nl=False)
        return
    result, backend, _, _ = _semantic(task, domain, problem, allow_code, timeout, max_expansions, explain=True,
                                      physics_check=physics_check)
    if fmt == "json":
        data = {"plan": [{"action": n, "args": list(a)} for n, a in result.plan], "trace": trace_data(result.trace),
                "geometry": list(getattr(getattr(backend, "builtin", None), "notes", [])),
                # every tool's uses per mode: rejected (the failed check), candidate, kept, failed (the check)
                "candidates": getattr(getattr(backend, "builtin", None), "candidate_report", list)(),
                # the motion checks that failed: which motion, of what, where (waypoint) and against what
                "motions": list(getattr(getattr(backend, "builtin", None), "motion_failures", []))}
        physics = getattr(getattr(backend, "builtin", None), "physics", None)
        if physics is not None:  # --physics-check: the rollouts run and their CPU seconds
            data["physics"] = {"rollouts": physics.rollouts, "cpu_seconds": round(physics.seconds, 3)}
        click.echo(json.dumps(data, indent=2))
    else:
        click.echo(explain_text(result, getattr(getattr(backend, "builtin", None), "notes", [])), nl=False)
    if not result.found:  # the reasoning (its "No plan:" line, or the JSON's trace) says why, once; the exit code
        click.echo("affpddl: no plan exists (the reason is the explanation's last step)", err=True)
        raise _Exit(exitcodes.NO_PLAN)


def _explain_regression(task: Task, timeout, max_expansions) -> str:
    """The regression steps of a plain-PDDL plan, from the goal back to the initial state."""
    from affpddl.planner.plan import plan_task

    result = _search(lambda: plan_task(task.domain, task.problem, timeout=timeout, max_expansions=max_expansions),
                     task.problem.span.source.name if task.problem.span else "")
    g = result.task
    lines = ["Regression from the goal (a plain-PDDL domain: literals are regressed through the actions that achieve them)."]
    for n, step in enumerate(reversed(result.steps), 1):
        achieved = " ".join(sorted(g.literal_text(l) for l in step.achieved))
        lines.append(f"{n}. {step.action.name} achieves {achieved}.")
        lines.append(f"   Before it must hold: {' '.join(sorted(g.literal_text(l) for l in step.before)) or 'nothing'}.")
    lines.append(f"The last subgoal holds in the initial state; the plan has {len(result.steps)} actions "
                 f"({result.stats.expanded} subgoals expanded, {result.stats.pruned_mutex} pruned as mutex).")
    return "\n".join(lines) + "\n"


def _geometric(task: Task, domain: str, problem: str, allow_code: bool, timeout, max_expansions,
               ignore_collisions: bool = False):
    """Plan a domain that binds the built-in geometric evaluators: the result and the geometric backend."""
    if not task.domain.attachments or all(a.is_python for a in task.domain.attachments.values()):
        raise DiagnosticError([Diagnostic.at_file(
            domain, "this command needs a domain whose predicates are bound to the built-in geometric evaluators")])
    result, backend, _, _ = _semantic(task, domain, problem, allow_code, timeout, max_expansions,
                                ignore_collisions=ignore_collisions)
    return result, backend.builtin


@main.command()
@click.argument("domain", type=click.Path(dir_okay=False))
@click.argument("problem", type=click.Path(dir_okay=False))
@click.option("--tree", "tree_file", type=click.Path(dir_okay=False), help="Also write the tree that is run (BT.CPP XML).")
@click.option("--gif", "gif_file", type=click.Path(dir_okay=False), help="Record the run as an animated GIF.")
@click.option("--gif-size", default="320,240", show_default=True, help="The GIF's width,height in pixels.")
@click.option("--replans", type=click.IntRange(min=0), default=2, show_default=True,
              help="Re-plan from the observed state at most this many times when the tree fails.")
@click.option("--timeout", type=click.FloatRange(min=0, min_open=True), help="Planning time limit (exit 3): the first plan's counted from the start of the run, "
                   "each re-plan's from its own start.")
@click.option("--max-expansions", type=click.IntRange(min=1), help="Planning expansion limit (exit 3).")
@click.option("--allow-code", is_flag=True, help="Let the domain's 'python:module:function' attachments be imported and run.")
@click.option("--ignore-collisions", is_flag=True,
              help="Diagnostic: plan and move as if a held tool had no collision geometry (the arm still avoids "
                   "obstacles); physics alone decides whether the tool passes.")
@click.option("--physics-check", is_flag=True,
              help="Roll out every stroke the planner keeps in PyBullet (a fresh headless world of the predicted "
                   "state) and accept it only when the object ends where the action puts it and nothing jams or "
                   "tips; a rejected stroke gives way to the next candidate.  Off by default: it costs planning "
                   "time (docs/physics-check.md).")
@_command
@_cache_option
def simulate(domain, problem, tree_file, gif_file, gif_size, replans, timeout, max_expansions, allow_code,
             ignore_collisions, physics_check=False) -> None:
    """Plan, then run the tree in BehaviorTree.CPP with its leaves acting in a PyBullet world of the scene.

    Physics is on: the arm follows collision-free IK waypoints, a grasped tool is attached to the gripper,
    bodies move only when something touches them.  When the tree fails, the task is planned again from the
    observed state (a tool in the hand first put back) and the new tree run.  Prints each goal condition and whether it holds at the end.
    Exit 0 when every goal holds, 1 when not (or when no plan exists), 3 on a limit (the first plan's or a
    re-plan's).  --ignore-collisions is a diagnostic: plan and move as if a held tool had no collision
    geometry (the arm still avoids obstacles), so that physics alone decides whether a tool the planner
    rejects would pass.
    """
    from affpddl.sim.execute import Executor
    from affpddl.sim.gif import GifRecorder
    from affpddl.sim.world import SimWorld

    _writable(gif_file, (".gif",), "the run", "'--gif'")
    gif_w, gif_h = (int(v) for v in _floats(gif_size, 2, "--gif-size"))
    if gif_w < 16 or gif_h < 16 or gif_w * gif_h > 4_000_000:
        raise click.BadParameter(f"{gif_size!r}: a GIF of 16 x 16 to 4 megapixels", param_hint="'--gif-size'")
    task = _load(domain, problem)
    if not task.domain.attachments or all(a.is_python for a in task.domain.attachments.values()):
        raise DiagnosticError([Diagnostic.at_file(
            domain, "this command needs a domain whose predicates are bound to the built-in geometric evaluators")])
    plan = _planned(task, domain, problem, 0.0, allow_code, timeout, max_expansions,
                    ignore_collisions=ignore_collisions, physics_check=physics_check)
    backend = plan.backend.builtin
    if tree_file:
        _write(plan.xml(), tree_file)
        click.echo(f"wrote {tree_file}", err=True)
    with SimWorld.from_scene(task.problem.scene, Path(problem).resolve().parent) as sim:
        recorder = None
        if gif_file:  # framed on the task (the goal's objects and regions, the tools), the running action below
            from affpddl.sim.overlays import task_focus, task_regions
            from affpddl.sim.render import task_camera

            camera = task_camera(sim, task_focus(task.problem, task.domain, plan.result), gif_w, gif_h,
                                 regions=task_regions(backend, task.problem))
            recorder = GifRecorder(sim, gif_file, camera=camera, width=gif_w, height=gif_h, robot_alpha=0.5)
        executor = _captioned(Executor, recorder)(task.domain, task.problem, backend, sim, timeout=timeout)
        _stage("simulating", lambda: f"{sim.time:.1f} s simulated")
        try:
            outcome = executor.execute(replans=replans, first=plan)
        finally:
            if recorder is not None:
                _stage("writing the GIF")
                recorder.save()
    _progress[0].done()
    for n, run in enumerate(outcome.runs, 1):
        label = "tree" if n == 1 else f"tree {n} (re-planned)"
        click.echo(f"{label}: {run.status.lower()}; executed: {', '.join(run.executed) or 'nothing'}"
                   + (f"; {run.failure}" if run.failure else ""))
    for text, ok in outcome.goals:
        click.echo(f"goal {text}: {'holds' if ok else 'does not hold'}")
    if gif_file:
        click.echo(f"wrote {gif_file}", err=True)
    click.echo("success" if outcome.success else f"failure: {outcome.reason}")
    if not outcome.success:
        raise _Exit(exitcodes.LIMIT if outcome.limit else exitcodes.NO_PLAN)


def _captioned(executor_class, recorder):
    """The executor class whose actions, while they run, are the GIF's caption."""
    if recorder is None:
        return executor_class
    from affpddl.bt.model import label

    class Captioned(executor_class):
        def run_action(self, leaf, state, following):
            recorder.caption = f"running: {label(leaf)}"
            try:
                return super().run_action(leaf, state, following)
            finally:
                recorder.caption = ""

    return Captioned


def _writable(path: str | None, suffixes: tuple[str, ...], what: str, option: str) -> None:
    """Refuse (exit 2, before any work) a file name whose extension is not one the command writes."""
    if path is not None and not path.lower().endswith(suffixes):
        raise click.BadParameter(f"{path!r}: cannot write {what} as {Path(path).suffix or 'a file without an extension'}"
                                 f"; name it {' or '.join(suffixes)}", param_hint=option)


def _floats(text: str | None, n: int, what: str):
    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != n:
        raise click.BadParameter(f"{what} must be {n} comma-separated numbers, got {text!r}")
    return values


@main.command()
@click.argument("domain", type=click.Path(dir_okay=False))
@click.argument("problem", type=click.Path(dir_okay=False))
@click.option("-o", "--output", type=click.Path(dir_okay=False), required=True, help="The picture of the scene (PNG).")
@click.option("--tree", "tree_file", type=click.Path(dir_okay=False), help="Also draw the tree: .svg or .png.")
@click.option("--eye", help="Camera position x,y,z (default: front-left, above).")
@click.option("--target", help="Point the camera looks at, x,y,z (default: the scene's centre).")
@click.option("--size", default="800,600", show_default=True, help="Image width,height in pixels.")
@click.option("--timeout", type=click.FloatRange(min=0, min_open=True), help="Planning time limit, from the start of the run (exit 3).")
@click.option("--allow-code", is_flag=True, help="Let the domain's 'python:module:function' attachments be imported and run.")
@click.option("--inset", is_flag=True, help="Add a panel on the right (the picture gets wider): a top-down view of "
                                            "the task region with a scale bar, and the colours' key.")
@click.option("--whole", is_flag=True, help="Frame the whole scene and the robot, not only the task region.")
@click.option("--opaque-robot", is_flag=True, help="Draw the robot opaque (by default it is translucent).")
@click.option("--tree-collapse", is_flag=True, help="In the tree picture, draw each PPA as one box.")
@_command
@_cache_option
def render(domain, problem, output, tree_file, eye, target, size, timeout, allow_code, inset, whole, opaque_robot,
           tree_collapse) -> None:
    """Plan, and draw the scene: the tool prototype (its length and width from Algorithm 1) at the hardest
    target, the chosen tool's contact region (red) and grasp point (green), the goal regions (blue), the plan
    (or why there is none) in the caption.

    The camera frames the task (the goal's objects and regions, the chosen tools, the obstacles around them;
    --whole: everything), the robot is drawn translucent so that it hides nothing.  Without a plan the scene
    is still drawn, the reason in the caption, and the exit code is 1 (no tree is drawn)."""
    from affpddl.sim.overlays import KEY, plan_caption, planning_overlays, task_focus, task_regions
    from affpddl.sim.render import Camera, default_camera, render_png, task_camera, with_inset
    from affpddl.sim.tree_svg import tree_png, tree_svg
    from affpddl.sim.world import SimWorld

    _writable(output, (".png",), "the scene picture", "'-o' / '--output'")
    _writable(tree_file, (".svg", ".png"), "the tree picture", "'--tree'")
    width, height = (int(v) for v in _floats(size, 2, "--size"))
    eye_v, target_v = _floats(eye, 3, "--eye"), _floats(target, 3, "--target")
    task = _load(domain, problem)
    if not task.domain.attachments or all(a.is_python for a in task.domain.attachments.values()):
        raise DiagnosticError([Diagnostic.at_file(
            domain, "this command needs a domain whose predicates are bound to the built-in geometric evaluators")])
    result, backend, _, _ = _semantic(task, domain, problem, allow_code, timeout, None, explain=True)
    backend = backend.builtin
    focus, regions = task_focus(task.problem, task.domain, result), task_regions(backend, task.problem)
    with SimWorld.from_scene(task.problem.scene, Path(problem).resolve().parent) as sim:
        camera = default_camera(sim, width, height) if whole else task_camera(sim, focus, width, height,
                                                                              regions=regions)
        if eye_v or target_v:
            camera = Camera(eye_v or camera.eye, target_v or camera.target, camera.up, width, height, camera.fov)
        image = render_png(sim, output, camera, planning_overlays(backend, result if result.found else None,
                                                                  task.domain),
                           robot_alpha=1.0 if opaque_robot else 0.35, caption=plan_caption(task.problem, result))
        if inset:
            from affpddl.sim.render import bounding_boxes

            image = with_inset(sim, image, bounding_boxes(sim, focus) + list(regions), key=KEY,
                               robot_alpha=1.0 if opaque_robot else 0.35)
            image.save(output, format="PNG")
    click.echo(f"wrote {output}", err=True)
    if not result.found:
        click.echo(f"affpddl: no plan exists: {result.reason}", err=True)
        raise _Exit(exitcodes.NO_PLAN)
    if tree_file:
        if tree_file.lower().endswith(".png"):
            tree_png(result.tree, tree_file, collapse=tree_collapse)
        else:
            _write(tree_svg(result.tree, collapse=tree_collapse), tree_file)
        click.echo(f"wrote {tree_file}", err=True)


@main.command()
@click.argument("grid", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "out_dir", type=click.Path(file_okay=False), required=True,
              help="The folder for the problems, trials.jsonl, the summaries and the pictures.")
@click.option("--jobs", type=click.IntRange(min=1), help="Worker processes (default: the machine's cores).")
@click.option("--ray", "ray_address", is_flag=False, flag_value="local", default=None, metavar="[ADDRESS]",
              help="Run the trials as Ray tasks: a local Ray, or the cluster at ADDRESS ('auto': the running one). "
                   "Needs pip install 'affpddl[ray]'.")
@click.option("--max-cells", type=click.IntRange(min=1), help="Run only the grid's first N cells.")
@click.option("--resume", is_flag=True, help="Keep the trials already in OUT/ and run only the others.")
@click.option("--physics-check", is_flag=True,
              help="Plan every cell with the physics check (as plan --physics-check; each record's physics_check "
                   "says so); forced runs never use it.")
@_command
def evaluate(grid, out_dir, jobs, ray_address, max_cells, resume, physics_check=False) -> None:
    """Run an evaluation GRID (TOML: tool families x task templates x placements x seeds, docs/evaluate.md):
    every cell planned, the plan simulated or the rejected tool forced, K perturbed starts; one JSON line
    per trial in OUT/trials.jsonl, summaries and pictures beside it.  Exit 0 when the run is complete
    (whatever the trials found), 2 on a bad grid (nothing is run), 130 when interrupted (OUT/ stays
    consistent: --resume goes on)."""
    import os

    from affpddl.evaluate.runner import evaluate as run

    if ray_address is not None:
        try:
            import ray  # noqa: F401
        except ImportError:
            raise click.UsageError("--ray needs Ray: pip install 'affpddl[ray]'") from None
    summary = run(grid, out_dir, jobs=jobs or os.cpu_count() or 1, use_ray=ray_address is not None,
                  ray=None if ray_address in (None, "local") else ray_address, max_cells=max_cells, resume=resume,
                  physics_check=physics_check)
    a = summary["all"]
    click.echo(f"{a['cells']} cells: {a['accepted']} accepted, {a['accepted_success']} succeeded; {a['rejected']} "
               f"rejected, {a['forced_success']} of {a['forced_tried']} forced succeeded; wrote {out_dir}/summary.md")


@main.command()
def evaluators() -> None:
    """List the built-in evaluators an (:attachments ...) section can bind, and the robot models.

    Each evaluator's arguments are the kinds of scene entry it reads: a body,
    the robot or a region.  A relation evaluator's first kind is the tuple's
    entity, the others its parameters.
    """
    from affpddl.model.registry import EVALUATORS, ROBOT_MODELS

    width = max(len(name) for name in EVALUATORS)
    for spec in EVALUATORS.values():
        click.echo(f"{spec.name:<{width}}  {spec.kind:<9}  ({', '.join(spec.slots)})  {spec.summary}")
    click.echo("")
    for name, summary in ROBOT_MODELS.items():
        click.echo(f"robot model {name}: {summary}")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
