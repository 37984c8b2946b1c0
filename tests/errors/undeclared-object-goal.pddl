; domain: domains/plain.pddl
(define (problem p)
  (:domain plain)
  (:objects a b - block table1 - table)
  (:init (on a table1) (clear a))
  (:goal (on a tabel)))
