"""The compile pass: what the checked model holds, construct by construct, and what it reports."""

from __future__ import annotations

import pytest

from affpddl.diagnostics import DiagnosticError, Diagnostics, Source
from affpddl.grammar.parser import parse_source
from affpddl.model import model as m
from affpddl.model.compile import compile_domain, compile_problem


def compile_text(domain_text: str, problem_text: str | None = None):
    d = Diagnostics()
    domain = compile_domain(parse_source(Source("d.pddl", domain_text), d), d)
    problem = None
    if problem_text is not None:
        problem = compile_problem(parse_source(Source("p.pddl", problem_text), d), domain, d)
    return domain, problem, d


def ok(domain_text: str, problem_text: str | None = None):
    domain, problem, d = compile_text(domain_text, problem_text)
    assert not d.has_errors, [x.headline() for x in d]
    return domain, problem, d


def headlines(d: Diagnostics, severity: str = "error") -> list[str]:
    return [x.headline() for x in d if x.severity.value == severity]


TYPED = """(define (domain log)
  (:requirements :strips :typing)
  (:types truck plane - vehicle vehicle place - object city)
  (:constants hub - place)
  (:predicates (at ?v - vehicle ?p - place) (in-city ?p - place ?c - city))
  (:action drive
    :parameters (?t - truck ?from ?to - place)
    :precondition (and (at ?t ?from) (not (= ?from ?to)))
    :effect (and (at ?t ?to) (not (at ?t ?from)))))"""


def test_type_hierarchy():
    domain, _, _ = ok(TYPED.replace(":typing", ":typing :negative-preconditions :equality"))
    types = domain.types
    assert types.ancestors("truck") == {"truck", "vehicle", "object"}
    assert types.is_subtype(("truck",), ("vehicle",))
    assert not types.is_subtype(("vehicle",), ("truck",))
    assert types.overlaps(("vehicle",), ("truck",))
    assert not types.overlaps(("place",), ("truck",))
    assert domain.constants == {"hub": ("place",)}


def test_action_model():
    domain, _, d = ok(TYPED.replace(":typing", ":typing :negative-preconditions :equality"))
    (drive,) = domain.actions
    assert drive.params == (
        m.Parameter("?t", ("truck",)),
        m.Parameter("?from", ("place",)),
        m.Parameter("?to", ("place",)),
    )
    assert drive.precondition == m.And((m.Atom("at", ("?t", "?from")), m.Not(m.Equal("?from", "?to"))))
    assert drive.effects == (
        m.Effect(m.Atom("at", ("?t", "?to"))),
        m.Effect(m.Atom("at", ("?t", "?from")), negated=True),
    )
    assert not headlines(d, "warning")


def test_features_used_but_not_declared_are_warnings():
    _, _, d = ok(TYPED)
    # (not (= ...)) needs :equality only, as competition domains assume.
    assert headlines(d, "warning") == ["d.pddl:8:43: warning: requirement :equality is used but not declared"]


def test_adl_implies_its_parts():
    _, _, d = ok(TYPED.replace(":strips :typing", ":adl"))
    assert not list(d)


def test_names_resolve_case_insensitively_to_the_declared_spelling():
    domain, problem, _ = ok(
        "(define (domain d) (:types Block) (:predicates (On ?x - Block)) "
        "(:action A :parameters (?X - block) :precondition (on ?x) :effect (not (ON ?X))))",
        "(define (problem p) (:domain D) (:objects B1 - BLOCK) (:init (on b1)) (:goal (not (On B1))))",
    )
    (a,) = domain.actions
    assert a.precondition == m.Atom("On", ("?X",))
    assert problem.init == (m.Atom("On", ("B1",)),)
    assert problem.objects == {"B1": ("Block",)}


