"""Grounding (affpddl.planner.ground): hand-written domains construct by construct, and every
IPC corpus task, checked against Fast Downward's translator and, through a small search on
the ground task, against the independent validator (affpddl.validate)."""

from __future__ import annotations

import contextlib
import heapq
import io
import os
import random
import subprocess
import sys
import time
from pathlib import Path

import pytest

from affpddl.diagnostics import Diagnostics, Source
from affpddl.frontend import load
from affpddl.grammar.parser import parse_source
from affpddl.model import model as m
from affpddl.model.compile import compile_domain, compile_problem
from affpddl.planner import ground as ground_module
from affpddl.planner.ground import GroundingError, ground
from affpddl.planner.task import GroundTask, atom_of, is_negative, neg, pos
from affpddl.validate import validate

ROOT = Path(__file__).resolve().parents[1]


def compiled(domain_text: str, problem_text: str) -> tuple[m.Domain, m.Problem]:
    d = Diagnostics()
    domain = compile_domain(parse_source(Source("d.pddl", domain_text), d), d)
    problem = compile_problem(parse_source(Source("p.pddl", problem_text), d), domain, d)
    assert not d.has_errors, [x.headline() for x in d if x.is_error]
    return domain, problem


def grounded(domain_text: str, problem_text: str, **kw) -> GroundTask:
    return ground(*compiled(domain_text, problem_text), **kw)


def names(task: GroundTask) -> list[str]:
    return [a.name for a in task.actions]


def lit(task: GroundTask, text: str) -> int:
    """The literal of '(p a b)' or '(not (p a b))' in `task`."""
    negated = text.startswith("(not ")
    inner = text[5:-1] if negated else text
    words = inner.strip("()").split()
    atom = task.atom_index[m.Atom(words[0], tuple(words[1:]))]
    return neg(atom) if negated else pos(atom)


def texts(task: GroundTask, lits) -> set[str]:
    return {task.literal_text(x) for x in lits}


def action(task: GroundTask, name: str, variant: int = 0):
    found = [a for a in task.actions if a.name == name and a.variant == variant]
    assert found, f"{name} (variant {variant}) not in {names(task)}"
    return found[0]


# ------------------------------------------------------------ typing/either --

TYPES = """(define (domain types)
  (:requirements :typing)
  (:types truck plane - vehicle  vehicle place - object  boat)
  (:constants depot - place)
  (:predicates (at ?v - object ?p - place) (visited ?p - place))
  (:action go
    :parameters (?v - vehicle ?to - place)
    :precondition (and)
    :effect (and (at ?v ?to) (visited ?to)))
  (:action sail
    :parameters (?v - (either boat plane) ?to - place)
    :effect (at ?v ?to)))"""

TYPES_P = """(define (problem p) (:domain types)
  (:objects t1 - truck p1 - plane b1 - boat home - place)
  (:init) (:goal (at t1 home)))"""


def test_objects_are_typed_with_subtypes_and_either():
    task = grounded(TYPES, TYPES_P)
    go = sorted(a.args for a in task.actions if a.schema == "go")
    # vehicle: its subtypes' objects (not the boat); place: the constant first, then the problem's object
    assert go == sorted([("t1", "depot"), ("t1", "home"), ("p1", "depot"), ("p1", "home")])
    sail = [a.args for a in task.actions if a.schema == "sail"]
    assert sail == [("p1", "depot"), ("p1", "home"), ("b1", "depot"), ("b1", "home")]
    # declaration order: constants before the problem's objects, parameters in order, the first slowest
    assert [a.args for a in task.actions if a.schema == "go"] == [
        ("t1", "depot"), ("t1", "home"), ("p1", "depot"), ("p1", "home")]


# ----------------------------------------------------------------- statics --

ROADS = """(define (domain roads)
  (:requirements :typing :negative-preconditions :equality)
  (:types city truck)
  (:predicates (road ?a ?b - city) (at ?t - truck ?c - city) (big ?c - city) (closed ?c - city))
  (:action drive
    :parameters (?t - truck ?from ?via ?to - city)
    :precondition (and (at ?t ?from) (road ?from ?via) (road ?via ?to) (not (closed ?via)))
    :effect (and (not (at ?t ?from)) (at ?t ?to))))"""


