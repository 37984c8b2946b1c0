(define (domain d)
  (:requirements :strips :semantics)
  (:predicates (near ?o ?r))
  (:attachments (near reachable-poses))
  (:action a
    :parameters (?o ?r)
    :effect (near ?o ?r)))
