; A domain file that holds nothing but comments.
; (define (domain d))