def roads_problem(n: int, closed: tuple[int, ...] = ()) -> str:
    cities = " ".join(f"c{i}" for i in range(n))
    roads = " ".join(f"(road c{i} c{i + 1})" for i in range(n - 1))
    shut = " ".join(f"(closed c{i})" for i in closed)
    return f"""(define (problem p) (:domain roads)
      (:objects {cities} - city t - truck)
      (:init (at t c0) {roads} {shut}) (:goal (at t c{n - 1})))"""


def test_static_atoms_are_evaluated_and_simplified_away():
    task = grounded(ROADS, roads_problem(5, closed=(2,)))
    # c0->c1->c2 has c2 closed; c1->c2->c3 too; c2->c3->c4 is fine, but from c2: reachable?
    assert names(task) == ["(drive t c0 c1 c2)", "(drive t c2 c3 c4)"]
    preds = {a.predicate for a in task.atoms}
    assert preds == {"at"}  # road and closed are static: no atom of theirs is left
    assert m.Atom("road", ("c0", "c1")) in task.static_facts
    assert action(task, "(drive t c0 c1 c2)").precondition == (lit(task, "(at t c0)"),)


def test_statics_drive_the_join_not_the_cross_product(monkeypatch):
    """200 cities: the cross product of ?from ?via ?to is 8 million; the join sees ~200 instances."""
    seen = []
    original = ground_module._Grounder.inst

    def counting(self, node, s):
        if node is not True and node is not False and node[0] == "and":
            seen.append(1)
        return original(self, node, s)

    monkeypatch.setattr(ground_module._Grounder, "inst", counting)
    t0 = time.process_time()  # CPU time: a loaded machine does not change it
    task = grounded(ROADS, roads_problem(200))
    assert time.process_time() - t0 < 5
    assert len(seen) <= 200  # one precondition instance per path of two roads (198)
    assert len(task.actions) == 99  # from c0 by steps of two: c0->c2, c2->c4, ...


def test_equality_is_evaluated_at_grounding_time():
    domain = """(define (domain eq) (:requirements :equality :negative-preconditions)
      (:constants hub)
      (:predicates (p ?x ?y) (q ?x))
      (:action a :parameters (?x ?y) :precondition (not (= ?x ?y)) :effect (p ?x ?y))
      (:action b :parameters (?x) :precondition (= ?x hub) :effect (q ?x)))"""
    task = grounded(domain, "(define (problem e) (:domain eq) (:objects o1 o2) (:init) (:goal (p o1 o2)))")
    assert names(task) == [
        "(a hub o1)", "(a hub o2)", "(a o1 hub)", "(a o1 o2)", "(a o2 hub)", "(a o2 o1)", "(b hub)"]


# ---------------------------------------------------- negative preconditions --

SWITCH = """(define (domain switch) (:requirements :negative-preconditions)
  (:predicates (on ?l) (broken ?l) (seen ?l))
  (:action switch-on :parameters (?l) :precondition (and (not (on ?l)) (not (broken ?l))) :effect (on ?l))
  (:action look :parameters (?l) :precondition (not (on ?l)) :effect (seen ?l))
  (:action break :parameters (?l) :precondition (on ?l) :effect (broken ?l)))"""


def test_negative_preconditions_and_their_reachability():
    problem = "(define (problem s) (:domain switch) (:objects l1 l2) (:init (on l2) (broken l2)) (:goal (on l1)))"
    task = grounded(SWITCH, problem)
    # l2 is on and nothing switches it off: (not (on l2)) is never reachable, so neither is look l2
    assert "(look l2)" not in names(task) and "(switch-on l2)" not in names(task)
    assert "(look l1)" in names(task)
    on = action(task, "(switch-on l1)")
    assert texts(task, on.precondition) == {"(not (on l1))", "(not (broken l1))"}
    # (on l2) is true and never deleted: it is simplified away like a static fact
    assert m.Atom("on", ("l2",)) in task.static_facts
    assert m.Atom("on", ("l2",)) not in task.atom_index
    assert texts(task, task.init) == set()  # (broken l2) is true forever too


