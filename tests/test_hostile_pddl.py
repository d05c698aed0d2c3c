"""Hostile PDDL and plan files, generated here (no stored megabytes): each class ends in a
typed error naming file:line:column, through the library and through the command line."""

from __future__ import annotations

import pytest
from cli_check import assert_clean_failure, run_cli

from coast_z3.errors import DuplicateName, PDDLSemanticError, PDDLSyntaxError, PlannerError
from coast_z3.pddl import domain_to_pddl, ground, parse_domain, parse_problem
from coast_z3.pddl.parser import MAX_NUMBER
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


# ----------------------------------------------------------------------------- names and numbers

COSTS = """(define (domain d) (:requirements :action-costs) (:predicates (p ?x))
 (:functions (total-cost) - number)
 (:action a :parameters (?x) :precondition (and) :effect (and (p ?x) (increase (total-cost) COST))))"""


def _cost_problem(obj: str = "o", start: str = "0") -> str:
    return (f"(define (problem x) (:domain d) (:objects {obj}) (:init (= (total-cost) {start}))"
            f"\n(:goal (p {obj})) (:metric minimize (total-cost)))")


@pytest.mark.parametrize("name", ["é", "caf\u00e9", "o.b", "o#", "1a", "@", "@1", "a@b",
                                  "#o1", "\uff4f", "o\u200b", "_o"])
def test_names_outside_pddl_are_refused_for_every_backend(name):
    domain = parse_domain(COSTS.replace("COST", "1"), "d.pddl")
    with pytest.raises(PDDLSyntaxError, match="not a valid PDDL name") as info:
        parse_problem(_cost_problem(name), domain, "p.pddl")
    assert (info.value.line, info.value.column) == (1, 43)


def test_names_reserved_for_our_auxiliary_facts_are_refused():
    with pytest.raises(PDDLSyntaxError, match="reserved"):
        parse_domain("(define (domain d) (:predicates (@aux1)))", "d.pddl")


@pytest.mark.parametrize("planner", ["auto", "fd"])
def test_pddlstream_constants_with_an_at_sign_plan_with_every_backend(planner):
    # PDDLStream's own TAMP domains declare (:constants @sink @stove)
    text = DOMAIN.replace("(:predicates", "(:constants @sink) (:predicates")
    domain = parse_domain(text, "d.pddl")
    problem = parse_problem(_problem("(and (q) (p @sink))", init="(p o) (p @sink)"), domain)
    assert solve_task(planner, ground(domain, problem)).status.solved


@pytest.mark.parametrize("where", ["(:types é - object)", "(:types a - é)",
                                   "(:constants é)", "(:predicates (é))"])
def test_names_are_checked_in_every_declaration(where):
    text = f"(define (domain d) {where})"
    with pytest.raises(PDDLSyntaxError, match="not a valid PDDL name"):
        parse_domain(text, "d.pddl")
    with pytest.raises(PDDLSyntaxError, match="not a valid variable"):
        parse_domain("(define (domain d) (:predicates (p ?é)))", "d.pddl")


@pytest.mark.parametrize("cost, error", [
    (".5", PDDLSyntaxError), ("5.", PDDLSyntaxError), ("1_000", PDDLSyntaxError),
    ("1e-400", PDDLSyntaxError), ("1e3", PDDLSyntaxError), ("inf", PDDLSyntaxError),
    ("nan", PDDLSyntaxError), ("0x10", PDDLSyntaxError), ("+1", PDDLSyntaxError),
    ("\u0661", PDDLSyntaxError),  # an Arabic-Indic digit: float() reads it as 1
    ("-5", PDDLSemanticError), ("1" * 32, PDDLSemanticError),
    (str(MAX_NUMBER + 1), PDDLSemanticError)])
def test_numbers_outside_pddl_are_refused_for_every_backend(cost, error):
    with pytest.raises(error) as info:
        parse_domain(COSTS.replace("COST", cost), "d.pddl")
    assert (info.value.line, info.value.column) == (3, 93)
    domain = parse_domain(COSTS.replace("COST", "1"), "d.pddl")
    with pytest.raises(error):
        parse_problem(_cost_problem(start=cost), domain, "p.pddl")


@pytest.mark.parametrize("cost, value", [("0", 0.0), ("007", 7.0), ("2.5", 2.5),
                                         (str(MAX_NUMBER), float(MAX_NUMBER)),
                                         ("0.0000001", 1e-7)])
def test_pddl_numbers_are_read_and_written_back_exactly(cost, value):
    domain = parse_domain(COSTS.replace("COST", cost), "d.pddl")
    amount = domain.actions[0].effect.effects[1].amount
    assert amount == value
    # the writer's text (the sandbox and Fast Downward read it) parses to the same domain
    assert parse_domain(domain_to_pddl(domain), "again.pddl") == domain


def test_fractional_costs_are_refused_by_fast_downward_before_it_runs():
    domain = parse_domain(COSTS.replace("COST", "2.5"), "d.pddl")
    task = ground(domain, parse_problem(_cost_problem(), domain, "p.pddl"))
    assert solve_task("auto", task).status.solved
    with pytest.raises(PlannerError, match="integer costs only"):
        solve_task("fd", task)


@pytest.mark.parametrize("planner", ["auto", "fd"])
def test_names_and_numbers_through_the_command_line(planner, tmp_path):
    domain = tmp_path / "d.pddl"
    domain.write_text(COSTS.replace("COST", "1"))
    problem = tmp_path / "p.pddl"
    problem.write_text(_cost_problem("caf\u00e9"))
    result = run_cli("plan", "--planner", planner, str(domain), str(problem))
    assert f"{problem}:1:43: " in assert_clean_failure(result, problem)
    domain.write_text(COSTS.replace("COST", "2.5" if planner == "fd" else ".5"))
    problem.write_text(_cost_problem())
    result = run_cli("plan", "--planner", planner, str(domain), str(problem))
    if planner == "auto":
        assert "expected a number" in assert_clean_failure(result, domain)
    else:
        assert "integer costs only" in assert_clean_failure(result, None)
