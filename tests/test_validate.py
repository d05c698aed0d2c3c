import pytest
from conftest import load_case

from coast_z3.errors import PlanFormatError
from coast_z3.pddl import PlanStep, parse_domain, parse_problem, read_plan, validate_plan

DOMAIN = parse_domain("""(define (domain v) (:requirements :adl)
  (:types box place)
  (:predicates (at ?b - box ?p - place) (free ?p - place) (locked ?p - place) (sorted))
  (:derived (sorted) (forall (?b - box) (exists (?p - place) (and (at ?b ?p) (locked ?p)))))
  (:action push
    :parameters (?b - box ?from ?to - place)
    :precondition (and (at ?b ?from) (free ?to) (not (locked ?from)) (not (= ?from ?to)))
    :effect (and (at ?b ?to) (not (at ?b ?from)) (free ?from) (not (free ?to))))
  (:action lock
    :parameters (?p - place)
    :precondition (or (not (free ?p)) (locked ?p))
    :effect (locked ?p))
  (:action guarded
    :parameters (?p - place)
    :precondition (imply (free ?p) (locked ?p))
    :effect ()))""")
PROBLEM = parse_problem("""(define (problem v1) (:domain v)
  (:objects b1 b2 - box p1 p2 p3 - place)
  (:init (at b1 p1) (at b2 p2) (free p3))
  (:goal (sorted)))""", DOMAIN)


def _steps(*steps):
    return [PlanStep(name, tuple(args)) for name, *args in steps]


def test_valid_plan():
    plan = _steps(("push", "b1", "p1", "p3"), ("lock", "p3"), ("lock", "p2"))
    result = validate_plan(DOMAIN, PROBLEM, plan)
    assert result.valid, result.message
    assert result.cost == 3 and result.steps_executed == 3
    assert "valid plan: 3 step(s)" in result.message


@pytest.mark.parametrize("plan, step, fragment", [
    ([("fly", "b1")], 1, "unknown action 'fly'; the domain has guarded, lock, push"),
    ([("push", "b1", "p1")], 1, "takes 3 argument(s), got 2"),
    ([("push", "b9", "p1", "p3")], 1, "unknown object 'b9'"),
    ([("push", "p1", "p1", "p3")], 1, "argument 'p1' for ?b must be of type box, but is of "
                                      "type place"),
    ([("push", "b1", "p1", "p2")], 1, "precondition not satisfied: (free p2) is false"),
    ([("push", "b1", "p1", "p3"), ("push", "b1", "p3", "p3")], 2,
     "(free p3) is false"),
    ([("lock", "p1"), ("push", "b1", "p1", "p3")], 2, "(locked p1) is true"),
    ([("lock", "p3")], 1, "none of the alternatives of (or (not (free p3)) (locked p3)) holds"),
    ([("guarded", "p3")], 1, "(free p3) holds, so (locked p3) must hold, but (locked p3) is "
                             "false"),
])
def test_invalid_plans_say_why(plan, step, fragment):
    result = validate_plan(DOMAIN, PROBLEM, _steps(*plan))
    assert not result.valid
    assert result.failed_step == step
    assert fragment in result.message, result.message
    assert result.message.startswith(f"step {step} ")


def test_goal_failure_explained():
    result = validate_plan(DOMAIN, PROBLEM, _steps(("push", "b1", "p1", "p3"), ("lock", "p3")))
    assert not result.valid and result.failed_step is None
    assert result.message == "goal not satisfied after the last step: (sorted) is false"


def test_equality_failure():
    problem = parse_problem("""(define (problem v2) (:domain v) (:objects b1 - box p1 - place)
      (:init (at b1 p1) (free p1)) (:goal (sorted)))""", DOMAIN)
    result = validate_plan(DOMAIN, problem, _steps(("push", "b1", "p1", "p1")))
    assert "p1 and p1 are the same object" in result.message


def test_read_plan_with_comments_and_case():
    steps = read_plan("; a plan\n(PUSH b1 P1 p3) ; first\n\n(lock p3)\n; cost = 2 (unit cost)\n",
                      "plan.txt")
    assert steps == [PlanStep("push", ("b1", "p1", "p3"), 2), PlanStep("lock", ("p3",), 4)]
    result = validate_plan(DOMAIN, PROBLEM, steps + [PlanStep("lock", ("p1",), 5)])
    assert "(line 5)" in result.message


@pytest.mark.parametrize("text, line, column, fragment", [
    ("(push b1 p1 p3)\npush", 2, 1, "expected '(action arg ...)'"),
    ("(push (b1) p1)", 1, 7, "action name and object names only"),
    ("()", 1, 1, "empty step"),
    ("(push b1\n", 1, 1, "never closed"),
])
def test_plan_format_errors(text, line, column, fragment):
    with pytest.raises(PlanFormatError) as info:
        read_plan(text, "plan.txt")
    assert (info.value.line, info.value.column) == (line, column)
    assert fragment in info.value.message


def test_cost_metric():
    domain, problem = load_case("briefcase-3-2")
    lengths = {k.args: v for k, v in problem.init_numeric if k.name == "length"}
    (start,) = [a.args[0] for a in problem.init if a.predicate == "case-at"]
    (road,) = [a.args for a in problem.init if a.predicate == "road" and a.args[0] == start]
    result = validate_plan(domain, problem, [("move", road)])
    assert result.failed_step is None  # the move is fine; the goal is not reached
    assert result.cost == lengths[road]