def test_conditional_and_quantified_effects_are_flattened():
    domain, _, _ = ok(
        """(define (domain d) (:requirements :adl)
        (:predicates (p ?x) (q ?x) (r))
        (:action a :parameters ()
          :effect (and (r) (forall (?x) (when (q ?x) (and (p ?x) (forall (?y) (when (r) (not (q ?y))))))))))"""
    )
    (a,) = domain.actions
    x, y = m.Parameter("?x", ("object",)), m.Parameter("?y", ("object",))
    assert a.effects == (
        m.Effect(m.Atom("r", ())),
        m.Effect(m.Atom("p", ("?x",)), False, (x,), m.Atom("q", ("?x",))),
        m.Effect(m.Atom("q", ("?y",)), True, (x, y), m.And((m.Atom("q", ("?x",)), m.Atom("r", ())))),
    )


def test_action_costs():
    domain, problem, _ = ok(
        """(define (domain d) (:requirements :typing :action-costs) (:types loc)
        (:predicates (at ?l - loc)) (:functions (total-cost) - number (dist ?a ?b - loc) - number)
        (:action go :parameters (?a ?b - loc) :precondition (at ?a)
          :effect (and (at ?b) (not (at ?a)) (increase (total-cost) (dist ?a ?b)))))""",
        """(define (problem p) (:domain d) (:objects x y - loc) (:init (at x) (= (total-cost) 0) (= (dist x y) 4))
        (:goal (at y)) (:metric minimize (total-cost)))""",
    )
    (go,) = domain.actions
    assert go.costs == (m.CostEffect(m.FunctionTerm("total-cost", ()), m.FunctionTerm("dist", ("?a", "?b"))),)
    assert problem.numeric_init == (
        m.NumericFact(m.FunctionTerm("total-cost", ()), 0.0),
        m.NumericFact(m.FunctionTerm("dist", ("x", "y")), 4.0),
    )
    assert problem.metric == m.Metric(True, m.FunctionTerm("total-cost", ()))


def test_problem_objects_include_domain_constants():
    _, problem, _ = ok(TYPED.replace(":typing", ":adl"), "(define (problem p) (:domain log) (:objects t1 - truck) (:init (at t1 hub)) (:goal (at t1 hub)))")
    assert problem.init == (m.Atom("at", ("t1", "hub")),)


def test_repeated_init_facts_are_kept_once():
    _, problem, _ = ok(TYPED.replace(":typing", ":adl"), "(define (problem p) (:domain log) (:objects t - truck) (:init (at t hub) (at t hub)) (:goal (and)))")
    assert problem.init == (m.Atom("at", ("t", "hub")),)


# ------------------------------------------------------------------ checks --


def test_several_independent_errors_in_one_run():
    _, _, d = compile_text(
        """(define (domain d) (:requirements :strips :typing) (:types a)
        (:predicates (p ?x - a) (p ?y))
        (:action x :parameters (?v - b) :precondition (q ?v) :effect (p ?w)))"""
    )
    assert headlines(d) == [
        "d.pddl:2:34: error: predicate 'p' is declared twice (first at 2:22)",
        "d.pddl:3:38: error: undeclared type 'b'",
        "d.pddl:3:56: error: undeclared predicate 'q'",
        "d.pddl:3:73: error: unbound variable ?w in action 'x'",
    ]


def test_wrongly_typed_constant_is_an_error_and_variable_of_a_supertype_a_warning():
    _, _, d = compile_text(
        TYPED.replace(":typing", ":adl").replace("(in-city ?p - place ?c - city))", "(in-city ?p - place ?c - city) (busy ?v - vehicle))")
        .replace("(not (= ?from ?to)))", "(not (= ?from ?to)) (in-city hub hub))")
    )
    assert headlines(d) == ["d.pddl:8:71: error: argument 2 of 'in-city' must be of type 'city', but 'hub' is of type 'place'"]
    _, _, d = compile_text(TYPED.replace(":typing", ":adl").replace("(?t - truck ?from", "(?t - vehicle ?from").replace("(at ?t ?to)", "(at ?t ?to) (in-city ?to ?t)"))
    assert headlines(d) == ["d.pddl:9:43: error: argument 2 of 'in-city' must be of type 'city', but '?t' is of type 'vehicle'"]


