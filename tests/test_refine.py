"""The incremental refinement loop on a toy continuous problem (no PyBullet)."""

from __future__ import annotations

import pytest
from conftest import TOY_DOMAIN, TOY_STREAMS

from coast_z3.domains import toy
from coast_z3.refine import refine_incremental
from coast_z3.refine.result import RefinementStatus
from coast_z3.streams import from_fn, from_gen_fn, from_test
from coast_z3.streams.language import Or, PDDLProblem
from coast_z3.streams.problem import load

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
    return PDDLProblem(TOY_DOMAIN, {"a": "a"}, TOY_STREAMS, stream_map, init, goal)


@pytest.mark.parametrize("planner", ["z3", "pysat"])
def test_a_failed_region_is_blocked_and_the_other_one_used(planner):
    narrow, wide = (2.0, 2.5), (5.0, 7.0)
    failures = 0
    for regions in ([narrow, wide], [wide, narrow]):  # the first plan picks one of the two
        loaded = load(problem(regions, regions))
        result = refine_incremental(loaded, planner, attempts=5)
        assert result.status is RefinementStatus.SOLVED, result.reason
        pick, place = result.plan
        assert pick.name == "pick" and pick.args[0] == "a" and pick.args[1] == 0.0
        assert place.name == "place" and place.args[2] == wide and place.args[1] == 6.0
        assert place.args[3] == pytest.approx(6.1)
        for failure in result.failures:  # stream, real inputs, action, symbolic state
            assert failure.stream == "sample-pose" and failure.inputs == ("a", narrow)
            assert failure.action[0] == "place" and failure.step == 1
            assert any(atom.predicate == "holding" for atom in failure.state)
        assert result.stats.refinement_failures == len(result.failures)
        assert result.stats.planner_calls == len(result.failures) + 1
        assert result.stats.constraints_learned == len(result.failures)
        failures += len(result.failures)
    assert failures >= 1  # in one of the two orders the narrow region was tried first


def test_refinement_failures_until_nothing_is_left():
    narrow = (2.0, 2.5)
    loaded = load(problem([narrow], [narrow]))
    result = refine_incremental(loaded, "pysat", attempts=3, max_horizon=6)
    # the learned blocks leave no plan, so the loop restarts from the first constraints and
    # samples on (probabilistic completeness) until the failure limit: no sample ever fits
    assert result.status is RefinementStatus.FAILURE_LIMIT and result.plan is None
    assert result.stats.strategy.restarts >= 1
    assert len(result.failures) >= 1 and result.failures[0].stream == "sample-pose"


def test_failure_limit():
    narrow = (2.0, 2.5)
    loaded = load(problem([narrow], [narrow]))
    result = refine_incremental(loaded, "pysat", attempts=3, max_failures=1)
    assert result.status is RefinementStatus.FAILURE_LIMIT and len(result.failures) == 1


# ------------------------------------------------------------------ the PDDLStream surface


def test_solve_unpacks_like_pddlstream_and_reports_stats():
    import coast_z3

    narrow, wide = (2.0, 2.5), (5.0, 7.0)
    solution = coast_z3.solve(problem([narrow, wide], [narrow, wide]), planner="pysat",
                              max_time=30, unit_costs=True, max_planner_time=10)
    plan, cost, certificate = solution
    assert [a.name for a in plan] == ["pick", "place"] and cost == 2.0
    assert solution.plan is plan and solution.stats["status"] == "solved"
    assert solution.stats["method"] == "incremental" and solution.stats["planner"] == "pysat"
    assert ("contained", "a", 6.0, wide) in certificate.preimage_facts
    assert solution.stats["ignored_options"] == ["max_planner_time", "unit_costs"]
    for key in ("refinement_failures", "planning_time_s", "sampling_time_s", "total_time_s",
                "planner_calls", "constraints_learned"):
        assert key in solution.stats
    failed = coast_z3.solve(problem([narrow], [narrow]), planner="pysat", max_time=30,
                            max_failures=2)
    assert failed.plan is None and failed.cost == coast_z3.INF
    assert failed.stats["status"] in ("failure-limit", "unsolvable")


def _one_constraint(p):
    from coast_z3.constraints.builder import ConstraintBuilder
    from coast_z3.streams.problem import load

    c = ConstraintBuilder(load(p).domain)
    c.never(c.fact("holding", "?b"))
    return c.build()


