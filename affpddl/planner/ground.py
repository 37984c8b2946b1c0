"""Grounding: the checked (lifted) model -> the ground task of `affpddl.planner.task`.

    task = ground(domain, problem, keep_fluent=frozenset({"canreachobj"}))

The steps, in order:

1. Objects are the domain's constants and the problem's objects, in declaration
   order; a type's objects include those of its subtypes, `(either a b)` is the
   union.
2. A predicate is *static* when no effect of any action (plain or conditional)
   names it and it is not in `keep_fluent` (lower-case names: the predicates the
   semantic layer evaluates by attachments or changes through RelationTuples).
   Static atoms are evaluated from the initial state, `=` at grounding time.
3. Each action is instantiated by a join: its parameters are bound in an order
   chosen so that the static atoms of the top-level conjunction of its
   precondition generate the bindings (an index lookup on the already bound
   positions), and static literals and (in)equalities filter them as soon as
   their variables are bound.  Only the parameters that no static atom
   constrains range over all objects of their type.  Forall effects are bound
   the same way, by the static atoms of their condition.
4. Each instance's precondition is simplified (true/false propagation,
   quantifiers expanded over typed objects) and turned into DNF; each disjunct
   is one `GroundAction` variant.  An effect condition with k disjuncts gives k
   `GroundEffect`s with the same literal.  A formula with more than `dnf_cap`
   disjuncts is a `GroundingError` naming it.
5. Relaxed reachability (delete relaxation; `not p` is reachable when p is false
   initially or some reachable action may delete it; atoms of `keep_fluent`
   predicates that no effect changes may be true or false) prunes actions,
   variants and effects that can never apply, atoms that can never be true, and
   atoms that are true initially and can never be deleted (these join the
   static facts).  The remaining atoms are numbered densely, ordered by
   predicate declaration and then by the declaration order of their arguments.

Everything is deterministic: actions follow the declaration order of the
schemas, and within a schema the declaration order of the objects bound to its
parameters (the first parameter varying slowest).

A `deadline` (affpddl.planner.limits) is checked every few hundred join steps,
instances and reached actions: when the time is up, `SearchLimit` is raised.
"""

from __future__ import annotations

from itertools import product
from typing import Iterator

from affpddl.model import model as m
from affpddl.planner.limits import NO_DEADLINE, Deadline
from affpddl.planner.task import GroundAction, GroundEffect, GroundTask

DNF_CAP = 1024  # disjuncts per formula
TOTAL_COST = "total-cost"
PHASE = "while grounding the task"


class GroundingError(ValueError):
    """The task cannot be grounded: a formula too large in DNF, a cost without a value, ..."""


# ------------------------------------------------------------------ formulas --
#
# Lifted formulas in negation normal form, as tuples:
#   ("lit", negated, key, name, args)   key: predicate lower-case, name: as declared
#   ("eq", negated, left, right)
#   ("and", parts) / ("or", parts)
#   ("forall", vars, body) / ("exists", vars, body)   vars: ((name, objects), ...)
#   True / False
#
# Ground formulas: True, False, an int literal (2 * atom + negated), or
#   ("and", parts) / ("or", parts) whose parts are not constants.


def _conj(parts: list) -> object:
    out = []
    for p in parts:
        if p is False:
            return False
        if p is True:
            continue
        if isinstance(p, tuple) and p[0] == "and":
            out.extend(p[1])
        else:
            out.append(p)
    if not out:
        return True
    return out[0] if len(out) == 1 else ("and", tuple(out))


def _disj(parts: list) -> object:
    out = []
    for p in parts:
        if p is True:
            return True
        if p is False:
            continue
        if isinstance(p, tuple) and p[0] == "or":
            out.extend(p[1])
        else:
            out.append(p)
    if not out:
        return False
    return out[0] if len(out) == 1 else ("or", tuple(out))


def _vars_of(node) -> set[str]:
    """The variables of a lifted literal ('lit' or 'eq')."""
    if node[0] == "lit":
        return {a for a in node[4] if a[0] == "?"}
    return {a for a in (node[2], node[3]) if a[0] == "?"}


