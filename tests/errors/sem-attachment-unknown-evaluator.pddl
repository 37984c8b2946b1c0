(define (domain d)
  (:requirements :strips :semantics)
  (:predicates (hasHook ?r))
  (:attachments (hasHook has-hok))
  (:action a
    :parameters (?r)
    :effect (hasHook ?r)))
