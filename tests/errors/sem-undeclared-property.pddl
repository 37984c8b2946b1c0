(define (domain d)
  (:requirements :strips :semantics)
  (:properties (pose :dynamic))
  (:predicates (at ?o ?p) :semantics ((?o poze equality ?p)))
  (:action a
    :parameters (?o ?p)
    :effect (at ?o ?p)))
