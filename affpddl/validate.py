"""A plan validator on the lifted model, independent of the grounder (so that it checks it).

    result = validate(task.domain, task.problem, read_plan(Path("plan.txt").read_text()))
    if not result.ok:
        print(result.message)   # "step 3 (move rooma roomc): precondition false: (connected rooma roomc) is false"

Semantics (those of VAL and the IPC): a state is the set of true ground atoms
(closed world); each step's action must exist, take the right number of
arguments, each an object of its parameter's type; its precondition is
evaluated in the current state as a full ADL formula (quantifiers over typed
objects); its effects, conditional and universal ones included, are all
evaluated in the state before it and applied deletes first, then adds; its
cost increases `(total-cost)` by a number or a function's value from the
problem's numeric :init.  After the last step the goal must hold.  The plan's
cost is the final `(total-cost)` when the task has costs (an action with an
`increase`, or a :metric over total-cost), else the number of steps.

A predicate bound to an attachment (geometry) is not a fact of the state:
`validate(..., oracle=fn)` asks `fn(step, atom)` for its truth before step
`step` (1-based; len(plan) + 1 for the goal) -- e.g. the geometric backend's
answer in the state the planner predicted there.  Without an oracle such
atoms are read from the state like any other.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from itertools import product

from affpddl.model import model as m

TOTAL_COST = "total-cost"

Plan = list[tuple[str, tuple[str, ...]]]


@dataclass(frozen=True)
class ValidationResult:
    ok: bool
    cost: float  # the final total-cost with costs, else the number of steps (of the steps applied, if not ok)
    steps: int  # how many steps were applied without fault
    message: str  # "plan valid: ..." or the first fault: "step N (action args): why" / "goal not reached: why"
    failed_step: int | None = None  # 1-based index of the step at fault; None if ok or the goal failed
    state: frozenset[m.Atom] = frozenset()  # the true atoms after the last step applied

    def __bool__(self) -> bool:
        return self.ok


# ------------------------------------------------------------- plan files --

_STEP = re.compile(r"\(([^()]*)\)")


def read_plan(text: str) -> Plan:
    """The steps of an IPC plan file: `(action arg ...)` per line, case kept, `;` comments.

    Lines of the form `0: (action args) [1]` (timestamped output) are read too;
    a line with text but no `( ... )` is an error naming it."""
    plan: Plan = []
    for number, line in enumerate(text.splitlines(), 1):
        body = line.split(";", 1)[0].strip()
        if not body:
            continue
        groups = _STEP.findall(body)
        rest = _STEP.sub(" ", body)
        if not groups or "(" in rest or ")" in rest:
            raise ValueError(f"line {number}: cannot read {line.strip()!r} as (action arg ...)")
        for group in groups:
            words = group.split()
            if not words:
                raise ValueError(f"line {number}: an empty step ()")
            plan.append((words[0], tuple(words[1:])))
    return plan


# ---------------------------------------------------------------- formulas --


def _term(t: str, s: dict[str, str]) -> str:
    return s.get(t, t) if t.startswith("?") else t


def _atom_text(atom: m.Atom, s: dict[str, str]) -> str:
    return f"({' '.join((atom.predicate, *(_term(a, s) for a in atom.args)))})"


def _type_text(types: tuple[str, ...]) -> str:
    return types[0] if len(types) == 1 else f"(either {' '.join(types)})"


def _vars_text(variables: tuple[m.Parameter, ...]) -> str:
    return " ".join(f"{p.name} - {_type_text(p.types)}" for p in variables)


def formula_text(c: m.Condition, s: dict[str, str] | None = None) -> str:
    """PDDL text of a condition, with the variables in `s` replaced by their objects."""
    s = s or {}
    if isinstance(c, m.Atom):
        return _atom_text(c, s)
    if isinstance(c, m.Equal):
        return f"(= {_term(c.left, s)} {_term(c.right, s)})"
    if isinstance(c, m.Not):
        return f"(not {formula_text(c.part, s)})"
    if isinstance(c, (m.And, m.Or)):
        word = "and" if isinstance(c, m.And) else "or"
        return f"({word}{''.join(' ' + formula_text(p, s) for p in c.parts)})"
    if isinstance(c, m.Imply):
        return f"(imply {formula_text(c.condition, s)} {formula_text(c.consequence, s)})"
    if isinstance(c, (m.Exists, m.Forall)):
        word = "exists" if isinstance(c, m.Exists) else "forall"
        inner = {k: v for k, v in s.items() if k not in {p.name for p in c.variables}}
        return f"({word} ({_vars_text(c.variables)}) {formula_text(c.body, inner)})"
    raise TypeError(f"unknown condition {c!r}")


class _World:
    """The objects of a task and formula evaluation over a state."""

    def __init__(self, domain: m.Domain, problem: m.Problem) -> None:
        self.domain = domain
        self.types = domain.types
        self.objects: dict[str, tuple[str, ...]] = dict(domain.constants)
        for name, types in problem.objects.items():
            self.objects.setdefault(name, types)
        self.by_key = {name.lower(): name for name in self.objects}
        self._of_type: dict[tuple[str, ...], list[str]] = {}
        self.oracle = None  # (step, atom) -> bool for attached predicates; see `validate`
        self.step = 0

    def of_type(self, types: tuple[str, ...]) -> list[str]:
        found = self._of_type.get(types)
        if found is None:
            found = self._of_type[types] = self.types.objects_of(types, self.objects)
        return found

    def assignments(self, variables: tuple[m.Parameter, ...], s: dict[str, str]):
        names = [p.name for p in variables]
        for values in product(*(self.of_type(p.types) for p in variables)):
            yield {**s, **dict(zip(names, values))}

    def holds(self, c: m.Condition, s: dict[str, str], state: set) -> bool:
        if isinstance(c, m.Atom):
            args = tuple(_term(a, s) for a in c.args)
            if self.oracle is not None and c.predicate.lower() in self.domain.attachments:
                return bool(self.oracle(self.step, m.Atom(c.predicate, args)))
            return (c.predicate.lower(), args) in state
        if isinstance(c, m.Equal):
            return _term(c.left, s) == _term(c.right, s)
        if isinstance(c, m.Not):
            return not self.holds(c.part, s, state)
        if isinstance(c, m.And):
            return all(self.holds(p, s, state) for p in c.parts)
        if isinstance(c, m.Or):
            return any(self.holds(p, s, state) for p in c.parts)
        if isinstance(c, m.Imply):
            return not self.holds(c.condition, s, state) or self.holds(c.consequence, s, state)
        if isinstance(c, m.Exists):
            return any(self.holds(c.body, b, state) for b in self.assignments(c.variables, s))
        if isinstance(c, m.Forall):
            return all(self.holds(c.body, b, state) for b in self.assignments(c.variables, s))
        raise TypeError(f"unknown condition {c!r}")

    def why_false(self, c: m.Condition, s: dict[str, str], state: set, negated: bool = False) -> str:
        """Why `c` (or `not c` when `negated`) is false in `state`: the smallest part at fault."""
        if isinstance(c, m.Atom):
            return f"{_atom_text(c, s)} is {'true' if negated else 'false'}"
        if isinstance(c, m.Equal):
            left, right = _term(c.left, s), _term(c.right, s)
            return f"{left} and {right} are the same object" if negated else f"{left} and {right} are different objects"
        if isinstance(c, m.Not):
            return self.why_false(c.part, s, state, not negated)
        conjunctive = isinstance(c, m.And) != negated if isinstance(c, (m.And, m.Or)) else None
        if conjunctive is True:  # (and ...) or (not (or ...)): the first part at fault
            for p in c.parts:
                if self.holds(p, s, state) == negated:
                    return self.why_false(p, s, state, negated)
        if conjunctive is False:
            text = formula_text(c, s)
            return f"every part of {text} holds" if negated else f"no part of {text} holds"
        if isinstance(c, m.Imply):
            if not negated:
                return f"{formula_text(c.condition, s)} holds, but " + self.why_false(c.consequence, s, state)
            return f"{formula_text(c, s)} holds"
        if isinstance(c, (m.Exists, m.Forall)):
            universal = isinstance(c, m.Forall) != negated
            if universal:  # a counterexample
                for b in self.assignments(c.variables, s):
                    if self.holds(c.body, b, state) == negated:
                        where = ", ".join(f"{p.name} = {b[p.name]}" for p in c.variables)
                        return f"for {where}: " + self.why_false(c.body, b, state, negated)
            text = formula_text(c.body, {k: v for k, v in s.items() if k not in {p.name for p in c.variables}})
            if negated:
                return f"{formula_text(c, s)} holds"
            return f"no {_vars_text(c.variables)} satisfies {text}"
        return f"{formula_text(c, s)} is {'true' if negated else 'false'}"


def _mentions_total_cost(expr) -> bool:
    if isinstance(expr, m.FunctionTerm):
        return expr.name.lower() == TOTAL_COST
    if isinstance(expr, m.MetricOp):
        return any(_mentions_total_cost(a) for a in expr.args)
    return False


def validate(domain: m.Domain, problem: m.Problem, plan: Plan, *, oracle=None) -> ValidationResult:
    """Apply `plan` to the problem's initial state and check the goal; the first fault is reported.
    `oracle(step, atom)`: the truth of attached predicates (see the module docstring)."""
    world = _World(domain, problem)
    world.oracle = oracle
    actions = {a.name.lower(): a for a in domain.actions}
    has_costs = any(a.costs for a in domain.actions) or (
        problem.metric is not None and _mentions_total_cost(problem.metric.expression)
    )
    state: set[tuple[str, tuple[str, ...]]] = {(a.predicate.lower(), a.args) for a in problem.init}
    numbers: dict[tuple[str, tuple[str, ...]], float] = {
        (f.target.name.lower(), f.target.args): f.value for f in problem.numeric_init
    }
    numbers.setdefault((TOTAL_COST, ()), 0.0)

    def cost_so_far(steps: int) -> float:
        return numbers[(TOTAL_COST, ())] if has_costs else float(steps)

    def atoms() -> frozenset[m.Atom]:
        return frozenset(m.Atom(domain.predicates[key].name, args) for key, args in state)

    def fail(index: int, step_text: str, why: str) -> ValidationResult:
        return ValidationResult(
            False, cost_so_far(index - 1), index - 1, f"step {index} {step_text}: {why}", index, atoms()
        )

    for index, (name, args) in enumerate(plan, 1):
        world.step = index
        step_text = f"({' '.join((name, *args))})"
        action = actions.get(name.lower())
        if action is None:
            return fail(index, step_text, f"unknown action '{name}'")
        if len(args) != len(action.params):
            n = len(action.params)
            return fail(
                index, step_text,
                f"wrong arity: action '{action.name}' takes {n} argument{'' if n == 1 else 's'}, but {len(args)} "
                f"{'is' if len(args) == 1 else 'are'} given",
            )
        s: dict[str, str] = {}
        for i, (arg, param) in enumerate(zip(args, action.params), 1):
            obj = world.by_key.get(arg.lower())
            if obj is None:
                return fail(index, step_text, f"argument {i} '{arg}' is not an object of the problem")
            its = world.objects[obj]
            if not world.types.is_subtype(its, param.types):
                return fail(
                    index, step_text,
                    f"argument {i} '{obj}' of action '{action.name}' ({param.name}) must be of type "
                    f"'{_type_text(param.types)}', but it is of type '{_type_text(its)}'",
                )
            s[param.name] = obj
        if not world.holds(action.precondition, s, state):
            return fail(index, step_text, "precondition false: " + world.why_false(action.precondition, s, state))

        adds: set = set()
        deletes: set = set()
        for e in action.effects:
            for b in world.assignments(e.variables, s) if e.variables else (s,):
                if world.holds(e.condition, b, state):
                    atom = (e.atom.predicate.lower(), tuple(_term(a, b) for a in e.atom.args))
                    (deletes if e.negated else adds).add(atom)
        increases: list[tuple[tuple[str, tuple[str, ...]], float]] = []
        for c in action.costs:
            for b in world.assignments(c.variables, s) if c.variables else (s,):
                if not world.holds(c.condition, b, state):
                    continue
                amount = c.amount
                if isinstance(amount, m.FunctionTerm):
                    key = (amount.name.lower(), tuple(_term(a, b) for a in amount.args))
                    if key not in numbers:
                        text = f"({' '.join((amount.name, *key[1]))})"
                        return fail(index, step_text, f"the cost {text} has no value in the problem's :init")
                    amount = numbers[key]
                target = (c.target.name.lower(), tuple(_term(a, b) for a in c.target.args))
                if target not in numbers:
                    text = f"({' '.join((c.target.name, *target[1]))})"
                    return fail(index, step_text, f"{text} is increased, but it has no value in the problem's :init")
                increases.append((target, amount))
        state -= deletes
        state |= adds
        for target, amount in increases:
            numbers[target] += amount

    steps = len(plan)
    cost = cost_so_far(steps)
    world.step = steps + 1
    if not world.holds(problem.goal, {}, state):
        why = "goal not reached: " + world.why_false(problem.goal, {}, state)
        return ValidationResult(False, cost, steps, why, None, atoms())
    unit = "" if has_costs else " (unit costs: the plan's length)"
    message = f"plan valid: {steps} step{'' if steps == 1 else 's'}, cost {cost:g}{unit}"
    return ValidationResult(True, cost, steps, message, None, atoms())
