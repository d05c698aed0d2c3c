; Shelf streams, on coast_z3.sim (PyBullet). The fluent ones read the blocks' poses in the
; state where the action runs, so a block standing in the way makes them fail: that is the
; only way the planner learns about the shelf's geometry. Inputs are ordered so that the last
; sampled one is what the refinement resamples when a stream fails: the placement for IK (one
; pose near a wall may leave no solution while the next does), IK's output for a motion.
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
    :inputs (?b ?g ?p)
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
