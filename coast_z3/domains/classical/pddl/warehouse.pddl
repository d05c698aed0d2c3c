; Warehouse: robots move crates between zones. A zone may be sealed only when every crate
; assigned to it is there (forall + imply), a robot may enter a zone only if no other robot is
; in it (negated exists), and a crate may be lifted by any robot that is free (or).
(define (domain warehouse)
  (:requirements :adl)
  (:types robot crate zone)
  (:predicates (robot-at ?r - robot ?z - zone) (crate-at ?c - crate ?z - zone)
               (holding ?r - robot ?c - crate) (free ?r - robot) (heavy ?c - crate)
               (strong ?r - robot) (assigned ?c - crate ?z - zone) (sealed ?z - zone)
               (adjacent ?a ?b - zone))
  (:action move
    :parameters (?r - robot ?from ?to - zone)
    :precondition (and (robot-at ?r ?from) (adjacent ?from ?to) (not (sealed ?to))
                       (not (exists (?o - robot) (and (not (= ?o ?r)) (robot-at ?o ?to)))))
    :effect (and (robot-at ?r ?to) (not (robot-at ?r ?from))))
  (:action lift
    :parameters (?r - robot ?c - crate ?z - zone)
    :precondition (and (robot-at ?r ?z) (crate-at ?c ?z) (free ?r) (not (sealed ?z))
                       (or (not (heavy ?c)) (strong ?r)))
    :effect (and (holding ?r ?c) (not (crate-at ?c ?z)) (not (free ?r))))
  (:action drop
    :parameters (?r - robot ?c - crate ?z - zone)
    :precondition (and (robot-at ?r ?z) (holding ?r ?c))
    :effect (and (crate-at ?c ?z) (free ?r) (not (holding ?r ?c))))
  (:action seal
    :parameters (?r - robot ?z - zone)
    :precondition (and (robot-at ?r ?z) (free ?r)
                       (forall (?c - crate) (imply (assigned ?c ?z) (crate-at ?c ?z))))
    :effect (sealed ?z)))
