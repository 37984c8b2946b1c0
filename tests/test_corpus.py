"""Every domain and problem of the IPC corpus loads (warnings allowed, no error)."""

from __future__ import annotations

from affpddl.diagnostics import DiagnosticError
from affpddl.frontend import load


def test_every_file_of_the_domain_loads(ipc_domain):
    failures = []
    try:
        load(ipc_domain.domain)
    except DiagnosticError as exc:
        failures.append(_first(exc))
    for problem in ipc_domain.problems:
        try:
            task = load(ipc_domain.domain, problem)
        except DiagnosticError as exc:
            failures.append(_first(exc))
            continue
        assert task.problem is not None
    assert ipc_domain.problems, f"{ipc_domain.name} has no problems"
    assert not failures, "\n".join(failures)


def _first(exc: DiagnosticError) -> str:
    errors = [d for d in exc.diagnostics if d.is_error] or list(exc.diagnostics)
    return errors[0].render() if errors else str(exc)
