"""The horizon's lower bound (issue 17): the goal's layer in the delete relaxation is never
above the shortest plan's horizon, and the planner does not call the solver below it."""

import pytest
from conftest import SMALL_CASES, load_case
from test_sat_planner import DOORS, DOORS_PROBLEM

from coast_z3.domains import classical
from coast_z3.pddl import ground, parse_domain, parse_problem, validate_plan
from coast_z3.planners import PlanStatus, create_planner
from coast_z3.planners.sat.bounds import goal_layer
from coast_z3.planners.sat.planner import SatSession

CHAIN = """(define (domain chain) (:predicates (at ?x) (link ?x ?y) (lit ?x))
  (:action step :parameters (?x ?y) :precondition (and (at ?x) (link ?x ?y))
    :effect (and (at ?y) (not (at ?x))))
  (:action light :parameters (?x) :precondition (at ?x)
    :effect (when (at ?x) (lit ?x))))"""
CHAIN_PROBLEM = """(define (problem c) (:domain chain) (:objects a b c d)
  (:init (at a) (link a b) (link b c) (link c d))
  (:goal (and (lit d) (lit b))))"""


def _tasks():
    for name in sorted(SMALL_CASES):
        for seed in (0, 1):
            domain, problem = load_case(name, seed)
            yield f"{name}/{seed}", domain, problem, ground(domain, problem)
    for label, d, p in (("doors", DOORS, DOORS_PROBLEM), ("chain", CHAIN, CHAIN_PROBLEM)):
        domain = parse_domain(d)
        problem = parse_problem(p, domain)
        yield label, domain, problem, ground(domain, problem)


def _shortest_horizon(task, encoding):
    """Asked of the solver horizon by horizon from 0, the bound not used."""
    session = SatSession(task, "pysat", encoding)
    for horizon in range(0, 40):
        if session.solve(horizon, None):
            return horizon
    raise AssertionError("no plan within 40 steps")


@pytest.mark.parametrize("encoding", ["seq", "exists"])
def test_the_goal_layer_is_never_above_the_shortest_plan(encoding):
    tight = 0
    for label, _, _, task in _tasks():
        bound = goal_layer(task)
        shortest = _shortest_horizon(task, encoding)
        assert bound is not None and 0 < bound <= shortest, label
        tight += bound == shortest
    assert tight >= (1 if encoding == "seq" else 5)  # and not a trivial bound


def test_the_goal_layer_counts_steps_conditional_effects_and_axioms():
    by_label = {label: task for label, _, _, task in _tasks()}
    # chain: a -> b -> c -> d is three steps, lighting d a fourth; (lit b) on the way
    assert goal_layer(by_label["chain"]) == 4
    # doors: open r1-r2 (reach r2 and r3 follow by the axioms), then go to r3
    assert goal_layer(by_label["doors"]) == 2
    domain = parse_domain(CHAIN)
    unreachable = parse_problem(CHAIN_PROBLEM.replace("(link c d)", ""), domain)
    assert goal_layer(ground(domain, unreachable)) is None
    done = parse_problem(CHAIN_PROBLEM.replace("(at a)", "(at a) (lit d) (lit b)"), domain)
    assert goal_layer(ground(domain, done)) == 0


@pytest.mark.parametrize("solver", ["z3", "pysat"])
@pytest.mark.parametrize("schedule", ["interleaved", "linear"])
def test_no_solver_call_below_the_bound(solver, schedule):
    domain = parse_domain(classical.domain_text("shelf"))
    problem = parse_problem(classical.shelf(4, seed=0), domain)
    task = ground(domain, problem)
    result = create_planner(solver, schedule=schedule).solve(task)
    assert result.status is PlanStatus.SOLVED
    assert validate_plan(domain, problem, result.plan).valid
    assert result.stats["lower_bound"] == 2 == len(result.plan)
    assert result.stats["solver_calls"] == 1  # horizons 0 and 1 were two calls before


def test_a_bound_beyond_the_maximum_horizon_is_no_plan_within_it():
    domain = parse_domain(CHAIN)
    task = ground(domain, parse_problem(CHAIN_PROBLEM, domain))
    result = create_planner("pysat", max_horizon=3).solve(task)
    assert result.status is PlanStatus.UNSOLVABLE_WITHIN_HORIZON
    assert result.stats["solver_calls"] == 0
