"""Semantic relevance: actions found by the dispositions they change, not by predicate names."""

from __future__ import annotations

from pathlib import Path

from affpddl.diagnostics import Diagnostics, Source
from affpddl.frontend import load
from affpddl.grammar.parser import parse_source
from affpddl.model.compile import compile_domain
from affpddl.planner.relevance import RelevanceIndex, dependencies_of

ROOT = Path(__file__).resolve().parents[1]
TOOLUSE = load(ROOT / "domains" / "tooluse.pddl", ROOT / "problems" / "push-screwdriver.pddl")
TYPES = {name.lower(): types for name, types in TOOLUSE.problem.objects.items()}


def relevant(domain, predicate: str, args: tuple[str, ...], types=TYPES):
    index = RelevanceIndex(domain)
    pred = domain.predicate(predicate)
    out = []
    for dep in dependencies_of(pred, args):
        for r in index.relevant(dep, types):
            out.append((dep.disposition, r.action.name, dict(r.binding), r.distance, r.via_inheritance))
    return out


def test_relevance_by_disposition_without_a_name_match():
    # No effect names canReachObj; it depends on the can's pose and the robot's eeconfig.
    found = relevant(TOOLUSE.domain, "canReachObj", ("can", "fetch"))
    assert [(d, a) for d, a, *_ in found] == [
        ("pose", "push"), ("pose", "pull"), ("pose", "poke"), ("eeconfig", "augment"),
    ]
    assert found[0][2] == {"?o": "can"}
    assert found[3][2] == {"?r": "fetch"}


def test_static_shape_of_the_robot_changes_by_affordance_inheritance():
    found = relevant(TOOLUSE.domain, "hasHook", ("fetch",))
    assert found == [("hook", "augment", {"?r": "fetch"}, 1, True)]


def test_plain_effects_are_tuples_of_their_predicate():
    found = relevant(TOOLUSE.domain, "robotHandEmpty", ("fetch",))
    # its own truth: drop adds it, pick-up deletes it; its boundedness: pick-up, drop, and
    # augment, which bounds the robot's hand (its tuple bounding the tool ?t, a physobj, cannot be fetch).
    assert [(d, a, b) for d, a, b, *_ in found] == [
        ("robotHandEmpty", "pick-up", {"?r": "fetch"}), ("robotHandEmpty", "drop", {"?r": "fetch"}),
        ("boundedness", "pick-up", {"?r": "fetch"}), ("boundedness", "drop", {"?r": "fetch"}),
        ("boundedness", "augment", {"?r": "fetch"}),
    ]


def test_entity_types_rule_out_other_entities():
    untyped = relevant(TOOLUSE.domain, "robotHandEmpty", ("fetch",), types=None)
    assert ("boundedness", "augment") in [(d, a) for d, a, *_ in untyped]


SUBTYPES = """(define (domain shapes)
  (:requirements :strips :semantics)
  (:properties (configuration :dynamic) (shape :subtype-of configuration) (hook :subtype-of shape)
               (flat :subtype-of shape))
  (:predicates (hooked ?x) :semantics ((?x hook existence))
               (shaped ?x) :semantics ((?x shape existence)))
  (:action reconfigure :parameters (?x) :semantics ((?x configuration unknown)))
  (:action reshape :parameters (?x) :semantics ((?x shape unknown)))
  (:action bend :parameters (?x) :semantics ((?x hook unknown)))
  (:action flatten :parameters (?x) :semantics ((?x flat unknown))))"""


def test_subtype_relevance_most_specific_first():
    d = Diagnostics()
    domain = compile_domain(parse_source(Source("shapes.pddl", SUBTYPES), d), d)
    assert not d.has_errors
    hooked = [(a, dist) for _, a, _, dist, _ in relevant(domain, "hooked", ("x",), types=None)]
    assert hooked == [("bend", 0), ("reshape", -1), ("reconfigure", -2)]
    shaped = [(a, dist) for _, a, _, dist, _ in relevant(domain, "shaped", ("x",), types=None)]
    assert shaped == [("reshape", 0), ("bend", 1), ("flatten", 1), ("reconfigure", -1)]
