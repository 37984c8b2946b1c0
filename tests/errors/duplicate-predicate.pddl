(define (domain d)
  (:requirements :strips)
  (:predicates (p ?x)
               (q ?x)
               (p ?x ?y))
  (:action a
    :parameters (?x)
    :precondition (p ?x)
    :effect (q ?x)))
