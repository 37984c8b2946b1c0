; Thesis §7.3.2, second task: move the can to a region with no straight line
; from it (a wall is in the way): pull it out to an intermediate pose with the
; hammer's claw, then push it from there with the back of the hammer's head.
(define (problem pull-then-push)
  (:domain tool-use)
  (:objects fetch - robot
            can hammer - physobj
            aside - pose)
  (:init (robotHandEmpty fetch))
  (:goal (objectAtPose can aside))
  (:scene
    (robot fetch :model fetch :base (0 0 0) :joints ((torso_lift_joint 0.2)))
    (obstacle table :shape (box 1.2 1.2 0.75) :pose (1.0 0 0.375))
    ; a narrow dead-end channel: closed at its far end, open toward the robot
    (obstacle wall-left :shape (box 0.35 0.01 0.06) :pose (0.975 0.05 0.78))
    (obstacle wall-right :shape (box 0.35 0.01 0.06) :pose (0.975 -0.05 0.78))
    (obstacle wall-end :shape (box 0.01 0.11 0.06) :pose (1.155 0 0.78))
    (body can :shape (cylinder 0.033 0.122) :pose (0.90 0 0.811) :mass 0.3
          :properties ((rigidity true)))
    ; a claw hammer: handle 0.300 × 0.032 × 0.025; head: neck, striking face, claw yawed 25° back (its tip
    ; toward the handle, as a claw curves: a pocket that keeps a pulled can against the handle)
    (body hammer
          :shape (compound (part (box 0.300 0.032 0.025) :pose (0.150 0 0))
                           (part (box 0.030 0.070 0.025) :pose (0.315 0 0))
                           (part (cylinder 0.015 0.030) :pose (0.315 0.050 0 1.5708 0 0))
                           (part (box 0.022 0.055 0.012) :pose (0.300 -0.060 0 0 0 -0.436)))
          :pose (0.45 -0.30 0.765) :mass 0.6 :properties ((rigidity true)))
    ; beside the channel, behind its left wall: no straight line from the can in the channel; from its
    ; axis about 0.1 m out of the mouth (x <= 0.70) a free one, along which a push takes it away from the robot
    (region aside :shape (box 0.12 0.12 0.12) :pose (0.95 0.30 0.811))))
