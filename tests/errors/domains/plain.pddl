; A small plain typed domain for the problem cases.
(define (domain plain)
  (:requirements :strips :typing)
  (:types block table - object)
  (:predicates (on ?b - block ?t - table) (clear ?b - block))
  (:action take
    :parameters (?b - block ?t - table)
    :precondition (and (on ?b ?t) (clear ?b))
    :effect (and (clear ?b) (not (on ?b ?t)))))
