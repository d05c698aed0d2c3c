"""Hostile PDDL and plan files, generated here (no stored megabytes): each class ends in a
typed error naming file:line:column, through the library and through the command line."""

from __future__ import annotations

import pytest
from cli_check import assert_clean_failure, run_cli

from coast_z3.errors import DuplicateName, PDDLSyntaxError
from coast_z3.pddl import ground, parse_domain, parse_problem
from coast_z3.pddl.sexpr import MAX_DEPTH
from coast_z3.planners import solve_task

DOMAIN = """(define (domain d) (:requirements :adl) (:predicates (p ?x) (q))
 (:action a :parameters (?x) :precondition (p ?x) :effect (q)))"""


def _nested(ops: list[str], depth: int, leaf: str = "(q)") -> str:
    levels = [ops[level % len(ops)] for level in reversed(range(depth))]  # outermost first
    closers = [")" if op == "not" else " (q))" for op in levels]
    return "".join(f"({op} " for op in levels) + leaf + "".join(reversed(closers))


def _problem(goal: str, objects: str = "o", init: str = "(p o)") -> str:
    return f"(define (problem x) (:domain d) (:objects {objects}) (:init {init})\n(:goal {goal}))"


@pytest.mark.parametrize("ops, depth", [(["and"], 340), (["or"], 1000), (["and", "not"], 100_000),
                                        (["and", "or", "not", "not"], 5000)])
def test_deep_goals_are_syntax_errors_not_recursion(ops, depth):
    domain = parse_domain(DOMAIN, "d.pddl")
    with pytest.raises(PDDLSyntaxError, match="nested more than") as info:
        parse_problem(_problem(_nested(ops, depth)), domain, "p.pddl")
    assert info.value.line == 2  # the goal's line, at the first list too deep


def test_deep_effects_and_preconditions_in_a_domain_are_syntax_errors():
    deep = _nested(["and"], 500, "(q)")
    text = DOMAIN.replace(":effect (q)", f":effect {deep}")
    with pytest.raises(PDDLSyntaxError, match="nested more than"):
        parse_domain(text, "d.pddl")


@pytest.mark.parametrize("planner", ["auto", "fd"])
def test_the_deepest_accepted_goal_plans_through_every_stage(planner):
    # the cap is only safe if everything downstream copes at the cap: parse, ground,
    # the writer, Fast Downward's translator, the validator
    goal = _nested(["and", "or", "not", "not"], MAX_DEPTH - 4, "(q)")
    domain = parse_domain(DOMAIN, "d.pddl")
    problem = parse_problem(_problem(goal), domain, "p.pddl")
    result = solve_task(planner, ground(domain, problem))
    assert result.status.solved


def test_deep_goal_through_the_command_line(tmp_path):
    (tmp_path / "d.pddl").write_text(DOMAIN)
    problem = tmp_path / "p.pddl"
    problem.write_text(_problem(_nested(["and", "not"], 100_000)))
    result = run_cli("plan", str(tmp_path / "d.pddl"), str(problem))
    message = assert_clean_failure(result, problem)
    assert "nested more than" in message


def test_many_objects_parse_in_linear_time_and_a_late_duplicate_is_found(tmp_path):
    # the duplicate check scanned the list (quadratic): 50k objects took 53 s; the
    # timeout is the bound, not a measurement
    n = 50_000
    (tmp_path / "d.pddl").write_text(DOMAIN)
    problem = tmp_path / "p.pddl"
    objects = " ".join(f"o{i}" for i in range(n))
    problem.write_text(_problem("(q)", objects + "\n o17", "(p o0)"))
    result = run_cli("plan", str(tmp_path / "d.pddl"), str(problem), timeout=30)
    message = assert_clean_failure(result, problem)
    assert f"{problem}:2:2: object 'o17' is declared twice" in message
    domain = parse_domain(DOMAIN, "d.pddl")
    with pytest.raises(DuplicateName):
        parse_problem(_problem("(q)", objects + " o17", "(p o0)"), domain, "p.pddl")
    assert len(parse_problem(_problem("(q)", objects, "(p o0)"), domain).objects) == n
