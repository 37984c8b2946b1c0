"""The predicted state of the semantic planner, and actions applied to it.

A `State` holds the symbolic facts that are true and the values of
dispositions that actions set through RelationTuples: `(can, pose)` is the
region or sampled pose the can was moved to, `(fetch, eeconfig)` the tool the
robot holds (affordance inheritance), `(hammer, boundedness)` true when held.
Geometric predicates are not stored: an attachment evaluates them from the
state (affpddl.semattach.interface).  States are immutable and hashable.
"""

from __future__ import annotations

from dataclasses import dataclass

from affpddl.model import model as m

UNKNOWN = "unknown"
# The entity of the value (CONTEXT, "needs") the planner adds to the state while an attachment answers for an
# action's precondition: the evaluators that action's preconditions bind, comma-separated (never a body's name)
CONTEXT = "?context"


@dataclass(frozen=True, slots=True)
class State:
    facts: frozenset[m.Atom]
    values: tuple[tuple[tuple[str, str], object], ...] = ()  # ((entity, property), value), sorted

    def value(self, entity: str, disposition: str, default=None):
        for key, v in self.values:
            if key == (entity, disposition):
                return v
        return default

    def with_values(self, changes: dict[tuple[str, str], object]) -> "State":
        merged = dict(self.values)
        merged.update(changes)
        return State(self.facts, tuple(sorted(merged.items(), key=lambda kv: kv[0])))

    def with_facts(self, facts: frozenset[m.Atom]) -> "State":
        return State(facts, self.values)


def substitute(term, binding: dict[str, str]):
    return binding.get(term.lower(), term) if isinstance(term, str) else term


def ground_atom(atom: m.Atom, binding: dict[str, str]) -> m.Atom:
    return m.Atom(atom.predicate, tuple(substitute(a, binding) for a in atom.args))


def tuple_changes(action: m.Action, binding: dict[str, str]) -> dict[tuple[str, str], object]:
    """The disposition values the action's :semantics set: equality gives the
    parameter, affinh the inherited entity (the grasp is not known), unknown UNKNOWN."""
    out: dict[tuple[str, str], object] = {}
    for t in action.semantics:
        entity = substitute(t.entity, binding)
        if t.relation == "equality":
            out[(entity, t.disposition)] = substitute(t.params[0], binding)
        elif t.relation == "affinh":
            out[(entity, t.disposition)] = substitute(t.params[0], binding)
        elif t.relation == "existence":
            out[(entity, t.disposition)] = m.TRUE
        else:
            out[(entity, t.disposition)] = UNKNOWN
    return out
