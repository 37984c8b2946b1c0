"""The one interface between the planner and semantic attachments.

    evaluate(evaluator, args, state) -> bool        is the attached predicate true?
    sample(evaluator, entity, params, state) -> [value, ...]
                                                    candidate values of a function relation

`evaluator` is the name the domain binds in `(:attachments ...)`: a built-in
(affpddl.model.registry) or 'python:module:function'.  A Python evaluator
is a function `fn(args, state) -> bool` (predicate) or
`fn(entity, params, state) -> list` (relation); it is imported only when the
user allows it (`--allow-code`), with the domain file's folder on the import
path.  The built-in geometric evaluators (affpddl.semattach.backend) plug
into the same calls; `backend_for` combines both for a task.
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path
from typing import Callable, Protocol

from affpddl.diagnostics import Diagnostic, DiagnosticError, Severity
from affpddl.model import model as m
from affpddl.model.state import State


class Backend(Protocol):
    def evaluate(self, evaluator: str, args: tuple[str, ...], state: State) -> bool: ...

    def sample(self, evaluator: str, entity: str, params: tuple, state: State) -> list[str]: ...


class Unavailable(Exception):
    """An evaluator the domain names cannot be used (not allowed, not importable, not built)."""


class FunctionBackend:
    """Evaluators given as Python callables, by evaluator name."""

    def __init__(self, predicates: dict[str, Callable], relations: dict[str, Callable] | None = None) -> None:
        self.predicates = predicates
        self.relations = relations or {}

    def evaluate(self, evaluator: str, args: tuple[str, ...], state: State) -> bool:
        return bool(self.predicates[evaluator](args, state))

    def sample(self, evaluator: str, entity: str, params: tuple, state: State) -> list[str]:
        return list(self.relations[evaluator](entity, params, state))


def python_backend(domain: m.Domain, domain_file: str | Path, allow_code: bool) -> FunctionBackend:
    """Import every 'python:module:function' evaluator of the domain (only with `allow_code`)."""
    refs = [a for a in domain.attachments.values() if a.is_python]
    if refs and not allow_code:
        a = refs[0]
        raise DiagnosticError([Diagnostic(
            Severity.ERROR, a.span,
            f"'{a.name}' is evaluated by Python code ({a.evaluator}); run with --allow-code to let affpddl import it",
        )])
    folder = str(Path(domain_file).resolve().parent)
    predicates: dict[str, Callable] = {}
    relations: dict[str, Callable] = {}
    for a in refs:
        module_name, _, function = a.evaluator[len("python:"):].partition(":")
        if folder not in sys.path:
            sys.path.insert(0, folder)
        try:
            fn = getattr(importlib.import_module(module_name), function)
        except (ImportError, AttributeError) as exc:
            raise DiagnosticError([Diagnostic(
                Severity.ERROR, a.span, f"cannot import {a.evaluator}: {exc}",
            )]) from None
        target = predicates if a.name.lower() in domain.predicates else relations
        target[a.evaluator] = fn
    return FunctionBackend(predicates, relations)


class CompositeBackend:
    """Evaluators by name: Python ones first, the rest built in."""

    def __init__(self, python: FunctionBackend, builtin: Backend | None) -> None:
        self.python = python
        self.builtin = builtin

    def _pick(self, evaluator: str, table: dict) -> Backend:
        if evaluator in table or self.builtin is None:
            return self.python
        return self.builtin

    def evaluate(self, evaluator: str, args: tuple[str, ...], state: State) -> bool:
        return self._pick(evaluator, self.python.predicates).evaluate(evaluator, args, state)

    def sample(self, evaluator: str, entity: str, params: tuple, state: State) -> list[str]:
        return self._pick(evaluator, self.python.relations).sample(evaluator, entity, params, state)


def backend_for(domain: m.Domain, problem: m.Problem, domain_file: str | Path, problem_file: str | Path,
                allow_code: bool, *, ignore_collisions: bool = False, physics=None) -> Backend:
    """The backend a task needs: its Python evaluators (only with `allow_code`) and, when it binds a
    built-in evaluator, the geometric backend over the problem's scene (meshes relative to the problem).
    `ignore_collisions` (a diagnostic, `affpddl simulate --ignore-collisions`): a held tool has no collision
    geometry in the backend's model (`Hand(..., collisions=False)`, affpddl.semattach.hand).  `physics`
    (`--physics-check`): a factory (scene, base folder) -> checker whose `check(backend, stroke, state)` must
    confirm every stroke the reach checks keep (affpddl.sim.physcheck.PhysicsCheck, passed in by the commands:
    the geometry layer does not import the simulator); None: off."""
    python = python_backend(domain, domain_file, allow_code)
    builtin = [a for a in domain.attachments.values() if not a.is_python]
    if not builtin:
        return python
    from affpddl.semattach.backend import GeometricBackend
    from affpddl.semattach.world import GeometryError

    scene = problem.scene
    if scene is None or scene.robot is None:
        a = builtin[0]
        raise DiagnosticError([Diagnostic(
            Severity.ERROR, problem.span,
            f"'{a.name}' is evaluated by the built-in geometric evaluator '{a.evaluator}', which needs the "
            f"problem's (:scene ...) with a robot",
        )])
    try:
        focus = tuple(dict.fromkeys(a for atom in m.atoms_of(problem.goal) for a in atom.args))
        base = Path(problem_file).resolve().parent
        geometric = GeometricBackend(scene, base, focus=focus, tool_collisions=not ignore_collisions,
                                     physics=None if physics is None else physics(scene, base))
    except GeometryError as exc:
        raise DiagnosticError([Diagnostic(Severity.ERROR, exc.span or problem.span, exc.message)]) from None
    return CompositeBackend(python, geometric)
