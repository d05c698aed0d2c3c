"""The refinement runner shared by the method loop and COAST's queue: the Method protocol's
defaults and hooks, the status enum and its words, the stats and their one JSON form, one
source of the defaults, typed errors for bad options."""

from __future__ import annotations

import inspect
import json

import pytest

from coast_z3.domains import toy
from coast_z3.errors import CoastZ3Error, OptionError
from coast_z3.refine import refine, refine_coast
from coast_z3.refine.defaults import DEFAULT_MAX_TIME_S
from coast_z3.refine.methods import Method, VizCoastMethod
from coast_z3.refine.result import RefinementStats, RefinementStatus, stats_json
from coast_z3.refine.solve import solve
from coast_z3.streams.problem import load


class Counting(Method):
    """A method of a user's own: only ``learn`` is written; the other hooks are defaults."""

    name = "counting"

    def __init__(self) -> None:
        self.learned = 0

    def learn(self, failure, block, constraints):
        self.learned += 1
        return constraints.with_constraints(block)


def test_a_method_with_only_learn_runs_on_the_protocol_defaults():
    result = refine(load(toy.benchmark_problem(3)), Counting(), "pysat", max_time=60)
    assert result.status is RefinementStatus.SOLVED, result.reason
    assert result.stats.method == "counting" and result.stats.feedback is None
    assert Counting.relax(Counting(), "no plan", [], None) is None  # the default hook
    assert result.stats.constraints_learned == len(result.failures) >= 1


def test_the_loop_calls_relax_on_a_method_that_has_it():
    """A no-plan answer goes to the method's own relax (before: reached through getattr, and
    only by name)."""
    from coast_z3.constraints.builder import ConstraintBuilder

    loaded = load(toy.benchmark_problem(0))
    c = ConstraintBuilder(loaded.domain)
    c.never(c.fact("holding", "red"), id="no-red")  # red must be picked: no plan
    impossible = c.build()

    class Relaxing(Counting):
        asked: list = []

        def relax(self, reason, conflicting, constraints):
            self.asked.append([x["id"] for x in conflicting])
            return constraints.without("no-red")

    method = Relaxing()
    result = refine(loaded, method, "pysat", max_time=60, constraints=impossible)
    assert result.status is RefinementStatus.SOLVED, result.reason
    assert method.asked == [["no-red"]]


def test_status_words_are_the_command_lines_and_stats_have_one_json_form():
    assert [s.json_status for s in RefinementStatus] == [
        "solved", "unsolvable", "timeout", "failure-limit", "interrupted", "error",
        "over-max-cost"]
    result = refine_coast(load(toy.benchmark_problem(1)), "z3", max_time=60,
                          encoding="flags")
    assert isinstance(result.stats, RefinementStats)
    data = stats_json(result.stats)
    json.dumps(data)  # plain JSON
    assert data["method"] == "coast" and data["coast_encoding"] == "flags"
    assert data["refinement_failures"] == len(result.failures)
    assert data["queue_pops"] == result.stats.strategy.queue_pops
    assert "restarts" not in data and "constraints_at_end" not in data
    solution = solve(toy.benchmark_problem(1), method="incremental", max_time=60)
    assert solution.stats["status"] == "solved"
    for key in ("planner_calls", "optimistic_results", "constraints_learned",
                "refinement_failures", "constraints_at_end", "sampling_time_s", "streams",
                "stream_calls", "samples_discarded", "total_time_s", "preimage", "cost"):
        assert key in solution.stats, key


def test_one_default_time_limit_for_every_entry_point():
    """refine() and refine_coast() had 60 s of their own while solve() and the CLI had 600."""
    from coast_z3.vlm.run import solve_with_vlm

    for entry in (refine, refine_coast, solve, solve_with_vlm):
        assert inspect.signature(entry).parameters["max_time"].default == DEFAULT_MAX_TIME_S


@pytest.mark.parametrize("call", [
    lambda: solve(toy.benchmark_problem(0), method="nope"),
    lambda: solve(toy.benchmark_problem(0), algorithm="nope"),
    lambda: solve(toy.benchmark_problem(0), stream_errors="ignore"),
    lambda: refine_coast(load(toy.benchmark_problem(0)), "z3", encoding="clock"),
    lambda: VizCoastMethod(feedback_size=0),
])
def test_bad_options_are_typed_errors(call):
    with pytest.raises(OptionError) as caught:
        call()
    assert isinstance(caught.value, CoastZ3Error) and isinstance(caught.value, ValueError)
