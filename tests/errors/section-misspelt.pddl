(define (domain d)
  (:requirements :strips)
  (:predicate (p ?x))
  (:action a
    :parameters (?x)
    :precondition (p ?x)
    :effect (not (p ?x))))
