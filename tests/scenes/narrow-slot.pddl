; A push through a narrow slot: a barrier 0.92 m out with a slot 0.04 m wide and 0.25 m tall, a channel
; 0.10 m wide behind it, the can in the channel 4 mm off the slot's axis (y = 0.004), the goal region beyond
; the channel on the slot's axis.  The one tool is a stick 0.35 x 0.03 x 0.02 m lying flat on a stand, one end
; toward the robot.  The line from the can to the region is turned 2.2 degrees from the slot's axis, so a
; test link on that line passes the slot 7-9 mm off its middle (tests/test_augment.py).
(define (problem narrow-slot)
  (:domain tool-use)
  (:objects fetch - robot
            stick can - physobj
            beyond - pose)
  (:init (robotHandEmpty fetch))
  (:goal (objectAtPose can beyond))
  (:scene
    (robot fetch :model fetch :base (0 0 0) :joints ((torso_lift_joint 0.2)))
    (obstacle table :shape (box 1.2 1.2 0.75) :pose (1 0 0.375))
    (obstacle board-left :shape (box 0.01 0.225 0.25) :pose (0.92 0.1325 0.875))
    (obstacle board-right :shape (box 0.01 0.225 0.25) :pose (0.92 -0.1325 0.875))
    (obstacle wall-left :shape (box 0.165 0.01 0.1) :pose (1.0075 0.055 0.8))
    (obstacle wall-right :shape (box 0.165 0.01 0.1) :pose (1.0075 -0.055 0.8))
    (obstacle stand :shape (box 0.16 0.2 0.08) :pose (0.57 -0.4 0.79))
    (body stick
          :shape (compound (part (box 0.35 0.03 0.02) :pose (0.175 0 0)))
          :pose (0.44 -0.4 0.841 0 0 0) :mass 0.3 :properties ((rigidity true)))
    (body can :shape (cylinder 0.033 0.122) :pose (1.04 0.004 0.811) :mass 0.3
          :properties ((rigidity true)))
    (region beyond :shape (box 0.08 0.1 0.12) :pose (1.14 0 0.811))))