# ------------------------------------------------------ disjunction -> variants --

OR = """(define (domain alt) (:requirements :disjunctive-preconditions :negative-preconditions)
  (:predicates (key ?d) (code ?d) (open ?d) (alarm))
  (:action open :parameters (?d)
    :precondition (and (not (open ?d)) (or (key ?d) (and (code ?d) (not (alarm)))))
    :effect (open ?d))
  (:action get :parameters (?d) :effect (and (key ?d) (code ?d) (alarm))))"""


def test_a_disjunctive_precondition_gives_one_variant_per_disjunct():
    task = grounded(OR, "(define (problem a) (:domain alt) (:objects door) (:init) (:goal (open door)))")
    v0, v1 = action(task, "(open door)", 0), action(task, "(open door)", 1)
    assert texts(task, v0.precondition) == {"(not (open door))", "(key door)"}
    assert texts(task, v1.precondition) == {"(not (open door))", "(code door)", "(not (alarm))"}
    assert v0.effects == v1.effects
    assert [a.variant for a in task.actions if a.schema == "open"] == [0, 1]
    assert all(list(a.precondition) == sorted(a.precondition) for a in task.actions)


def test_a_static_disjunct_removes_the_split():
    domain = """(define (domain alt) (:requirements :disjunctive-preconditions :negative-preconditions)
      (:predicates (master ?d) (code ?d) (open ?d) (alarm))
      (:action open :parameters (?d)
        :precondition (and (not (open ?d)) (or (master ?d) (and (code ?d) (not (alarm)))))
        :effect (open ?d))
      (:action get :parameters (?d) :effect (and (code ?d) (alarm))))"""
    problem = "(define (problem a) (:domain alt) (:objects door) (:init (master door)) (:goal (open door)))"
    task = grounded(domain, problem)
    assert [(a.name, a.variant) for a in task.actions if a.schema == "open"] == [("(open door)", 0)]
    assert texts(task, action(task, "(open door)").precondition) == {"(not (open door))"}


def test_the_dnf_is_capped_with_a_clear_error():
    parts = " ".join(f"(or (a{i}) (b{i}))" for i in range(12))  # 4096 disjuncts
    preds = " ".join(f"(a{i}) (b{i})" for i in range(12))
    domain = f"""(define (domain big) (:requirements :disjunctive-preconditions)
      (:predicates {preds} (done))
      (:action huge :parameters () :precondition (and {parts}) :effect (done))
      (:action set :parameters () :effect (and {preds})))"""
    problem = "(define (problem b) (:domain big) (:init) (:goal (done)))"
    with pytest.raises(GroundingError, match="action 'huge'.*1024 disjuncts") as info:
        grounded(domain, problem)
    assert isinstance(info.value, ValueError)
    assert len(grounded(domain, problem, dnf_cap=5000).actions) == 4096 + 1


# ------------------------------------------------------------ quantifiers --

ROOMS = """(define (domain rooms) (:requirements :typing :adl)
  (:types room ball)
  (:predicates (in ?b - ball ?r - room) (lit ?r - room) (done) (seen ?b - ball) (big ?b - ball))
  (:action finish :parameters (?r - room)
    :precondition (and (forall (?b - ball) (imply (big ?b) (in ?b ?r)))
                       (exists (?b - ball) (and (seen ?b) (in ?b ?r))))
    :effect (done))
  (:action look :parameters (?b - ball) :effect (seen ?b)))"""


def test_exists_and_forall_expand_over_typed_objects():
    problem = """(define (problem r) (:domain rooms)
      (:objects r1 r2 - room b1 b2 b3 - ball)
      (:init (in b1 r1) (in b2 r1) (in b3 r2) (big b1) (big b2))
      (:goal (forall (?b - ball) (seen ?b))))"""
    task = grounded(ROOMS, problem)
    # forall big ball in r2: b1, b2 are in r1 for ever (in is static here): finish r2 is false
    finish = [a for a in task.actions if a.schema == "finish"]
    assert [a.name for a in finish] == ["(finish r1)"] * 2  # exists: b1 or b2 seen
    assert [texts(task, a.precondition) for a in finish] == [{"(seen b1)"}, {"(seen b2)"}]
    assert [texts(task, g) for g in task.goals] == [{"(seen b1)", "(seen b2)", "(seen b3)"}]


