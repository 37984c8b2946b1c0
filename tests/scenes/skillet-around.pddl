; A pull-then-push layout with the thesis's skillet (bundled grid cell around-0.thesis-2.table.s0): the pan's
; hook pulls only held at the pan's far end, its flat end pushes only held near it: one grasp serves not both.

(define (problem cell-31669568)
  (:domain tool-use)
  (:objects fetch - robot
            obj-1 obj-2 - physobj
            pose-1 - pose)
  (:init (robotHandEmpty fetch))
  (:goal (objectAtPose obj-1 pose-1))
  (:scene
    (robot fetch :model fetch :base (0 0 0) :joints ((torso_lift_joint 0.2)))
    (obstacle obs-1 :shape (box 1.2 1.2 0.75) :pose (1 0 0.375))
    (obstacle obs-2 :shape (box 0.35 0.01 0.06) :pose (0.975 0.055 0.78))
    (obstacle obs-3 :shape (box 0.35 0.01 0.06) :pose (0.975 -0.055 0.78))
    (obstacle obs-4 :shape (box 0.01 0.12 0.06) :pose (1.145 0 0.78))
    (body obj-1 :shape (cylinder 0.033 0.122) :pose (0.9 0 0.811) :mass 0.3
          :properties ((rigidity true)))
    (body obj-2
          :shape (compound (part (cylinder 0.13 0.045) :pose (0 0 0))
                           (part (box 0.175 0.03 0.02) :pose (0.2175 0 0.0125)))
          :pose (0.745 -0.4 0.7735 0 0 3.1416) :mass 1.2 :properties ((rigidity true)))
    (region pose-1 :shape (box 0.12 0.12 0.12) :pose (0.95 0.32 0.811))))
