(define (domain d)
  (:requirements :strips)
  (:predicates (p ?x))
  (:action a
    :parameters (?x)
    :precond (p ?x)
    :effect (not (p ?x))))