def test_goal_true_and_false_after_simplification():
    domain = "(define (domain g) (:predicates (s ?x) (f ?x)) (:action a :parameters (?x) :effect (f ?x)))"
    true_goal = grounded(domain, "(define (problem g) (:domain g) (:objects o) (:init (s o)) (:goal (s o)))")
    assert true_goal.goals == ((),)
    false_goal = grounded(domain, "(define (problem g) (:domain g) (:objects o) (:init) (:goal (s o)))")
    assert false_goal.goals == ()


# ----------------------------------------------------- conditional effects --

LIFT = """(define (domain lift) (:requirements :typing :adl)
  (:types person floor)
  (:predicates (at ?p - person ?f - floor) (lift-at ?f - floor) (inside ?p - person)
               (vip ?p - person) (paid ?p - person) (served ?p - person) (log ?f - floor))
  (:action stop :parameters (?f - floor)
    :precondition (lift-at ?f)
    :effect (and (forall (?p - person)
                   (when (and (at ?p ?f) (or (vip ?p) (paid ?p))) (and (inside ?p) (not (at ?p ?f)))))
                 (forall (?p - person) (when (and (inside ?p) (vip ?p)) (served ?p)))
                 (when (not (lift-at ?f)) (log ?f))))
  (:action pay :parameters (?p - person) :effect (paid ?p)))"""


def test_forall_when_effects_ground_per_object_and_per_disjunct():
    problem = """(define (problem l) (:domain lift)
      (:objects ann bob - person f1 f2 - floor)
      (:init (lift-at f1) (at ann f1) (at bob f1) (vip ann))
      (:goal (served ann)))"""
    task = grounded(LIFT, problem)
    stop = action(task, "(stop f1)")
    effects = {(frozenset(texts(task, e.condition)), task.literal_text(e.literal)) for e in stop.effects}
    assert effects == {
        # vip is static: ann's condition loses it, bob's (or (vip bob) (paid bob)) becomes (paid bob)
        (frozenset({"(at ann f1)"}), "(inside ann)"),
        (frozenset({"(at ann f1)"}), "(not (at ann f1))"),
        (frozenset({"(at bob f1)", "(paid bob)"}), "(inside bob)"),
        (frozenset({"(at bob f1)", "(paid bob)"}), "(not (at bob f1))"),
        (frozenset({"(inside ann)"}), "(served ann)"),  # bob is not a vip: his effect is dropped
        # (when (not (lift-at f1)) ...) contradicts the precondition: dropped
    }
    deletes = [is_negative(e.literal) for e in stop.effects]
    assert deletes == sorted(deletes, reverse=True)  # deletes first


def test_an_effect_condition_with_k_disjuncts_gives_k_effects():
    problem = """(define (problem l) (:domain lift)
      (:objects ann - person f1 - floor) (:init (lift-at f1) (at ann f1)) (:goal (inside ann)))"""
    domain = LIFT.replace("(:action pay :parameters (?p - person) :effect (paid ?p))",
                          "(:action pay :parameters (?p - person) :effect (and (paid ?p) (vip ?p)))")
    assert domain != LIFT
    task = grounded(domain, problem)
    stop = action(task, "(stop f1)")
    inside = [texts(task, e.condition) for e in stop.effects if task.literal_text(e.literal) == "(inside ann)"]
    assert sorted(map(sorted, inside)) == [["(at ann f1)", "(paid ann)"], ["(at ann f1)", "(vip ann)"]]