def test_solve_options_are_checked():
    import coast_z3

    p = problem([(5.0, 7.0)], [(5.0, 7.0)])
    with pytest.raises(ValueError, match="unknown method 'ida'.*coast\\+fd"):
        coast_z3.solve(p, method="ida")
    with pytest.raises(ValueError, match="takes no constraints file"):
        coast_z3.solve(p, method="coast", constraints=_one_constraint(p))
    with pytest.raises(TypeError, match="unexpected keyword.*colour"):
        coast_z3.solve(p, colour="red")
    solution = coast_z3.solve(p, planner="ff-astar", max_time=30)  # PDDLStream's FD names
    assert solution.stats["planner_requested"] == "auto" and \
        solution.stats["planner_mapped_from"] == "ff-astar"
    assert solution.plan is not None


def test_pddlstream_module_paths_and_alias():
    import sys

    import coast_z3.compat.pddlstream as compat
    from coast_z3.compat.pddlstream.language.generator import from_gen_fn as via_path

    assert via_path is from_gen_fn
    saved = {k: v for k, v in sys.modules.items() if k.split(".")[0] == "pddlstream"}
    try:
        for k in saved:
            del sys.modules[k]
        compat.alias()
        from pddlstream.algorithms.focused import solve_focused
        from pddlstream.algorithms.meta import solve
        from pddlstream.language.constants import And, PDDLProblem, print_solution
        from pddlstream.language.stream import StreamInfo
        from pddlstream.utils import read

        assert callable(solve) and callable(solve_focused) and callable(print_solution)
        assert And(("a",), ("b",)) == ("and", ("a",), ("b",)) and PDDLProblem._fields[0] == \
            "domain_pddl"
        assert StreamInfo(p_success=0.5).p_success == 0.5 and callable(read)
    finally:
        for k in [k for k in sys.modules if k.split(".")[0] == "pddlstream"]:
            del sys.modules[k]
        sys.modules.update(saved)


def test_a_raising_stream_is_reported_and_counts_as_a_failed_sample():
    from coast_z3.errors import StreamFunctionError

    def broken(block, region):
        raise ValueError("no collision model for this block")
        yield  # pragma: no cover

    p = problem([(5.0, 7.0)], [(5.0, 7.0)])
    p = PDDLProblem(p.domain_pddl, p.constant_map, p.stream_pddl,
                    {**p.stream_map, "sample-pose": from_gen_fn(broken)}, p.init, p.goal)
    result = refine_incremental(load(p), "pysat", max_horizon=4)
    assert result.status is RefinementStatus.UNSOLVABLE and result.failures
    error = result.stats.sampling.errors[0]
    assert error["stream"] == "sample-pose" and "no collision model" in error["error"]
    assert "(5.0, 7.0)" in error["inputs"]
    with pytest.raises(StreamFunctionError, match="stream 'sample-pose' raised ValueError"):
        refine_incremental(load(p), "pysat", fail_fast=True)


def test_a_stream_that_never_yields_is_bounded_by_the_time_budget():
    import time

    def silent(block, region):
        while True:
            time.sleep(0.01)
            yield None

    p = problem([(5.0, 7.0)], [(5.0, 7.0)])
    p = PDDLProblem(p.domain_pddl, p.constant_map, p.stream_pddl,
                    {**p.stream_map, "sample-pose": from_gen_fn(silent)}, p.init, p.goal)
    start = time.monotonic()
    result = refine_incremental(load(p), "pysat", max_time=0.5, attempts=10**6)
    assert result.status is RefinementStatus.TIMEOUT and time.monotonic() - start < 3


# ------------------------------------------------------------------ negated test streams

def _cfree_problem():
    goal_region, parking = (5.0, 7.0), (10.0, 12.0)
    stream_map = {
        "sample-pose": from_gen_fn(lambda b, r: iter([((r[0] + r[1]) / 2,)])),
        "test-cfree": from_test(lambda b, p, b2, p2: abs(p - p2) >= 1.0),
    }
    init = [("Block", "a"), ("Block", "b"), ("Pose", "a", 0.0), ("AtPose", "a", 0.0),
            ("Pose", "b", 6.0), ("AtPose", "b", 6.0), ("HandEmpty",), ("Region", goal_region),
            ("Region", parking)]
    return PDDLProblem(toy.DOMAIN, {"a": "a", "b": "b"}, toy.STREAMS, stream_map, init,
                       ("In", "a", goal_region))



