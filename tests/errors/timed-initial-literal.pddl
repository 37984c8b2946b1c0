; domain: domains/plain.pddl
(define (problem p)
  (:domain plain)
  (:objects a b - block t - table)
  (:init (on a t) (at 10 (clear a)))
  (:goal (clear b)))
