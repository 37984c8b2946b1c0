(define (domain d)
  (:requirements :strips :typing)
  (:types block - thing
          thing - block)
  (:predicates (clear ?b - block))
  (:action a
    :parameters (?b - block)
    :precondition (clear ?b)
    :effect (not (clear ?b))))