def test_negated_test_stream_through_a_derived_predicate():
    """continuous_tamp's pattern: placing relies on (not (UnsafePose ..)), whose axiom negates
    the cfree test. Optimistically every test passes; on real values the centre of the goal
    region is occupied by b, so the first placement fails the test and b must move first."""
    result = refine_incremental(load(_cfree_problem()), "pysat", max_failures=20)
    assert result.status is RefinementStatus.SOLVED, result.reason
    names = [(a.name, a.args[0]) for a in result.plan]
    assert names.index(("pick", "b")) < names.index(("place", "a"))  # b moved out first
    b_final = [a.args[1] for a in result.plan if a.name == "place" and a.args[0] == "b"][-1]
    a_final = [a.args[1] for a in result.plan if a.name == "place" and a.args[0] == "a"][-1]
    assert a_final == 6.0 and abs(a_final - b_final) >= 1.0
    assert result.failures and result.failures[0].stream == "test-cfree"


FLUENT_DOMAIN = """(define (domain toy-fluent) (:requirements :strips)
  (:predicates (Block ?b) (Region ?r) (Pose ?b ?p) (AtPose ?b ?p) (Holding ?b) (HandEmpty)
               (Contained ?b ?p ?r) (In ?b ?r) (Placement ?b ?p ?t))
  (:action pick :parameters (?b ?p)
    :precondition (and (AtPose ?b ?p) (HandEmpty))
    :effect (and (Holding ?b) (not (AtPose ?b ?p)) (not (HandEmpty))))
  (:action place :parameters (?b ?p ?r ?t)
    :precondition (and (Holding ?b) (Contained ?b ?p ?r) (Placement ?b ?p ?t))
    :effect (and (AtPose ?b ?p) (HandEmpty) (In ?b ?r) (not (Holding ?b)))))"""
FLUENT_STREAMS = """(define (stream toy-fluent)
  (:stream sample-pose :inputs (?b ?r) :domain (and (Block ?b) (Region ?r))
    :outputs (?p) :certified (and (Pose ?b ?p) (Contained ?b ?p ?r)))
  (:stream plan-placement :inputs (?b ?p) :domain (Pose ?b ?p) :fluents (AtPose)
    :outputs (?t) :certified (Placement ?b ?p ?t)))"""


def test_fluent_stream_sees_the_state_where_its_action_runs():
    seen = []

    def plan_placement(block, pose, fluents=()):
        seen.append(sorted(fluents))
        others = [p for (_, b, p) in fluents if b != block]
        if all(abs(pose - p) >= 1.0 for p in others):
            yield (("trajectory", block, pose),)

    stream_map = {"sample-pose": from_gen_fn(lambda b, r: iter([((r[0] + r[1]) / 2,)])),
                  "plan-placement": from_gen_fn(plan_placement)}
    init = [("Block", "a"), ("Block", "b"), ("Pose", "a", 0.0), ("AtPose", "a", 0.0),
            ("Pose", "b", 6.0), ("AtPose", "b", 6.0), ("HandEmpty",), ("Region", (5.0, 7.0)),
            ("Region", (10.0, 12.0))]
    p = PDDLProblem(FLUENT_DOMAIN, {"a": "a", "b": "b"}, FLUENT_STREAMS, stream_map, init,
                    ("In", "a", (5.0, 7.0)))
    result = refine_incremental(load(p), "pysat", max_failures=20, attempts=2)
    assert result.status is RefinementStatus.SOLVED, result.reason
    place_a = [a for a in result.plan if a.name == "place" and a.args[0] == "a"][-1]
    assert place_a.args[3] == ("trajectory", "a", 6.0)
    # the stream saw the state: AtPose facts over real values, b no longer at 6.0 in the end
    assert all(f[0] == "atpose" for state in seen for f in state)
    assert any(("atpose", "b", 6.0) in state for state in seen)
    assert result.failures and result.failures[0].stream == "plan-placement"


