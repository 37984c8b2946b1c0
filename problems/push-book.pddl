; Thesis §7.3.1, the first task again without the screwdriver (the same layout
; as push-screwdriver.pddl): the book is held end-on by one end and turned
; edge-on to pass the slot; the umbrella has no flat end; the skillet has no
; grasp that is reachable where it lies and fits a flat-end push.
(define (problem push-book)
  (:domain tool-use)
  (:objects fetch - robot
            can book skillet umbrella - physobj
            beyond - pose)
  (:init (robotHandEmpty fetch))
  (:goal (objectAtPose can beyond))
  (:scene
    (robot fetch :model fetch :base (0 0 0) :joints ((torso_lift_joint 0.2)))
    (obstacle table :shape (box 1.2 1.2 0.75) :pose (1.0 0 0.375))
    ; the barrier: two boards leaving a slot 0.05 m wide and 0.25 m tall.  It stands 0.92 m out: a tool
    ; held end-on with its end at the can puts the gripper about 0.28 m behind the can, and a level hand
    ; closer than about 0.67 m to the base (0.85 m up, torso 0.2) is more than the arm can fold to
    (obstacle board-left :shape (box 0.01 0.225 0.25) :pose (0.92 0.1375 0.875))
    (obstacle board-right :shape (box 0.01 0.225 0.25) :pose (0.92 -0.1375 0.875))
    ; the channel behind it, 0.10 m wide
    (obstacle wall-left :shape (box 0.165 0.01 0.10) :pose (1.0075 0.055 0.80))
    (obstacle wall-right :shape (box 0.165 0.01 0.10) :pose (1.0075 -0.055 0.80))
    (body can :shape (cylinder 0.033 0.122) :pose (1.05 0 0.811) :mass 0.3
          :properties ((rigidity true)))
    ; a book lying on a box (a shelf), one end toward the robot
    (obstacle stand :shape (box 0.16 0.20 0.08) :pose (0.64 -0.50 0.79))
    (body book :shape (box 0.235 0.156 0.030) :pose (0.60 -0.50 0.845) :mass 0.5
          :properties ((rigidity true)))
    ; a 10-inch skillet: pan Ø0.26 × 0.045, handle 0.175 × 0.030 × 0.020, the handle toward the robot
    (body skillet
          :shape (compound (part (cylinder 0.130 0.045) :pose (0 0 0))
                           (part (box 0.175 0.030 0.020) :pose (0.2175 0 0.0125)))
          :pose (0.58 -0.25 0.7725 0 0 3.1416) :mass 1.2 :properties ((rigidity true)))
    ; a furled umbrella: ferrule, canopy Ø0.06 × 0.52, stick, grip and a J crook, lying along x beside the barrier
    (body umbrella
          :shape (compound (part (cylinder 0.005 0.080) :pose (0.040 0 0 0 1.5708 0))
                           (part (cylinder 0.030 0.520) :pose (0.340 0 0 0 1.5708 0))
                           (part (cylinder 0.007 0.120) :pose (0.660 0 0 0 1.5708 0))
                           (part (cylinder 0.014 0.100) :pose (0.770 0 0 0 1.5708 0))
                           (part (cylinder 0.014 0.050) :pose (0.838 0.012 0 0 1.5708 0.785))
                           (part (cylinder 0.014 0.050) :pose (0.858 0.058 0 0 1.5708 1.5708))
                           (part (cylinder 0.014 0.050) :pose (0.838 0.103 0 0 1.5708 2.356))
                           (part (cylinder 0.014 0.040) :pose (0.800 0.118 0 0 1.5708 3.1416)))
          :pose (0.42 0.50 0.78 3.1416 0 0) :mass 0.4 :properties ((rigidity true)))
    (region beyond :shape (box 0.08 0.10 0.12) :pose (1.14 0 0.811))))
