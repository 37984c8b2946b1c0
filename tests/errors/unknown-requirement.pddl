(define (domain d)
  (:requirements :strips :negative-precondition)
  (:predicates (p ?x))
  (:action a
    :parameters (?x)
    :precondition (p ?x)
    :effect (not (p ?x))))
