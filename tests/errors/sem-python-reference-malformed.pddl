(define (domain d)
  (:requirements :strips :semantics)
  (:predicates (near ?o ?r))
  (:attachments (near "python:my-pkg.geometry"))
  (:action a
    :parameters (?o ?r)
    :effect (near ?o ?r)))
