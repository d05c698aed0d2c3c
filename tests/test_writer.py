import pytest
from test_parser import FULL, PROBLEM

from coast_z3.domains import classical
from coast_z3.pddl import domain_to_pddl, parse_domain, parse_problem, problem_to_pddl

GENERATED = {
    "blocksworld": lambda s: classical.blocksworld(7, s),
    "gripper": lambda s: classical.gripper(4, s),
    "logistics": lambda s: classical.logistics(3, 4, seed=s),
    "briefcase": lambda s: classical.briefcase(4, 3, s),
    "warehouse": lambda s: classical.warehouse(4, 4, seed=s),
    "shelf": lambda s: classical.shelf(6, s),
}


def _round_trip(domain_text: str, problem_text: str):
    domain = parse_domain(domain_text)
    problem = parse_problem(problem_text, domain)
    domain2 = parse_domain(domain_to_pddl(domain))
    problem2 = parse_problem(problem_to_pddl(problem), domain2)
    assert domain2 == domain
    assert problem2 == problem
    # printing is a fixpoint after one round
    assert domain_to_pddl(domain2) == domain_to_pddl(domain)
    assert problem_to_pddl(problem2) == problem_to_pddl(problem)


@pytest.mark.parametrize("name", classical.DOMAINS)
@pytest.mark.parametrize("seed", [0, 1])
def test_round_trip_bundled(name, seed):
    _round_trip(classical.domain_text(name), GENERATED[name](seed))


def test_round_trip_full_feature_domain():
    _round_trip(FULL, PROBLEM)


def test_either_types_round_trip():
    text = """(define (domain e) (:requirements :typing) (:types a b)
      (:predicates (p ?x - (either a b)))
      (:action act :parameters (?x - (either a b) ?y - a) :precondition (p ?x) :effect ()))"""
    problem = "(define (problem q) (:domain e) (:objects x - a y - b) (:init (p x)) (:goal (p y)))"
    _round_trip(text, problem)
