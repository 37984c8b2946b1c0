; Forms nested deeper than 100 levels: the compile pass and the planner walk formulas
; recursively, so the parser stops there, at the first '(' too deep.
(define (domain deep)
  (:requirements :strips :negative-preconditions)
  (:predicates (p))
  (:action a
    :parameters ()
    :precondition
      (not (not (not (not (not (not (not (not (not (not 
      (not (not (not (not (not (not (not (not (not (not 
      (not (not (not (not (not (not (not (not (not (not 
      (not (not (not (not (not (not (not (not (not (not 
      (not (not (not (not (not (not (not (not (not (not 
      (not (not (not (not (not (not (not (not (not (not 
      (not (not (not (not (not (not (not (not (not (not 
      (not (not (not (not (not (not (not (not (not (not 
      (not (not (not (not (not (not (not (not (not (not 
      (not (not (not (not (not (not (not (not (not (not 
      (not (not (not (not (not (not (not (not (not (not 
      (not (not (not (not (not (not (not (not (not (not 
      (p)
      ))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))
    :effect (p)))