def test_viz_coast_revision_hook_gets_the_cached_failures():
    from coast_z3.constraints import ConstraintBuilder
    from coast_z3.refine import VizCoastMethod, refine

    loaded = load(_cfree_problem())
    calls = []

    def revise(failures, constraints):
        calls.append(([f.stream for f in failures], constraints.ids()))
        if "b-first" in constraints.ids():
            return constraints
        c = ConstraintBuilder(loaded.domain)
        # what a VLM would write: do not place a while b still sits in the goal region
        start = loaded.session.intern(6.0)
        c.forbid(c.action("place", "a"), when=c.fact("atpose", "b", start),
                 reason="b must be out of the way", id="b-first")
        return constraints.with_constraints(*c.build().constraints)

    method = VizCoastMethod(feedback_size=1, revise=revise)
    result = refine(loaded, method, "pysat", max_failures=20)
    assert result.status is RefinementStatus.SOLVED, result.reason
    assert calls and calls[0][0] == ["test-cfree"] and calls[0][1] == ["tmp-block-1"]
    assert result.stats.method == "viz-coast" and result.stats.feedback.revisions >= 1
    names = [(a.name, a.args[0]) for a in result.plan]
    assert names.index(("pick", "b")) < names.index(("place", "a"))


def test_viz_coast_without_a_hook_falls_back_to_permanent_blocks():
    import coast_z3

    solution = coast_z3.solve(_cfree_problem(), method="viz-coast", planner="pysat",
                              feedback_size=1, max_time=30)
    assert solution.plan is not None and solution.stats["method"] == "viz-coast"
    assert solution.stats["revisions"] == 1


def test_stream_plan_priority_respects_dependencies_and_puts_fluent_streams_last():
    from coast_z3.domains import toy
    from coast_z3.pddl.ground import ground
    from coast_z3.planners import create_planner
    from coast_z3.refine.replay import plan_states
    from coast_z3.streams.optimistic import stream_plan
    from coast_z3.streams.problem import optimistic_problem

    loaded = load(toy.benchmark_problem(5))
    problem, facts = optimistic_problem(loaded)
    task = ground(loaded.domain, problem)
    planned = create_planner("pysat").solve(task, None)
    plan = [(a.name, a.args) for a in planned.plan]
    states = plan_states(task, planned.plan)
    plain = stream_plan(loaded.domain, plan, facts, states)
    tests_first = stream_plan(loaded.domain, plan, facts, states,
                              priority=lambda r: 0 if r.stream.name == "test-cfree" else 1)
    assert sorted(r.key for r in plain) == sorted(r.key for r in tests_first)
    assert tests_first[0].stream.name != "test-cfree" or not any(
        x.startswith("#") for x in tests_first[0].inputs)
    for ordered in (plain, tests_first):  # producers always come before their consumers
        seen: set[str] = set()
        for result in ordered:
            assert all(not x.startswith("#") or x in seen for x in result.inputs)
            seen.update(result.outputs)
    position = {r.key: i for i, r in enumerate(tests_first)}
    first_test = min(position[r.key] for r in tests_first if r.stream.name == "test-cfree")
    assert first_test <= min(position[r.key] for r in plain if r.stream.name == "test-cfree")


def test_a_refinement_failure_records_the_partial_bindings():
    from coast_z3.domains import toy

    result = refine_incremental(load(toy.benchmark_problem(0)), "pysat")
    failure = result.failures[0]
    assert failure.stream == "test-cfree"
    bound = dict(failure.bindings)
    assert bound and all(name.startswith("#") for name in bound)
    assert failure.inputs[1] in bound.values()  # the sampled pose that collided


def test_rules_certify_facts_from_their_premises():
    """PDDLStream's :rule: (Placeable ?b ?p) follows from (Pose ?b ?p); the place action needs
    it. Without rules no plan exists; with them the stream plan samples the premises."""
    from coast_z3.domains import toy

    domain = toy.DOMAIN.replace("(CFree ?b ?p ?b2 ?p2) (UnsafePose ?b ?p))",
                                "(CFree ?b ?p ?b2 ?p2) (UnsafePose ?b ?p) (Placeable ?b ?p))")
    domain = domain.replace("(Contained ?b ?p ?r) (not (UnsafePose ?b ?p)))",
                            "(Contained ?b ?p ?r) (Placeable ?b ?p) (not (UnsafePose ?b ?p)))")
    assert domain != toy.DOMAIN
    streams = toy.STREAMS[:-1] + """
  (:rule :inputs (?b ?p) :domain (Pose ?b ?p) :certified (Placeable ?b ?p)))"""
    base = toy.benchmark_problem(0)
    problem = PDDLProblem(domain, base.constant_map, streams, base.stream_map, base.init,
                          base.goal)
    result = refine_incremental(load(problem), "pysat")
    assert result.status is RefinementStatus.SOLVED, result.reason
    assert any(f[0] == "placeable" for f in result.stats.preimage)
    without = PDDLProblem(domain, base.constant_map, toy.STREAMS, base.stream_map, base.init,
                          base.goal)
    assert refine_incremental(load(without), "pysat").status is RefinementStatus.UNSOLVABLE


