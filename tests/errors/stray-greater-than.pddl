(define (domain d)
  (:requirements :strips)
  (:predicates (p ?x) > (q ?x))
  (:action a
    :parameters (?x)
    :effect (p ?x)))
