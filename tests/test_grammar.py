"""One test per construct of the grammar: text in, expected AST out (spans are not compared)."""

from __future__ import annotations

import pytest

from affpddl.diagnostics import DiagnosticError, Diagnostics, Source
from affpddl.grammar import ast
from affpddl.grammar.parser import parse_source


def I(text: str) -> ast.Ident:  # noqa: E743 - short name for fixtures
    return ast.Ident(text)


def T(name: str, *types: str) -> ast.TypedName:
    return ast.TypedName(I(name), tuple(I(t) for t in types))


def A(pred: str, *args: str) -> ast.Atom:
    return ast.Atom(I(pred), tuple(I(a) for a in args))


def parse(text: str, name: str = "t.pddl"):
    diagnostics = Diagnostics()
    tree = parse_source(Source(name, text), diagnostics)
    return tree, diagnostics


def domain(body: str) -> ast.Domain:
    tree, _ = parse(f"(define (domain d) {body})")
    assert isinstance(tree, ast.Domain)
    return tree


def action(text: str) -> ast.ActionDecl:
    (decl,) = domain(text).actions
    return decl


def precondition(gd: str) -> ast.Formula:
    return action(f"(:action a :parameters (?x ?y) :precondition {gd})").precondition


def effect(eff: str) -> ast.Effect:
    return action(f"(:action a :parameters (?x ?y) :effect {eff})").effect


# ------------------------------------------------------------------ domain --


def test_domain_name_and_requirements():
    tree = domain("(:requirements :strips :TYPING)")
    assert tree.name == I("d")
    assert tree.requirements == (I(":strips"), I(":TYPING"))


def test_keywords_are_case_insensitive():
    tree, _ = parse("(DEFINE (Domain d) (:Predicates (p)) (:ACTION a :Parameters () :Effect (AND (p) (NOT (p)))))")
    assert tree.predicates[0].name == I("p")
    assert tree.actions[0].effect == ast.AndEffect(
        (ast.AddEffect(A("p")), ast.DeleteEffect(A("p")))
    )


def test_types_with_several_levels_and_either():
    tree = domain("(:types truck car - vehicle vehicle - object depot place - (either location building) thing)")
    assert tree.types == (
        T("truck", "vehicle"),
        T("car", "vehicle"),
        T("vehicle", "object"),
        T("depot", "location", "building"),
        T("place", "location", "building"),
        T("thing"),
    )


def test_constants():
    assert domain("(:constants a b - block c)").constants == (T("a", "block"), T("b", "block"), T("c"))


def test_predicates_with_typed_and_untyped_parameters():
    (p, q) = domain("(:predicates (on ?x ?y - block) (clear ?x))").predicates
    assert p == ast.PredicateDecl(I("on"), (T("?x", "block"), T("?y", "block")), None)
    assert q == ast.PredicateDecl(I("clear"), (T("?x"),), None)


def test_functions_with_number_type():
    fns = domain("(:functions (total-cost) - number (road-length ?a ?b - place) - number)").functions
    assert fns == (
        ast.FunctionDecl(I("total-cost"), (), I("number")),
        ast.FunctionDecl(I("road-length"), (T("?a", "place"), T("?b", "place")), I("number")),
    )


def test_action_parts():
    decl = action("(:action move :parameters (?a - place ?b - place) :precondition (at ?a) :effect (at ?b))")
    assert decl.name == I("move")
    assert decl.params == (T("?a", "place"), T("?b", "place"))
    assert decl.precondition == A("at", "?a")
    assert decl.effect == ast.AddEffect(A("at", "?b"))
    assert decl.semantics is None


def test_empty_precondition_and_effect():
    decl = action("(:action noop :parameters () :precondition () :effect ())")
    assert decl.precondition == ast.And(())
    assert decl.effect == ast.AndEffect(())


# --------------------------------------------------------- goal descriptions --


