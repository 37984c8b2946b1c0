; domain: ../domains/semantic.pddl
; the goal region inside the wall
(define (problem region-inside-wall)
  (:domain semantic)
  (:objects fetch - robot can - physobj goal - pose)
  (:init)
  (:goal (at can goal))
  (:scene
    (robot fetch :model fetch :joints ((torso_lift_joint 0.2)))
    (obstacle table :shape (box 1 1 0.75) :pose (1 0 0.375))
    (obstacle wall :shape (box 0.02 0.4 0.2) :pose (1.2 0 0.85))
    (body can :shape (cylinder 0.033 0.122) :pose (1 0 0.811))
    (region goal :shape (box 0.01 0.2 0.1) :pose (1.2 0 0.85))))