def test_stream_functions_give_the_refined_plan_its_cost():
    from coast_z3.domains import toy

    domain = toy.DOMAIN.replace(":derived-predicates :equality)",
                                ":derived-predicates :equality :action-costs)")
    domain = domain.replace("(UnsafePose ?b ?p))\n", "(UnsafePose ?b ?p))\n"
                            "  (:functions (Travel ?b ?p) (total-cost))\n", 1)
    domain = domain.replace("(In ?b ?r) (not (Holding ?b)))))",
                            "(In ?b ?r) (not (Holding ?b)) (increase (total-cost) "
                            "(Travel ?b ?p)))))")
    assert domain.count("Travel") == 2
    streams = toy.STREAMS[:-1] + "\n  (:function (Travel ?b ?p) (Pose ?b ?p)))"
    base = toy.benchmark_problem(0)
    stream_map = dict(base.stream_map, travel=lambda block, pose: abs(pose - 2.0))
    problem = PDDLProblem(domain, base.constant_map, streams, stream_map, base.init, base.goal)
    import coast_z3

    solution = coast_z3.solve(problem, planner="pysat")
    assert solution.plan is not None, solution.stats["reason"]
    expected = sum(abs(a.args[1] - 2.0) for a in solution.plan if a.name == "place")
    assert solution.cost == pytest.approx(expected) and solution.cost > 4


def test_external_predicates_are_evaluated_lazily_as_negated_tests():
    """PDDLStream's :predicate: (Collide ...) is assumed false while planning and evaluated
    on the real poses during refinement; a true value is a refinement failure."""
    from coast_z3.domains import toy

    domain = toy.DOMAIN.replace("(CFree ?b ?p ?b2 ?p2) (UnsafePose ?b ?p))",
                                "(Collide ?b ?p ?b2 ?p2) (UnsafePose ?b ?p))")
    domain = domain.replace("(not (CFree ?b ?p ?b2 ?p2))", "(Collide ?b ?p ?b2 ?p2)")
    assert "CFree" not in domain
    streams = toy.STREAMS.replace(
        "(:stream test-cfree :inputs (?b ?p ?b2 ?p2) :domain (and (Pose ?b ?p) (Pose ?b2 ?p2))\n"
        "    :certified (CFree ?b ?p ?b2 ?p2))",
        "(:predicate (Collide ?b ?p ?b2 ?p2) (and (Pose ?b ?p) (Pose ?b2 ?p2)))")
    assert ":predicate" in streams
    base = toy.benchmark_problem(0)
    calls = []
    widths = {"red": 1.0, "b1": 1.8}

    def collide(block, pose, other, other_pose):
        calls.append((block, other))
        return abs(pose - other_pose) < (widths[block] + widths[other]) / 2

    stream_map = {"sample-pose": base.stream_map["sample-pose"], "collide": collide}
    problem = PDDLProblem(domain, base.constant_map, streams, stream_map, base.init, base.goal)
    result = refine_incremental(load(problem), "pysat")
    assert result.status is RefinementStatus.SOLVED, result.reason
    assert result.failures and result.failures[0].stream == "not-collide"
    assert calls  # evaluated on real values, lazily
    placed = {a.args[0]: a.args[1] for a in result.plan if a.name == "place"}
    assert abs(placed["red"] - placed["b1"]) >= 1.4


def test_wild_outputs_bind_their_values_and_report_their_facts():
    from coast_z3.domains import toy
    from coast_z3.streams.generator import WildOutput

    base = toy.benchmark_problem(0)
    inner = base.stream_map["sample-pose"]

    def sample_pose(block, region):
        for batch in inner(block, region):
            yield [WildOutput(tuple(o), [("Sampled", block, o[0])]) for o in batch]

    stream_map = dict(base.stream_map, **{"sample-pose": sample_pose})
    problem = PDDLProblem(base.domain_pddl, base.constant_map, base.stream_pddl, stream_map,
                          base.init, base.goal)
    import coast_z3

    solution = coast_z3.solve(problem, planner="pysat")
    assert solution.plan is not None, solution.stats["reason"]
    wild = solution.stats["wild_facts"]
    assert wild and all(f[0] == "Sampled" for f in wild)
    placed = [a.args[1] for a in solution.plan if a.name == "place"]
    assert all(any(f[2] == p for f in wild) for p in placed)
    assert any(tuple(f) in set(solution.certificate.all_facts) for f in wild)