@pytest.mark.parametrize(
    "text, expected",
    [
        ("(p ?x)", A("p", "?x")),
        ("(and (p ?x) (q))", ast.And((A("p", "?x"), A("q")))),
        ("(or (p ?x) (q))", ast.Or((A("p", "?x"), A("q")))),
        ("(not (p ?x))", ast.Not(A("p", "?x"))),
        ("(imply (p ?x) (q ?y))", ast.Imply(A("p", "?x"), A("q", "?y"))),
        ("(exists (?z - t) (p ?z))", ast.Exists((T("?z", "t"),), A("p", "?z"))),
        ("(forall (?z ?w) (p ?z))", ast.Forall((T("?z"), T("?w")), A("p", "?z"))),
        ("(= ?x ?y)", ast.Equal(I("?x"), I("?y"))),
        ("(not (= ?x c))", ast.Not(ast.Equal(I("?x"), I("c")))),
    ],
    ids=["atom", "and", "or", "not", "imply", "exists", "forall", "equal", "not-equal"],
)
def test_goal_description(text, expected):
    assert precondition(text) == expected


# ----------------------------------------------------------------- effects --


@pytest.mark.parametrize(
    "text, expected",
    [
        ("(p ?x)", ast.AddEffect(A("p", "?x"))),
        ("(not (p ?x))", ast.DeleteEffect(A("p", "?x"))),
        ("(and (p ?x) (not (q)))", ast.AndEffect((ast.AddEffect(A("p", "?x")), ast.DeleteEffect(A("q"))))),
        ("(forall (?z) (p ?z))", ast.ForallEffect((T("?z"),), ast.AddEffect(A("p", "?z")))),
        ("(when (q) (p ?x))", ast.WhenEffect(A("q"), ast.AddEffect(A("p", "?x")))),
        (
            "(increase (total-cost) 3)",
            ast.IncreaseEffect(ast.FunctionTerm(I("total-cost"), ()), ast.Number(3.0, "3")),
        ),
        (
            "(increase (total-cost) (dist ?x ?y))",
            ast.IncreaseEffect(
                ast.FunctionTerm(I("total-cost"), ()), ast.FunctionTerm(I("dist"), (I("?x"), I("?y")))
            ),
        ),
    ],
    ids=["add", "delete", "and", "forall", "when", "increase-number", "increase-function"],
)
def test_effect(text, expected):
    assert effect(text) == expected


def test_nested_conditional_effects():
    eff = effect("(forall (?z) (when (and (q ?z) (not (r))) (and (p ?z) (not (q ?z)))))")
    assert eff == ast.ForallEffect(
        (T("?z"),),
        ast.WhenEffect(
            ast.And((A("q", "?z"), ast.Not(A("r")))),
            ast.AndEffect((ast.AddEffect(A("p", "?z")), ast.DeleteEffect(A("q", "?z")))),
        ),
    )


# ----------------------------------------------------- semantics extension --


def test_properties():
    props = domain("(:properties (pose :dynamic) (shape :static :subtype-of configuration) (hook :subtype-of shape))").properties
    assert props == (
        ast.PropertyDecl(I("pose"), (I(":dynamic"),), None),
        ast.PropertyDecl(I("shape"), (I(":static"),), I("configuration")),
        ast.PropertyDecl(I("hook"), (), I("shape")),
    )


def test_relations():
    assert domain("(:relations f_sl reachable)").relations == (I("f_sl"), I("reachable"))


def test_predicate_semantics():
    (p,) = domain("(:predicates (canReachObj ?o ?r) :semantics ((?o pose reachable ?r) (?r eeconfig reaches ?o)))").predicates
    assert p.semantics == (
        ast.RelationTuple(I("?o"), I("pose"), I("reachable"), (I("?r"),)),
        ast.RelationTuple(I("?r"), I("eeconfig"), I("reaches"), (I("?o"),)),
    )


def test_relation_tuple_parameters_may_be_names_and_numbers():
    (p,) = domain("(:predicates (p ?o) :semantics ((?o boundedness equality false) (?o mass greater 0.5)))").predicates
    assert p.semantics[0].params == (I("false"),)
    assert p.semantics[1].params == (ast.Number(0.5, "0.5"),)


