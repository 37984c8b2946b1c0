; The tool-use domain of "Improvisational Robot Tool Use using Affordance
; based Planning" (UCSD, 2023): push, pull, poke, pick-up, drop and Augment,
; with the predicates of thesis §3.2 and their RelationTuples (§4.2).
(define (domain tool-use)
  (:requirements :strips :typing :negative-preconditions :semantics)
  (:types robot physobj pose - object)

  ; Dispositions (thesis §4.2, §4.4.1): what can change, and what is a kind of what.
  (:properties
    (pose :dynamic)
    (boundedness :dynamic)
    (eeconfig :dynamic)
    (configuration :static)
    (shape :static :subtype-of configuration)
    (hook :static :subtype-of shape)
    (flat-end :static :subtype-of shape)
    (sharp-end :static :subtype-of shape)
    (dimensions :static :subtype-of configuration)
    (rigidity :static)
    (support :static))

  ; Function relations (thesis §4.4.2), evaluated by attachments.
  (:relations f_sl reachable reaches)

  (:predicates
    (objectAtPose ?o - physobj ?p - pose)       :semantics ((?o pose equality ?p))
    (straightLineExists ?o - physobj ?p - pose) :semantics ((?o pose f_sl ?p))
    (canReachObj ?o - physobj ?r - robot)       :semantics ((?o pose reachable ?r) (?r eeconfig reaches ?o))
    (canReachPose ?p - pose ?r - robot)         :semantics ((?r eeconfig reaches ?p))
    (hasHook ?r - robot)                        :semantics ((?r hook existence))
    (hasFlatEnd ?r - robot)                     :semantics ((?r flat-end existence))
    (isSlidable ?o - physobj)                   :semantics ((?o support existence))
    (isRollable ?o - physobj)                   :semantics ((?o shape existence))
    (isObjectFree ?o - physobj)                 :semantics ((?o boundedness equality false))
    (robotHandEmpty ?r - robot)                 :semantics ((?r boundedness equality false))
    (isHolding ?o - physobj ?r - robot)         :semantics ((?o boundedness equality true) (?r eeconfig reaches ?o)))

  ; Which evaluator answers each geometric predicate and relation.
  (:attachments
    (objectAtPose object-at-pose)
    (straightLineExists straight-line-exists)
    (canReachObj can-reach-object)
    (canReachPose can-reach-pose)
    (hasHook has-hook)
    (hasFlatEnd has-flat-end)
    (isSlidable is-slidable)
    (isRollable is-rollable)
    (isObjectFree object-free)
    (robotHandEmpty hand-empty)
    (isHolding holding)
    (f_sl straight-line-poses)
    (reachable reachable-poses))

  (:action push
    :parameters (?o - physobj ?p - pose ?r - robot)
    :precondition (and (canReachObj ?o ?r) (hasFlatEnd ?r) (isSlidable ?o)
                       (straightLineExists ?o ?p) (canReachPose ?p ?r))
    :effect (objectAtPose ?o ?p)
    :semantics ((?o pose equality ?p)))

  (:action pull
    :parameters (?o - physobj ?p - pose ?r - robot)
    :precondition (and (canReachObj ?o ?r) (hasHook ?r) (isSlidable ?o)
                       (straightLineExists ?o ?p) (canReachPose ?p ?r))
    :effect (objectAtPose ?o ?p)
    :semantics ((?o pose equality ?p)))

  (:action poke
    :parameters (?o - physobj ?p - pose ?r - robot)
    :precondition (and (canReachObj ?o ?r) (isRollable ?o) (straightLineExists ?o ?p))
    :effect (objectAtPose ?o ?p)
    :semantics ((?o pose equality ?p)))

  (:action pick-up
    :parameters (?o - physobj ?r - robot)
    :precondition (and (robotHandEmpty ?r) (canReachObj ?o ?r) (isObjectFree ?o))
    :effect (and (isHolding ?o ?r) (not (robotHandEmpty ?r)))
    :semantics ((?o boundedness equality true) (?r boundedness equality true)))

  (:action drop
    :parameters (?o - physobj ?r - robot)
    :precondition (isHolding ?o ?r)
    :effect (and (robotHandEmpty ?r) (not (isHolding ?o ?r)))
    :semantics ((?o boundedness equality false) (?r boundedness equality false)))

  (:action augment
    :parameters (?r - robot ?t - physobj)
    :precondition (and (robotHandEmpty ?r) (canReachObj ?t ?r))
    :semantics ((?r eeconfig affinh ?t) (?r boundedness equality true) (?t boundedness equality true))))