def test_a_block_learned_from_unlucky_samples_is_undone_by_a_restart():
    """The sampler yields nothing for its first draws (more than ``attempts``): the block it
    causes leaves no plan; without restarts that was the end ("unsolvable")."""
    from coast_z3.domains import toy

    base = toy.benchmark_problem(0)
    inner = base.stream_map["sample-pose"]
    draws = {"n": 0}

    def slow_start(block, region):
        for batch in inner(block, region):
            draws["n"] += 1
            yield [] if block == "red" and draws["n"] <= 25 else batch

    stream_map = dict(base.stream_map, **{"sample-pose": slow_start})
    p = PDDLProblem(base.domain_pddl, base.constant_map, base.stream_pddl, stream_map,
                    base.init, base.goal)
    result = refine_incremental(load(p), "pysat", attempts=10)
    assert result.status is RefinementStatus.SOLVED, result.reason
    assert result.stats.strategy.restarts >= 1


DOOR_DOMAIN = """(define (domain door)
  (:predicates (Route ?r) (Key ?k) (Open ?k) (Closed) (WalkedOpen) (WalkedClosed))
  (:action walk-closed :parameters (?r)
    :precondition (and (Route ?r) (Closed)) :effect (WalkedClosed))
  (:action walk-open :parameters (?r ?k)
    :precondition (and (Route ?r) (Open ?k)) :effect (WalkedOpen))
  (:action open-door :parameters (?k)
    :precondition (and (Key ?k) (Closed)) :effect (and (Open ?k) (not (Closed)))))"""
DOOR_STREAMS = """(define (stream door)
  (:stream find-key :outputs (?k) :certified (Key ?k) :fluents (Closed))
  (:stream find-route :outputs (?r) :certified (Route ?r) :fluents (Open)))"""


def test_a_fluent_result_relied_on_in_two_states_is_sampled_in_each():
    """One optimistic route serves a walk before and a walk after the door opens; the route
    stream reads the door's state. Sampled only where it is first used (before the fix),
    both walks got the route around the closed door; each walk must get its own state's,
    and the open door's key (sampled after the first route) must be bound when the second
    state is read."""
    seen = []

    def find_route(fluents=()):
        keys = [f[1] for f in fluents if f[0] == "open"]
        assert all(k == "brass" for k in keys), keys  # a key not yet sampled: None
        state = "open" if keys else "closed"
        seen.append(state)
        yield (f"route-{state}",)

    stream_map = {"find-route": from_gen_fn(find_route),
                  # fluent too, so the stream plan samples it after the first route
                  "find-key": from_gen_fn(lambda fluents=(): iter([("brass",)]))}
    p = PDDLProblem(DOOR_DOMAIN, {}, DOOR_STREAMS, stream_map, [("Closed",)],
                    ("and", ("WalkedOpen",), ("WalkedClosed",)))
    result = refine_incremental(load(p), "pysat", max_failures=5, attempts=2)
    assert result.status is RefinementStatus.SOLVED, result.reason
    routes = {a.name: a.args[0] for a in result.plan if a.name.startswith("walk")}
    assert routes == {"walk-closed": "route-closed", "walk-open": "route-open"}, result.plan
    assert sorted(set(seen)) == ["closed", "open"]


SPOT_DOMAIN = """(define (domain spot)
  (:predicates (Pose ?p) (PlacePlan ?p ?c) (PickPlan ?p ?c) (At ?p) (Holding) (Closed)
               (Open) (PlacedClosed) (PlacedOpen))
  (:action place-closed :parameters (?p ?c)
    :precondition (and (Pose ?p) (PlacePlan ?p ?c) (Holding) (Closed))
    :effect (and (At ?p) (PlacedClosed) (not (Holding))))
  (:action place-open :parameters (?p ?c)
    :precondition (and (Pose ?p) (PlacePlan ?p ?c) (Holding) (Open))
    :effect (and (At ?p) (PlacedOpen) (not (Holding))))
  (:action pick :parameters (?p ?c)
    :precondition (and (At ?p) (PickPlan ?p ?c))
    :effect (and (Holding) (not (At ?p))))
  (:action open-door :precondition (Closed) :effect (and (Open) (not (Closed)))))"""
