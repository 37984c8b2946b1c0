(define (domain d)
  (:requirements :strips :action-costs)
  (:predicates (p ?x))
  (:functions (total-cost) - number)
  (:action a
    :parameters (?x)
    :effect (and (p ?x) (assign total-cost 1))))
