; domain: domains/plain.pddl
(define (problem p)
  (:domain plain)
  (:requirements :action-costs)
  (:objects a b - block t - table)
  (:init (on a t) (= (total-cost) 0))
  (:goal (clear b)))