def test_forall_effects_over_an_empty_type_and_a_shadowed_parameter():
    domain = """(define (domain e) (:requirements :typing :adl)
      (:types a b)
      (:predicates (p ?x - a) (q ?y - b) (r ?x - a))
      (:action act :parameters (?x - a)
        :effect (and (forall (?y - b) (q ?y)) (forall (?x - a) (when (p ?x) (r ?x))) (p ?x))))"""
    task = grounded(domain, "(define (problem e) (:domain e) (:objects a1 a2 - a) (:init (p a2)) (:goal (r a1)))")
    effects = {a.name: {(frozenset(texts(task, e.condition)), task.literal_text(e.literal)) for e in a.effects}
               for a in task.actions}
    # no object of type b: no (q ...) effect; the inner ?x ranges over every a; (p a2) is true for ever
    assert effects == {
        "(act a1)": {(frozenset({"(p a1)"}), "(r a1)"), (frozenset(), "(r a2)"), (frozenset(), "(p a1)")},
        "(act a2)": {(frozenset({"(p a1)"}), "(r a1)"), (frozenset(), "(r a2)")},
    }


# ------------------------------------------------------------------- costs --

COSTS = """(define (domain c) (:requirements :typing :action-costs)
  (:types place)
  (:predicates (at ?p - place) (road ?a ?b - place))
  (:functions (total-cost) - number (length ?a ?b - place) - number)
  (:action drive :parameters (?a ?b - place)
    :precondition (and (at ?a) (road ?a ?b))
    :effect (and (not (at ?a)) (at ?b) (increase (total-cost) (length ?a ?b)) (increase (total-cost) 1))))"""

COSTS_P = """(define (problem c) (:domain c) (:objects x y z - place)
  (:init (at x) (road x y) (road y z) (= (length x y) 5) (= (length y z) 7) (= (total-cost) 0))
  (:goal (at z)) (:metric minimize (total-cost)))"""


def test_costs_come_from_the_numeric_init():
    task = grounded(COSTS, COSTS_P)
    assert task.has_costs
    assert {a.name: a.cost for a in task.actions} == {"(drive x y)": 6.0, "(drive y z)": 8.0}


def test_a_missing_cost_value_is_an_error_naming_it():
    problem = COSTS_P.replace("(= (length y z) 7)", "")
    with pytest.raises(GroundingError, match=r"\(length y z\)"):
        grounded(COSTS, problem)


def test_without_costs_every_action_costs_one():
    task = grounded(ROADS, roads_problem(5))
    assert not task.has_costs and {a.cost for a in task.actions} == {1.0}
    domain = SWITCH.replace("(:predicates", "(:functions (total-cost) - number) (:predicates")
    metric_only = grounded(domain, "(define (problem s) (:domain switch) (:objects l) (:init (= (total-cost) 0))"
                                   " (:goal (on l)) (:metric minimize (total-cost)))")
    assert metric_only.has_costs  # a metric over total-cost and no increase: every action is free
    assert {a.cost for a in metric_only.actions} == {0.0}


# ------------------------------------------------------ relaxed reachability --


def test_relaxed_reachability_prunes_actions_and_atoms():
    domain = """(define (domain chain) (:requirements :typing)
      (:types node)
      (:predicates (at ?n - node) (edge ?a ?b - node) (mark ?n - node))
      (:action move :parameters (?a ?b - node) :precondition (and (at ?a) (edge ?a ?b))
        :effect (and (at ?b) (not (at ?a))))
      (:action mark :parameters (?n - node) :precondition (at ?n) :effect (mark ?n)))"""
    problem = """(define (problem c) (:domain chain) (:objects n1 n2 n3 n4 - node)
      (:init (at n1) (edge n1 n2) (edge n3 n4)) (:goal (mark n4)))"""
    task = grounded(domain, problem)
    assert names(task) == ["(move n1 n2)", "(mark n1)", "(mark n2)"]
    assert {str(a) for a in task.atoms} == {"(at n1)", "(at n2)", "(mark n1)", "(mark n2)"}
    assert task.goals == ()  # (mark n4) is never reached
    assert sorted(task.atom_index.values()) == list(range(len(task.atoms)))  # dense
    assert [str(a) for a in task.atoms] == ["(at n1)", "(at n2)", "(mark n1)", "(mark n2)"]  # declaration order


