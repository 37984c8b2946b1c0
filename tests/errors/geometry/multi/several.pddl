; domain: ../../domains/semantic.pddl
; four faults, each at its entry: an unknown joint, a body inside the wall, a body floating, a region in the wall
(define (problem several)
  (:domain semantic)
  (:objects fetch - robot can box - physobj goal - pose)
  (:init)
  (:goal (at can goal))
  (:scene
    (robot fetch :model fetch :joints ((torso_lift_joinr 0.2)))
    (obstacle table :shape (box 1 1 0.75) :pose (1 0 0.375))
    (obstacle wall :shape (box 0.02 0.4 0.2) :pose (1.2 0 0.85))
    (body can :shape (cylinder 0.033 0.122) :pose (1.2 0 0.811))
    (body box :shape (box 0.05 0.05 0.05) :pose (0.8 -0.2 1.0))
    (region goal :shape (box 0.01 0.2 0.1) :pose (1.2 0 0.85))))
