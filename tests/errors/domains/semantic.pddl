; A small semantic domain for the scene cases: every physobj needs a body,
; every pose a region and every robot the robot of the scene.
(define (domain semantic)
  (:requirements :strips :typing :semantics)
  (:types robot physobj pose - object)
  (:properties (pose :dynamic) (rigidity :static))
  (:relations reachable)
  (:predicates
    (at ?o - physobj ?p - pose)     :semantics ((?o pose equality ?p))
    (reach ?o - physobj ?r - robot) :semantics ((?o pose reachable ?r)))
  (:attachments
    (at object-at-pose)
    (reach can-reach-object)
    (reachable reachable-poses))
  (:action push
    :parameters (?o - physobj ?p - pose ?r - robot)
    :precondition (reach ?o ?r)
    :effect (at ?o ?p)
    :semantics ((?o pose equality ?p))))