def _ground_and(parts) -> object:
    """Conjunction of ground parts, flattened, deduplicated, with complementary literals found."""
    lits: set[int] = set()
    out: list = []
    for p in parts:
        if p is True:
            continue
        if p is False:
            return False
        if isinstance(p, int):
            if p in lits:
                continue
            if p ^ 1 in lits:
                return False
            lits.add(p)
            out.append(p)
        elif p[0] == "and":
            for q in p[1]:
                if isinstance(q, int):
                    if q in lits:
                        continue
                    if q ^ 1 in lits:
                        return False
                    lits.add(q)
                out.append(q)
        else:
            out.append(p)
    if not out:
        return True
    return out[0] if len(out) == 1 else ("and", tuple(out))


def _ground_or(parts) -> object:
    lits: set[int] = set()
    out: list = []
    for p in parts:
        if p is False:
            continue
        if p is True:
            return True
        if isinstance(p, int):
            if p in lits:
                continue
            if p ^ 1 in lits:
                return True
            lits.add(p)
            out.append(p)
        elif p[0] == "or":
            for q in p[1]:
                if isinstance(q, int):
                    if q in lits:
                        continue
                    if q ^ 1 in lits:
                        return True
                    lits.add(q)
                out.append(q)
        else:
            out.append(p)
    if not out:
        return False
    return out[0] if len(out) == 1 else ("or", tuple(out))


def _absorb(clauses: list[frozenset]) -> list[frozenset]:
    """Drop repeated clauses and clauses that contain another one; keep the order."""
    unique = list(dict.fromkeys(clauses))
    if len(unique) < 2:
        return unique
    by_size = sorted(unique, key=len)
    if not by_size[0]:
        return [frozenset()]
    kept: set[frozenset] = set()
    kept_list: list[frozenset] = []
    for c in by_size:
        if not any(k <= c for k in kept_list):
            kept.add(c)
            kept_list.append(c)
    return [c for c in unique if c in kept]


class _TooBig(Exception):
    pass


def _dnf(g, cap: int) -> list[frozenset]:
    """The DNF of a ground formula as clauses (frozensets of literals); [] is false."""
    if g is True:
        return [frozenset()]
    if g is False:
        return []
    if isinstance(g, int):
        return [frozenset((g,))]
    tag, parts = g
    if tag == "and":
        lits = [p for p in parts if isinstance(p, int)]
        acc = [frozenset(lits)]
        for p in parts:
            if isinstance(p, int):
                continue
            d = _dnf(p, cap)
            if not d:
                return []
            new: list[frozenset] = []
            seen: set[frozenset] = set()
            for c in acc:
                for e in d:
                    if any(l ^ 1 in c for l in e):
                        continue
                    u = c | e
                    if u not in seen:
                        seen.add(u)
                        new.append(u)
                if len(new) > 4 * cap:
                    raise _TooBig
            acc = _absorb(new)
            if not acc:
                return []
            if len(acc) > cap:
                raise _TooBig
        return acc
    out: list[frozenset] = []
    for p in parts:
        out.extend(_dnf(p, cap))
        if len(out) > 4 * cap:
            raise _TooBig
    out = _absorb(out)
    if len(out) > cap:
        raise _TooBig
    return out


# ------------------------------------------------------------------- grounder --


class _Schema:
    """An action prepared for grounding: its precondition and effects in NNF, with join plans."""

    __slots__ = ("action", "order", "pre", "plan", "literals", "complex", "effects", "costs")

    def __init__(self, action, order, pre, plan, literals, complex_, effects, costs):
        self.action = action
        self.order = order  # parameter names
        self.pre = pre
        self.plan = plan
        # The precondition's top-level conjunction without its static literals and (in)equalities,
        # which the join guarantees: fluent literals as (name, args, negated), and the other parts.
        self.literals = literals
        self.complex = complex_
        self.effects = effects  # [(Effect, condition NNF, join plan or None)]
        self.costs = costs  # [(CostEffect, condition NNF, join plan or None)]


