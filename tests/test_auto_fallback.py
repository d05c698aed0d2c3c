"""``auto``'s fallback: after ``fallback_after_s`` seconds of SAT planning without an answer,
Fast Downward (lama-first) is asked, when it can take the constraints."""

from __future__ import annotations

from coast_z3.constraints import ConstraintBuilder
from coast_z3.domains import classical
from coast_z3.pddl import ground, parse_domain, parse_problem, validate_plan
from coast_z3.planners.auto import AutoPlanner
from coast_z3.planners.base import PlanStatus


def _blocksworld(n: int = 5):
    domain = parse_domain(classical.domain_text("blocksworld"))
    problem = parse_problem(classical.blocksworld(n, 0), domain)
    return domain, problem, ground(domain, problem)


def _valid(domain, problem, result) -> bool:
    steps = [(a.name, a.args) for a in result.plan]
    return validate_plan(domain, problem, steps).valid


def test_within_the_grace_time_the_sat_backend_answers():
    domain, problem, task = _blocksworld()
    result = AutoPlanner().solve(task)
    assert result.status is PlanStatus.SOLVED and result.stats["backend"] == "pysat"


def test_after_the_grace_time_fast_downward_answers():
    domain, problem, task = _blocksworld()
    planner = AutoPlanner(fallback_after_s=0.0)  # no grace: the SAT call times out at once
    result = planner.solve(task)
    assert result.status is PlanStatus.SOLVED and result.stats["backend"] == "fd-lama"
    assert planner.last_backend == "fd-lama" and _valid(domain, problem, result)


def test_constraints_fast_downward_cannot_take_stay_with_the_sat_backend():
    """Counting has no PDDL form: Fast Downward refuses, and pysat plans on to the deadline."""
    domain, problem, task = _blocksworld(4)
    c = ConstraintBuilder(domain, problem)
    c.at_most(1, "?b", c.fact("holding", "?b"), reason="one hand", id="one-hand")
    result = AutoPlanner(fallback_after_s=0.0).solve(task, c.build())
    assert result.status is PlanStatus.SOLVED and result.stats["backend"] == "pysat"


def test_never_falls_back_when_switched_off():
    domain, problem, task = _blocksworld(4)
    result = AutoPlanner(fallback_after_s=None).solve(task)
    assert result.stats["backend"] == "pysat"


def test_the_switch_is_a_conflict_budget_not_a_clock():
    """Which backend answers decides which plan a problem gets, so the switch must not
    depend on the machine's speed: with an ample wall cap, a spent conflict budget is what
    hands the task to Fast Downward, and a budget the SAT search does not reach leaves it
    with pysat, the same on any machine."""
    domain, problem, task = _blocksworld(8)
    spent = AutoPlanner(fallback_after_s=600.0, fallback_after_conflicts=1).solve(task)
    assert spent.stats["backend"] == "fd-lama" and spent.stats["fallback_by"] == "conflicts"
    assert _valid(domain, problem, spent)
    ample = AutoPlanner(fallback_after_s=600.0, fallback_after_conflicts=10**7).solve(task)
    assert ample.stats["backend"] == "pysat" and ample.stats["budget_spent"] is False
    assert 0 < ample.stats["conflicts"] < 10**7


def test_the_sat_planner_stops_at_its_conflict_budget():
    from coast_z3.planners.sat.planner import SatPlanner

    domain, problem, task = _blocksworld(8)
    for schedule in ("interleaved", "linear"):
        result = SatPlanner("pysat", schedule=schedule).solve(task, conflict_budget=1)
        assert result.status is PlanStatus.TIMEOUT and result.stats["budget_spent"]
        assert "conflict budget of 1" in result.reason
