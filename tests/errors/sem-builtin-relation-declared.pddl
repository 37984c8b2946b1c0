(define (domain d)
  (:requirements :strips :semantics)
  (:properties (pose :dynamic))
  (:relations reachable equality)
  (:predicates (near ?o ?r) :semantics ((?o pose reachable ?r)))
  (:action a
    :parameters (?o ?r)
    :effect (near ?o ?r)))
