; domain: domains/plain.pddl
(define (problem p)
  (:domain plain)
  (:objects a b - block t - table)
  (:init (on a b) (clear a))
  (:goal (clear b)))
