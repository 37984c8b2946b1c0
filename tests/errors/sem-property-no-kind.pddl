(define (domain d)
  (:requirements :strips :semantics)
  (:properties
    (pose :dynamic)
    (rigidity))
  (:predicates (rigid ?o) :semantics ((?o rigidity existence)))
  (:action a
    :parameters (?o)
    :effect (rigid ?o)))
