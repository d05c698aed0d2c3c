"""Refining a written plan (the VLM-only baseline's grounding): parse, ground, sample."""

from __future__ import annotations

import pytest

from coast_z3.domains import toy
from coast_z3.errors import PlanFormatError
from coast_z3.refine.skeleton import SkeletonRefiner, parse_skeleton
from coast_z3.streams.problem import load


@pytest.fixture
def refiner():
    return SkeletonRefiner(load(toy.benchmark_problem(0)))


def test_parse_wildcards_comments_and_numbering(refiner):
    steps = parse_skeleton("; plan\n1. (PICK red v0)\n(place red ?p goal) ; put it\n",
                           refiner.loaded.domain)
    assert [(s.name, s.args, s.line) for s in steps] == [
        ("pick", ("red", "v0"), 2), ("place", ("red", None, "goal"), 3)]
    assert str(steps[1]) == "(place red ? goal)"


@pytest.mark.parametrize("text, message", [
    ("(teleport red)", "unknown action 'teleport'"),
    ("(pick red)", "takes 2 argument"),
    ("pick red v0", "expected '\\(action arg ...\\)'"),
    ("; nothing", "no actions")])
def test_parse_errors_name_the_line(refiner, text, message):
    with pytest.raises(PlanFormatError, match=message):
        parse_skeleton(text, refiner.loaded.domain)


def test_a_plan_that_refines(refiner):
    outcome = refiner.try_plan("(pick b1 v1)\n(place b1 ? table)\n(pick red v0)\n"
                               "(place red ? goal)")
    assert outcome.status == "solved"
    assert [a.name for a in outcome.plan] == ["pick", "place", "pick", "place"]
    red = outcome.plan[-1].args[1]
    b1 = outcome.plan[1].args[1]
    assert 12.5 <= red <= 13.5 and abs(red - b1) >= 1.4  # real, collision-free values


def test_each_way_of_failing_says_why(refiner):
    blocked = refiner.try_plan("(pick red v0)\n(place red ? goal)")
    assert blocked.status == "refinement-failure" and blocked.failure.stream == "test-cfree"
    stuck = refiner.try_plan("(pick b1 v1)\n(pick red v0)")
    assert stuck.status == "no-grounding" and "(handempty) is false" in stuck.reason
    assert "line 2" in stuck.reason
    short = refiner.try_plan("(pick red v0)")
    assert short.status == "no-grounding" and "without reaching the goal" in short.reason
    wrong = refiner.try_plan("(pick red v9)")
    assert wrong.status == "no-grounding" and "no such action" in wrong.reason
