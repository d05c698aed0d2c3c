"""Planner conformance: every registered backend on the same tasks, every plan validated."""

import time

import pytest
from conftest import SMALL_CASES, load_case

from coast_z3.errors import PlannerError, UnknownBackend
from coast_z3.pddl import ground, parse_domain, parse_problem, validate_plan
from coast_z3.planners import (
    PlanStatus,
    backends,
    create_planner,
    solve_task,
    task_features,
)

BACKENDS = [b.name for b in backends() if b.available()[0]]
# optimal plan lengths, computed once with bfs and checked by hand on the small ones
OPTIMAL_COST = {"gripper-2": 5.0}


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("case", sorted(SMALL_CASES))
def test_backend_plans_validate(backend, case):
    domain, problem = load_case(case)
    task = ground(domain, problem)
    result = solve_task(backend, task, time_limit=60)
    assert result.status is PlanStatus.SOLVED, result.reason
    check = validate_plan(domain, problem, result.plan)
    assert check.valid, check.message
    assert result.cost == pytest.approx(check.cost)
    if case in OPTIMAL_COST and "optimal" in next(b for b in backends() if b.name == backend
                                                 ).features:
        assert result.cost == OPTIMAL_COST[case]


UNSOLVABLE = """(define (domain u) (:predicates (p) (q) (r))
  (:action a :parameters () :precondition (not (q)) :effect (and (p) (r)))
  (:action b :parameters () :precondition (p) :effect (and (q) (not (p)))))"""


@pytest.mark.parametrize("backend", BACKENDS)
def test_backend_reports_unsolvable(backend):
    domain = parse_domain(UNSOLVABLE)
    problem = parse_problem("(define (problem x) (:domain u) (:goal (and (p) (q))))", domain)
    result = solve_task(backend, ground(domain, problem), time_limit=30)
    assert result.status in (PlanStatus.UNSOLVABLE, PlanStatus.UNSOLVABLE_WITHIN_HORIZON)
    assert result.plan is None and result.reason


def test_bfs_uniform_cost_prefers_cheap_plan():
    text = """(define (domain c) (:requirements :action-costs)
      (:predicates (g) (m))
      (:functions (total-cost) - number)
      (:action direct :parameters () :precondition () :effect (and (g) (increase (total-cost) 10)))
      (:action step1 :parameters () :precondition () :effect (and (m) (increase (total-cost) 1)))
      (:action step2 :parameters () :precondition (m) :effect (and (g) (increase (total-cost) 2))))"""
    domain = parse_domain(text)
    problem = parse_problem("(define (problem x) (:domain c) (:init (= (total-cost) 0)) "
                            "(:goal (g)) (:metric minimize (total-cost)))", domain)
    result = solve_task("bfs", ground(domain, problem))
    assert [a.name for a in result.plan] == ["step1", "step2"] and result.cost == 3


def test_bfs_honours_deadline():
    from coast_z3.domains import classical

    domain = parse_domain(classical.domain_text("blocksworld"))
    task = ground(domain, parse_problem(classical.blocksworld(14, 3), domain))
    planner = create_planner("bfs")
    start = time.monotonic()
    result = planner.solve(task, deadline=start + 0.2)
    assert result.status is PlanStatus.TIMEOUT
    assert time.monotonic() - start < 5


def test_bfs_state_bound():
    from coast_z3.domains import classical

    domain = parse_domain(classical.domain_text("blocksworld"))
    task = ground(domain, parse_problem(classical.blocksworld(9, 3), domain))
    result = create_planner("bfs", max_states=50).solve(task)
    assert result.status is PlanStatus.ERROR and "too large" in result.reason


def test_unknown_backend_lists_known():
    domain, problem = load_case("gripper-2")
    with pytest.raises(UnknownBackend, match="unknown planner 'nope'; available: .*bfs"):
        solve_task("nope", ground(domain, problem))


def test_features_are_checked_before_planning():
    domain, problem = load_case("briefcase-3-2")
    task = ground(domain, problem)
    assert {"conditional-effects", "derived-predicates"} <= task_features(task)
    with pytest.raises(PlannerError, match="does not support constraints"):
        solve_task("bfs", task, constraints=object())


def test_auto_picks_pysat_and_z3_for_raw_callbacks():
    from coast_z3.constraints.builder import ConstraintBuilder
    from coast_z3.domains import classical
    from coast_z3.pddl import ground, parse_domain, parse_problem
    from coast_z3.planners import create_planner

    domain = parse_domain(classical.domain_text("blocksworld"))
    problem = parse_problem(classical.blocksworld(4, seed=0), domain)
    task = ground(domain, problem)
    auto = create_planner("auto")
    plain = auto.solve(task)
    assert plain.status.solved and plain.stats["backend"] == "pysat"
    c = ConstraintBuilder(domain, problem)

    @c.z3
    def anything(step, v):
        return True

    raw = auto.solve(task, c.build())
    assert raw.status.solved and raw.stats["backend"] == "z3" and auto.last_backend == "z3"
    assert raw.plan  # (the two solvers may pick different plans of the same encoding)
