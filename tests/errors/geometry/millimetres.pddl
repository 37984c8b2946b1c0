; domain: ../domains/semantic.pddl
; the table and the can in millimetres
(define (problem millimetres)
  (:domain semantic)
  (:objects fetch - robot can - physobj goal - pose)
  (:init)
  (:goal (at can goal))
  (:scene
    (robot fetch :model fetch :joints ((torso_lift_joint 0.2)))
    (obstacle table :shape (box 1000 1000 750) :pose (1000 0 375))
    (obstacle wall :shape (box 0.02 0.4 0.2) :pose (1.2 0 0.85))
    (body can :shape (cylinder 33 122) :pose (1000 0 811))
    (region goal :shape (box 0.2 0.2 0.1) :pose (0.8 0.3 0.81))))
