(define (domain d)
  (:requirements :strips :semantics)
  (:properties (pose :dynamic))
  (:predicates (at ?o ?p))
  (:action push
    :parameters (?o ?p)
    :effect (at ?o ?p)
    :semantics ((?o pose equality ?q))))