class _RawAction:
    __slots__ = ("schema", "args", "variants", "effects")

    def __init__(self, schema: _Schema, args: tuple[str, ...], variants: list[frozenset]):
        self.schema = schema
        self.args = args
        self.variants = variants  # the DNF of the precondition
        self.effects: list[tuple[frozenset, int]] | None = None  # computed once the action is reached

    def binding(self) -> dict[str, str]:
        return dict(zip(self.schema.order, self.args))


class _Grounder:
    def __init__(self, domain: m.Domain, problem: m.Problem, keep_fluent: frozenset[str], dnf_cap: int,
                 deadline: Deadline = NO_DEADLINE) -> None:
        self.deadline = deadline
        self._ticks = 0  # the clock is read every 256 ticks
        self.domain = domain
        self.problem = problem
        self.cap = dnf_cap
        self.keep = frozenset(k.lower() for k in keep_fluent)

        objects: dict[str, tuple[str, ...]] = dict(domain.constants)
        for name, types in problem.objects.items():
            objects.setdefault(name, types)
        self.objects = objects
        self.object_index = {name: i for i, name in enumerate(objects)}
        self._typed: dict[tuple[str, ...], tuple[str, ...]] = {}

        self.effect_preds = {e.atom.predicate.lower() for a in domain.actions for e in a.effects}
        self.fluent = self.effect_preds | self.keep
        self.pred_order = {key: i for i, key in enumerate(domain.predicates)}

        self.static: dict[str, set[tuple[str, ...]]] = {}
        self.static_atoms: list[m.Atom] = []
        for atom in problem.init:
            key = atom.predicate.lower()
            if key not in self.fluent:
                self.static.setdefault(key, set()).add(atom.args)
                self.static_atoms.append(m.Atom(atom.predicate, atom.args))
        self._index: dict[tuple[str, tuple[int, ...]], dict[tuple, list[tuple]]] = {}

        self.atom_ids: dict[tuple[str, tuple[str, ...]], int] = {}
        self.atom_keys: list[tuple[str, tuple[str, ...]]] = []
        self.numeric = {(f.target.name.lower(), f.target.args): f.value for f in problem.numeric_init}

    # ---------------------------------------------------------- objects --
    def typed(self, types: tuple[str, ...]) -> tuple[str, ...]:
        found = self._typed.get(types)
        if found is None:
            found = self._typed[types] = tuple(self.domain.types.objects_of(types, self.objects))
        return found

    def intern(self, name: str, args: tuple[str, ...]) -> int:
        key = (name, args)
        i = self.atom_ids.get(key)
        if i is None:
            i = self.atom_ids[key] = len(self.atom_keys)
            self.atom_keys.append(key)
        return i

    # ---------------------------------------------------------- lifted NNF --
    def nnf(self, c: m.Condition, negated: bool = False):
        if isinstance(c, m.Atom):
            return ("lit", negated, c.predicate.lower(), c.predicate, c.args)
        if isinstance(c, m.Equal):
            return ("eq", negated, c.left, c.right)
        if isinstance(c, m.Not):
            return self.nnf(c.part, not negated)
        if isinstance(c, m.And):
            parts = [self.nnf(p, negated) for p in c.parts]
            return _disj(parts) if negated else _conj(parts)
        if isinstance(c, m.Or):
            parts = [self.nnf(p, negated) for p in c.parts]
            return _conj(parts) if negated else _disj(parts)
        if isinstance(c, m.Imply):
            if negated:
                return _conj([self.nnf(c.condition), self.nnf(c.consequence, True)])
            return _disj([self.nnf(c.condition, True), self.nnf(c.consequence)])
        if isinstance(c, (m.Exists, m.Forall)):
            variables = tuple((p.name, self.typed(p.types)) for p in c.variables)
            body = self.nnf(c.body, negated)
            if body is True or body is False:
                # forall over no objects is true, exists over none false, whatever the body
                if all(objs for _, objs in variables):
                    return body
            universal = isinstance(c, m.Forall) != negated
            return ("forall" if universal else "exists", variables, body)
        raise TypeError(f"unknown condition {c!r}")

    # ------------------------------------------------------------ instances --
    def inst(self, node, s: dict[str, str]):
        """The ground, simplified formula of lifted `node` under the substitution `s`."""
        if node is True or node is False:
            return node
        tag = node[0]
        if tag == "lit":
            args = tuple(s[a] if a[0] == "?" else a for a in node[4])
            key = node[2]
            if key in self.fluent:
                return 2 * self.intern(node[3], args) + node[1]
            facts = self.static.get(key)
            return (facts is not None and args in facts) != node[1]
        if tag == "eq":
            left = s[node[2]] if node[2][0] == "?" else node[2]
            right = s[node[3]] if node[3][0] == "?" else node[3]
            return (left == right) != node[1]
        if tag == "and":
            out = []
            for p in node[1]:
                g = self.inst(p, s)
                if g is False:
                    return False
                out.append(g)
            return _ground_and(out)
        if tag == "or":
            out = []
            for p in node[1]:
                g = self.inst(p, s)
                if g is True:
                    return True
                out.append(g)
            return _ground_or(out)
        variables, body = node[1], node[2]
        names = [v for v, _ in variables]
        universal = tag == "forall"
        out = []
        inner = dict(s)
        for values in product(*(objs for _, objs in variables)):
            self._ticks += 1
            if not self._ticks & 255:
                self.deadline.check(PHASE)
            inner.update(zip(names, values))
            g = self.inst(body, inner)
            if universal and g is False:
                return False
            if not universal and g is True:
                return True
            out.append(g)
        return _ground_and(out) if universal else _ground_or(out)

    # ---------------------------------------------------------------- joins --
    def plan_join(self, variables: list[tuple[str, tuple[str, ...]]], bound: set[str], formula):
        """Steps that bind `variables` (name, objects), given the variables in `bound`.

        The static atoms of the top-level conjunction of `formula` generate
        bindings; its static literals and (in)equalities filter them."""
        conjuncts = list(formula[1]) if isinstance(formula, tuple) and formula[0] == "and" else [formula]
        wanted = {v for v, _ in variables}
        generators = []
        filters = []
        for c in conjuncts:
            if not isinstance(c, tuple):
                continue
            if c[0] == "eq" or (c[0] == "lit" and c[2] not in self.fluent):
                if _vars_of(c) <= wanted | bound:
                    filters.append(c)
                    if c[0] == "lit" and not c[1] and _vars_of(c) & wanted:
                        generators.append(c)
        known = set(bound) - wanted  # a quantified variable may shadow a parameter
        domains = dict(variables)
        steps = []  # (kind, item, new_vars, type_checks, filters)
        pending_filters = list(filters)

        def take_filters():
            ready = [f for f in pending_filters if _vars_of(f) <= known]
            for f in ready:
                pending_filters.remove(f)
            return ready

        pre_filters = take_filters()
        remaining = list(generators)
        order = [v for v, _ in variables]
        while any(v not in known for v in order):
            candidates = [g for g in remaining if _vars_of(g) - known]
            if candidates:
                def score(g):
                    fixed = sum(1 for a in g[4] if a[0] != "?" or a in known)
                    return (-fixed, len(self.static.get(g[2], ())))

                g = min(candidates, key=score)
                remaining.remove(g)
                positions = tuple(i for i, a in enumerate(g[4]) if a[0] != "?" or a in known)
                new_vars = []
                for a in g[4]:
                    if a[0] == "?" and a not in known and a not in new_vars:
                        new_vars.append(a)
                known.update(new_vars)
                checks = [(v, frozenset(domains[v])) for v in new_vars]
                steps.append(("atom", (g, positions), new_vars, checks, take_filters()))
            else:
                v = next(v for v in order if v not in known)
                known.add(v)
                steps.append(("var", (v, domains[v]), [v], [], take_filters()))
        return pre_filters, steps

    def check(self, f, s) -> bool:
        if f[0] == "eq":
            left = s[f[2]] if f[2][0] == "?" else f[2]
            right = s[f[3]] if f[3][0] == "?" else f[3]
            return (left == right) != f[1]
        args = tuple(s[a] if a[0] == "?" else a for a in f[4])
        facts = self.static.get(f[2])
        return (facts is not None and args in facts) != f[1]

    def index(self, key: str, positions: tuple[int, ...]) -> dict[tuple, list[tuple]]:
        found = self._index.get((key, positions))
        if found is None:
            found = {}
            for fact in sorted(self.static.get(key, ()), key=self._fact_order):
                found.setdefault(tuple(fact[i] for i in positions), []).append(fact)
            self._index[(key, positions)] = found
        return found

    def _fact_order(self, fact):
        return tuple(self.object_index.get(a, -1) for a in fact)

    def run_join(self, plan, s: dict[str, str]) -> Iterator[dict[str, str]]:
        pre_filters, steps = plan
        if not all(self.check(f, s) for f in pre_filters):
            return
        yield from self._join(steps, 0, s)

    def _join(self, steps, i, s) -> Iterator[dict[str, str]]:
        if i == len(steps):
            yield s
            return
        self._ticks += 1  # each call loops over at most the objects of a type, or the facts of a key
        if not self._ticks & 255:
            self.deadline.check(PHASE)
        kind, item, new_vars, checks, filters = steps[i]
        if kind == "var":
            v, objects = item
            for obj in objects:
                s[v] = obj
                if all(self.check(f, s) for f in filters):
                    yield from self._join(steps, i + 1, s)
            s.pop(v, None)
            return
        g, positions = item
        args = g[4]
        key = tuple((s[args[p]] if args[p][0] == "?" else args[p]) for p in positions)
        for fact in self.index(g[2], positions).get(key, ()):
            ok = True
            bound_here = []
            for a, value in zip(args, fact):
                if a[0] != "?":
                    continue
                if a in s:
                    if s[a] != value:
                        ok = False
                        break
                else:
                    s[a] = value
                    bound_here.append(a)
            if ok:
                for v, allowed in checks:
                    if s[v] not in allowed:
                        ok = False
                        break
            if ok and all(self.check(f, s) for f in filters):
                yield from self._join(steps, i + 1, s)
            for a in bound_here:
                del s[a]

    # --------------------------------------------------------------- actions --
    def schema(self, action: m.Action) -> _Schema | None:
        params = [(p.name, self.typed(p.types)) for p in action.params]
        if any(not objs for _, objs in params):
            return None
        pre = self.nnf(action.precondition)
        if pre is False:
            return None
        bound = {p.name for p in action.params}

        def prepared(items):
            out = []
            for item in items:
                variables = [(p.name, self.typed(p.types)) for p in item.variables]
                cond = self.nnf(item.condition)
                if cond is False:
                    continue
                out.append((item, cond, self.plan_join(variables, bound, cond) if variables else None))
            return out

        conjuncts = list(pre[1]) if isinstance(pre, tuple) and pre[0] == "and" else [pre]
        literals, complex_ = [], []
        for c in conjuncts:
            if c is True:
                continue
            if c[0] == "eq" or (c[0] == "lit" and c[2] not in self.fluent):
                continue  # a filter or a generator of the join
            if c[0] == "lit":
                literals.append((c[3], c[4], int(c[1])))
            else:
                complex_.append(c)
        return _Schema(
            action, [v for v, _ in params], pre, self.plan_join(params, set(), pre),
            literals, complex_, prepared(action.effects), prepared(action.costs),
        )

    def instantiate_precondition(self, schema: _Schema, args: tuple[str, ...]):
        """The ground precondition of an instance the join produced (its static conjuncts hold)."""
        s = dict(zip(schema.order, args))
        ids, keys = self.atom_ids, self.atom_keys
        lits = []
        for name, template, negated in schema.literals:
            key = (name, tuple(s[a] if a[0] == "?" else a for a in template))
            i = ids.get(key)
            if i is None:
                i = ids[key] = len(keys)
                keys.append(key)
            lits.append(2 * i + negated)
        if not schema.complex:
            unique = list(dict.fromkeys(lits))
            if not unique:
                return True
            if any(l ^ 1 in unique for l in unique):
                return False  # p and (not p)
            return unique[0] if len(unique) == 1 else ("and", tuple(unique))
        parts = list(lits)
        for c in schema.complex:
            g = self.inst(c, s)
            if g is False:
                return False
            parts.append(g)
        return _ground_and(parts)

    def ground_actions(self) -> list[_RawAction]:
        """Every instance of every action whose precondition is not false after static simplification."""
        out: list[_RawAction] = []
        oi = self.object_index
        for action in self.domain.actions:
            schema = self.schema(action)
            if schema is None:
                continue
            order = schema.order
            found = [tuple(s[v] for v in order) for s in self.run_join(schema.plan, {})]
            found.sort(key=lambda args: tuple(oi[a] for a in args))
            for k, args in enumerate(found):
                if not k & 255:
                    self.deadline.check(PHASE)
                g = self.instantiate_precondition(schema, args)
                if g is False:
                    continue
                try:
                    variants = _dnf(g, self.cap)
                except _TooBig:
                    raise GroundingError(
                        f"the precondition of action '{action.name}' has more than {self.cap} disjuncts in "
                        f"disjunctive normal form for ({' '.join((action.name, *args))}); rewrite it or split "
                        f"the action"
                    ) from None
                if variants:
                    out.append(_RawAction(schema, args, variants))
        return out

    def bindings(self, variables, plan, s) -> Iterator[dict[str, str]]:
        if not variables:
            yield s
            return
        names = [p.name for p in variables]
        outer = {k: v for k, v in s.items() if k not in names}
        found = [tuple(b[n] for n in names) for b in self.run_join(plan, outer)]
        oi = self.object_index
        found.sort(key=lambda vals: tuple(oi[a] for a in vals))
        for vals in found:
            yield {**s, **dict(zip(names, vals))}

    def ground_effects(self, r: _RawAction) -> list[tuple[frozenset, int]]:
        out: dict[tuple[frozenset, int], None] = {}
        s = r.binding()
        empty = frozenset()
        for e, cond, plan in r.schema.effects:
            atom = e.atom
            for b in self.bindings(e.variables, plan, s):
                g = cond if cond is True else self.inst(cond, b)
                if g is False:
                    continue
                args = tuple(b[a] if a[0] == "?" else a for a in atom.args)
                lit = 2 * self.intern(atom.predicate, args) + e.negated
                if g is True:
                    out[(empty, lit)] = None
                    continue
                try:
                    clauses = _dnf(g, self.cap)
                except _TooBig:
                    raise GroundingError(
                        f"the condition of an effect of action '{r.schema.action.name}' on ({atom.predicate} ...) "
                        f"has more than {self.cap} disjuncts in disjunctive normal form"
                    ) from None
                for clause in clauses:
                    out[(clause, lit)] = None
        return list(out)

    def ground_cost(self, r: _RawAction) -> float:
        total = 0.0
        action = r.schema.action
        s = r.binding()
        for c, cond, plan in r.schema.costs:
            if c.target.name.lower() != TOTAL_COST:
                raise GroundingError(
                    f"action '{action.name}' increases ({c.target.name}); only (total-cost) is supported"
                )
            for b in self.bindings(c.variables, plan, s):
                g = self.inst(cond, b)
                if g is False:
                    continue
                if g is not True:
                    raise GroundingError(
                        f"action '{action.name}' has a cost under a condition that depends on the state; "
                        "only conditions on static predicates are supported"
                    )
                amount = c.amount
                if isinstance(amount, m.FunctionTerm):
                    args = tuple(b[a] if a[0] == "?" else a for a in amount.args)
                    value = self.numeric.get((amount.name.lower(), args))
                    if value is None:
                        term = f"({' '.join((amount.name, *args))})"
                        raise GroundingError(
                            f"the cost of action ({' '.join((action.name, *r.args))}) is {term}, "
                            f"which has no value in the problem's :init"
                        )
                    amount = value
                total += amount
        return total

    def semantics(self, r: _RawAction) -> tuple[m.RelationTuple, ...]:
        s = r.binding()
        return tuple(
            m.RelationTuple(
                s.get(t.entity, t.entity),
                t.disposition,
                t.relation,
                tuple(s.get(p, p) if isinstance(p, str) else p for p in t.params),
                t.span,
            )
            for t in r.schema.action.semantics
        )

    @property
    def has_costs(self) -> bool:
        if any(a.costs for a in self.domain.actions):
            return True
        metric = self.problem.metric
        return metric is not None and _mentions_total_cost(metric.expression)

    # ----------------------------------------------------------------- run --
    def run(self) -> GroundTask:
        init_atoms = [a for a in self.problem.init if a.predicate.lower() in self.fluent]
        init = {self.intern(a.predicate, a.args) for a in init_atoms}
        goal = self.inst(self.nnf(self.problem.goal), {})
        try:
            goal_clauses = _dnf(goal, self.cap)
        except _TooBig:
            raise GroundingError(f"the goal has more than {self.cap} disjuncts in disjunctive normal form") from None
        raw = self.ground_actions()
        reach, reached = self.reachability(raw, init)
        n = len(self.atom_keys)

        never = [not reach[2 * a] for a in range(n)]  # never true
        invariant = [a in init and not reach[2 * a + 1] for a in range(n)]  # true, never deleted

        def always(lit: int) -> bool:
            return invariant[lit >> 1] if not lit & 1 else never[lit >> 1]

        def live(clause) -> frozenset | None:
            if not all(reach[l] for l in clause):
                return None
            return frozenset(l for l in clause if not always(l))

        kept = [a for a in range(n) if not never[a] and not invariant[a]]
        kept.sort(key=self._atom_order)
        new_id = {a: i for i, a in enumerate(kept)}

        def renum(clause) -> tuple[int, ...]:
            return tuple(sorted(2 * new_id[l >> 1] + (l & 1) for l in clause))

        has_costs = self.has_costs
        actions: list[GroundAction] = []
        for k, (r, ok) in enumerate(zip(raw, reached)):
            if not k & 255:
                self.deadline.check(PHASE)
            if not ok:
                continue
            variants = _absorb([c for c in (live(v) for v in r.variants) if c is not None])
            if not variants:
                continue
            cost = self.ground_cost(r) if has_costs else 1.0
            semantics = self.semantics(r)
            effects = []
            for cond, lit in r.effects or ():
                c = live(cond)
                if c is None or not reach[lit]:
                    continue
                if lit & 1 and never[lit >> 1]:
                    continue  # deletes what is never true
                if not lit & 1 and invariant[lit >> 1]:
                    continue  # adds what is always true
                effects.append((c, lit))
            k = 0
            for pre in variants:
                ground_effects = _variant_effects(pre, effects)
                if not ground_effects and not semantics:
                    continue  # changes nothing: of no use to any plan
                actions.append(
                    GroundAction(
                        schema=r.schema.action.name,
                        args=r.args,
                        precondition=renum(pre),
                        effects=tuple(GroundEffect(renum(c), 2 * new_id[l >> 1] + (l & 1)) for c, l in ground_effects),
                        cost=cost,
                        variant=k,
                        semantics=semantics,
                    )
                )
                k += 1

        goals = _absorb([c for c in (live(g) for g in goal_clauses) if c is not None])
        atoms = [m.Atom(*self.atom_keys[a]) for a in kept]
        static = list(self.static_atoms) + [m.Atom(*self.atom_keys[a]) for a in range(n) if invariant[a]]
        attached = {k for k in self.domain.attachments if k in self.domain.predicates}
        return GroundTask(
            atoms=atoms,
            atom_index={a: i for i, a in enumerate(atoms)},
            init=frozenset(new_id[a] for a in init if a in new_id),
            goals=tuple(renum(g) for g in goals),
            actions=actions,
            static_facts=frozenset(static),
            has_costs=has_costs,
            evaluated=frozenset(i for i, a in enumerate(atoms) if a.predicate.lower() in attached),
        )

    def reachability(self, raw: list[_RawAction], init: set[int]) -> tuple[bytearray, bytearray]:
        """Which literals (1 per literal) and which actions are reachable under delete relaxation.

        The effects of an action are grounded when it is first reached (those
        of the others are never needed), so atoms are still being added: an
        atom first met in an effect is not in the initial state, its negation
        is reachable from the start."""
        reach = bytearray()
        queue: list[int] = []
        keep, effect_preds, keys = self.keep, self.effect_preds, self.atom_keys
        known = 0  # atoms whose initial literals are set

        def make(lit: int) -> None:
            if not reach[lit]:
                reach[lit] = 1
                queue.append(lit)

        def new_atoms() -> None:
            nonlocal known
            n = len(keys)
            if n == known:
                return
            reach.extend(bytes(2 * (n - known)))
            for a in range(known, n):
                key = keys[a][0].lower()
                free = key in keep and key not in effect_preds  # evaluated, never changed: true or false
                if a in init or free:
                    make(2 * a)
                if a not in init or free:
                    make(2 * a + 1)
            known = n

        new_atoms()
        counts: list[int] = []
        targets: list[int] = []  # >= 0: the action reached; < 0: ~literal made reachable
        watch: dict[int, list[int]] = {}
        reached = bytearray(len(raw))

        def add_clause(clause, target: int) -> None:
            cid = len(counts)
            missing = 0
            for l in clause:
                if not reach[l]:
                    missing += 1
                    watch.setdefault(l, []).append(cid)
            counts.append(missing)
            targets.append(target)
            if missing == 0:
                fire(cid)

        def fire(cid: int) -> None:
            t = targets[cid]
            if t < 0:
                make(~t)
                return
            if reached[t]:
                return
            reached[t] = 1
            self.deadline.check(PHASE)  # once per action reached: its effects are grounded now
            r = raw[t]
            r.effects = self.ground_effects(r)
            new_atoms()
            for cond, lit in r.effects:
                add_clause(cond, ~lit)

        for ai, r in enumerate(raw):
            if not ai & 255:
                self.deadline.check(PHASE)
            for v in r.variants:
                add_clause(v, ai)
        while queue:
            lit = queue.pop()
            for cid in watch.pop(lit, ()):
                counts[cid] -= 1
                if counts[cid] == 0:
                    fire(cid)
        return reach, reached

    def _atom_order(self, a: int):
        name, args = self.atom_keys[a]
        predicate = self.pred_order.get(name.lower(), len(self.pred_order))
        return predicate, tuple(self.object_index.get(x, -1) for x in args)


