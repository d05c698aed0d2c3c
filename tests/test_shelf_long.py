"""The long-horizon Shelf tasks (issue 17): the generator's layout, and plans that validate and
keep the corridor rule in every state (the benchmark's six tasks behind ``slow``)."""

import pytest

from coast_z3.constraints import constraints_from_source, violations
from coast_z3.domains import classical
from coast_z3.pddl import ground, parse_domain, parse_problem, validate_plan
from coast_z3.pddl.model import Atom
from coast_z3.planners import PlanStatus, create_planner


def _load(blocks, seed):
    domain = parse_domain(classical.domain_text("shelf"))
    problem = parse_problem(classical.shelf_long(blocks, seed), domain)
    rules = constraints_from_source(classical.SHELF_CORRIDOR, domain, problem)
    return domain, problem, rules


def _tile(problem, block):
    (tile,) = [a.args[1] for a in problem.init if a.predicate == "on" and a.args[0] == block]
    return tile


@pytest.mark.parametrize("blocks,seed", [(7, 3), (8, 0), (9, 5), (11, 2)])
def test_layout_boxes_in_the_red_block_and_the_goal(blocks, seed):
    domain, problem, _ = _load(blocks, seed)
    on = {a.args[1] for a in problem.init if a.predicate == "on"}
    assert len(on) == blocks  # one block per tile
    red = _tile(problem, "red")
    (goal,) = problem.goal.operands if hasattr(problem.goal, "operands") else (problem.goal,)
    goal_tile = goal.args[1]
    assert red[1] == goal_tile[1] == "3" and red[2] != goal_tile[2]  # both at the back
    assert goal_tile not in on
    for column in (red[2], goal_tile[2]):
        assert {f"t1{column}", f"t2{column}"} <= on  # every tile in front is occupied
    assert classical.shelf_long(blocks, seed) == classical.shelf_long(blocks, seed)


def test_layout_rejects_too_few_or_too_many_blocks():
    for blocks in (4, 12):
        with pytest.raises(ValueError, match="blocks fit"):
            classical.shelf_long(blocks, 0)


def _check_plan(planner, blocks, seed, encoding="exists"):
    domain, problem, rules = _load(blocks, seed)
    task = ground(domain, problem)
    result = create_planner(planner, encoding=encoding).solve(task, rules)
    assert result.status is PlanStatus.SOLVED, result.reason
    assert validate_plan(domain, problem, result.plan).valid
    assert not violations(rules, task, result.plan)
    # the corridor rule is what makes it long: the red block is picked only once its column
    # is clear in front
    assert len(result.plan) >= 10
    return result


@pytest.mark.parametrize("planner", ["z3", "pysat"])
def test_long_plan_validates_and_keeps_the_corridor(planner):
    _check_plan(planner, 7, 1)


@pytest.mark.slow
@pytest.mark.parametrize("planner", ["z3", "pysat"])
@pytest.mark.parametrize("encoding", ["seq", "exists"])
@pytest.mark.parametrize("blocks,seed", classical.SHELF_LONG_TASKS)
def test_benchmark_tasks_plan_validate_and_keep_the_corridor(planner, encoding, blocks, seed):
    result = _check_plan(planner, blocks, seed, encoding)
    assert len(result.plan) >= 14  # 8-0: 14 steps; the others 16 or more


def test_without_the_corridor_the_plan_is_short():
    domain, problem, _ = _load(8, 0)
    result = create_planner("pysat").solve(ground(domain, problem))
    assert len(result.plan) == 2
    assert result.plan[0].name == "pick" and result.plan[0].args[0] == "red"
    assert Atom("on", ("red", _tile(problem, "red"))) in problem.init
