; Thesis §7.3.1, second task: pull the can closer.  It stands at the far end of
; a wide channel, out of the gripper's reach; of the objects around, the
; skillet's pan is a hook-like part beside its handle.
(define (problem pull-skillet)
  (:domain tool-use)
  (:objects fetch - robot
            can skillet umbrella screwdriver book - physobj
            near - pose)
  (:init (robotHandEmpty fetch))
  (:goal (objectAtPose can near))
  (:scene
    (robot fetch :model fetch :base (0 0 0) :joints ((torso_lift_joint 0.2)))
    (obstacle table :shape (box 1.2 1.2 0.75) :pose (1.0 0 0.375))
    ; a channel 0.32 m wide, its far end beyond the robot's reach
    (obstacle wall-left :shape (box 0.50 0.01 0.06) :pose (1.20 0.165 0.78))
    (obstacle wall-right :shape (box 0.50 0.01 0.06) :pose (1.20 -0.165 0.78))
    (body can :shape (cylinder 0.033 0.122) :pose (1.25 0 0.811) :mass 0.3
          :properties ((rigidity true)))
    ; a 10-inch skillet: pan Ø0.26 × 0.045, handle 0.175 × 0.030 × 0.020, the handle pointing to -y
    (body skillet
          :shape (compound (part (cylinder 0.130 0.045) :pose (0 0 0))
                           (part (box 0.175 0.030 0.020) :pose (0.2175 0 0.0125)))
          :pose (0.74 -0.22 0.7725 0 0 -1.5708) :mass 1.2 :properties ((rigidity true)))
    ; a furled umbrella: ferrule, canopy Ø0.06 × 0.52, stick, grip and a J crook, lying along y
    (body umbrella
          :shape (compound (part (cylinder 0.005 0.080) :pose (0.040 0 0 0 1.5708 0))
                           (part (cylinder 0.030 0.520) :pose (0.340 0 0 0 1.5708 0))
                           (part (cylinder 0.007 0.120) :pose (0.660 0 0 0 1.5708 0))
                           (part (cylinder 0.014 0.100) :pose (0.770 0 0 0 1.5708 0))
                           (part (cylinder 0.014 0.050) :pose (0.838 0.012 0 0 1.5708 0.785))
                           (part (cylinder 0.014 0.050) :pose (0.858 0.058 0 0 1.5708 1.5708))
                           (part (cylinder 0.014 0.050) :pose (0.838 0.103 0 0 1.5708 2.356))
                           (part (cylinder 0.014 0.040) :pose (0.800 0.118 0 0 1.5708 3.1416)))
          :pose (0.50 0.26 0.78 0 0 -1.5708) :mass 0.4 :properties ((rigidity true)))
    ; handle Ø0.032 × 0.100, shaft Ø0.006 × 0.150, lying along x, shaft away from the robot
    (body screwdriver
          :shape (compound (part (cylinder 0.016 0.100) :pose (0 0 0 0 1.5708 0))
                           (part (cylinder 0.003 0.150) :pose (0.125 0 0 0 1.5708 0)))
          :pose (0.56 0.32 0.766) :mass 0.1 :properties ((rigidity true)))
    ; a book lying on a box (a shelf), one end toward the robot
    (obstacle stand :shape (box 0.16 0.20 0.08) :pose (0.72 0.50 0.79))
    (body book :shape (box 0.235 0.156 0.030) :pose (0.68 0.50 0.845) :mass 0.5
          :properties ((rigidity true)))
    (region near :shape (box 0.14 0.14 0.12) :pose (0.90 0 0.811))))
