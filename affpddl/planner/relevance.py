"""Semantic relevance (thesis §4.3): which actions can change what a condition is about.

Every effect is a RelationTuple.  A plain effect `p(args)` is the tuple
(args, p, equality, true) and `(not p(args))` is (args, p, equality, false):
the disposition is the predicate itself.  A predicate's dependencies are its
declared RelationTuples plus that implicit one.  So one mechanism serves
plain PDDL (a condition p(x) is changed by the actions whose effects name p)
and the extension (canReachObj(?o ?r) depends on the pose of ?o and the
eeconfig of ?r, and is changed by push, pull and augment although no effect
names it).

An action is relevant to a condition when one of its effect tuples changes a
disposition the condition depends on, of an entity that can be the same:
the same property, a subtype of it, or a supertype (thesis §4.4.1); an
`affinh` effect on an entity's eeconfig changes every static property of that
entity (the end effector inherits the tool's shape).  Candidates are ordered
most specific first: the property itself, then its subtypes, nearest first,
then its supertypes, nearest first; ties keep the domain's order.
"""

from __future__ import annotations

from dataclasses import dataclass

from affpddl.model import model as m

EQUALITY = "equality"
AFFINH = "affinh"


@dataclass(frozen=True, slots=True)
class Change:
    """One effect tuple of an action schema, with the entity as a tuple of terms."""

    action: str
    entity: tuple[str, ...]
    disposition: str
    relation: str
    params: tuple
    plain: bool  # from an :effect atom (disposition = predicate), not from :semantics


@dataclass(frozen=True, slots=True)
class Dependency:
    """What a condition is about: the disposition of an entity (terms of the predicate's parameters)."""

    entity: tuple[str, ...]
    disposition: str
    relation: str
    params: tuple
    plain: bool


@dataclass(frozen=True, slots=True)
class Relevant:
    """An action relevant to a condition, and why."""

    action: m.Action
    change: Change
    dependency: Dependency
    binding: tuple[tuple[str, str], ...]  # action parameter -> term of the condition
    distance: int  # 0: same property; >0 subtype; <0 supertype; affinh inheritance counts as 1
    via_inheritance: bool = False

    @property
    def why(self) -> str:
        d = self.dependency
        c = self.change
        if d.plain:
            verb = "adds" if c.params and c.params[0] == m.TRUE else "deletes"
            return f"its effect {verb} ({' '.join((d.disposition, *d.entity))})"
        what = f"the {d.disposition} of {' '.join(d.entity)}"
        if self.via_inheritance:
            return f"it changes the eeconfig of {' '.join(d.entity)} by affordance inheritance, so {what} may change"
        if self.distance == 0:
            return f"it changes {what}"
        kind = "a subtype" if self.distance > 0 else "a supertype"
        return f"it changes {c.disposition}, {kind} of {d.disposition}, of {' '.join(d.entity)}"


def changes_of(action: m.Action) -> list[Change]:
    """The action's effects as tuples: plain effects first, then its :semantics."""
    out = []
    for effect in action.effects:
        out.append(Change(action.name, effect.atom.args, effect.atom.predicate, EQUALITY,
                          (m.FALSE if effect.negated else m.TRUE,), True))
    for t in action.semantics:
        out.append(Change(action.name, (t.entity,), t.disposition, t.relation, t.params, False))
    return out


def dependencies_of(predicate: m.Predicate, args: tuple[str, ...]) -> list[Dependency]:
    """What an atom of `predicate` with `args` depends on: its own truth, then its tuples."""
    sub = {p.name.lower(): a for p, a in zip(predicate.params, args)}

    def s(term):
        return sub.get(term.lower(), term) if isinstance(term, str) else term

    out = [Dependency(tuple(args), predicate.name, EQUALITY, (m.TRUE,), True)]
    for t in predicate.semantics:
        out.append(Dependency((s(t.entity),), t.disposition, t.relation, tuple(s(p) for p in t.params), False))
    return out


