(define (domain d)
  (:requirements :strips :semantics)
  (:predicates (hasHook ?r))
  (:attachments (hasHoook has-hook))
  (:action a
    :parameters (?r)
    :effect (hasHook ?r)))
