; Packing (the paper's second domain): slabs, big blocks and small blocks start on the table;
; the goal is every item inside the container and the lid on it.
;
; Deliberately blind to volume, as in the paper: an item goes on the container's floor or on
; an item already inside, and the lid goes on while the box is open; nothing here says how
; many items the floor holds, that a slab covers it, or how tall a stack may be under the
; lid. The streams find it out (no collision-free placement, a stack that falls in a short
; physics check, a lid that collides with what sticks out), or a constraints file says it.
;
; As in Shelf, the arm starts every action at its home configuration and returns to it, so
; each action carries its two motions (home <-> the pre-grasp configuration above the
; object), planned by the fluent motion streams with the items where the state puts them.
; Slab, Block, BigBlock and SmallBlock are the items' kinds (static, read by no action): the
; vocabulary a constraints file uses.
(define (domain coast-packing)
  (:requirements :strips :equality)
  (:predicates
    (Item ?o) (Slab ?o) (Block ?o) (BigBlock ?o) (SmallBlock ?o) (Lid ?o) (Movable ?o)
    (Pose ?o ?p) (Grasp ?o ?g) (FloorPose ?o ?p) (StackPose ?o ?p ?u)
    (LidPose ?o ?p)
    (Kin ?o ?p ?g ?q ?t) (FreeMotion ?o ?p ?q ?m) (HoldingMotion ?o ?g ?q ?m)
    (AtPose ?o ?p) (OnTable ?o) (OnFloor ?o) (On ?o ?u) (Inside ?o) (AtGrasp ?o ?g)
    (HandEmpty) (Open) (Closed))
  (:action pick
    :parameters (?o ?p ?g ?q ?t ?m1 ?m2)
    :precondition (and (Kin ?o ?p ?g ?q ?t) (FreeMotion ?o ?p ?q ?m1)
                       (HoldingMotion ?o ?g ?q ?m2)
                       (AtPose ?o ?p) (OnTable ?o) (HandEmpty))
    :effect (and (AtGrasp ?o ?g)
                 (not (AtPose ?o ?p)) (not (OnTable ?o)) (not (HandEmpty))))
  (:action place-floor
    :parameters (?o ?p ?g ?q ?t ?m1 ?m2)
    :precondition (and (Item ?o) (FloorPose ?o ?p) (Kin ?o ?p ?g ?q ?t)
                       (HoldingMotion ?o ?g ?q ?m1) (FreeMotion ?o ?p ?q ?m2)
                       (AtGrasp ?o ?g) (Open))
    :effect (and (AtPose ?o ?p) (OnFloor ?o) (Inside ?o) (HandEmpty)
                 (not (AtGrasp ?o ?g))))
  (:action stack
    :parameters (?o ?p ?u ?g ?q ?t ?m1 ?m2)
    :precondition (and (Item ?o) (StackPose ?o ?p ?u) (Inside ?u)
                       (Kin ?o ?p ?g ?q ?t) (HoldingMotion ?o ?g ?q ?m1)
                       (FreeMotion ?o ?p ?q ?m2) (AtGrasp ?o ?g) (Open))
    :effect (and (AtPose ?o ?p) (On ?o ?u) (Inside ?o) (HandEmpty)
                 (not (AtGrasp ?o ?g))))
  (:action place-lid
    :parameters (?o ?p ?g ?q ?t ?m1 ?m2)
    :precondition (and (Lid ?o) (LidPose ?o ?p) (Kin ?o ?p ?g ?q ?t)
                       (HoldingMotion ?o ?g ?q ?m1) (FreeMotion ?o ?p ?q ?m2)
                       (AtGrasp ?o ?g) (Open))
    :effect (and (AtPose ?o ?p) (Closed) (HandEmpty)
                 (not (AtGrasp ?o ?g)) (not (Open)))))
