"""The syntax tree of a domain or problem file, exactly as written.

Every node is a frozen dataclass that carries the `Span` of its source text
(None only in nodes built by hand, as test fixtures do).  Spans do not take
part in equality, so two files that say the same thing in
different layouts give equal trees.  Names keep the spelling they were written
with; the compile pass (affpddl.model) resolves them case-insensitively.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Union

from affpddl.diagnostics import Source, Span


def _span():
    return field(default=None, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Ident:
    """A name, a ?variable or a :keyword token."""

    text: str
    span: Span = _span()

    @property
    def key(self) -> str:
        """The case-insensitive lookup key of the name."""
        return self.text.lower()

    @property
    def is_variable(self) -> bool:
        return self.text.startswith("?")


@dataclass(frozen=True, slots=True)
class Number:
    value: float
    text: str
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class String:
    value: str
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class TypedName:
    """One entry of a typed list; `types` is empty when none was given and has
    several entries for `(either a b)`."""

    name: Ident
    types: tuple[Ident, ...]
    span: Span = _span()


# ------------------------------------------------------------------ formulas --


@dataclass(frozen=True, slots=True)
class Atom:
    predicate: Ident
    args: tuple[Ident, ...]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class And:
    parts: tuple["Formula", ...]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Or:
    parts: tuple["Formula", ...]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Not:
    part: "Formula"
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Imply:
    condition: "Formula"
    consequence: "Formula"
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Exists:
    variables: tuple[TypedName, ...]
    body: "Formula"
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Forall:
    variables: tuple[TypedName, ...]
    body: "Formula"
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Equal:
    left: Ident
    right: Ident
    span: Span = _span()


Formula = Union[Atom, And, Or, Not, Imply, Exists, Forall, Equal]

# ------------------------------------------------------------------- effects --


@dataclass(frozen=True, slots=True)
class FunctionTerm:
    """`(total-cost)`, `(road-length ?a ?b)` or a bare function name."""

    name: Ident
    args: tuple[Ident, ...]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class AddEffect:
    atom: Atom
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class DeleteEffect:
    atom: Atom
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class AndEffect:
    parts: tuple["Effect", ...]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class ForallEffect:
    variables: tuple[TypedName, ...]
    body: "Effect"
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class WhenEffect:
    condition: Formula
    body: "Effect"
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class IncreaseEffect:
    target: FunctionTerm
    amount: Union[Number, FunctionTerm]
    span: Span = _span()


Effect = Union[AddEffect, DeleteEffect, AndEffect, ForallEffect, WhenEffect, IncreaseEffect]

# ------------------------------------------------------- semantics extension --


@dataclass(frozen=True, slots=True)
class RelationTuple:
    """`(entity disposition realization parameter*)`, thesis §4.2."""

    entity: Ident
    disposition: Ident
    relation: Ident
    params: tuple[Union[Ident, Number], ...]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class PropertyDecl:
    """`(hook :static :subtype-of shape)`; `kinds` holds the :static/:dynamic keywords given."""

    name: Ident
    kinds: tuple[Ident, ...]
    parent: Ident | None
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class AttachmentDecl:
    """`(canReachObj reach-object)`: binds a predicate or relation to an evaluator."""

    name: Ident
    evaluator: Union[Ident, String]
    span: Span = _span()


# ---------------------------------------------------------------- the domain --


@dataclass(frozen=True, slots=True)
class PredicateDecl:
    name: Ident
    params: tuple[TypedName, ...]
    semantics: tuple[RelationTuple, ...] | None
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class FunctionDecl:
    name: Ident
    params: tuple[TypedName, ...]
    type: Ident | None
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class ActionDecl:
    name: Ident
    params: tuple[TypedName, ...]
    precondition: Formula | None
    effect: Effect | None
    semantics: tuple[RelationTuple, ...] | None
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Section:
    """Where a top-level section such as `(:predicates ...)` was written."""

    keyword: Ident
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Domain:
    name: Ident
    requirements: tuple[Ident, ...]
    types: tuple[TypedName, ...]
    constants: tuple[TypedName, ...]
    predicates: tuple[PredicateDecl, ...]
    functions: tuple[FunctionDecl, ...]
    properties: tuple[PropertyDecl, ...]
    relations: tuple[Ident, ...]
    attachments: tuple[AttachmentDecl, ...]
    actions: tuple[ActionDecl, ...]
    sections: tuple[Section, ...] = field(default=(), compare=False, repr=False)
    source: Source | None = field(default=None, compare=False, repr=False)
    span: Span = _span()


# --------------------------------------------------------------- the problem --


@dataclass(frozen=True, slots=True)
class NumericInit:
    """`(= (total-cost) 0)` in :init."""

    target: FunctionTerm
    value: Number
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class MetricOp:
    op: str
    args: tuple[Union[Number, FunctionTerm, "MetricOp"], ...]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Metric:
    direction: Ident
    expression: Union[Number, FunctionTerm, MetricOp]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class DatumList:
    """A parenthesised list in the :scene section."""

    items: tuple["Datum", ...]
    span: Span = _span()


Datum = Union[Ident, Number, String, DatumList]


@dataclass(frozen=True, slots=True)
class Problem:
    name: Ident
    domain_name: Ident | None
    requirements: tuple[Ident, ...]
    objects: tuple[TypedName, ...]
    init: tuple[Union[Atom, Not, NumericInit], ...]
    goal: Formula | None
    metric: Metric | None
    scene: tuple[Datum, ...] | None
    sections: tuple[Section, ...] = field(default=(), compare=False, repr=False)
    source: Source | None = field(default=None, compare=False, repr=False)
    span: Span = _span()