def test_keep_fluent_predicates_are_neither_static_nor_assumed_false():
    domain = """(define (domain k) (:requirements :typing)
      (:types obj)
      (:predicates (reachable ?o - obj) (held ?o - obj))
      (:action grasp :parameters (?o - obj) :precondition (reachable ?o) :effect (held ?o)))"""
    problem = "(define (problem k) (:domain k) (:objects a b - obj) (:init (reachable a)) (:goal (held b)))"
    plain = grounded(domain, problem)
    assert names(plain) == ["(grasp a)"] and {str(a) for a in plain.atoms} == {"(held a)"}
    kept = grounded(domain, problem, keep_fluent=frozenset({"reachable"}))
    assert names(kept) == ["(grasp a)", "(grasp b)"]
    assert texts(kept, action(kept, "(grasp b)").precondition) == {"(reachable b)"}
    assert texts(kept, kept.init) == {"(reachable a)"}
    assert [texts(kept, g) for g in kept.goals] == [{"(held b)"}]


def test_the_tool_use_domain_keeps_its_semantics():
    task = load(ROOT / "domains" / "tooluse.pddl", ROOT / "problems" / "push-screwdriver.pddl")
    attached = frozenset(task.domain.attachments)
    g = ground(task.domain, task.problem, keep_fluent=attached)
    push = action(g, "(push can beyond fetch)")
    assert [str(t) for t in push.semantics] == ["(can pose equality beyond)"]
    augment = action(g, "(augment fetch screwdriver)")  # no :effect, only :semantics: kept
    assert augment.effects == ()
    assert [str(t) for t in augment.semantics] == ["(fetch eeconfig affinh screwdriver)",
                                                    "(fetch boundedness equality true)",
                                                    "(screwdriver boundedness equality true)"]
    assert g.evaluated and all(g.atoms[a].predicate.lower() in attached for a in g.evaluated)


def test_grounding_is_deterministic():
    problem = """(define (problem l) (:domain lift)
      (:objects ann bob cy - person f1 f2 f3 - floor)
      (:init (lift-at f1) (at ann f1) (at bob f2) (at cy f3) (vip ann)) (:goal (served ann)))"""
    a, b = grounded(LIFT, problem), grounded(LIFT, problem)
    assert a.atoms == b.atoms and a.actions == b.actions and a.goals == b.goals and a.init == b.init


def test_grounding_does_not_depend_on_string_hashing():
    """Same numbering and order in processes with different hash seeds (sets of names iterate differently)."""
    script = (
        "import sys; sys.path.insert(0, sys.argv[1]); from test_ground import *; "
        "p = '(define (problem l) (:domain lift) (:objects ann bob cy - person f1 f2 f3 - floor) "
        "(:init (lift-at f1) (at ann f1) (at bob f2) (at cy f3) (vip ann) (vip cy)) (:goal (served ann)))'; "
        "t = grounded(LIFT, p); print(repr((t.atoms, t.actions, sorted(t.init), t.goals)))"
    )
    outputs = set()
    for seed in ("1", "2"):
        env = {**os.environ, "PYTHONHASHSEED": seed}
        run = subprocess.run([sys.executable, "-c", script, str(ROOT / "tests")], env=env,
                             capture_output=True, text=True, timeout=60)
        assert run.returncode == 0, run.stderr
        outputs.add(run.stdout)
    assert len(outputs) == 1


# ---------------------------------------------------------------- the corpus --


def _search(task: GroundTask, limit: int = 200_000):
    """Greedy best-first search (goal count) on the ground task; the plan or None."""
    goals = task.goals
    if not goals:
        return None

    def holds(lits, state):
        return all((atom_of(x) in state) != is_negative(x) for x in lits)

    def h(state):
        return min(sum(1 for x in g if (atom_of(x) in state) == is_negative(x)) for g in goals)

    start = frozenset(task.init)
    parent = {start: None}
    frontier = [(h(start), 0, start)]
    tick = 0
    while frontier and tick < limit:
        hv, _, state = heapq.heappop(frontier)
        if hv == 0:
            plan = []
            while parent[state] is not None:
                state, act = parent[state]
                plan.append((act.schema, act.args))
            return plan[::-1]
        for act in task.actions:
            if not holds(act.precondition, state):
                continue
            fired = [e.literal for e in act.effects if holds(e.condition, state)]
            nxt = (state - {atom_of(x) for x in fired if is_negative(x)}) | {
                atom_of(x) for x in fired if not is_negative(x)}
            if nxt not in parent:
                parent[nxt] = (state, act)
                tick += 1
                heapq.heappush(frontier, (h(nxt), tick, nxt))
    return None


