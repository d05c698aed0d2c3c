"""A run is a function of its inputs and ``seed``: the same problem under different hash seeds
(PYTHONHASHSEED changes the iteration order of every set and dict of strings) must give the
same plan, the same refinement failures and the same planner calls.

Before the optimistic instantiation read the initial facts in sorted order, the order of a
frozenset named the optimistic objects, and ``incremental`` on the 7-block toy took 7, 100
(failure limit), 8, 62, 10 and 9 failures under hash seeds 0-5.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from coast_z3 import solve
from coast_z3.domains import toy
from coast_z3.refine.refinement import relevant_state

CHILD = r"""
import json, sys, tempfile, os
from coast_z3 import solve
from coast_z3.domains import toy
reference = os.path.join(tempfile.mkdtemp(), "toy_reference.py")
with open(reference, "w") as f:
    f.write(toy.REFERENCE_CONSTRAINTS)
runs = []
for blocks, method, planner, extra in [(7, "incremental", "z3", {}),
                                       (6, "incremental", "pysat", {}),
                                       (5, "viz-coast", "auto", {"constraints": reference}),
                                       (6, "incremental", "pysat", {"shared_outputs": True}),
                                       (5, "viz-coast", "auto", {"constraints": reference,
                                                                 "shared_outputs": True})]:
    s = solve(toy.problem(blocks, 0), method=method, planner=planner, seed=0, max_time=60,
              **extra)
    runs.append({"plan": [[a.name, repr(a.args)] for a in s.plan or []],
                 "status": s.stats["status"], "failures": s.stats["refinement_failures"],
                 "planner_calls": s.stats["planner_calls"],
                 "stream_calls": s.stats["stream_calls"]})
print(json.dumps(runs))
"""


def _run_child(hash_seed: str) -> list[dict]:
    env = dict(os.environ, PYTHONHASHSEED=hash_seed)
    done = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def test_the_same_seed_gives_the_same_result_under_every_hash_seed():
    results = {h: _run_child(h) for h in ("0", "1", "2", "3")}
    first = results["0"]
    assert all(run["status"] == "solved" for run in first)
    for hash_seed, runs in results.items():
        assert runs == first, f"PYTHONHASHSEED={hash_seed} differs from 0"


@pytest.mark.parametrize("seed", range(5))
def test_incremental_blocks_generalise_over_unrelated_blocks(seed):
    # conditioned on the whole state, a block held only there: every subset of the clutter
    # moved before the blocker was a new state, and 7 blocks took 7-11 failures (100 under an
    # unlucky object order); conditioned on what the failed instance reads, 1-2
    s = solve(toy.problem(7, seed), method="incremental", planner="z3", seed=seed, max_time=60)
    assert s.stats["status"] == "solved"
    assert s.stats["refinement_failures"] <= 3


def test_the_relevant_state_is_what_the_failed_instance_reads():
    from coast_z3.pddl.model import Atom
    from coast_z3.streams.optimistic import StreamResult
    from coast_z3.streams.parser import StreamDecl

    test = StreamDecl("test-cfree", ("?b", "?p", "?b2", "?p2"), (), (), ())
    failed = StreamResult(test, ("red", "#p1", "b1", "v1"), (), (), (), 0, 0)
    state = frozenset({Atom("holding", ("red",)), Atom("atpose", ("b1", "v1")),
                       Atom("atpose", ("b2", "v2")), Atom("in", ("b3", "goal"))})
    assert relevant_state(failed, state) == {Atom("holding", ("red",)),
                                             Atom("atpose", ("b1", "v1"))}
    motion = StreamDecl("plan-motion", ("?q1", "?q2"), (), ("?t",), (), fluents=("atpose",))
    failed = StreamResult(motion, ("q1", "q2"), ("#t1",), (), (), 0, 0)
    assert relevant_state(failed, state) == {Atom("atpose", ("b1", "v1")),
                                             Atom("atpose", ("b2", "v2"))}


@pytest.mark.parametrize("method", ["incremental", "viz-coast", "coast+z3"])
def test_the_phase_times_sum_to_the_total(method, tmp_path):
    from coast_z3.refine.phases import PHASES

    extra = {}
    if method == "viz-coast":
        reference = tmp_path / "reference.py"
        reference.write_text(toy.REFERENCE_CONSTRAINTS)
        extra["constraints"] = str(reference)
    s = solve(toy.problem(4, 0), method=method, seed=0, max_time=60, **extra).stats
    phases = sum(s[f"{name}_time_s"] for name in PHASES)
    assert all(s[f"{name}_time_s"] >= 0 for name in PHASES)
    # every second is booked: the phases and the rest add up to the total exactly, and the
    # rest (the loop's own few lines between phases) is within the 5 %, or 25 ms on
    # a machine so loaded that those lines are preempted (8 ms seen at load 9)
    assert abs(phases + s["other_time_s"] - s["total_time_s"]) < 1e-3
    assert abs(s["total_time_s"] - phases) <= max(0.05 * s["total_time_s"], 0.025)
    assert s["planning_time_s"] > 0 and s["grounding_time_s"] > 0 and s["load_time_s"] > 0
    if method == "viz-coast":
        assert s["constraints_time_s"] > 0


def test_a_phase_clock_rejects_an_unknown_phase():
    from coast_z3.refine.phases import PhaseClock

    clock = PhaseClock()
    with pytest.raises(ValueError, match="unknown phase 'search'"):
        clock.add("search", 1.0)


SHELF_CHILD = r"""
import hashlib, json
from coast_z3 import solve
from coast_z3.domains.registry import get_domain
s = solve(get_domain("shelf").problem(3), method="incremental", seed=0, max_time=120)
print(json.dumps({"status": s.stats["status"], "failures": s.stats["refinement_failures"],
                  "plan": hashlib.sha256(repr([(a.name, repr(a.args)) for a in s.plan or []])
                                         .encode()).hexdigest()}))
"""


def test_a_shelf_plan_is_the_same_under_every_hash_seed():
    # IK seeds, RRT-Connect and its shortcuts are counted, not timed: the trajectories too
    runs = []
    for hash_seed in ("0", "1"):
        env = dict(os.environ, PYTHONHASHSEED=hash_seed)
        done = subprocess.run([sys.executable, "-c", SHELF_CHILD], env=env, text=True,
                              capture_output=True, timeout=300)
        assert done.returncode == 0, done.stderr
        runs.append(json.loads(done.stdout.strip().splitlines()[-1]))
    assert runs[0]["status"] == "solved" and runs[0] == runs[1]
