"""The plan validator (affpddl.validate): valid plans, each kind of fault with its message,
conditional and universal effects, costs, and IPC plan files."""

from __future__ import annotations


import pytest

from affpddl.diagnostics import Diagnostics, Source
from affpddl.frontend import load
from affpddl.grammar.parser import parse_source
from affpddl.model import model as m
from affpddl.model.compile import compile_domain, compile_problem
from affpddl.validate import read_plan, validate

from conftest import ipc_dir


def compiled(domain_text: str, problem_text: str) -> tuple[m.Domain, m.Problem]:
    d = Diagnostics()
    domain = compile_domain(parse_source(Source("d.pddl", domain_text), d), d)
    problem = compile_problem(parse_source(Source("p.pddl", problem_text), d), domain, d)
    assert not d.has_errors, [x.headline() for x in d if x.is_error]
    return domain, problem


def check(domain_text: str, problem_text: str, plan_text: str):
    return validate(*compiled(domain_text, problem_text), read_plan(plan_text))


ROBOT = """(define (domain robot) (:requirements :typing :adl :action-costs)
  (:types room item - object box - item)
  (:predicates (at ?r - room) (door ?a ?b - room) (in ?i - item ?r - room) (holding ?i - item)
               (free) (light ?r - room) (lamp-on))
  (:functions (total-cost) - number (distance ?a ?b - room) - number)
  (:action move :parameters (?from ?to - room)
    :precondition (and (at ?from) (or (door ?from ?to) (door ?to ?from)))
    :effect (and (not (at ?from)) (at ?to)
                 (forall (?i - item) (when (holding ?i) (and (not (in ?i ?from)) (in ?i ?to))))
                 (increase (total-cost) (distance ?from ?to))))
  (:action pick :parameters (?i - item ?r - room)
    :precondition (and (at ?r) (in ?i ?r) (free))
    :effect (and (holding ?i) (not (free)) (increase (total-cost) 1)))
  (:action drop :parameters (?i - item)
    :precondition (holding ?i)
    :effect (and (not (holding ?i)) (free) (increase (total-cost) 1)))
  (:action toggle :parameters ()
    :precondition (forall (?b - box) (not (holding ?b)))
    :effect (and (when (lamp-on) (not (lamp-on))) (when (not (lamp-on)) (lamp-on))
                 (increase (total-cost) 2))))"""

ROBOT_P = """(define (problem fetch) (:domain robot)
  (:objects a b c - room ball - item crate - box)
  (:init (at a) (door a b) (door b c) (in ball a) (in crate b) (free)
         (= (distance a b) 3) (= (distance b a) 3) (= (distance b c) 4) (= (distance c b) 4)
         (= (total-cost) 0))
  (:goal (and (in ball c) (free) (lamp-on)))
  (:metric minimize (total-cost)))"""

GOOD = """; a comment line
(pick ball a)
(move a b)   ; inline comment
(MOVE B C)
(drop ball)
(toggle)
; cost = 11 (general cost)
"""


def test_a_valid_plan_with_conditional_effects_and_costs():
    result = check(ROBOT, ROBOT_P, GOOD)
    assert result.ok, result.message
    assert result.cost == 1 + 3 + 4 + 1 + 2 and result.steps == 5
    assert result.message == "plan valid: 5 steps, cost 11"
    assert m.Atom("in", ("ball", "c")) in result.state and m.Atom("in", ("ball", "a")) not in result.state


def test_conditional_effects_are_evaluated_in_the_state_before_the_action():
    # toggle twice: on, then off (both whens see the old state; with sequential evaluation it would flip twice)
    result = check(ROBOT, ROBOT_P, GOOD.replace("(toggle)", "(toggle)\n(toggle)"))
    assert not result.ok and result.message == "goal not reached: (lamp-on) is false"
    assert result.failed_step is None and result.steps == 6 and result.cost == 13


def test_delete_then_add():
    domain = """(define (domain d) (:predicates (p) (q))
      (:action a :parameters () :precondition (q) :effect (and (p) (not (p)) (not (q)) (q))))"""
    result = check(domain, "(define (problem x) (:domain d) (:init (q)) (:goal (and (p) (q))))", "(a)")
    assert result.ok and result.cost == 1  # no costs: the plan's length


def test_unknown_action():
    result = check(ROBOT, ROBOT_P, "(pick ball a)\n(fly a c)")
    assert not result.ok and result.failed_step == 2 and result.steps == 1
    assert result.message == "step 2 (fly a c): unknown action 'fly'"


def test_wrong_arity():
    result = check(ROBOT, ROBOT_P, "(move a)")
    assert result.message == "step 1 (move a): wrong arity: action 'move' takes 2 arguments, but 1 is given"


def test_argument_of_wrong_type_and_unknown_object():
    result = check(ROBOT, ROBOT_P, "(pick a ball)")
    assert result.message == (
        "step 1 (pick a ball): argument 1 'a' of action 'pick' (?i) must be of type 'item', but it is of type 'room'"
    )
    assert check(ROBOT, ROBOT_P, "(pick ball nowhere)").message == (
        "step 1 (pick ball nowhere): argument 2 'nowhere' is not an object of the problem")
    # a subtype is fine: crate is a box, a box an item
    assert check(ROBOT, ROBOT_P, "(move a b)\n(pick crate b)").steps == 2


