(define (domain d)
  (:requirements :strips :semantics)
  (:properties (pose :dynamic))
  (:relations reachable)
  (:predicates (near ?o ?r) :semantics ((?o pose reachable ?r)))
  (:attachments (reachable can-reach-object))
  (:action a
    :parameters (?o ?r)
    :effect (near ?o ?r)))
