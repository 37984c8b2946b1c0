; The supertype of vehicle and package is misspelt: reported where it is written, not at the first use
(define (domain transport)
  (:requirements :strips :typing)
  (:types
    location locatable - object
    vehicle package - locatabel)
  (:predicates (at ?x - locatable ?l - location)
               (in ?p - package ?v - vehicle))
  (:action drive
    :parameters (?v - vehicle ?from ?to - location)
    :precondition (at ?v ?from)
    :effect (and (not (at ?v ?from)) (at ?v ?to)))
  (:action load
    :parameters (?p - package ?v - vehicle ?l - location)
    :precondition (and (at ?p ?l) (at ?v ?l))
    :effect (and (not (at ?p ?l)) (in ?p ?v))))
