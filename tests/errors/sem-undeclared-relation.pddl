(define (domain d)
  (:requirements :strips :semantics)
  (:properties (pose :dynamic))
  (:relations reachable)
  (:predicates (near ?o ?r) :semantics ((?o pose reachabel ?r)))
  (:action a
    :parameters (?o ?r)
    :effect (near ?o ?r)))
