"""Fast Downward backend and the PDDL compilation of constraints."""

from __future__ import annotations

import time

import pytest

from coast_z3.constraints import ConstraintBuilder, constraints_from_source, violations
from coast_z3.constraints.to_pddl import compile_to_pddl
from coast_z3.domains import classical
from coast_z3.errors import ConstraintError, PlannerError
from coast_z3.pddl import ground, parse_domain, parse_problem, validate_plan
from coast_z3.pddl.writer import domain_to_pddl, problem_to_pddl
from coast_z3.planners import PlanStatus, create_planner
from coast_z3.planners.fd import FastDownwardPlanner, driver_path

pytestmark = pytest.mark.skipif(not driver_path().is_file(), reason="no Fast Downward")


def shelf(blocks=5, seed=0):
    domain = parse_domain(classical.domain_text("shelf"))
    return domain, parse_problem(classical.shelf(blocks, seed), domain)


def _rules(domain, problem):
    free = sorted(a.args[0] for a in problem.init if a.predicate == "free")
    keep = next(t for t in free if t not in ("t22", "t12"))
    c = ConstraintBuilder(domain, problem)
    c.never(c.fact("on", "?b", keep), reason="keep one free tile free")
    c.always(c.fact("handempty") | c.exists("?b", c.fact("holding", "?b")))
    return constraints_from_source(classical.SHELF_CORRIDOR, domain, problem).with_constraints(
        *c.build().constraints)


def _on_original(task, plan):
    index = {(a.name, a.args): a for a in task.actions}
    return [index[(a.name, a.args)] for a in plan]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_compiled_pddl_keeps_the_constraints(seed):
    """Plans for the compiled PDDL (found by our own SAT planner, no constraints given) keep
    every compiled constraint: the compilation alone carries their meaning."""
    domain, problem = shelf(5, seed)
    task = ground(domain, problem)
    cs = _rules(domain, problem)
    compiled_domain, compiled_problem = compile_to_pddl(cs, domain, problem)
    # it is real PDDL: printed and read back identically
    again = parse_domain(domain_to_pddl(compiled_domain))
    assert domain_to_pddl(again) == domain_to_pddl(compiled_domain)
    parse_problem(problem_to_pddl(compiled_problem), again)
    result = create_planner("pysat", encoding="seq", schedule="linear").solve(ground(compiled_domain,
                                                                   compiled_problem))
    assert result.status is PlanStatus.SOLVED
    plan = _on_original(task, result.plan)
    assert validate_plan(domain, problem, plan).valid
    assert violations(cs, task, plan) == []
    # and it costs exactly what the constrained SAT plan costs (both are optimal here)
    direct = create_planner("pysat", encoding="seq", schedule="linear").solve(task, cs)
    assert len(direct.plan) == len(plan)


@pytest.mark.parametrize("name", ["fd", "fd-lama"])
def test_fast_downward_with_constraints(name):
    domain, problem = shelf(6, 1)
    task = ground(domain, problem)
    cs = _rules(domain, problem)
    result = create_planner(name).solve(task, cs)
    assert result.status is PlanStatus.SOLVED, result.reason
    assert validate_plan(domain, problem, result.plan).valid
    assert violations(cs, task, result.plan) == []
    assert result.stats["returncode"] == 0


def test_constraints_without_a_pddl_form_are_rejected():
    domain, problem = shelf(4, 0)
    task = ground(domain, problem)
    c = ConstraintBuilder(domain, problem, filename="rules.py")
    c.at_most(1, "?b", c.fact("holding", "?b"))
    with pytest.raises(ConstraintError, match="at_most constraints have no PDDL form"):
        create_planner("fd").solve(task, c.build())
    c = ConstraintBuilder(domain, problem)
    c.forbid(c.action("pick"), when=c.next(c.fact("free", "t11")))
    with pytest.raises(ConstraintError, match=r"next\(...\) has no PDDL form"):
        create_planner("fd").solve(task, c.build())


def test_unsolvable_and_timeout_and_missing_model():
    domain, problem = shelf(4, 0)
    task = ground(domain, problem)
    c = ConstraintBuilder(domain, problem)
    c.never(c.fact("holding", "red"))
    result = create_planner("fd").solve(task, c.build())
    assert result.status is PlanStatus.UNSOLVABLE
    big = parse_domain(classical.domain_text("blocksworld"))
    hard = ground(big, parse_problem(classical.blocksworld(60, seed=3), big))
    start = time.monotonic()
    result = create_planner("fd").solve(hard, deadline=time.monotonic() + 0.3)
    assert result.status is PlanStatus.TIMEOUT and time.monotonic() - start < 5
    bare = type(task)(**{**{f: getattr(task, f) for f in task.__dataclass_fields__},
                         "domain": None})
    with pytest.raises(PlannerError, match="lifted domain"):
        create_planner("fd").solve(bare)


def test_options_are_checked():
    with pytest.raises(ValueError, match="unknown Fast Downward configuration"):
        FastDownwardPlanner("astar")
    with pytest.raises(PlannerError, match="does not take option"):
        create_planner("fd-lama", bound=3)
    domain, problem = shelf(5, 0)
    result = create_planner("fd", bound=2).solve(ground(domain, problem))
    assert result.status is PlanStatus.UNSOLVABLE_WITHIN_HORIZON  # the cost bound prunes all


def test_solve_lifted_reads_the_plan_without_a_ground_task():
    from coast_z3.domains import classical
    from coast_z3.pddl import ground, parse_domain, parse_problem
    from coast_z3.pddl.validate import validate_plan
    from coast_z3.planners.fd import FastDownwardPlanner

    domain = parse_domain(classical.domain_text("blocksworld"))
    problem = parse_problem(classical.blocksworld(4, seed=1), domain)
    lifted = FastDownwardPlanner().solve_lifted(domain, problem)
    assert lifted.status.solved and lifted.steps
    assert all(isinstance(name, str) and isinstance(args, tuple) for name, args in lifted.steps)
    same = FastDownwardPlanner().solve(ground(domain, problem))
    assert [(a.name, a.args) for a in same.plan] == list(lifted.steps)
    assert validate_plan(domain, problem, list(lifted.steps)).valid


def test_learned_blocks_stay_one_literal_for_fast_downward():
    """Ground state-action blocks (what the refinement loop learns) on one action become one
    derived predicate over its parameters, not a negated conjunction each: Fast Downward's
    translator multiplied those out (four 7-literal blocks: 7^4 action copies, 11.5 s of
    translation on PDDLStream's idtmp). The plans still keep every block."""
    domain, problem = shelf(5, 0)
    task = ground(domain, problem)
    plain = create_planner("fd-lama").solve(task)
    assert plain.status is PlanStatus.SOLVED
    c = ConstraintBuilder(domain, problem)
    state = [a for a in problem.init if a.predicate in ("on", "free")][:6]
    picks = [a for a in task.actions if a.name == "pick"][:4]
    for i, action in enumerate(picks):
        c.forbid(c.action(action.name, *action.args),
                 when=c.all_of(*(c.fact(a.predicate, *a.args) for a in state)), id=f"b{i}")
    cs = c.build()
    compiled, _ = compile_to_pddl(cs, domain, problem)
    added = {p.name for p in compiled.predicates} - {p.name for p in domain.predicates}
    assert added == {"coast-forbidden-pick"}
    result = create_planner("fd-lama").solve(task, cs)
    assert result.status is PlanStatus.SOLVED, result.reason
    assert validate_plan(domain, problem, result.plan).valid
    assert violations(cs, task, result.plan) == []
