; Six independent faults in the semantics extension: one run reports them all.
(define (domain several)
  (:requirements :strips :semantics)
  (:properties (pose :dynamic) (rigidity :static) (support))
  (:relations reachable)
  (:predicates
    (at ?o ?p)    :semantics ((?o poze equality ?p))
    (near ?o ?r)  :semantics ((?o pose reachabel ?r)))
  (:attachments (near can-reach-objct))
  (:action squash
    :parameters (?o ?p)
    :effect (at ?o ?p)
    :semantics ((?o rigidity equality false) (?o pose equality ?q))))