def test_action_semantics():
    decl = action("(:action augment :parameters (?r ?t) :semantics ((?r eeconfig affinh ?t)))")
    assert decl.semantics == (ast.RelationTuple(I("?r"), I("eeconfig"), I("affinh"), (I("?t"),)),)
    assert decl.effect is None


def test_attachments():
    atts = domain('(:attachments (canReachObj can-reach-object) (f_sl "python:my.mod:fn"))').attachments
    assert atts == (
        ast.AttachmentDecl(I("canReachObj"), I("can-reach-object")),
        ast.AttachmentDecl(I("f_sl"), ast.String("python:my.mod:fn")),
    )


# ----------------------------------------------------------------- problem --

PROBLEM = """
(define (problem p) (:domain d)
  (:requirements :typing)
  (:objects a b - block c)
  (:init (on a b) (clear a) (= (total-cost) 0) (= (dist a b) 2.5))
  (:goal (and (on b a) (not (clear b))))
  (:metric minimize (total-cost)))
"""


def test_problem_sections():
    tree, _ = parse(PROBLEM)
    assert isinstance(tree, ast.Problem)
    assert tree.name == I("p") and tree.domain_name == I("d")
    assert tree.requirements == (I(":typing"),)
    assert tree.objects == (T("a", "block"), T("b", "block"), T("c"))
    assert tree.init == (
        A("on", "a", "b"),
        A("clear", "a"),
        ast.NumericInit(ast.FunctionTerm(I("total-cost"), ()), ast.Number(0.0, "0")),
        ast.NumericInit(ast.FunctionTerm(I("dist"), (I("a"), I("b"))), ast.Number(2.5, "2.5")),
    )
    assert tree.goal == ast.And((A("on", "b", "a"), ast.Not(A("clear", "b"))))
    assert tree.metric == ast.Metric(I("minimize"), ast.FunctionTerm(I("total-cost"), ()))


def test_metric_arithmetic():
    tree, _ = parse("(define (problem p) (:domain d) (:goal (and)) (:metric minimize (+ (total-cost) (* 2 (f)))))")
    assert tree.metric.expression == ast.MetricOp(
        "+", (ast.FunctionTerm(I("total-cost"), ()), ast.MetricOp("*", (ast.Number(2.0, "2"), ast.FunctionTerm(I("f"), ()))))
    )


def test_scene_is_read_as_data():
    tree, _ = parse('(define (problem p) (:domain d) (:goal (and)) (:scene (body can :shape (cylinder 0.03 0.1) :mesh "a.stl")))')
    (entry,) = tree.scene
    assert entry == ast.DatumList(
        (
            I("body"), I("can"), I(":shape"),
            ast.DatumList((I("cylinder"), ast.Number(0.03, "0.03"), ast.Number(0.1, "0.1"))),
            I(":mesh"), ast.String("a.stl"),
        )
    )


def test_comments_are_ignored():
    tree = domain("; a comment\n(:predicates ; another\n (p))")
    assert tree.predicates[0].name == I("p")


# ------------------------------------------------------------------- spans --


def test_spans_point_at_the_source():
    text = "(define (domain d)\n  (:predicates (on ?x ?y)))"
    tree, _ = parse(text)
    pred = tree.predicates[0]
    assert (pred.span.line, pred.span.column, pred.span.end_line, pred.span.end_column) == (2, 16, 2, 26)
    assert (pred.name.span.line, pred.name.span.column) == (2, 17)
    assert pred.params[1].name.span.column == 23
    assert str(pred.span) == "t.pddl:2:16"


def test_typed_list_starting_with_a_type_is_an_error():
    tree, diagnostics = parse("(define (domain d) (:types - block))")
    (error,) = diagnostics.errors
    assert error.headline() == "t.pddl:1:28: error: expected a name before '- type'"


def test_syntax_error_is_raised_with_position():
    with pytest.raises(DiagnosticError) as info:
        parse("(define (domain d)\n  (:predicates (p ?x)\n")
    (error,) = info.value.diagnostics
    assert error.headline().startswith("t.pddl:2:")
    assert "expected ')' to close '(:predicates'" in error.message
