; The Sussman anomaly: C sits on A; build the tower A on B on C.  Achieving the
; goals one at a time undoes the other, so the planner must interleave them.
(define (problem sussman)
  (:domain blocks)
  (:objects a b c - block)
  (:init (on c a) (ontable a) (ontable b) (clear c) (clear b) (handempty))
  (:goal (and (on a b) (on b c))))
