; Thesis §7.3.2, first task: pick the can up.  Augment cannot serve the pick
; itself (the hand must be empty), so the can is pulled within reach with the
; hammer's claw, the hammer dropped, and the can picked up.
(define (problem pick-hammer)
  (:domain tool-use)
  (:objects fetch - robot
            can hammer - physobj)
  (:init (robotHandEmpty fetch))
  (:goal (isHolding can fetch))
  (:scene
    (robot fetch :model fetch :base (0 0 0) :joints ((torso_lift_joint 0.2)))
    (obstacle table :shape (box 1.2 1.2 0.75) :pose (1.0 0 0.375))
    ; a narrow channel (0.09 m: the palm does not fit, rolled or not) with low walls
    (obstacle wall-left :shape (box 0.35 0.01 0.06) :pose (0.975 0.05 0.78))
    (obstacle wall-right :shape (box 0.35 0.01 0.06) :pose (0.975 -0.05 0.78))
    (body can :shape (cylinder 0.033 0.122) :pose (0.90 0 0.811) :mass 0.3
          :properties ((rigidity true)))
    ; a claw hammer: handle 0.300 × 0.032 × 0.025; head: neck, striking face, claw yawed 25° back (its tip
    ; toward the handle, as a claw curves: a pocket that keeps a pulled can against the handle)
    (body hammer
          :shape (compound (part (box 0.300 0.032 0.025) :pose (0.150 0 0))
                           (part (box 0.030 0.070 0.025) :pose (0.315 0 0))
                           (part (cylinder 0.015 0.030) :pose (0.315 0.050 0 1.5708 0 0))
                           (part (box 0.022 0.055 0.012) :pose (0.300 -0.060 0 0 0 -0.436)))
          :pose (0.45 0.30 0.765) :mass 0.6 :properties ((rigidity true)))))
