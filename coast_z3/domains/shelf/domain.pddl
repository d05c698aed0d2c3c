; Shelf (the paper's first domain): blocks on a 4 x 3 grid of tiles inside a shelf that is open
; only on the side facing the robot. The goal is the red block on the middle tile t11.
;
; Deliberately blind to the geometry, as in the paper: pick and place ask only that the hand is
; empty or holding, that the tile is clear, and that the streams certified a grasp, a
; placement, an inverse-kinematics solution with its straight-in approach and the motions to
; and from it. Nothing here says that a block standing in front of a tile blocks that approach:
; the streams find it out (IK and collision checking), or a constraints file says it.
;
; The arm starts every pick and place at its home configuration and returns to it, so each
; action carries its two motions (home <-> the pre-grasp configuration), which the motion
; streams plan with the blocks where the state puts them. InFront is the tiles' layout (static,
; read by no action): the vocabulary a constraints file uses to talk about corridors.
(define (domain coast-shelf)
  (:requirements :strips :equality)
  (:predicates
    (Block ?b) (Tile ?r) (InFront ?f ?r)
    (Pose ?b ?p) (Grasp ?b ?g) (Supported ?b ?p ?r)
    (Kin ?b ?p ?g ?q ?t) (FreeMotion ?b ?p ?q ?m) (HoldingMotion ?b ?g ?q ?m)
    (AtPose ?b ?p) (On ?b ?r) (Clear ?r) (AtGrasp ?b ?g) (HandEmpty))
  (:action pick
    :parameters (?b ?p ?r ?g ?q ?t ?m1 ?m2)
    :precondition (and (Kin ?b ?p ?g ?q ?t) (FreeMotion ?b ?p ?q ?m1)
                       (HoldingMotion ?b ?g ?q ?m2)
                       (AtPose ?b ?p) (On ?b ?r) (HandEmpty))
    :effect (and (AtGrasp ?b ?g) (Clear ?r)
                 (not (AtPose ?b ?p)) (not (On ?b ?r)) (not (HandEmpty))))
  (:action place
    :parameters (?b ?p ?r ?g ?q ?t ?m1 ?m2)
    :precondition (and (Kin ?b ?p ?g ?q ?t) (HoldingMotion ?b ?g ?q ?m1)
                       (FreeMotion ?b ?p ?q ?m2) (Supported ?b ?p ?r)
                       (AtGrasp ?b ?g) (Clear ?r))
    :effect (and (AtPose ?b ?p) (On ?b ?r) (HandEmpty)
                 (not (AtGrasp ?b ?g)) (not (Clear ?r)))))
