; domain: domains/plain.pddl
(define (domain other)
  (:requirements :strips)
  (:predicates (p ?x)))
