; Cooking (the paper's third domain): two arms, left and right, each with a plate and a pot
; beside it, and a plate between them. Both pots start covered by lids. The left pot fries an
; ingredient put into it; the right pot steams every ingredient inside it when a lid is put
; on it. The goal gives each ingredient a state (Fried, Steamed or Raw) and a plate.
; Ingredients may not be put on the table; lids may (Placeable says what may go where).
;
; Deliberately blind to the geometry, as in the paper: pick and place ask only for an empty or
; holding hand and the streams' certificates. Nothing here says that a lid on a pot is in the
; way of the hand, that one arm cannot reach the other's side, that lids do not stack, that a
; lid covers a whole plate, or that lifting a lid drops what lies on it: the streams find it
; out (inverse kinematics, collisions, placements, a short physics check), or a constraints
; file says it.
;
; Every pick and place starts at the arm's home configuration and returns to it, so each
; action carries its motions (one plan-pick or plan-place result: the pre-grasp
; configuration, the approach and the two motions), planned with the bodies where the state
; puts them.
(define (domain coast-cooking)
  (:requirements :strips :equality :conditional-effects)
  (:predicates
    (Arm ?a) (Ingredient ?o) (Lid ?o) (Graspable ?o) (Surface ?s) (Plate ?s) (Pot ?s) (Table ?s)
    (Fryer ?s) (Steamer ?s) (Placeable ?o ?s)
    (Pose ?o ?p) (Grasp ?o ?g) (Supported ?o ?p ?s)
    (PickPlan ?a ?o ?p ?g ?c) (PlacePlan ?a ?o ?p ?g ?c)
    (AtPose ?o ?p) (On ?o ?s) (AtGrasp ?a ?o ?g) (HandEmpty ?a)
    (Raw ?o) (Fried ?o) (Steamed ?o))
  (:action pick
    :parameters (?a ?o ?p ?s ?g ?c)
    :precondition (and (PickPlan ?a ?o ?p ?g ?c) (AtPose ?o ?p) (On ?o ?s) (HandEmpty ?a))
    :effect (and (AtGrasp ?a ?o ?g)
                 (not (AtPose ?o ?p)) (not (On ?o ?s)) (not (HandEmpty ?a))))
  (:action place
    :parameters (?a ?o ?p ?s ?g ?c)
    :precondition (and (PlacePlan ?a ?o ?p ?g ?c) (Supported ?o ?p ?s) (AtGrasp ?a ?o ?g))
    :effect (and (AtPose ?o ?p) (On ?o ?s) (HandEmpty ?a) (not (AtGrasp ?a ?o ?g))
                 (when (and (Fryer ?s) (Ingredient ?o)) (and (Fried ?o) (not (Raw ?o))))
                 (forall (?i) (when (and (Steamer ?s) (Lid ?o) (On ?i ?s))
                                    (and (Steamed ?i) (not (Raw ?i))))))))
