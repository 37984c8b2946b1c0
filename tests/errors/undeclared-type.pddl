(define (domain d)
  (:requirements :strips :typing)
  (:types block table)
  (:predicates (on ?b - blok ?t - table))
  (:action a
    :parameters (?b - block ?t - table)
    :precondition (on ?b ?t)
    :effect (not (on ?b ?t))))
