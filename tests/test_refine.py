"""The incremental refinement loop on a toy continuous problem (no PyBullet)."""

from __future__ import annotations

import pytest

from coast_z3.refine import refine_incremental
from coast_z3.streams import from_fn, from_gen_fn
from coast_z3.streams.language import Or, PDDLProblem
from coast_z3.streams.problem import load

DOMAIN = """(define (domain toy) (:requirements :strips)
  (:predicates (Block ?b) (Region ?r) (Pose ?b ?p) (AtPose ?b ?p) (Holding ?b) (HandEmpty)
               (Contained ?b ?p ?r) (In ?b ?r) (Conf ?q) (Kin ?b ?p ?q))
  (:action pick :parameters (?b ?p ?q)
    :precondition (and (AtPose ?b ?p) (HandEmpty) (Kin ?b ?p ?q))
    :effect (and (Holding ?b) (not (AtPose ?b ?p)) (not (HandEmpty))))
  (:action place :parameters (?b ?p ?r ?q)
    :precondition (and (Holding ?b) (Contained ?b ?p ?r) (Kin ?b ?p ?q))
    :effect (and (AtPose ?b ?p) (HandEmpty) (In ?b ?r) (not (Holding ?b)))))"""
STREAMS = """(define (stream toy)
  (:stream sample-pose :inputs (?b ?r) :domain (and (Block ?b) (Region ?r))
    :outputs (?p) :certified (and (Pose ?b ?p) (Contained ?b ?p ?r)))
  (:stream inverse-kinematics :inputs (?b ?p) :domain (Pose ?b ?p)
    :outputs (?q) :certified (and (Conf ?q) (Kin ?b ?p ?q))))"""

WIDTH = 1.0  # the block's width: it fits a region only if the region is at least this wide


def sample_pose(block, region):
    low, high = region
    while True:  # a sampler: yields a pose when the block fits, nothing otherwise
        yield ((low + high) / 2,) if high - low >= WIDTH else None


def problem(regions, goal_regions):
    stream_map = {"sample-pose": from_gen_fn(sample_pose),
                  "inverse-kinematics": from_fn(lambda b, p: (p + 0.1,))}
    init = [("Block", "a"), ("Pose", "a", 0.0), ("AtPose", "a", 0.0), ("HandEmpty",)]
    init += [("Region", r) for r in regions]
    goal = Or(*(("In", "a", r) for r in goal_regions))
    return PDDLProblem(DOMAIN, {"a": "a"}, STREAMS, stream_map, init, goal)


@pytest.mark.parametrize("planner", ["z3", "pysat"])
def test_a_failed_region_is_blocked_and_the_other_one_used(planner):
    narrow, wide = (2.0, 2.5), (5.0, 7.0)
    failures = 0
    for regions in ([narrow, wide], [wide, narrow]):  # the first plan picks one of the two
        loaded = load(problem(regions, regions))
        result = refine_incremental(loaded, planner, attempts=5)
        assert result.status == "solved", result.reason
        pick, place = result.plan
        assert pick.name == "pick" and pick.args[0] == "a" and pick.args[1] == 0.0
        assert place.name == "place" and place.args[2] == wide and place.args[1] == 6.0
        assert place.args[3] == pytest.approx(6.1)
        for failure in result.failures:  # stream, real inputs, action, symbolic state
            assert failure.stream == "sample-pose" and failure.inputs == ("a", narrow)
            assert failure.action[0] == "place" and failure.step == 1
            assert any(atom.predicate == "holding" for atom in failure.state)
        assert result.stats["refinement_failures"] == len(result.failures)
        assert result.stats["planner_calls"] == len(result.failures) + 1
        assert result.stats["constraints_learned"] == len(result.failures)
        failures += len(result.failures)
    assert failures >= 1  # in one of the two orders the narrow region was tried first


def test_refinement_failures_until_nothing_is_left():
    narrow = (2.0, 2.5)
    loaded = load(problem([narrow], [narrow]))
    result = refine_incremental(loaded, "pysat", attempts=3, max_horizon=6)
    assert result.status == "unsolvable" and result.plan is None
    assert len(result.failures) >= 1 and result.failures[0].stream == "sample-pose"


def test_failure_limit():
    narrow = (2.0, 2.5)
    loaded = load(problem([narrow], [narrow]))
    result = refine_incremental(loaded, "pysat", attempts=3, max_failures=1)
    assert result.status == "failure-limit" and len(result.failures) == 1