def test_variable_of_a_supertype_may_fill_a_subtype_argument_with_a_warning():
    _, _, d = ok(
        """(define (domain d) (:requirements :typing) (:types truck - vehicle)
        (:predicates (fast ?t - truck) (moving ?v - vehicle))
        (:action a :parameters (?v - vehicle) :precondition (moving ?v) :effect (fast ?v)))"""
    )
    assert headlines(d, "warning") == [
        "d.pddl:3:87: warning: argument 1 of 'fast' is of type 'truck', but ?v is of type 'vehicle' and may not be one"
    ]


def test_goal_naming_an_undeclared_object():
    _, _, d = compile_text(TYPED.replace(":typing", ":adl"), "(define (problem p) (:domain log) (:objects t1 - truck) (:init) (:goal (at t2 hub)))")
    assert headlines(d) == ["p.pddl:1:76: error: undeclared object 't2'"]


# ---------------------------------------------------------------- semantics --

SEMANTIC = """(define (domain s)
  (:requirements :strips :typing :semantics)
  (:types robot thing place)
  (:properties (pose :dynamic) (eeconfig :dynamic) (configuration :static)
               (shape :subtype-of configuration) (hook :subtype-of shape) (grip :dynamic :subtype-of eeconfig))
  (:relations f_sl)
  (:predicates
    (at ?o - thing ?p - place) :semantics ((?o pose equality ?p))
    (line ?o - thing ?p - place) :semantics ((?o pose f_sl ?p))
    (hooked ?r - robot) :semantics ((?r hook exists)))
  (:attachments (line straight-line-exists) (f_sl straight-line-poses))
  (:action push :parameters (?o - thing ?p - place ?r - robot)
    :precondition (and (line ?o ?p) (hooked ?r))
    :effect (at ?o ?p)
    :semantics ((?o pose equality ?p)))
  (:action augment :parameters (?r - robot ?t - thing)
    :semantics ((?r eeconfig affinh ?t))))"""


def test_properties_inherit_static_or_dynamic():
    domain, _, _ = ok(SEMANTIC)
    props = domain.properties
    assert props["shape"] == m.Property("shape", False, "configuration")
    assert props["hook"] == m.Property("hook", False, "shape")
    assert props["grip"] == m.Property("grip", True, "eeconfig")
    assert props["pose"].dynamic


def test_relation_tuples_of_predicates_and_actions():
    domain, _, _ = ok(SEMANTIC)
    assert domain.predicate("at").semantics == (m.RelationTuple("?o", "pose", "equality", ("?p",)),)
    assert domain.predicate("line").semantics == (m.RelationTuple("?o", "pose", "f_sl", ("?p",)),)
    assert domain.predicate("hooked").semantics == (m.RelationTuple("?r", "hook", "existence", ()),)  # synonym
    push, augment = domain.actions
    assert push.semantics == (m.RelationTuple("?o", "pose", "equality", ("?p",)),)
    assert augment.semantics == (m.RelationTuple("?r", "eeconfig", "affinh", ("?t",)),)
    assert augment.effects == ()
    assert domain.relations == ("f_sl",)
    assert domain.attachments["line"] == m.Attachment("line", "straight-line-exists")


def test_a_subtype_has_the_kind_of_its_supertype():
    _, _, d = compile_text(SEMANTIC.replace("(grip :dynamic :subtype-of eeconfig)", "(grip :dynamic :subtype-of shape)"))
    assert headlines(d) == [
        "d.pddl:5:81: error: property 'grip' is :dynamic, but its supertype 'shape' is :static; "
        "a subtype has the kind of its supertype"
    ]


def test_relation_parameters_match_the_bound_evaluator():
    _, _, d = compile_text(SEMANTIC.replace("((?o pose f_sl ?p))", "((?o pose f_sl ?p ?o))"))
    assert headlines(d) == [
        "d.pddl:9:46: error: relation 'f_sl' is evaluated by 'straight-line-poses', which takes 1 parameter (region), "
        "but 2 are given"
    ]


