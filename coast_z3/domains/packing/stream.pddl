; Packing streams, on coast_z3.sim (PyBullet). The placement streams are fluent: they read
; the items' poses in the state where the action runs, so a full floor leaves no clear pose,
; a stack that would fall fails the physics check, and a lid meeting what sticks out above
; the walls collides: that is the only way the planner learns about the container's volume.
; A stack pose reads the pose of the item below from the state too (rather than taking it as
; an input), so that every stack pose is one optimistic level deep whatever the layer: with
; the pose as an input a stack two blocks high on a slab needed five instantiation levels,
; and planning at level 5 on a 6-item problem did not finish in 250 s.
(define (stream coast-packing)
  (:stream sample-grasp
    :inputs (?o)
    :domain (Movable ?o)
    :outputs (?g)
    :certified (Grasp ?o ?g))
  (:stream sample-floor
    :inputs (?o)
    :domain (Item ?o)
    :fluents (AtPose)
    :outputs (?p)
    :certified (and (Pose ?o ?p) (FloorPose ?o ?p)))
  (:stream sample-stack
    :inputs (?o ?u)
    :domain (and (Item ?o) (Item ?u))
    :fluents (AtPose)
    :outputs (?p)
    :certified (and (Pose ?o ?p) (StackPose ?o ?p ?u)))
  (:stream sample-lid
    :inputs (?o)
    :domain (Lid ?o)
    :fluents (AtPose)
    :outputs (?p)
    :certified (and (Pose ?o ?p) (LidPose ?o ?p)))
  (:stream inverse-kinematics
    :inputs (?o ?g ?p)
    :domain (and (Pose ?o ?p) (Grasp ?o ?g))
    :fluents (AtPose)
    :outputs (?q ?t)
    :certified (Kin ?o ?p ?g ?q ?t))
  (:stream plan-free-motion
    :inputs (?o ?p ?g ?q ?t)
    :domain (Kin ?o ?p ?g ?q ?t)
    :fluents (AtPose)
    :outputs (?m)
    :certified (FreeMotion ?o ?p ?q ?m))
  (:stream plan-holding-motion
    :inputs (?o ?p ?g ?q ?t)
    :domain (Kin ?o ?p ?g ?q ?t)
    :fluents (AtPose)
    :outputs (?m)
    :certified (HoldingMotion ?o ?g ?q ?m)))