SPOT_STREAMS = """(define (stream spot)
  (:stream sample-pose :outputs (?p) :certified (Pose ?p) :fluents (Open))
  (:stream plan-place :inputs (?p) :domain (Pose ?p) :outputs (?c)
    :certified (PlacePlan ?p ?c) :fluents (Open))
  (:stream plan-pick :inputs (?p) :domain (Pose ?p) :outputs (?c)
    :certified (PickPlan ?p ?c) :fluents (Open)))"""


def test_a_fluent_placement_carried_by_effects_is_sampled_again_where_it_is_reused():
    """One optimistic pose is placed at with the door closed and again with it open; the
    open door's leaf stands on the near spots, so the second place needs a far one. The
    pose is carried on (the place's effect, the motion streams' input): before the fix it
    was sampled once, with the door closed, and every place motion to it with the door open
    failed. A copy sampled in the open state replaces it from the second place on, the
    motions to it included, and the last pick takes the copy."""
    def sample_pose(fluents=()):
        spot = "far" if ("open",) in fluents else "near"
        for i in range(100):
            yield (f"{spot}-{i}",)

    def plan_place(pose, fluents=()):
        if ("open",) in fluents and pose.startswith("near"):
            return  # the door's leaf is in the way
        yield (f"place-to-{pose}",)

    stream_map = {"sample-pose": from_gen_fn(sample_pose),
                  "plan-place": from_gen_fn(plan_place),
                  "plan-pick": from_gen_fn(lambda pose, fluents=(): iter([(f"pick-{pose}",)]))}
    p = PDDLProblem(SPOT_DOMAIN, {}, SPOT_STREAMS, stream_map, [("Closed",), ("Holding",)],
                    ("and", ("PlacedClosed",), ("PlacedOpen",), ("Holding",)))
    result = refine_incremental(load(p), "pysat", max_failures=5, attempts=3)
    assert result.status is RefinementStatus.SOLVED, result.reason
    steps = [(a.name, *a.args) for a in result.plan if a.name != "open-door"]
    assert steps == [("place-closed", "near-0", "place-to-near-0"),
                     ("pick", "near-0", "pick-near-0"),
                     ("place-open", "far-0", "place-to-far-0"),
                     ("pick", "far-0", "pick-far-0")], result.plan
    assert result.stats.refinement_failures == 0


REACH_DOMAIN = """(define (domain reach)
  (:predicates (Pose ?p) (Conf ?q) (Kin ?p ?q) (Free ?q) (AtConf ?q) (Done))
  (:action move :parameters (?q) :precondition (Free ?q) :effect (AtConf ?q))
  (:action grab :parameters (?p ?q) :precondition (and (Kin ?p ?q) (AtConf ?q))
    :effect (Done)))"""
REACH_STREAMS = """(define (stream reach)
  (:stream sample-pose :outputs (?p) :certified (Pose ?p))
  (:stream ik :inputs (?p) :domain (Pose ?p) :outputs (?q)
    :certified (and (Kin ?p ?q) (Conf ?q)))
  (:stream free :inputs (?q) :domain (Conf ?q) :fluents (AtConf) :certified (Free ?q)))"""


def test_blocks_over_every_optimistic_object_get_fresh_samples_not_unsolvable():
    """The pose's first two samples give configurations no free motion reaches (a fluent
    test over the configuration only, as PDDLStream's idtmp has between two placements'
    configurations). The failure blocks the one optimistic configuration; no plan is left,
    and nothing behind the failed test can be redrawn directly (inverse kinematics is a
    function), so before the fix the loop ended "unsolvable". The pose behind it gets a
    fresh optimistic output, whose samples continue the generator."""
    def poses():
        for i in range(100):
            yield (float(i),)

    p = PDDLProblem(REACH_DOMAIN, {}, REACH_STREAMS,
                    {"sample-pose": from_gen_fn(poses), "ik": from_fn(lambda p: (p + 0.5,)),
                     "free": from_test(lambda q, fluents=(): q > 2.0)}, [], ("Done",))
    result = refine_incremental(load(p), "pysat", max_failures=20, attempts=2)
    assert result.status is RefinementStatus.SOLVED, result.reason
    assert [a.args for a in result.plan] == [(2.5,), (2.0, 2.5)]
    assert result.stats.strategy.fresh_copies == 1
