; domain: ../domains/semantic.pddl
; the can in inches
(define (problem inches)
  (:domain semantic)
  (:objects fetch - robot can - physobj goal - pose)
  (:init)
  (:goal (at can goal))
  (:scene
    (robot fetch :model fetch :joints ((torso_lift_joint 0.2)))
    (obstacle table :shape (box 1 1 0.75) :pose (1 0 0.375))
    (obstacle wall :shape (box 0.02 0.4 0.2) :pose (1.2 0 0.85))
    (body can :shape (cylinder 1.3 4.8) :pose (1 0 0.811))
    (region goal :shape (box 0.2 0.2 0.1) :pose (0.8 0.3 0.81))))