def test_an_action_may_not_change_a_static_property():
    _, _, d = compile_text(SEMANTIC.replace("(?r eeconfig affinh ?t)", "(?t hook equality true)"))
    assert headlines(d) == [
        "d.pddl:17:21: error: action 'augment' changes the static property 'hook' of ?t; only :dynamic properties can be changed"
    ]


# -------------------------------------------------------------------- scene --

SCENE_PROBLEM = """(define (problem sp) (:domain s)
  (:objects fetch - robot can - thing goal - place)
  (:init)
  (:goal (at can goal))
  (:scene
    (robot fetch :model fetch :base (0 0 0 0 0 1.5707963267948966) :joints ((torso_lift_joint 0.2)))
    (obstacle table :shape (box 1 1 0.7) :pose (1 0 0.35))
    (body can :shape (cylinder 0.03 0.1) :pose (1 0 0.75) :mass 0.3 :properties ((configuration round)))
    (region goal :shape (box 0.2 0.2 0.1) :pose (1.5 0 0.75 1 0 0 0))))"""


def test_scene_model():
    from affpddl.model import scene as s

    _, problem, _ = ok(SEMANTIC, SCENE_PROBLEM)
    scene = problem.scene
    assert scene.robot.model == "fetch"
    assert scene.robot.joints == (("torso_lift_joint", 0.2),)
    w, x, y, z = scene.robot.base.orientation
    assert (round(w, 6), x, y, round(z, 6)) == (round(0.5**0.5, 6), 0, 0, round(0.5**0.5, 6))
    assert scene.obstacles["table"].shape == s.Box((1.0, 1.0, 0.7))
    assert scene.bodies["can"] == s.Body("can", s.Cylinder(0.03, 0.1), s.Pose((1.0, 0.0, 0.75)), 0.3, (("configuration", "round"),))
    assert scene.regions["goal"].pose == s.Pose((1.5, 0.0, 0.75), (1.0, 0.0, 0.0, 0.0))


def test_objects_that_attachments_need_geometry_for():
    _, _, d = compile_text(SEMANTIC, SCENE_PROBLEM.replace("(region goal :shape (box 0.2 0.2 0.1) :pose (1.5 0 0.75 1 0 0 0))", ""))
    assert headlines(d) == [
        "p.pddl:2:39: error: object 'goal' needs a region in :scene: it can be an argument of 'line', "
        "which is evaluated by 'straight-line-exists'; add (region goal ...)"
    ]


def test_a_problem_without_scene_for_a_geometric_domain():
    _, _, d = compile_text(SEMANTIC, "(define (problem sp) (:domain s) (:objects can - thing goal - place) (:init) (:goal (at can goal)))")
    assert headlines(d) == [
        "p.pddl:1:18: error: problem 'sp' has no :scene, but the domain's attachments need geometry for can, goal"
    ]


def test_mesh_paths_resolve_against_the_problem_file(tmp_path):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "mug.stl").write_text("solid mug\nendsolid mug\n")
    problem_file = tmp_path / "p.pddl"
    problem_file.write_text(SCENE_PROBLEM.replace("(cylinder 0.03 0.1)", '(mesh "meshes/mug.stl" :scale 0.001)'))
    domain_file = tmp_path / "d.pddl"
    domain_file.write_text(SEMANTIC)
    from affpddl.frontend import load

    task = load(domain_file, problem_file)
    mesh = task.problem.scene.bodies["can"].shape
    assert mesh.path == str(tmp_path / "meshes" / "mug.stl") and mesh.scale == (0.001, 0.001, 0.001)
    problem_file.write_text(SCENE_PROBLEM.replace("(cylinder 0.03 0.1)", '(mesh "meshes/cup.stl")'))
    with pytest.raises(DiagnosticError) as info:
        load(domain_file, problem_file)
    assert "mesh file 'meshes/cup.stl' not found" in info.value.diagnostics[0].message
