(define (domain d)
  (:requirements :strips :semantics)
  (:predicates (p ?x))
  (:attachments (p "python:pkg.mod:fn))
  (:action a
    :parameters (?x)
    :effect (p ?x)))
