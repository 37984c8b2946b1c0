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
    """The file's AST, or None when it cannot be read or parsed (the fault is in `diagnostics`)."""
    try:
        tree = parse_source(Source.read(path), diagnostics)
    except DiagnosticError as exc:
        known = {id(d) for d in diagnostics}  # a parse error is already collected; an unreadable file is not
        diagnostics.extend(d for d in exc.diagnostics if id(d) not in known)
        return None
    if not isinstance(tree, want):
        found = "a problem" if isinstance(tree, ast.Problem) else "a domain"
        expected = "a domain" if want is ast.Domain else "a problem"
        diagnostics.error(tree.span, f"expected {expected} file, but this is {found}")
        return None
    return tree


def load(domain_path: str | Path, problem_path: str | Path | None = None) -> Task:
    diagnostics = Diagnostics()
    domain_ast = _parse(domain_path, ast.Domain, diagnostics)
    problem_ast = _parse(problem_path, ast.Problem, diagnostics) if problem_path is not None else None
    if domain_ast is None:
        raise DiagnosticError(diagnostics.sorted())
    domain = compile_domain(domain_ast, diagnostics)
    # A problem is checked even when its domain has errors, to report its own
    # faults in the same run; no model is handed out then.
    problem = compile_problem(problem_ast, domain, diagnostics) if problem_ast is not None else None
    if diagnostics.has_errors or (problem_path is not None and problem_ast is None):
        raise DiagnosticError(diagnostics.sorted())
    return Task(domain, problem, tuple(diagnostics.sorted()))
