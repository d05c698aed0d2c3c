"""``exhaustive``: PDDLStream's incremental algorithm (streams on real values, then a plan on
real facts), on a roadmap that plan-first methods cannot guess."""

from __future__ import annotations

import numpy as np
import pytest

import coast_z3
from coast_z3.errors import OptionError
from coast_z3.streams.generator import from_gen_fn, from_test
from coast_z3.streams.language import PDDLProblem

DOMAIN = """(define (domain roadmap) (:requirements :strips :derived-predicates)
  (:predicates (Conf ?q) (AtConf ?q) (Region ?r) (Contained ?q ?r) (Motion ?q1 ?q2) (In ?r))
  (:derived (In ?r) (exists (?q) (and (AtConf ?q) (Contained ?q ?r))))
  (:action move :parameters (?q1 ?q2)
    :precondition (and (AtConf ?q1) (Motion ?q1 ?q2))
    :effect (and (AtConf ?q2) (not (AtConf ?q1)))))"""

STREAMS = """(define (stream roadmap)
  (:stream sample-region :inputs (?r) :domain (Region ?r) :outputs (?q)
    :certified (and (Conf ?q) (Contained ?q ?r)))
  (:stream connect :inputs (?q1 ?q2) :domain (and (Conf ?q1) (Conf ?q2))
    :certified (Motion ?q1 ?q2)))"""

REGIONS = {"env": (0.0, 1.0), "goal": (0.9, 1.0)}


def roadmap(seed: int = 0, reach: float = 0.2, streams: str = STREAMS) -> PDDLProblem:
    """A point on [0, 1] from 0 into [0.9, 1]; ``connect`` links samples at most ``reach``
    apart, so a path needs a chain of five or more samples that only the test links."""
    rng = np.random.default_rng(seed)

    def sample(region):
        low, high = REGIONS[region]
        while True:
            yield (round(float(rng.uniform(low, high)), 4),)

    init = [("Conf", 0.0), ("AtConf", 0.0), ("Region", "env"), ("Region", "goal")]
    return PDDLProblem(DOMAIN, {"env": "env", "goal": "goal"}, streams,
                       {"sample-region": from_gen_fn(sample),
                        "connect": from_test(lambda a, b: abs(a - b) <= reach)},
                       init, ("In", "goal"))


def test_exhaustive_grows_the_roadmap_until_a_path_exists():
    solution = coast_z3.solve(roadmap(0), method="exhaustive", max_time=60)
    assert solution.plan is not None, solution.stats["reason"]
    assert solution.stats["refinement_failures"] == 0
    steps = [args for _, args in solution.plan]
    assert steps[0][0] == 0.0 and steps[-1][1] >= 0.9
    assert all(abs(a - b) <= 0.2 for a, b in steps)  # every move is a tested edge
    assert all(b == c for (_, b), (c, _) in zip(steps, steps[1:]))  # a connected path


def test_plan_first_cannot_guess_the_chain():
    """Why the method exists: the same problem is a refinement failure after another for a
    plan-first method (each optimistic chain needs all its samples near each other)."""
    # the failure limit must end it, not the clock: 30 s gave only 16 failures in a CI
    # run on a loaded machine
    solution = coast_z3.solve(roadmap(0), method="incremental", max_time=600,
                              max_refinement_failures=12)
    assert solution.plan is None and solution.stats["refinement_failures"] >= 12
    assert solution.stats["status"] != "timeout", solution.stats["reason"]


def test_pddlstreams_incremental_algorithm_is_exhaustive():
    from coast_z3.compat.pddlstream.algorithms.incremental import solve_incremental

    solution = solve_incremental(roadmap(1), max_time=60)
    assert solution.plan is not None
    assert solution.stats["method"] == "exhaustive"


def test_a_fluent_stream_is_refused():
    fluent = STREAMS.replace(":certified (Motion ?q1 ?q2)",
                             ":fluents (AtConf) :certified (Motion ?q1 ?q2)")
    with pytest.raises(OptionError, match="fluent"):
        coast_z3.solve(roadmap(0, streams=fluent), method="exhaustive", max_time=10)


