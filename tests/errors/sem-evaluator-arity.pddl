(define (domain d)
  (:requirements :strips :semantics)
  (:predicates (hasHook ?r ?t))
  (:attachments (hasHook has-hook))
  (:action a
    :parameters (?r ?t)
    :effect (hasHook ?r ?t)))
