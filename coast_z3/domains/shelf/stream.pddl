; Shelf streams, on coast_z3.sim (PyBullet). The fluent ones read the blocks' poses in the
; state where the action runs, so a block standing in the way makes them fail: that is the
; only way the planner learns about the shelf's geometry.
(define (stream coast-shelf)
  (:stream sample-grasp
    :inputs (?b)
    :domain (Block ?b)
    :outputs (?g)
    :certified (Grasp ?b ?g))
  (:stream sample-place
    :inputs (?b ?r)
    :domain (and (Block ?b) (Tile ?r))
    :outputs (?p)
    :certified (and (Pose ?b ?p) (Supported ?b ?p ?r)))
  (:stream inverse-kinematics
    :inputs (?b ?p ?g)
    :domain (and (Pose ?b ?p) (Grasp ?b ?g))
    :fluents (AtPose)
    :outputs (?q ?t)
    :certified (Kin ?b ?p ?g ?q ?t))
  (:stream plan-free-motion
    :inputs (?b ?p ?g ?q ?t)
    :domain (Kin ?b ?p ?g ?q ?t)
    :fluents (AtPose)
    :outputs (?m)
    :certified (FreeMotion ?b ?p ?q ?m))
  (:stream plan-holding-motion
    :inputs (?b ?p ?g ?q ?t)
    :domain (Kin ?b ?p ?g ?q ?t)
    :fluents (AtPose)
    :outputs (?m)
    :certified (HoldingMotion ?b ?g ?q ?m)))
