"""The ground task: what the regression search works on.

Atoms are numbered; a literal is an int, `2 * atom` for the atom being true
and `2 * atom + 1` for it being false (`lit ^ 1` is its complement).
Preconditions, effect conditions and goals are conjunctions of literals; a
disjunctive precondition or goal is split into several conjunctions (an
action then has several `GroundAction` variants, told apart by `variant`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from affpddl.model import model as m


def pos(atom: int) -> int:
    return 2 * atom


def neg(atom: int) -> int:
    return 2 * atom + 1


def atom_of(lit: int) -> int:
    return lit >> 1


def is_negative(lit: int) -> bool:
    return bool(lit & 1)


@dataclass(frozen=True, slots=True)
class GroundEffect:
    """When every literal of `condition` holds before the action, `literal` holds after it."""

    condition: tuple[int, ...]
    literal: int


@dataclass(frozen=True, slots=True)
class GroundAction:
    schema: str  # the action's name, as declared
    args: tuple[str, ...]  # objects, in the order of the schema's parameters
    precondition: tuple[int, ...]  # a conjunction of literals, sorted
    effects: tuple[GroundEffect, ...]  # deletes before adds is the semantics of application
    cost: float = 1.0
    variant: int = 0  # which disjunct of a split precondition
    semantics: tuple[m.RelationTuple, ...] = ()  # the schema's tuples with arguments substituted

    @property
    def name(self) -> str:
        return f"({' '.join((self.schema, *self.args))})"


@dataclass
class GroundTask:
    atoms: list[m.Atom]  # index -> ground atom
    atom_index: dict[m.Atom, int]
    init: frozenset[int]  # the atoms true initially (closed world)
    goals: tuple[tuple[int, ...], ...]  # the goal in disjunctive normal form
    actions: list[GroundAction]
    static_facts: frozenset[m.Atom] = frozenset()  # true static atoms (simplified away from the task)
    has_costs: bool = False  # the problem has a metric over action costs
    evaluated: frozenset[int] = field(default_factory=frozenset)  # atoms an attachment evaluates

    def literal_text(self, lit: int) -> str:
        text = str(self.atoms[atom_of(lit)])
        return f"(not {text})" if is_negative(lit) else text
