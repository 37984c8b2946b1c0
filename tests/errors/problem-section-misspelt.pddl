; domain: domains/plain.pddl
(define (problem p)
  (:domain plain)
  (:object a b - block t - table)
  (:init (on a t))
  (:goal (clear b)))