def test_an_unreachable_goal_is_unsolvable_once_every_instance_is_done():
    """A finite roadmap (a test-only stream over fixed confs): when every instance has given
    all it can and no plan exists, the run ends as unsolvable instead of waiting for the
    time limit."""
    streams = """(define (stream fixed)
      (:stream connect :inputs (?q1 ?q2) :domain (and (Conf ?q1) (Conf ?q2))
        :certified (Motion ?q1 ?q2)))"""
    init = [("Conf", 0.0), ("AtConf", 0.0), ("Conf", 0.5), ("Conf", 0.95),
            ("Contained", 0.95, "goal"), ("Region", "goal")]
    problem = PDDLProblem(DOMAIN, {"goal": "goal"}, streams,
                          {"connect": from_test(lambda a, b: abs(a - b) <= 0.2)},
                          init, ("In", "goal"))
    solution = coast_z3.solve(problem, method="exhaustive", max_time=60)
    assert solution.plan is None and solution.stats["status"] == "unsolvable"



def test_the_instances_found_round_by_round_are_those_of_a_join_over_everything():
    """The semi-naive growth (each round joins only through the new facts) finds the same
    stream instances as joining every domain over all facts, for facts arriving in batches."""
    from collections import defaultdict

    from coast_z3.pddl.model import Atom
    from coast_z3.refine.exhaustive import _Instances, _key
    from coast_z3.streams.optimistic import join_domain
    from coast_z3.streams.parser import parse_stream_pddl

    streams = parse_stream_pddl("""(define (stream s)
  (:stream pair :inputs (?m ?a ?b) :domain (and (Conf ?m ?a) (Conf ?m ?b)) :outputs (?t)
    :certified (Motion ?m ?a ?t ?b))
  (:stream next :inputs (?m) :domain (Mode ?m) :outputs (?n) :certified (Mode ?n)))""").streams
    rng = np.random.default_rng(3)
    index: dict[str, list[tuple[str, ...]]] = defaultdict(list)
    instances = _Instances(streams)
    instances.grow(index, None)
    known: set[Atom] = set()
    for _ in range(6):
        batch = []
        for _ in range(5):
            m = f"m{rng.integers(3)}"
            fact = (Atom("conf", (m, f"q{rng.integers(8)}")) if rng.random() < 0.8
                    else Atom("mode", (m,)))
            if fact not in known:
                known.add(fact)
                batch.append(fact)
                index[fact.predicate].append(fact.args)
        instances.grow(index, batch)
        expected = {_key(s, {v: b[v] for v in s.inputs}) for s in streams
                    for b in join_domain(s.domain, index)}
        found = [_key(s, i) for s, i in instances.known]
        assert len(found) == len(set(found)) and set(found) == expected
    assert len(expected) > 20  # the batches made pairs and successors


def test_growing_the_instances_stops_at_the_deadline():
    """A round's join can take seconds (rmmp's 26th: 7k new facts, 12 s past the script's
    limit); it checks the deadline and says it was cut short."""
    from collections import defaultdict

    from coast_z3.pddl.model import Atom
    from coast_z3.refine.exhaustive import _Instances
    from coast_z3.streams.parser import parse_stream_pddl

    streams = parse_stream_pddl("""(define (stream s)
  (:stream pair :inputs (?a ?b) :domain (and (Conf ?a) (Conf ?b)) :outputs (?t)
    :certified (Motion ?a ?t ?b)))""").streams
    index: dict[str, list[tuple[str, ...]]] = defaultdict(list)
    facts = [Atom("conf", (f"q{i}",)) for i in range(100)]
    for fact in facts:
        index["conf"].append(fact.args)
    instances = _Instances(streams)
    assert not instances.grow(index, facts, out_of_time=lambda: True)
    assert instances.grow(index, facts) and len(instances.known) == 100 * 100
