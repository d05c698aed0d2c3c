; Symbolic Shelf: blocks on a 4x3 grid of tiles in a shelf open on its front side (row 1).
; A block is picked or placed by reaching in from the front, which the symbolic model does
; not know about: the corridor constraint (tests/fixtures, benchmarks) adds that knowledge.
(define (domain shelf)
  (:requirements :strips :typing)
  (:types block tile)
  (:predicates (on ?b - block ?t - tile) (free ?t - tile) (holding ?b - block) (handempty)
               (in-front ?f - tile ?t - tile) (red ?b - block))
  (:action pick
    :parameters (?b - block ?t - tile)
    :precondition (and (on ?b ?t) (handempty))
    :effect (and (holding ?b) (free ?t) (not (on ?b ?t)) (not (handempty))))
  (:action place
    :parameters (?b - block ?t - tile)
    :precondition (and (holding ?b) (free ?t))
    :effect (and (on ?b ?t) (handempty) (not (free ?t)) (not (holding ?b)))))
