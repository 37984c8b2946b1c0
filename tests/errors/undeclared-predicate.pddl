(define (domain d)
  (:requirements :strips)
  (:predicates (holding ?x) (clear ?x))
  (:action a
    :parameters (?x)
    :precondition (holdng ?x)
    :effect (clear ?x)))
