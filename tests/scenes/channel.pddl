; The channel scene the geometry tests are written against (table, channel walls, can, four tools).
; Its answers are pinned in tests/test_world.py and tests/test_sim.py; the thesis scenarios live in problems/.


(define (problem channel)
  (:domain tool-use)
  (:objects fetch - robot
            can screwdriver book skillet umbrella - physobj
            beyond - pose)
  (:init (robotHandEmpty fetch))
  (:goal (objectAtPose can beyond))
  (:scene
    (robot fetch :model fetch :base (0 0 0) :joints ((torso_lift_joint 0.2)))
    (obstacle table :shape (box 1.2 1.2 0.75) :pose (1.0 0 0.375))
    (obstacle wall-left :shape (box 0.60 0.01 0.10) :pose (1.25 0.055 0.80))
    (obstacle wall-right :shape (box 0.60 0.01 0.10) :pose (1.25 -0.055 0.80))
    (body can :shape (cylinder 0.033 0.122) :pose (1.28 0 0.811) :mass 0.3
          :properties ((rigidity true)))
    (body screwdriver
          :shape (compound (part (cylinder 0.016 0.100) :pose (0 0 0 0 1.5708 0))
                           (part (cylinder 0.003 0.150) :pose (0.125 0 0 0 1.5708 0)))
          :pose (0.62 0.30 0.766) :mass 0.1 :properties ((rigidity true)))
    (body book :shape (box 0.235 0.156 0.030) :pose (0.62 0.45 0.765) :mass 0.5
          :properties ((rigidity true)))
    (body skillet
          :shape (compound (part (cylinder 0.130 0.045) :pose (0 0 0))
                           (part (box 0.175 0.030 0.020) :pose (0.2175 0 0.0125)))
          :pose (0.60 -0.35 0.7725) :mass 1.2 :properties ((rigidity true)))
    (body umbrella
          :shape (compound (part (cylinder 0.030 0.520) :pose (0 0 0 0 1.5708 0))
                           (part (cylinder 0.014 0.220) :pose (0.37 0 0 0 1.5708 0)))
          :pose (0.45 -0.20 0.78) :mass 0.4 :properties ((rigidity true)))
    (region beyond :shape (box 0.20 0.20 0.10) :pose (1.70 0 0.80))))
