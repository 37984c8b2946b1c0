(define (domain d)
  (:requirements :strips :semantics)
  (:properties (pose :dynamic) (rigidity :static))
  (:predicates (soft ?o))
  (:action squash
    :parameters (?o)
    :effect (soft ?o)
    :semantics ((?o rigidity equality false))))
