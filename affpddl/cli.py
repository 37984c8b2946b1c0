"""The `affpddl` command line: click commands over the library, nothing more.

Every command reads its files through `affpddl.frontend.load`; a fault in the
user's input is printed as `FILE:LINE:COL: error: message` with the source
line and a caret, and ends with exit code 2 (see affpddl.exitcodes).
"""

from __future__ import annotations

import sys
import traceback
from contextlib import contextmanager
from functools import wraps
from pathlib import Path

import click

from affpddl import __version__, exitcodes
from affpddl.diagnostics import Diagnostic, DiagnosticError, Severity
from affpddl.export import domain_text, plain_domain, plain_problem, problem_text
from affpddl.frontend import Task, load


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
        try:
            fn(*args, **kwargs)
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


def _load(domain: str, problem: str | None) -> Task:
    task = load(domain, problem)
    _print_diagnostics(task.diagnostics)
    return task


@click.group(context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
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
@_command
def check(domain: str, problem: str | None) -> None:
    """Parse and check DOMAIN (and PROBLEM against it).

    Prints a one-line summary, or every error found as FILE:LINE:COL: error:
    with the source line and a caret (exit code 2).  Warnings (a requirement
    used but not declared, say) are printed and do not fail the check.

    \b
    Example:
      affpddl check domains/tooluse.pddl problems/push-screwdriver.pddl
    """
    task = _load(domain, problem)
    click.echo(summary(task))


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
@click.option("--timeout", type=click.FloatRange(min=0, min_open=True), help="Give up after this many seconds (exit 3).")
@click.option("--max-expansions", type=click.IntRange(min=1), help="Give up after expanding this many subgoals (exit 3).")
@click.option("--allow-code", is_flag=True, help="Let the domain's 'python:module:function' attachments be imported and run.")
@click.option(
    "--cache-dir", type=click.Path(file_okay=False),
    help="Keep the tools' shape analyses (convex parts, superquadrics) in this folder and reuse them in later runs "
         "(off by default: then nothing but the input files and the meshes they name is read).",
)
@_command
def plan(domain: str, problem: str, output: str | None, fmt: str, timeout: float | None, max_expansions: int | None,
         allow_code: bool, cache_dir: str | None) -> None:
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
        plan = _api_plan(task, domain, problem, parse_seconds, timeout=timeout, max_expansions=max_expansions,
                         allow_code=allow_code, cache_dir=cache_dir)
        _write(_render_api(plan, fmt), output)
        if fmt == "plan" and plan.objects() and output not in (None, "-"):
            companion = str(Path(output).with_suffix(".objects.pddl"))
            _write(plan.objects(), companion)
            click.echo(f"wrote {companion}", err=True)
        if output not in (None, "-"):
            click.echo(f"wrote {output}", err=True)
        return
    start = time.perf_counter()
    result = _search(lambda: plan_task(task.domain, task.problem, timeout=timeout, max_expansions=max_expansions), problem)
    search_seconds = time.perf_counter() - start
    text = render_plan(task.domain, task.problem, result, fmt)
    if fmt == "json":  # the one part of any format that is not byte-stable: the times
        data = json.loads(text)
        data["stats"] = {"times": {"parse": parse_seconds, "geometry": 0.0, "search": search_seconds},
                         "expansions": result.stats.expanded}
        text = json.dumps(data, indent=2) + "\n"
    _write(text, output)
    if output not in (None, "-"):
        click.echo(f"wrote {output}", err=True)


def _api_plan(task: Task, domain: str, problem: str, parse_seconds: float, **options):
    """affpddl.api.plan with the command line's endings: no plan exit 1, a limit exit 3 (see `_search`)."""
    from affpddl import api

    def warn(backend) -> None:
        world = getattr(getattr(backend, "builtin", None), "world", None)
        _print_diagnostics(Diagnostic(Severity.WARNING, span, message) for message, span in getattr(world, "repairs", ()))

    loaded = api.Task(task.domain, task.problem, task.diagnostics, Path(domain), Path(problem), parse_seconds)
    try:
        return _search(lambda: api.plan(loaded, on_backend=warn, **options), domain)
    except api.NoPlan as exc:
        click.echo(f"affpddl: no plan exists: {exc.reason}", err=True)
        raise _Exit(exitcodes.NO_PLAN) from None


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


@contextmanager
def _shape_cache(folder: str | None):
    """Shape analyses kept in `folder` while the block runs (affpddl.semattach.shapes.parts); None: in memory only."""
    if folder is None:
        yield
        return
    from affpddl.semattach.shapes.parts import set_disk_cache

    set_disk_cache(folder)
    try:
        yield
    finally:
        set_disk_cache(None)


def _search(run, file: str, allow_none: bool = False):
    """Run a planner: a limit is exit 3, no plan exit 1 (with the reason; returned instead with
    `allow_none`), a task that cannot be grounded a diagnostic on `file`; otherwise the result."""
    from affpddl.planner.ground import GroundingError
    from affpddl.planner.regression import SearchLimit

    try:
        result = run()
    except SearchLimit as exc:
        click.echo(f"affpddl: no plan yet: {exc.reason} after {exc.stats.expanded} expansions", err=True)
        raise _Exit(exitcodes.LIMIT) from None
    except GroundingError as exc:
        raise DiagnosticError([Diagnostic.at_file(file, str(exc))]) from None
    if not result.found and not allow_none:
        click.echo(f"affpddl: no plan exists: {result.reason}", err=True)
        raise _Exit(exitcodes.NO_PLAN)
    return result


def _semantic(task: Task, domain_file: str, problem_file: str, allow_code: bool, timeout, max_expansions,
              explain: bool = False, ignore_collisions: bool = False):
    """Plan a domain with attachments by Algorithm 2 (affpddl.planner.expansion): the result and the
    backend that answered its attachments (its notes explain the geometric decisions). With `explain`, a
    search that finds no plan returns its result (the trace says why) instead of ending the command."""
    from affpddl.planner.expansion import Expander
    from affpddl.semattach.interface import backend_for

    backend = backend_for(task.domain, task.problem, domain_file, problem_file, allow_code,
                          ignore_collisions=ignore_collisions)
    world = getattr(getattr(backend, "builtin", None), "world", None)
    _print_diagnostics(Diagnostic(Severity.WARNING, span, message) for message, span in getattr(world, "repairs", ()))
    expander = Expander(task.domain, task.problem, backend, timeout=timeout, max_expansions=max_expansions)
    return _search(expander.solve, domain_file, allow_none=explain), backend


@main.command()
@click.argument("domain", type=click.Path(dir_okay=False))
@click.argument("problem", type=click.Path(dir_okay=False))
@click.option("--format", "fmt", type=click.Choice(["text", "json"]), default="text", show_default=True)
@click.option("--timeout", type=click.FloatRange(min=0, min_open=True), help="Give up after this many seconds (exit 3).")
@click.option("--max-expansions", type=click.IntRange(min=1), help="Give up after this many expansions (exit 3).")
@click.option("--allow-code", is_flag=True, help="Let the domain's 'python:module:function' attachments be imported and run.")
@_command
def explain(domain: str, problem: str, fmt: str, timeout, max_expansions, allow_code: bool) -> None:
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
    result, backend = _semantic(task, domain, problem, allow_code, timeout, max_expansions, explain=True)
    if fmt == "json":
        data = {"plan": [{"action": n, "args": list(a)} for n, a in result.plan], "trace": trace_data(result.trace),
                "geometry": list(getattr(getattr(backend, "builtin", None), "notes", []))}
        click.echo(json.dumps(data, indent=2))
    else:
        click.echo(explain_text(result, getattr(getattr(backend, "builtin", None), "notes", [])), nl=False)
    if not result.found:  # the reasoning is the answer to "why no plan?"; the exit code still says so
        click.echo(f"affpddl: no plan exists: {result.reason}", err=True)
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
    result, backend = _semantic(task, domain, problem, allow_code, timeout, max_expansions,
                                ignore_collisions=ignore_collisions)
    return result, backend.builtin


@main.command()
@click.argument("domain", type=click.Path(dir_okay=False))
@click.argument("problem", type=click.Path(dir_okay=False))
@click.option("--tree", "tree_file", type=click.Path(dir_okay=False), help="Also write the tree that is run (BT.CPP XML).")
@click.option("--gif", "gif_file", type=click.Path(dir_okay=False), help="Record the run as an animated GIF.")
@click.option("--replans", type=click.IntRange(min=0), default=2, show_default=True,
              help="Re-plan from the observed state at most this many times when the tree fails.")
@click.option("--timeout", type=click.FloatRange(min=0, min_open=True), help="Planning time limit, each time (exit 3).")
@click.option("--max-expansions", type=click.IntRange(min=1), help="Planning expansion limit (exit 3).")
@click.option("--allow-code", is_flag=True, help="Let the domain's 'python:module:function' attachments be imported and run.")
@click.option("--ignore-collisions", is_flag=True,
              help="Diagnostic: plan and move as if a held tool had no collision geometry (the arm still avoids "
                   "obstacles); physics alone decides whether the tool passes.")
@_command
def simulate(domain, problem, tree_file, gif_file, replans, timeout, max_expansions, allow_code,
             ignore_collisions) -> None:
    """Plan, then run the tree in BehaviorTree.CPP with its leaves acting in a PyBullet world of the scene.

    Physics is on: the arm follows collision-free IK waypoints, a grasped tool is attached to the gripper,
    bodies move only when something touches them.  When the tree fails, the task is planned again from the
    observed state and the new tree run.  Prints each goal condition and whether it holds at the end.
    Exit 0 when every goal holds, 1 when not (or when no plan exists), 3 on a limit.
    --ignore-collisions is a diagnostic: plan and move as if a held tool had no collision geometry (the arm
    still avoids obstacles), so that physics alone decides whether a tool the planner rejects would pass.
    """
    from affpddl import api

    task = _load(domain, problem)
    if not task.domain.attachments or all(a.is_python for a in task.domain.attachments.values()):
        raise DiagnosticError([Diagnostic.at_file(
            domain, "this command needs a domain whose predicates are bound to the built-in geometric evaluators")])
    plan = _api_plan(task, domain, problem, 0.0, timeout=timeout, max_expansions=max_expansions,
                     allow_code=allow_code, ignore_collisions=ignore_collisions)
    if tree_file:
        _write(plan.xml(), tree_file)
        click.echo(f"wrote {tree_file}", err=True)
    outcome = api.simulate(plan.task, plan=plan, gif=gif_file, replans=replans, timeout=timeout)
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
        raise _Exit(exitcodes.NO_PLAN)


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
@click.option("--timeout", type=click.FloatRange(min=0, min_open=True), help="Planning time limit (exit 3).")
@click.option("--allow-code", is_flag=True, help="Let the domain's 'python:module:function' attachments be imported and run.")
@_command
def render(domain, problem, output, tree_file, eye, target, size, timeout, allow_code) -> None:
    """Plan, and draw the scene: the tool prototype (its length and width from Algorithm 1) at the hardest
    target, the chosen tool's contact region (red) and grasp point (green), the goal regions (blue)."""
    from affpddl.sim.render import Camera, default_camera, render_png
    from affpddl.sim.tree_svg import tree_png, tree_svg
    from affpddl.sim.overlays import planning_overlays
    from affpddl.sim.world import SimWorld

    width, height = (int(v) for v in _floats(size, 2, "--size"))
    eye_v, target_v = _floats(eye, 3, "--eye"), _floats(target, 3, "--target")
    task = _load(domain, problem)
    result, backend = _geometric(task, domain, problem, allow_code, timeout, None)
    with SimWorld.from_scene(task.problem.scene, Path(problem).resolve().parent) as sim:
        camera = default_camera(sim, width, height)
        if eye_v or target_v:
            camera = Camera(eye_v or camera.eye, target_v or camera.target, camera.up, width, height, camera.fov)
        render_png(sim, output, camera, planning_overlays(backend, result, task.domain))
    click.echo(f"wrote {output}", err=True)
    if tree_file:
        if tree_file.lower().endswith(".png"):
            tree_png(result.tree, tree_file)
        else:
            _write(tree_svg(result.tree), tree_file)
        click.echo(f"wrote {tree_file}", err=True)


@main.command()
def evaluators() -> None:
    """List the built-in evaluators an (:attachments ...) section can bind, and the robot models.

    Each evaluator's arguments are the kinds of scene entry it reads: a body,
    the robot or a region.  A relation evaluator's first kind is the tuple's
    entity, the others its parameters.
    """
    from affpddl.semattach.registry import EVALUATORS, ROBOT_MODELS

    width = max(len(name) for name in EVALUATORS)
    for spec in EVALUATORS.values():
        click.echo(f"{spec.name:<{width}}  {spec.kind:<9}  ({', '.join(spec.slots)})  {spec.summary}")
    click.echo("")
    for name, summary in ROBOT_MODELS.items():
        click.echo(f"robot model {name}: {summary}")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
