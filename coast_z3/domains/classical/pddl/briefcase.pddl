; Briefcase: carrying the case moves whatever is inside (conditional effects under forall).
; Roads form a graph and the case may only travel where a road path exists (a recursive
; derived predicate); a derived "done" predicate collects the goal. Moves cost the road length.
(define (domain briefcase)
  (:requirements :typing :conditional-effects :derived-predicates :negative-preconditions
                 :equality :action-costs :existential-preconditions :universal-preconditions)
  (:types location item)
  (:predicates (case-at ?l - location) (at ?i - item ?l - location) (in ?i - item)
               (road ?a ?b - location) (connected ?a ?b - location)
               (wants ?i - item ?l - location) (delivered ?i - item) (done))
  (:functions (total-cost) - number (length ?a ?b - location) - number)
  (:derived (connected ?a ?b - location) (road ?a ?b))
  (:derived (connected ?a ?b - location)
    (exists (?c - location) (and (road ?a ?c) (connected ?c ?b))))
  (:derived (delivered ?i - item)
    (exists (?l - location) (and (wants ?i ?l) (at ?i ?l) (not (in ?i)))))
  (:derived (done) (forall (?i - item) (delivered ?i)))
  (:action move
    :parameters (?from ?to - location)
    :precondition (and (case-at ?from) (road ?from ?to) (not (= ?from ?to))
                       (connected ?to ?from))
    :effect (and (case-at ?to) (not (case-at ?from)) (increase (total-cost) (length ?from ?to))
                 (forall (?i - item)
                   (when (in ?i) (and (at ?i ?to) (not (at ?i ?from)))))))
  (:action put-in
    :parameters (?i - item ?l - location)
    :precondition (and (case-at ?l) (at ?i ?l) (not (in ?i)))
    :effect (and (in ?i) (increase (total-cost) 1)))
  (:action take-out
    :parameters (?i - item ?l - location)
    :precondition (and (in ?i) (case-at ?l))
    :effect (and (not (in ?i)) (increase (total-cost) 1))))
