(define (domain d)
  (:requirements :strips :semantics)
  (:properties (pose :dynamic))
  (:predicates (at ?o ?p))
  (:action push
    :parameters (?o ?p ?q)
    :effect (at ?o ?p)
    :semantics ((?o pose equality ?p ?q))))
