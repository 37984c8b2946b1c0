"""Reading a task: files -> AST -> checked model, with every diagnostic collected.

`load` is what every command calls.  It parses the domain and the problem (a
syntax error in one does not stop the other from being read), compiles them,
and raises `DiagnosticError` carrying all diagnostics, warnings included, if
any error was found.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from affpddl.diagnostics import Diagnostic, DiagnosticError, Diagnostics, Source
from affpddl.grammar import ast
from affpddl.grammar.parser import parse_source
from affpddl.model import model as m
from affpddl.model.compile import compile_domain, compile_problem


@dataclass(frozen=True)
class Task:
    domain: m.Domain
    problem: m.Problem | None
    diagnostics: tuple[Diagnostic, ...]  # warnings (there are no errors in a loaded task)


def _parse(path: str | Path, want: type, diagnostics: Diagnostics):
    try:
        source = Source.read(path)
        tree = parse_source(source, diagnostics)
    except DiagnosticError as exc:
        return None, exc.diagnostics
    if not isinstance(tree, want):
        found = "a problem" if isinstance(tree, ast.Problem) else "a domain"
        expected = "a domain" if want is ast.Domain else "a problem"
        diagnostics.error(tree.span, f"expected {expected} file, but this is {found}")
        return None, []
    return tree, []


def load(domain_path: str | Path, problem_path: str | Path | None = None) -> Task:
    diagnostics = Diagnostics()
    domain_ast, fatal = _parse(domain_path, ast.Domain, diagnostics)
    problem_ast = None
    fatal_problem: list[Diagnostic] = []
    if problem_path is not None:
        problem_diags = Diagnostics()
        problem_ast, fatal_problem = _parse(problem_path, ast.Problem, problem_diags)
        problem_items = list(problem_diags)
    else:
        problem_items = []
    if domain_ast is None:
        _fail(diagnostics, fatal, problem_items, fatal_problem)
    domain = compile_domain(domain_ast, diagnostics)
    problem = None
    if problem_ast is not None:
        diagnostics.extend(problem_items)
        problem_items = []
        if not diagnostics.has_errors:
            problem = compile_problem(problem_ast, domain, diagnostics)
        else:
            # The domain has errors: check the problem against what compiled, to
            # report its own faults too, but do not hand out a model.
            compile_problem(problem_ast, domain, diagnostics)
    if diagnostics.has_errors or fatal_problem:
        _fail(diagnostics, [], problem_items, fatal_problem)
    return Task(domain, problem, tuple(diagnostics.sorted()))


def _fail(diagnostics: Diagnostics, fatal, problem_items, fatal_problem) -> None:
    items = list(diagnostics.sorted()) if not fatal else list(fatal)
    seen = set(map(id, items))
    for d in list(problem_items) + list(fatal_problem):
        if id(d) not in seen:
            items.append(d)
    raise DiagnosticError(items)
