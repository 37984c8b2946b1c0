(define (domain d)
  (:requirements :strips :semantics)
  (:properties
    (shape :static :subtype-of hook)
    (hook :static :subtype-of shape))
  (:predicates (hasHook ?r) :semantics ((?r hook existence)))
  (:action a
    :parameters (?r)
    :effect (hasHook ?r)))