class PropertyLattice:
    """The :subtype-of hierarchy of a domain's properties."""

    def __init__(self, properties: dict[str, m.Property]) -> None:
        self.properties = properties

    def chain(self, name: str) -> list[str]:
        """The property and its supertypes, nearest first (lower-case)."""
        out = []
        key = name.lower()
        while key in self.properties and key not in out:
            out.append(key)
            parent = self.properties[key].parent
            key = parent.lower() if parent else ""
        return out or [name.lower()]

    def distance(self, condition: str, change: str) -> int | None:
        """0 for the same property, +k when `change` is k levels below `condition`,
        -k when k levels above, None when neither is a kind of the other."""
        up = self.chain(condition)
        if change.lower() in up:
            return -up.index(change.lower())
        down = self.chain(change)
        if condition.lower() in down:
            return down.index(condition.lower())
        return None

    def is_static(self, name: str) -> bool:
        prop = self.properties.get(name.lower())
        return prop is not None and not prop.dynamic


class RelevanceIndex:
    """Actions by the dispositions they change (thesis §4.3, Algorithm 2 line 22)."""

    def __init__(self, domain: m.Domain) -> None:
        self.domain = domain
        self.lattice = PropertyLattice(domain.properties)
        self.changes: dict[str, list[tuple[m.Action, Change]]] = {}
        self.inheriting: list[tuple[m.Action, Change]] = []  # affinh changes of eeconfig
        for action in domain.actions:
            for change in changes_of(action):
                self.changes.setdefault(change.disposition.lower(), []).append((action, change))
                if change.relation == AFFINH:
                    self.inheriting.append((action, change))

    def can_change(self, dependency: Dependency) -> bool:
        """Some action may change this disposition (it is dynamic, or inherited through Augment)."""
        return bool(self.relevant(dependency, entity_types=None))

    def relevant(self, dependency: Dependency, entity_types: dict[str, tuple[str, ...]] | None) -> list[Relevant]:
        """Relevant actions for one dependency, most specific first.

        `entity_types` maps the condition's terms (objects, or variables of an
        enclosing action) to their types, to rule out entities of another type;
        None accepts any."""
        found: list[tuple[tuple, Relevant]] = []
        order = 0
        names = list(self.changes)
        for key in names:
            distance = 0 if key == dependency.disposition.lower() else (
                None if dependency.plain or key not in self.domain.properties
                else self.lattice.distance(dependency.disposition, key)
            )
            if distance is None:
                continue
            for action, change in self.changes[key]:
                if change.plain != dependency.plain:
                    continue
                binding = self._unify(action, change.entity, dependency.entity, entity_types)
                if binding is None:
                    continue
                rank = (0 if distance == 0 else 1 if distance > 0 else 2, abs(distance), order)
                found.append((rank, Relevant(action, change, dependency, binding, distance)))
                order += 1
        if not dependency.plain and self.lattice.is_static(dependency.disposition):
            for action, change in self.inheriting:
                binding = self._unify(action, change.entity, dependency.entity, entity_types)
                if binding is not None:
                    found.append(((3, 1, order), Relevant(action, change, dependency, binding, 1, True)))
                    order += 1
        found.sort(key=lambda item: item[0])
        return [r for _, r in found]

    def _unify(self, action: m.Action, pattern: tuple[str, ...], terms: tuple[str, ...],
               types: dict[str, tuple[str, ...]] | None) -> tuple[tuple[str, str], ...] | None:
        if len(pattern) != len(terms):
            return None
        params = {p.name.lower(): p for p in action.params}
        binding: dict[str, str] = {}
        for pat, term in zip(pattern, terms):
            param = params.get(pat.lower())
            if param is None:  # a constant in the effect: it must be the same object
                if pat.lower() != term.lower():
                    return None
                continue
            if param.name in binding and binding[param.name].lower() != term.lower():
                return None
            if types is not None and term.lower() in types:
                if not self.domain.types.overlaps(types[term.lower()], param.types):
                    return None
            binding[param.name] = term
        return tuple(binding.items())
