(define (domain d)
  (:requirements :strips)
  (:predicates (on ?x ?y) (clear ?x))
  (:action a
    :parameters (?x ?y)
    :precondition (on ?x)
    :effect (clear ?y)))
