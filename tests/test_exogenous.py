"""A stream whose domain reads a fluent (PDDLStream's exogenous axioms): it is instantiated
on its static domain and its certified facts hold once the plan makes the fluent true."""

from __future__ import annotations

import coast_z3
from coast_z3.streams.generator import from_fn
from coast_z3.streams.language import PDDLProblem
from coast_z3.streams.problem import EXOGENOUS, load

DOMAIN = """(define (domain scan) (:requirements :strips)
  (:predicates (Block ?b) (Pose ?p) (AtPose ?b ?p) (Visible ?p) (Grasp ?g) (Grip ?g ?p)
               (Holding ?b) (HandEmpty))
  (:action scan :parameters (?p) :precondition (Pose ?p) :effect (Visible ?p))
  (:action pick :parameters (?b ?p ?g)
    :precondition (and (AtPose ?b ?p) (HandEmpty) (Grip ?g ?p))
    :effect (and (Holding ?b) (not (HandEmpty)) (not (AtPose ?b ?p)))))"""

STREAMS = """(define (stream scan)
  (:stream locate :inputs (?p) :domain (and (Pose ?p) (Visible ?p))
    :outputs (?g) :certified (and (Grasp ?g) (Grip ?g ?p))))"""


def problem(visible: bool = False) -> PDDLProblem:
    init = [("Block", "box"), ("Pose", 3.0), ("AtPose", "box", 3.0), ("HandEmpty",)]
    if visible:
        init.append(("Visible", 3.0))
    return PDDLProblem(DOMAIN, {"box": "box"}, STREAMS,
                       {"locate": from_fn(lambda p: (p + 0.5,))}, init, ("Holding", "box"))


def test_a_stream_reading_a_fluent_is_an_axiom_and_the_plan_makes_it_true():
    loaded = load(problem())
    locate = loaded.streams.streams[0]
    assert [a.predicate for a in locate.domain] == ["pose"]  # the fluent is read by the axiom
    assert {a.predicate for a in locate.certified} == {EXOGENOUS + "grasp", EXOGENOUS + "grip"}
    assert sorted(x.name for x in loaded.domain.axioms) == ["grasp", "grip"]
    solution = coast_z3.solve(problem(), max_time=60)
    assert solution.plan is not None, solution.stats["reason"]  # before: unreachable
    assert [a.name for a in solution.plan] == ["scan", "pick"]
    assert solution.plan[1].args == ("box", 3.0, 3.5)


def test_the_fluent_already_true_needs_no_scan():
    solution = coast_z3.solve(problem(visible=True), max_time=60)
    assert solution.plan is not None and [a.name for a in solution.plan] == ["pick"]
