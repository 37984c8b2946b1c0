"""Plain PDDL out of the checked model, for other planners.

`plain_domain` / `plain_problem` strip the semantics extension (properties,
relations, attachments, RelationTuples, the scene) and state the requirements
the file really uses; `domain_text` / `problem_text` print a model as PDDL that
Fast Downward's translator and the `pddl` package read (but for two limits of
the latter, see tests/test_export.py).  Reading the printed text back gives the
same plain model.
"""

from __future__ import annotations

import dataclasses

from affpddl.model import model as m
from affpddl.model import requirements as req

_ORDER = (
    ":strips", ":typing", ":negative-preconditions", ":disjunctive-preconditions", ":equality",
    ":existential-preconditions", ":universal-preconditions", ":quantified-preconditions",
    ":conditional-effects", ":adl", ":action-costs",
)


def _requirements(declared: tuple[str, ...], used: frozenset[str], has_functions: bool) -> tuple[str, ...]:
    """Declared flags plus every used one they do not cover.

    Dropped: :semantics, and the flags of features affpddl does not read
    (:fluents, :numeric-fluents, :durative-actions, ...), which a model cannot
    use; Fast Downward's translator rejects all of them.  Functions here are
    only ever action costs, and IPC-2008 :action-costs covers static cost
    functions with arguments (elevators' travel-slow), so that is the flag
    declared for them.  (The `pddl` package wants :numeric-fluents for such
    functions, which Fast Downward refuses: no one file satisfies both.)
    """
    flags = [f for f in declared if f in req.SUPPORTED and f != ":semantics"]
    covered = req.closure(flags)
    wanted = set(used)
    if has_functions:
        wanted.add(":action-costs")
    for flag in _ORDER:
        if flag in wanted and flag not in covered and flag != ":strips":
            flags.append(flag)
            covered = req.closure(flags)
    return tuple(flags) or (":strips",)


def plain_domain(domain: m.Domain) -> m.Domain:
    return dataclasses.replace(
        domain,
        requirements=_requirements(domain.requirements, domain.used_requirements, bool(domain.functions)),
        predicates={k: dataclasses.replace(p, semantics=()) for k, p in domain.predicates.items()},
        actions=tuple(dataclasses.replace(a, semantics=()) for a in domain.actions),
        properties={},
        relations=(),
        attachments={},
        used_requirements=domain.used_requirements - {":semantics"},
    )


def plain_problem(problem: m.Problem, domain: m.Domain) -> m.Problem:
    used = problem_features(problem)
    return dataclasses.replace(
        problem,
        requirements=_requirements(problem.requirements, used, False) if (problem.requirements or used) else (),
        scene=None,
    )


def problem_features(problem: m.Problem) -> frozenset[str]:
    """The requirement flags a problem's own text needs (its goal, its numbers)."""
    used: set[str] = set()
    _condition_features(problem.goal, used)
    if problem.objects and any(t != (m.OBJECT,) for t in problem.objects.values()):
        used.add(":typing")
    if problem.numeric_init or problem.metric is not None:
        used.add(":action-costs")
    return frozenset(used)


def _condition_features(c: m.Condition, used: set[str]) -> None:
    if isinstance(c, m.Not):
        used.add(":negative-preconditions" if isinstance(c.part, (m.Atom, m.Equal)) else ":disjunctive-preconditions")
        _condition_features(c.part, used)
    elif isinstance(c, (m.And, m.Or)):
        if isinstance(c, m.Or):
            used.add(":disjunctive-preconditions")
        for p in c.parts:
            _condition_features(p, used)
    elif isinstance(c, m.Imply):
        used.add(":disjunctive-preconditions")
        _condition_features(c.condition, used)
        _condition_features(c.consequence, used)
    elif isinstance(c, (m.Exists, m.Forall)):
        used.add(":existential-preconditions" if isinstance(c, m.Exists) else ":universal-preconditions")
        if any(v.types != (m.OBJECT,) for v in c.variables):
            used.add(":typing")
        _condition_features(c.body, used)
    elif isinstance(c, m.Equal):
        used.add(":equality")


# ----------------------------------------------------------------- printing --