def _variant_effects(pre: frozenset, effects: list[tuple[frozenset, int]]) -> list[tuple[frozenset, int]]:
    """The effects of one variant: conditions simplified by its precondition, redundant ones dropped,
    deletes first."""
    out: dict[tuple[frozenset, int], None] = {}
    for cond, lit in effects:
        if any(l ^ 1 in pre for l in cond):
            continue  # never fires with this precondition
        c = frozenset(l for l in cond if l not in pre)
        out[(c, lit)] = None
    items = list(out)
    by_lit: dict[int, list[frozenset]] = {}
    for c, lit in items:
        by_lit.setdefault(lit, []).append(c)
    kept: list[tuple[frozenset, int]] = []
    for c, lit in items:
        if any(o < c for o in by_lit[lit]):
            continue  # a weaker condition gives the same literal
        if lit & 1 and frozenset() in by_lit.get(lit ^ 1, ()):
            continue  # delete-then-add: an unconditional add of the same atom wins
        kept.append((c, lit))
    return [e for e in kept if e[1] & 1] + [e for e in kept if not e[1] & 1]


def _mentions_total_cost(expr) -> bool:
    if isinstance(expr, m.FunctionTerm):
        return expr.name.lower() == TOTAL_COST
    if isinstance(expr, m.MetricOp):
        return any(_mentions_total_cost(a) for a in expr.args)
    return False


def ground(
    domain: m.Domain,
    problem: m.Problem,
    keep_fluent: frozenset[str] = frozenset(),
    *,
    dnf_cap: int = DNF_CAP,
    deadline: Deadline | None = None,
) -> GroundTask:
    """The ground task of `problem`; `keep_fluent` names (lower-case) predicates never to treat as static.
    With a `deadline`, `SearchLimit` is raised when its time is up before the grounding is done."""
    return _Grounder(domain, problem, keep_fluent, dnf_cap, deadline or NO_DEADLINE).run()
