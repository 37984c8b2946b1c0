; domain: domains/semantic.pddl
(define (problem good)
  (:domain semantic)
  (:objects fetch - robot can - physobj goal - pose)
  (:init)
  (:goal (at can goal))
  (:scene
    (robot fetch :model fetch)
    (obstacle table :shape (box 1 1 0.75) :pose (1 0 0.375))
    (body can :shape (cylinder 0.0.33 0.122) :pose (1 0 0.81))
    (region goal :shape (box 0.2 0.2 0.1) :pose (1.5 0 0.8))))
