"""The checked model: what the planner works on.

Names are resolved (case-insensitively) and kept in the spelling of their
declaration.  Variables are strings that start with '?', objects and constants
plain strings.  Effects are flattened to the normal form of Fast Downward's
translator: each `Effect` is one literal with the universally quantified
variables and the condition under which it happens.  Spans are kept for
messages but take no part in equality, so the model of a re-printed file
equals the model of the original.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Union

from affpddl.diagnostics import Span

OBJECT = "object"
TRUE = "true"
FALSE = "false"


def _span():
    return field(default=None, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Type:
    name: str
    parents: tuple[str, ...]
    span: Span | None = _span()


class TypeHierarchy:
    """The types of a domain, `object` at the root; a type may have several
    parents when declared `- (either a b)`."""

    def __init__(self, types: dict[str, Type]) -> None:
        self.types = types  # lower-case name -> Type
        self._ancestors: dict[str, frozenset[str]] = {}

    def __eq__(self, other: object) -> bool:
        return isinstance(other, TypeHierarchy) and self.types == other.types

    def __contains__(self, name: str) -> bool:
        return name.lower() in self.types

    def canonical(self, name: str) -> str:
        return self.types[name.lower()].name

    def ancestors(self, name: str) -> frozenset[str]:
        """The type itself and every type above it, lower-case."""
        key = name.lower()
        cached = self._ancestors.get(key)
        if cached is None:
            seen = {key}
            stack = [key]
            while stack:
                t = self.types.get(stack.pop())
                for parent in t.parents if t else ():
                    p = parent.lower()
                    if p not in seen:
                        seen.add(p)
                        stack.append(p)
            seen.add(OBJECT)
            cached = self._ancestors[key] = frozenset(seen)
        return cached

    def is_subtype(self, types: tuple[str, ...], of: tuple[str, ...]) -> bool:
        """Every value of a union `types` is also a value of the union `of`."""
        wanted = {t.lower() for t in of}
        return all(self.ancestors(t) & wanted for t in types)

    def overlaps(self, a: tuple[str, ...], b: tuple[str, ...]) -> bool:
        """Some object could have both a type in `a` and one in `b`."""
        return any(
            x.lower() in self.ancestors(y) or y.lower() in self.ancestors(x) for x in a for y in b
        )

    def objects_of(self, types: tuple[str, ...], objects: dict[str, tuple[str, ...]]) -> list[str]:
        """The names in `objects` (name -> its types) that are of one of `types`."""
        return [name for name, its in objects.items() if self.is_subtype(its, types)]


@dataclass(frozen=True, slots=True)
class Parameter:
    name: str  # '?x'
    types: tuple[str, ...]  # never empty: untyped is ('object',)
    span: Span | None = _span()


# ---------------------------------------------------------------- formulas --


@dataclass(frozen=True, slots=True)
class Atom:
    predicate: str
    args: tuple[str, ...]
    span: Span | None = _span()

    def __str__(self) -> str:
        return f"({' '.join((self.predicate, *self.args))})"


@dataclass(frozen=True, slots=True)
class Equal:
    left: str
    right: str
    span: Span | None = _span()


@dataclass(frozen=True, slots=True)
class Not:
    part: "Condition"
    span: Span | None = _span()


@dataclass(frozen=True, slots=True)
class And:
    parts: tuple["Condition", ...]
    span: Span | None = _span()


@dataclass(frozen=True, slots=True)
class Or:
    parts: tuple["Condition", ...]
    span: Span | None = _span()


@dataclass(frozen=True, slots=True)
class Imply:
    condition: "Condition"
    consequence: "Condition"
    span: Span | None = _span()


@dataclass(frozen=True, slots=True)
class Exists:
    variables: tuple[Parameter, ...]
    body: "Condition"
    span: Span | None = _span()


@dataclass(frozen=True, slots=True)
class Forall:
    variables: tuple[Parameter, ...]
    body: "Condition"
    span: Span | None = _span()


Condition = Union[Atom, Equal, Not, And, Or, Imply, Exists, Forall]
TRUTH = And(())


# ----------------------------------------------------------------- effects --


@dataclass(frozen=True, slots=True)
class Effect:
    """`forall variables: when condition: literal` (adds, or deletes if `negated`)."""

    atom: Atom
    negated: bool = False
    variables: tuple[Parameter, ...] = ()
    condition: Condition = TRUTH
    span: Span | None = _span()


@dataclass(frozen=True, slots=True)
class FunctionTerm:
    name: str
    args: tuple[str, ...]
    span: Span | None = _span()


@dataclass(frozen=True, slots=True)
class CostEffect:
    """`(increase (total-cost) amount)`; `amount` a number or a function term."""

    target: FunctionTerm
    amount: Union[float, FunctionTerm]
    variables: tuple[Parameter, ...] = ()
    condition: Condition = TRUTH
    span: Span | None = _span()


# ------------------------------------------------------ semantics extension --


@dataclass(frozen=True, slots=True)
class Property:
    """A disposition: static (shape, mass) or dynamic (pose), maybe a subtype of another."""

    name: str
    dynamic: bool
    parent: str | None
    span: Span | None = _span()


@dataclass(frozen=True, slots=True)
class RelationTuple:
    """R(e, d, r, p): "the disposition d of entity e is related to p by r" (thesis §4.2)."""

    entity: str
    disposition: str
    relation: str
    params: tuple[Union[str, float], ...]
    span: Span | None = _span()

    def __str__(self) -> str:
        params = " ".join(str(p) for p in self.params)
        return f"({self.entity} {self.disposition} {self.relation}{' ' + params if params else ''})"


@dataclass(frozen=True, slots=True)
class Attachment:
    """A predicate or relation bound to an evaluator: a built-in name or 'python:module:function'."""

    name: str
    evaluator: str
    span: Span | None = _span()

    @property
    def is_python(self) -> bool:
        return self.evaluator.startswith("python:")


# -------------------------------------------------------- domain and problem --


@dataclass(frozen=True, slots=True)
class Predicate:
    name: str
    params: tuple[Parameter, ...]
    semantics: tuple[RelationTuple, ...] = ()
    span: Span | None = _span()


@dataclass(frozen=True, slots=True)
class Function:
    name: str
    params: tuple[Parameter, ...]
    type: str = "number"
    span: Span | None = _span()


@dataclass(frozen=True, slots=True)
class Action:
    name: str
    params: tuple[Parameter, ...]
    precondition: Condition
    effects: tuple[Effect, ...]
    costs: tuple[CostEffect, ...] = ()
    semantics: tuple[RelationTuple, ...] = ()
    span: Span | None = _span()


@dataclass(frozen=True, eq=True)
class Domain:
    name: str
    requirements: tuple[str, ...]  # as declared, lower-case, in order
    types: TypeHierarchy
    constants: dict[str, tuple[str, ...]]  # name -> types
    predicates: dict[str, Predicate]  # lower-case name -> Predicate
    functions: dict[str, Function]
    actions: tuple[Action, ...]
    properties: dict[str, Property] = field(default_factory=dict)
    relations: tuple[str, ...] = ()  # declared (non-built-in) relation names
    attachments: dict[str, Attachment] = field(default_factory=dict)  # lower-case name -> Attachment
    used_requirements: frozenset[str] = field(default=frozenset(), compare=False)
    span: Span | None = field(default=None, compare=False, repr=False)

    def predicate(self, name: str) -> Predicate:
        return self.predicates[name.lower()]

    @property
    def has_semantics(self) -> bool:
        return bool(self.properties or self.relations or self.attachments) or any(
            p.semantics for p in self.predicates.values()
        ) or any(a.semantics for a in self.actions)


@dataclass(frozen=True, slots=True)
class NumericFact:
    target: FunctionTerm
    value: float
    span: Span | None = _span()


@dataclass(frozen=True, slots=True)
class MetricOp:
    op: str
    args: tuple[Union[float, FunctionTerm, "MetricOp"], ...]


@dataclass(frozen=True, slots=True)
class Metric:
    minimize: bool
    expression: Union[float, FunctionTerm, MetricOp]


@dataclass(frozen=True, eq=True)
class Problem:
    name: str
    domain_name: str
    requirements: tuple[str, ...]
    objects: dict[str, tuple[str, ...]]  # declared in the problem: name -> types
    init: tuple[Atom, ...]  # in the order written, without repeats
    numeric_init: tuple[NumericFact, ...]
    goal: Condition
    metric: Metric | None = None
    scene: "object | None" = None  # affpddl.model.scene.Scene
    span: Span | None = field(default=None, compare=False, repr=False)


def atoms_of(condition) -> list["Atom"]:
    """The atoms of a condition, in order, whatever connectives hold them."""
    if isinstance(condition, Atom):
        return [condition]
    parts = getattr(condition, "parts", None) or ((condition.part,) if hasattr(condition, "part") else ())
    return [a for part in parts for a in atoms_of(part)]