def _num(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else repr(float(x))


def _typed(names_types, indent: str) -> str:
    """`a b - t` groups, in order, one group per line after the first.

    Untyped names go last: written before a typed group, `a b - t` would give
    them that group's type."""
    names_types = list(names_types)
    names_types = [nt for nt in names_types if nt[1] != (m.OBJECT,)] + [nt for nt in names_types if nt[1] == (m.OBJECT,)]
    groups: list[tuple[tuple[str, ...], list[str]]] = []
    for name, types in names_types:
        if groups and groups[-1][0] == types:
            groups[-1][1].append(name)
        else:
            groups.append((types, [name]))
    parts = []
    for types, names in groups:
        if types == (m.OBJECT,):
            parts.append(" ".join(names))
        else:
            parts.append(f"{' '.join(names)} - {_type(types)}")
    return f"\n{indent}".join(parts)


def _type(types: tuple[str, ...]) -> str:
    return types[0] if len(types) == 1 else f"(either {' '.join(types)})"


def _params(params: tuple[m.Parameter, ...]) -> str:
    return " ".join(f"{p.name} - {_type(p.types)}" if p.types != (m.OBJECT,) else p.name for p in params)


def condition_text(c: m.Condition) -> str:
    if isinstance(c, m.Atom):
        return str(c)
    if isinstance(c, m.Equal):
        return f"(= {c.left} {c.right})"
    if isinstance(c, m.Not):
        return f"(not {condition_text(c.part)})"
    if isinstance(c, (m.And, m.Or)):
        word = "and" if isinstance(c, m.And) else "or"
        return f"({word}{''.join(' ' + condition_text(p) for p in c.parts)})"
    if isinstance(c, m.Imply):
        return f"(imply {condition_text(c.condition)} {condition_text(c.consequence)})"
    word = "exists" if isinstance(c, m.Exists) else "forall"
    return f"({word} ({_params(c.variables)}) {condition_text(c.body)})"


def _fterm(t: m.FunctionTerm) -> str:
    return f"({' '.join((t.name, *t.args))})"


def _wrap(text: str, variables, condition) -> str:
    if condition != m.TRUTH:
        text = f"(when {condition_text(condition)} {text})"
    if variables:
        text = f"(forall ({_params(variables)}) {text})"
    return text


def effect_text(action: m.Action) -> str:
    parts = [_wrap(f"(not {e.atom})" if e.negated else str(e.atom), e.variables, e.condition) for e in action.effects]
    for cost in action.costs:
        amount = _num(cost.amount) if isinstance(cost.amount, (int, float)) else _fterm(cost.amount)
        parts.append(_wrap(f"(increase {_fterm(cost.target)} {amount})", cost.variables, cost.condition))
    if len(parts) == 1:
        return parts[0]
    return "(and" + "".join(f"\n      {p}" for p in parts) + ")"


def domain_text(domain: m.Domain) -> str:
    out = [f"(define (domain {domain.name})"]
    if domain.requirements:
        out.append(f"  (:requirements {' '.join(domain.requirements)})")
    types = [(t.name, t.parents) for k, t in domain.types.types.items() if k != m.OBJECT]
    if types:
        out.append(f"  (:types {_typed(types, '         ')})")
    if domain.constants:
        out.append(f"  (:constants {_typed(domain.constants.items(), '             ')})")
    if domain.predicates:
        preds = [f"({' '.join((p.name, _params(p.params))).rstrip()})" for p in domain.predicates.values()]
        out.append("  (:predicates" + "".join(f"\n    {p}" for p in preds) + ")")
    if domain.functions:
        fns = [f"({' '.join((f.name, _params(f.params))).rstrip()}) - number" for f in domain.functions.values()]
        out.append("  (:functions" + "".join(f"\n    {f}" for f in fns) + ")")
    for action in domain.actions:
        lines = [f"  (:action {action.name}", f"    :parameters ({_params(action.params)})"]
        if action.precondition != m.TRUTH:
            lines.append(f"    :precondition {condition_text(action.precondition)}")
        lines.append(f"    :effect {effect_text(action)}" if action.effects or action.costs else "    :effect (and)")
        out.append("\n".join(lines) + ")")
    return "\n".join(out) + ")\n"


def _metric_text(e) -> str:
    if isinstance(e, (int, float)):
        return _num(e)
    if isinstance(e, m.FunctionTerm):
        return _fterm(e)
    return f"({e.op} {' '.join(_metric_text(a) for a in e.args)})"


def problem_text(problem: m.Problem) -> str:
    out = [f"(define (problem {problem.name})", f"  (:domain {problem.domain_name})"]
    if problem.requirements:
        out.append(f"  (:requirements {' '.join(problem.requirements)})")
    if problem.objects:
        out.append(f"  (:objects {_typed(problem.objects.items(), '            ')})")
    facts = [str(a) for a in problem.init] + [f"(= {_fterm(f.target)} {_num(f.value)})" for f in problem.numeric_init]
    out.append("  (:init" + "".join(f"\n    {f}" for f in facts) + ")")
    out.append(f"  (:goal {condition_text(problem.goal)})")
    if problem.metric is not None:
        direction = "minimize" if problem.metric.minimize else "maximize"
        out.append(f"  (:metric {direction} {_metric_text(problem.metric.expression)})")
    return "\n".join(out) + ")\n"