def test_precondition_false_names_the_part():
    result = check(ROBOT, ROBOT_P, "(move b c)")
    assert result.message == "step 1 (move b c): precondition false: (at b) is false"
    result = check(ROBOT, ROBOT_P, "(move a c)")
    assert result.message == (
        "step 1 (move a c): precondition false: no part of (or (door a c) (door c a)) holds")
    result = check(ROBOT, ROBOT_P, "(pick ball a)\n(pick ball a)")
    assert result.message == "step 2 (pick ball a): precondition false: (free) is false"
    assert result.cost == 1 and result.steps == 1


def test_precondition_false_under_a_quantifier_gives_the_counterexample():
    result = check(ROBOT, ROBOT_P, "(move a b)\n(pick crate b)\n(toggle)")
    assert result.message == (
        "step 3 (toggle): precondition false: for ?b = crate: (holding crate) is true")


def test_goal_not_reached_names_the_part():
    result = check(ROBOT, ROBOT_P, "(pick ball a)\n(move a b)")
    assert not result.ok and result.failed_step is None
    assert result.message == "goal not reached: (in ball c) is false"


def test_quantified_goal_and_existential_precondition():
    domain = """(define (domain q) (:requirements :adl)
      (:predicates (seen ?x) (key ?x) (open))
      (:action look :parameters (?x) :effect (seen ?x))
      (:action unlock :parameters () :precondition (exists (?k) (and (key ?k) (seen ?k))) :effect (open)))"""
    problem = """(define (problem q) (:domain q) (:objects a b) (:init (key b))
      (:goal (and (open) (forall (?x) (seen ?x)))))"""
    assert check(domain, problem, "(look b)\n(unlock)\n(look a)").ok
    assert check(domain, problem, "(unlock)").message == (
        "step 1 (unlock): precondition false: no ?k - object satisfies (and (key ?k) (seen ?k))")
    assert check(domain, problem, "(look b)\n(unlock)").message == (
        "goal not reached: for ?x = a: (seen a) is false")


def test_a_cost_without_a_value():
    problem = ROBOT_P.replace("(= (distance b c) 4)", "")
    result = check(ROBOT, problem, "(pick ball a)\n(move a b)\n(move b c)")
    assert result.message == "step 3 (move b c): the cost (distance b c) has no value in the problem's :init"
    assert result.cost == 4 and result.steps == 2


def test_without_costs_the_cost_is_the_length():
    domain = "(define (domain d) (:predicates (p ?x)) (:action a :parameters (?x) :effect (p ?x)))"
    result = check(domain, "(define (problem x) (:domain d) (:objects o1 o2) (:init) (:goal (and (p o1) (p o2))))",
                   "(a o1)\n(a o2)\n(a o1)")
    assert result.ok and result.cost == 3


def test_empty_plan():
    domain = "(define (domain d) (:predicates (p)) (:action a :parameters () :effect (p)))"
    assert check(domain, "(define (problem x) (:domain d) (:init (p)) (:goal (p)))", "").ok
    assert check(domain, "(define (problem x) (:domain d) (:init) (:goal (p)))", "; nothing").message == (
        "goal not reached: (p) is false")


def test_read_plan():
    assert read_plan(GOOD) == [
        ("pick", ("ball", "a")), ("move", ("a", "b")), ("MOVE", ("B", "C")), ("drop", ("ball",)), ("toggle", ())]
    assert read_plan("0.000: (pick ball a) [1.000]\n1: (drop ball)") == [("pick", ("ball", "a")), ("drop", ("ball",))]
    with pytest.raises(ValueError, match="line 2"):
        read_plan("(pick ball a)\n(move a b\n")
    with pytest.raises(ValueError, match="line 1"):
        read_plan("pick ball a")


# ------------------------------------------------------------------ corpus --

GRIPPER_PLAN = """(pick ball1 rooma left)
(pick ball2 rooma right)
(move rooma roomb)
(drop ball1 roomb left)
(drop ball2 roomb right)
(move roomb rooma)
(pick ball3 rooma left)
(pick ball4 rooma right)
(move rooma roomb)
(drop ball3 roomb left)
(drop ball4 roomb right)
; cost = 11 (unit cost)
"""


@pytest.fixture
def gripper():
    folder = ipc_dir() / "gripper"
    if not (folder / "prob01.pddl").is_file():
        pytest.skip(f"IPC corpus not found: no gripper/prob01.pddl under {ipc_dir()} (set AFFPDDL_IPC)")
    return load(folder / "domain.pddl", folder / "prob01.pddl")


def test_an_ipc_plan(gripper):
    result = validate(gripper.domain, gripper.problem, read_plan(GRIPPER_PLAN))
    assert result.ok and result.cost == 11
    broken = GRIPPER_PLAN.replace("(move roomb rooma)\n", "")
    result = validate(gripper.domain, gripper.problem, read_plan(broken))
    assert result.message == "step 6 (pick ball3 rooma left): precondition false: (at-robby rooma) is false"
