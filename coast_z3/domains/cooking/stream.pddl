; Cooking streams, on coast_z3.sim (PyBullet). The fluent ones read where the state puts the
; bodies (AtPose) and what the arms hold (AtGrasp), so a lid in the way, a surface beyond an
; arm's reach or an object that would fall makes them fail: that is the only way the planner
; learns about the kitchen's geometry. The pose is the last input of plan-pick and plan-place,
; so a failed plan resamples the placement first.
(define (stream coast-cooking)
  (:stream sample-grasp
    :inputs (?o)
    :domain (Graspable ?o)
    :outputs (?g)
    :certified (Grasp ?o ?g))
  (:stream sample-place
    :inputs (?o ?s)
    :domain (Placeable ?o ?s)
    :fluents (AtPose AtGrasp)
    :outputs (?p)
    :certified (and (Pose ?o ?p) (Supported ?o ?p ?s)))
  (:stream plan-pick
    :inputs (?a ?o ?g ?p)
    :domain (and (Arm ?a) (Grasp ?o ?g) (Pose ?o ?p))
    :fluents (AtPose AtGrasp)
    :outputs (?c)
    :certified (PickPlan ?a ?o ?p ?g ?c))
  (:stream plan-place
    :inputs (?a ?o ?g ?p)
    :domain (and (Arm ?a) (Grasp ?o ?g) (Pose ?o ?p))
    :fluents (AtPose AtGrasp)
    :outputs (?c)
    :certified (PlacePlan ?a ?o ?p ?g ?c)))