def _fd_actions(domain: Path, problem: Path) -> set[str]:
    from fast_downward.translate import instantiate, normalize, options, pddl_parser

    with contextlib.redirect_stdout(io.StringIO()):
        options.set_options([str(domain), str(problem)])
        task = pddl_parser.open(str(domain), str(problem))
        normalize.normalize(task)
        _, _, actions, _, _, _ = instantiate.explore(task)
    return {" ".join(a.name.lower().split()).replace(" )", ")") for a in actions}


def test_every_corpus_task_grounds(ipc_domain):
    times = []
    for problem in ipc_domain.problems:
        task = load(ipc_domain.domain, problem)
        t0 = time.perf_counter()
        g = ground(task.domain, task.problem)
        times.append((time.perf_counter() - t0, problem.name, len(g.atoms), len(g.actions)))
        assert g.actions and g.goals, problem.name
        assert sorted(g.atom_index.values()) == list(range(len(g.atoms)))
    slowest = max(times)
    print(f"\n{ipc_domain.name}: {len(times)} tasks ground in {sum(t for t, *_ in times):.2f} s; "
          f"slowest {slowest[1]} {slowest[0]:.3f} s ({slowest[2]} atoms, {slowest[3]} actions)")


SEARCH_TOO_HARD = {"barman-opt11-strips"}  # for the naive goal-count search here; random walks check it


def _applicable(task: GroundTask, state: frozenset[int]):
    return [a for a in task.actions if _holds(a.precondition, state)]


def _holds(lits, state) -> bool:
    return all((atom_of(x) in state) != is_negative(x) for x in lits)


def _apply(act, state: frozenset[int]) -> frozenset[int]:
    fired = [e.literal for e in act.effects if _holds(e.condition, state)]
    return (state - {atom_of(x) for x in fired if is_negative(x)}) | {atom_of(x) for x in fired if not is_negative(x)}


def test_corpus_grounding_matches_fast_downward_and_the_validator(ipc_domain):
    """The first problem: the same ground actions as FD's translator; random walks on the ground
    task are valid step by step for the independent lifted validator, reach the same states,
    and agree on the goal; a plan found on the ground task is valid."""
    problem = ipc_domain.problems[0]
    task = load(ipc_domain.domain, problem)
    g = ground(task.domain, task.problem)
    assert {a.name.lower() for a in g.actions} == _fd_actions(ipc_domain.domain, problem)

    rng = random.Random(ipc_domain.name)
    for _ in range(3):
        state, plan = frozenset(g.init), []
        for _ in range(30):
            choices = _applicable(g, state)
            if not choices:
                break
            act = rng.choice(choices)
            state = _apply(act, state)
            plan.append((act.schema, act.args))
        result = validate(task.domain, task.problem, plan)
        assert result.steps == len(plan), result.message
        # the static facts (and the fluents never deleted) were simplified away: they are all still true
        assert result.state == frozenset(g.atoms[a] for a in state) | g.static_facts
        assert result.ok == any(_holds(goal, state) for goal in g.goals), result.message

    if ipc_domain.name in SEARCH_TOO_HARD:
        return
    plan = _search(g, limit=20_000)
    assert plan is not None, f"no plan found for {problem.name}"
    result = validate(task.domain, task.problem, plan)
    assert result.ok, result.message
    if g.has_costs:
        by_name = {(a.schema, a.args): a.cost for a in g.actions}
        assert result.cost == pytest.approx(sum(by_name[s] for s in plan) + _initial_cost(task.problem))


def _initial_cost(problem: m.Problem) -> float:
    return sum(f.value for f in problem.numeric_init if f.target.name.lower() == "total-cost")
