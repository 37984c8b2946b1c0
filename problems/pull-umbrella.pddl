; The pull of pull-skillet without the skillet: the umbrella's crook is the
; hook, and it is held part way along its canopy, not at its end.
(define (problem pull-umbrella)
  (:domain tool-use)
  (:objects fetch - robot
            can umbrella screwdriver book - physobj
            near - pose)
  (:init (robotHandEmpty fetch))
  (:goal (objectAtPose can near))
  (:scene
    (robot fetch :model fetch :base (0 0 0) :joints ((torso_lift_joint 0.2)))
    (obstacle table :shape (box 1.2 1.2 0.75) :pose (1.0 0 0.375))
    ; a channel 0.32 m wide
    (obstacle wall-left :shape (box 0.40 0.01 0.06) :pose (1.05 0.165 0.78))
    (obstacle wall-right :shape (box 0.40 0.01 0.06) :pose (1.05 -0.165 0.78))
    (body can :shape (cylinder 0.033 0.122) :pose (0.92 0 0.811) :mass 0.3
          :properties ((rigidity true)))
    ; a furled umbrella: ferrule, canopy Ø0.06 × 0.52, stick, grip and a J crook, beside the channel, the crook toward the robot
    (body umbrella
          :shape (compound (part (cylinder 0.005 0.080) :pose (0.040 0 0 0 1.5708 0))
                           (part (cylinder 0.030 0.520) :pose (0.340 0 0 0 1.5708 0))
                           (part (cylinder 0.007 0.120) :pose (0.660 0 0 0 1.5708 0))
                           (part (cylinder 0.014 0.100) :pose (0.770 0 0 0 1.5708 0))
                           (part (cylinder 0.014 0.050) :pose (0.838 0.012 0 0 1.5708 0.785))
                           (part (cylinder 0.014 0.050) :pose (0.858 0.058 0 0 1.5708 1.5708))
                           (part (cylinder 0.014 0.050) :pose (0.838 0.103 0 0 1.5708 2.356))
                           (part (cylinder 0.014 0.040) :pose (0.800 0.118 0 0 1.5708 3.1416)))
          :pose (1.25 0.30 0.78 0 0 3.1416) :mass 0.4 :properties ((rigidity true)))
    ; handle Ø0.032 × 0.100, shaft Ø0.006 × 0.150
    (body screwdriver
          :shape (compound (part (cylinder 0.016 0.100) :pose (0 0 0 0 1.5708 0))
                           (part (cylinder 0.003 0.150) :pose (0.125 0 0 0 1.5708 0)))
          :pose (0.55 0.12 0.766) :mass 0.1 :properties ((rigidity true)))
    ; a book lying on a box, one end toward the robot
    (obstacle stand :shape (box 0.16 0.16 0.08) :pose (0.58 -0.50 0.79))
    (body book :shape (box 0.235 0.156 0.030) :pose (0.54 -0.50 0.845) :mass 0.5
          :properties ((rigidity true)))
    (region near :shape (box 0.12 0.12 0.12) :pose (0.72 0 0.811))))
