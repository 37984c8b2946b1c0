; A small classical example: blocks on a table, one hand.  Plain PDDL: the
; same planner reads it, and its plain effects are RelationTuples of their
; own predicates (see docs/language.md).
(define (domain blocks)
  (:requirements :strips :typing)
  (:types block)
  (:predicates (on ?top ?below - block) (ontable ?b - block) (clear ?b - block)
               (handempty) (holding ?b - block))
  (:action pick-up
    :parameters (?b - block)
    :precondition (and (clear ?b) (ontable ?b) (handempty))
    :effect (and (holding ?b) (not (ontable ?b)) (not (clear ?b)) (not (handempty))))
  (:action put-down
    :parameters (?b - block)
    :precondition (holding ?b)
    :effect (and (ontable ?b) (clear ?b) (handempty) (not (holding ?b))))
  (:action stack
    :parameters (?top ?below - block)
    :precondition (and (holding ?top) (clear ?below))
    :effect (and (on ?top ?below) (clear ?top) (handempty) (not (holding ?top)) (not (clear ?below))))
  (:action unstack
    :parameters (?top ?below - block)
    :precondition (and (on ?top ?below) (clear ?top) (handempty))
    :effect (and (holding ?top) (clear ?below) (not (on ?top ?below)) (not (clear ?top)) (not (handempty)))))
