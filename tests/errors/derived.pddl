(define (domain d)
  (:requirements :strips)
  (:predicates (p ?x) (q ?x))
  (:derived (q ?x) (p ?x))
  (:action a
    :parameters (?x)
    :effect (p ?x)))
