"""COAST's prefix blocks as a rewrite of the model: it parses, and it blocks exactly the failed
continuation of the failed prefix."""

from __future__ import annotations

import pytest

from coast_z3.domains import classical
from coast_z3.pddl import ground, parse_domain, parse_problem
from coast_z3.pddl.task import GroundTask
from coast_z3.pddl.writer import domain_to_pddl, problem_to_pddl
from coast_z3.refine.coast import ENCODINGS, coast_rewrite, timestep
from coast_z3.refine.result import RefinementStatus, stats_json


def _applicable_sequence(task: GroundTask, steps, encoding: str = "flags") -> bool:
    """Whether ``steps`` (the domain's own actions) apply in order; in the ``timesteps``
    rewrite step i is the action with the timesteps i, i + 1 appended."""
    index = {(a.name, a.args): a for a in task.actions}
    state = task.initial_state()
    for i, (name, args) in enumerate(steps):
        if encoding == "timesteps":
            args = args + (timestep(i), timestep(i + 1))
        action = index.get((name, args))
        if action is None or not task.applicable(action, state):
            return False
        state = task.apply(action, state)
    return True


def _setup():
    domain = parse_domain(classical.domain_text("blocksworld"))
    problem = parse_problem(classical.blocksworld(3, seed=0), domain)
    return domain, problem


def _two_steps(task: GroundTask):
    """The first applicable action, the state after it, and an action applicable there."""
    s0 = task.initial_state()
    first = next(a for a in task.actions if task.applicable(a, s0))
    s1 = task.apply(first, s0)
    second = next(a for a in task.actions if task.applicable(a, s1))
    return first, s1, second


@pytest.mark.parametrize("encoding", ENCODINGS)
def test_rewrite_parses_and_blocks_the_failed_continuation_only(encoding):
    domain, problem = _setup()
    task = ground(domain, problem)
    # any two-step prefix that is applicable, and a third step that continues it
    first = next(a for a in task.actions if task.applicable(a, task.initial_state()))
    s1 = task.apply(first, task.initial_state())
    second = next(a for a in task.actions if task.applicable(a, s1))
    s2 = task.apply(second, s1)
    third = next(a for a in task.actions if task.applicable(a, s2))
    plan = ((first.name, first.args), (second.name, second.args), (third.name, third.args))
    new_domain, new_problem = coast_rewrite(domain, problem, [(plan, 2)], encoding=encoding)
    # real PDDL: printed, read back, printed the same
    again = parse_domain(domain_to_pddl(new_domain))
    assert domain_to_pddl(again) == domain_to_pddl(new_domain)
    again_problem = parse_problem(problem_to_pddl(new_problem), again)
    rewritten = ground(again, again_problem)
    assert _applicable_sequence(task, plan)
    assert not _applicable_sequence(rewritten, plan, encoding)  # the failed continuation is blocked
    assert _applicable_sequence(rewritten, plan[:2], encoding)  # the prefix itself is still allowed
    # another continuation of the same prefix stays possible
    others = [a for a in task.actions if task.applicable(a, s2) and a is not third]
    for other in others:
        assert _applicable_sequence(rewritten, plan[:2] + ((other.name, other.args),),
                                    encoding)


@pytest.mark.parametrize("encoding", ENCODINGS)
def test_failure_at_the_first_step_goes_into_the_initial_state(encoding):
    domain, problem = _setup()
    task = ground(domain, problem)
    first = next(a for a in task.actions if task.applicable(a, task.initial_state()))
    plan = ((first.name, first.args),)
    new_domain, new_problem = coast_rewrite(domain, problem, [(plan, 0)], encoding=encoding)
    rewritten = ground(new_domain, new_problem)
    assert not _applicable_sequence(rewritten, plan, encoding)
    assert any(str(a).startswith("(coast-fail-") for a in new_problem.init)


@pytest.mark.parametrize("encoding", ENCODINGS)
def test_the_block_holds_only_right_after_the_prefix_at_the_start(encoding):
    """The prefix is the plan's beginning: the same actions later in a plan are not blocked
    (an earlier version set the flag wherever the prefix's last action occurred)."""
    domain, problem = _setup()
    task = ground(domain, problem)
    s0 = task.initial_state()
    first, s1, second = _two_steps(task)
    plan = ((first.name, first.args), (second.name, second.args))
    rewritten = ground(*coast_rewrite(domain, problem, [(plan, 1)], encoding=encoding))
    assert not _applicable_sequence(rewritten, plan, encoding)
    # undo the first action and do it again: now it is step 2, and the continuation is fine
    undo = next(a for a in task.actions if task.applicable(a, s1)
                and task.apply(a, s1) == s0)
    later = ((first.name, first.args), (undo.name, undo.args), (first.name, first.args),
             (second.name, second.args))
    assert _applicable_sequence(task, later)
    assert _applicable_sequence(rewritten, later, encoding)


@pytest.mark.parametrize("encoding", ENCODINGS)
def test_optimistic_arguments_are_wildcards(encoding):
    from coast_z3.domains import toy
    from coast_z3.streams.problem import load, optimistic_problem

    loaded = load(toy.benchmark_problem(0))
    problem, _ = optimistic_problem(loaded, copies={("sample-pose", ("red", "goal")): 3})
    task = ground(loaded.domain, problem)
    poses = sorted({a.args[1] for a in task.actions
                    if a.name == "place" and a.args[0] == "red" and a.args[2] == "goal"})
    assert len(poses) >= 2 and all(p.startswith("#") for p in poses)
    pick = next(a for a in task.actions if a.name == "pick" and a.args[0] == "red")
    plan = (("pick", pick.args), ("place", ("red", poses[0], "goal")))
    rewritten = ground(*coast_rewrite(loaded.domain, problem, [(plan, 1)],
                                             encoding=encoding))
    for pose in poses:  # every sample of the failed placement is blocked after the prefix
        assert not _applicable_sequence(rewritten, (("pick", pick.args),
                                                    ("place", ("red", pose, "goal"))),
                                        encoding)


def test_coast_solves_the_toy_with_both_planners_and_learns_blocks():
    import coast_z3
    from coast_z3.domains import toy

    for method in ("coast+z3", "coast+fd"):
        solution = coast_z3.solve(toy.benchmark_problem(2), method=method, max_time=60)
        stats = solution.stats
        assert solution.plan is not None, stats["reason"]
        assert stats["refinement_failures"] >= 1 and stats["constraints_learned"] >= 1
        assert stats["queue_pops"] >= stats["refinement_failures"] + 1
        # (the sampling budget is measured time, so the exact plan may vary between runs)
        steps = [(a.name, a.args[0]) for a in solution.plan]
        assert steps[-1] == ("place", "red") and ("place", "b1") in steps  # blocker moved
        assert stats["planner"] == method.split("+")[1]


def test_binding_queue_finds_bindings_and_reports_the_deepest_failure():
    from coast_z3.domains import toy
    from coast_z3.refine.refinement import refine_plan
    from coast_z3.refine.sampling import Samplers
    from coast_z3.refine.skeleton import ground_skeleton, parse_skeleton
    from coast_z3.streams.problem import load, optimistic_problem

    loaded = load(toy.benchmark_problem(0))
    problem, facts = optimistic_problem(loaded)
    task = ground(loaded.domain, problem)

    def plan_of(text):
        return ground_skeleton(task, parse_skeleton(text, loaded.domain)).actions

    samplers = Samplers(loaded, attempts=10)
    blocked = plan_of("(pick red v0)\n(place red ? goal)")
    attempt = refine_plan(loaded, task, facts, blocked, samplers, 10, budget_s=0.05,
                          choice={}, binding_queue=True)
    assert attempt.failure is not None and attempt.failure.stream == "test-cfree"
    assert samplers.per_stream["sample-pose"][0] > 1  # it kept sampling within the budget
    moved = plan_of("(pick b1 v1)\n(place b1 ? table)\n(pick red v0)\n(place red ? goal)")
    good = refine_plan(loaded, task, facts, moved, samplers, 10, budget_s=0.05, choice={},
                       binding_queue=True)
    assert good.failure is None and [a.name for a in good.plan] == ["pick", "place"] * 2


@pytest.mark.parametrize("encoding", ENCODINGS)
def test_optimistic_arguments_earlier_in_the_prefix_match_any_sample(encoding):
    """A wildcard in the prefix (not only in the failed step): the block holds after the
    prefix with any sample there (timesteps: an existential over the log fact)."""
    from coast_z3.domains import toy
    from coast_z3.streams.problem import load, optimistic_problem

    loaded = load(toy.benchmark_problem(0))
    problem, _ = optimistic_problem(loaded, copies={("sample-pose", ("b1", "table")): 3})
    task = ground(loaded.domain, problem)
    poses = sorted({a.args[1] for a in task.actions
                    if a.name == "place" and a.args[0] == "b1" and a.args[2] == "table"})
    assert len(poses) >= 2
    s0 = task.initial_state()
    pick_b1, pick_red = (next(a.args for a in task.actions if a.name == "pick"
                              and a.args[0] == b and task.applicable(a, s0))
                         for b in ("b1", "red"))
    plan = (("pick", pick_b1), ("place", ("b1", poses[0], "table")), ("pick", pick_red))
    rewritten = ground(*coast_rewrite(loaded.domain, problem, [(plan, 2)], encoding=encoding))
    for pose in poses:
        steps = (("pick", pick_b1), ("place", ("b1", pose, "table")), ("pick", pick_red))
        assert _applicable_sequence(task, steps)
        assert _applicable_sequence(rewritten, steps[:2], encoding)
        assert not _applicable_sequence(rewritten, steps, encoding)
    # the same last step after another prefix is allowed
    assert _applicable_sequence(rewritten, (("pick", pick_red),), encoding)


def test_timestep_rewrite_is_coasts_mechanism():
    """Timestep objects, log and fail predicates, the conditional effect on the action
    before the failed one; the plan length is bounded by the timesteps."""
    domain, problem = _setup()
    task = ground(domain, problem)
    s0 = task.initial_state()
    first, s1, second = _two_steps(task)
    plan = ((first.name, first.args), (second.name, second.args))
    new_domain, new_problem = coast_rewrite(domain, problem, [(plan, 1)], timesteps=3)
    assert [c.name for c in new_domain.constants][:4] == [timestep(i) for i in range(4)]
    names = {p.name for p in new_domain.predicates}
    assert {"coast-at", "coast-next", f"coast-log-{first.name}",
            f"coast-fail-{second.name}"} <= names
    text = domain_to_pddl(new_domain)
    assert f"(coast-fail-{second.name} {' '.join(second.args)} coast-t1 coast-t2)" in text
    # three timesteps: three actions at most
    rewritten = ground(new_domain, new_problem)
    undo = next(a for a in task.actions if task.applicable(a, s1) and task.apply(a, s1) == s0)
    loop = ((first.name, first.args), (undo.name, undo.args), (first.name, first.args))
    assert _applicable_sequence(rewritten, loop, "timesteps")
    assert not _applicable_sequence(rewritten, loop + ((undo.name, undo.args),), "timesteps")
    with pytest.raises(ValueError, match="cannot hold a block"):
        coast_rewrite(domain, problem, [(plan, 1)], timesteps=1)
    with pytest.raises(ValueError, match="unknown COAST encoding"):
        coast_rewrite(domain, problem, [(plan, 1)], encoding="time")


def test_timesteps_grow_when_the_plan_needs_more_and_never_reach_the_plan():
    import coast_z3
    from coast_z3.domains import toy
    from coast_z3.refine.coast_queue import refine_coast
    from coast_z3.streams.problem import load

    loaded = load(toy.benchmark_problem(2))
    result = refine_coast(loaded, "z3", max_time=60, timesteps=2)
    assert result.status is RefinementStatus.SOLVED, result.reason
    assert result.stats.strategy.timestep_growths >= 1  # 2 timesteps hold no 4-step plan
    assert result.stats.strategy.encoding == "timesteps"
    arity = {a.name: len(a.parameters) for a in loaded.domain.actions}
    assert all(len(step.args) == arity[step.name] for step in result.plan)
    with pytest.raises(ValueError, match="unknown COAST encoding"):
        refine_coast(loaded, "z3", encoding="clock")
    with pytest.raises(ValueError, match="timesteps= belongs to"):
        refine_coast(loaded, "z3", encoding="flags", timesteps=8)
    with pytest.raises(ValueError, match="belongs to method='coast'"):
        coast_z3.solve(toy.benchmark_problem(0), method="incremental", coast_encoding="flags")


def test_the_flags_encoding_solves_through_solve():
    import coast_z3
    from coast_z3.domains import toy

    solution = coast_z3.solve(toy.benchmark_problem(2), method="coast+z3", max_time=60,
                              coast_encoding="flags")
    assert solution.plan is not None, solution.stats["reason"]
    assert solution.stats["coast_encoding"] == "flags"
    assert "timestep_growths" not in solution.stats


def test_grounding_does_not_retest_what_cannot_have_changed():
    """A timestep rewrite needs one relaxation round per timestep; the grounder looks at a
    schema again only when a predicate it reads got new atoms (it re-tested every rejected
    binding in every round before: 16641 candidates for 304 actions here)."""
    from coast_z3.domains import toy
    from coast_z3.streams.problem import load, optimistic_problem

    loaded = load(toy.benchmark_problem(5))
    problem, _ = optimistic_problem(loaded)
    base = ground(loaded.domain, problem)
    task = ground(*coast_rewrite(loaded.domain, problem, [], timesteps=16))
    assert len(task.actions) == 16 * len(base.actions)
    assert task.stats.relaxation_rounds == 17
    assert task.stats.candidate_actions < 10 * len(task.actions)


def test_coast_with_fast_downward_grounds_only_the_optimistic_task(monkeypatch):
    """Fast Downward grounds for itself: the rewritten sets go to it lifted (grounding them
    in Python too, only to read the plan back, was 40 % of coast+fd's time)."""
    from coast_z3.domains import toy
    from coast_z3.refine import coast_queue, runner
    from coast_z3.streams.problem import load

    calls = []
    real_ground = runner.ground
    for module in (runner, coast_queue):  # the optimistic task, and any rewritten set
        monkeypatch.setattr(module, "ground", lambda *a, **k: calls.append(a) or real_ground(*a, **k))
    result = coast_queue.refine_coast(load(toy.benchmark_problem(2)), "fd", max_time=60)
    assert result.status is RefinementStatus.SOLVED, result.reason
    assert result.stats.planner_calls >= 2 and len(calls) == 1


def test_a_planner_error_ends_coast_at_once(monkeypatch):
    """An error is not "no plan that short": no timestep growth, no other set, status error
    (the loop grew the timesteps up to the cap on an error before)."""
    from coast_z3.domains import toy
    from coast_z3.planners.base import PlanResult, PlanStatus
    from coast_z3.refine import coast_queue, runner
    from coast_z3.streams.problem import load

    class Broken:
        calls = 0

        def solve(self, task, constraints=None, *, deadline=None, seed=0):
            Broken.calls += 1
            return PlanResult(PlanStatus.ERROR, reason="the solver crashed")

    monkeypatch.setattr(runner, "create_planner", lambda name, **options: Broken())
    result = coast_queue.refine_coast(load(toy.benchmark_problem(0)), "z3", max_time=30)
    assert result.status is RefinementStatus.ERROR and "the solver crashed" in result.reason
    assert Broken.calls == 1 and result.stats.strategy.timestep_growths == 0
    assert "timestep_growths" not in stats_json(result.stats)


def test_a_function_streams_output_serves_a_later_plan():
    """An instance with nothing more to give (inverse kinematics: one output) offers that
    output again when a later stream plan needs it. Before, COAST's binding queue asked it
    for its second output, found none and reported a refinement failure of inverse
    kinematics: the kinematic toy's right plan failed that way."""
    from coast_z3.domains import toy
    from coast_z3.refine.refinement import refine_plan
    from coast_z3.refine.sampling import Samplers
    from coast_z3.streams.problem import load, optimistic_problem

    loaded = load(toy.kinematic_problem(2, 0))
    problem, facts = optimistic_problem(loaded)
    task = ground(loaded.domain, problem)
    by_text = {f"({a.name} {' '.join(a.args)})": a for a in task.actions}
    plan = [by_text[s] for s in ("(move v2 #q5)", "(pick b1 v1 #q5)", "(move #q5 #q8)",
                                 "(place b1 #p2 table #q8)", "(move #q8 #q6)",
                                 "(pick red v0 #q6)", "(move #q6 #q9)",
                                 "(place red #p3 goal #q9)")]
    samplers, choice = Samplers(loaded, attempts=10), {}
    for _ in range(3):  # the same plan again (COAST re-enqueues its sets)
        attempt = refine_plan(loaded, task, facts, plan, samplers, 10, budget_s=2.0,
                              choice=choice, binding_queue=True)
        assert attempt.failure is None, attempt.failure.reason


def _kinematic_rewrite(encoding: str, relevance):
    from coast_z3.domains import toy
    from coast_z3.refine.coast import Relevance
    from coast_z3.streams.problem import load, optimistic_problem

    loaded = load(toy.kinematic_problem(2, 0))
    problem, _ = optimistic_problem(loaded)
    base = ground(loaded.domain, problem)
    by_text = {f"({a.name} {' '.join(a.args)})": a for a in base.actions}

    def steps(text):
        return tuple((by_text[s].name, by_text[s].args) for s in text)

    # the first plan of the kinematic toy: red straight into the occupied goal region
    first = ["(move v2 #q6)", "(pick red v0 #q6)", "(move #q6 #q9)",
             "(place red #p3 goal #q9)"]
    block = (steps(first), 3)
    if relevance:
        block += (Relevance(frozenset({"red", "#p3", "b1", "v1"})),)
    task = ground(*coast_rewrite(loaded.domain, problem, [block], encoding=encoding))
    return task, steps


@pytest.mark.parametrize("encoding", ["flags", "relevant"])
def test_relevant_blocks_are_not_evaded_by_a_move_in_between(encoding):
    """A refinement failure of placing red where b1 stands cannot depend on the arm's moves:
    the ``relevant`` block still holds after one more move (COAST's exact prefix does not, so
    its loop met the same failure under every variant of the moves: issue #19), and it does
    not hold once b1 was moved, which is what the right plan does."""
    task, steps = _kinematic_rewrite(encoding, relevance=encoding == "relevant")
    detour = steps(["(move v2 #q6)", "(pick red v0 #q6)", "(move #q6 #q9)",
                    "(move #q9 #q6)", "(move #q6 #q9)", "(place red #p3 goal #q9)"])
    assert _applicable_sequence(task, detour) == (encoding == "flags")
    blocker_first = steps(["(move v2 #q5)", "(pick b1 v1 #q5)", "(move #q5 #q8)",
                           "(place b1 #p2 table #q8)", "(move #q8 #q6)", "(pick red v0 #q6)",
                           "(move #q6 #q9)", "(place red #p3 goal #q9)"])
    assert _applicable_sequence(task, blocker_first)


def test_coast_solves_the_kinematic_toy_well_inside_the_limit():
    """Issue #19: with move actions between pick and place, COAST's exact prefix blocks never
    converged (60 s timeouts after a million stream calls); ``coast``'s default encoding
    (relevant) solves it in a handful of failures and planner calls."""
    import coast_z3
    from coast_z3.domains import toy

    solution = coast_z3.solve(toy.kinematic_problem(2, 0), method="coast", planner="pysat",
                              max_time=60)
    assert solution.plan is not None, solution.stats["reason"]
    assert solution.stats["coast_encoding"] == "relevant"
    # 3-4 on a quiet machine; COAST's sampling budget is timed, so fewer samples per plan
    # under load can cost a few more (9 seen at load 9); the exact prefixes never converge
    assert solution.stats["refinement_failures"] <= 20
    assert solution.stats["stream_calls"] < 100_000
    assert [a.name for a in solution.plan].count("place") == 2


def test_coast_stops_grounding_a_timestep_rewrite_at_its_time_limit():
    """The grounder ignored COAST's deadline, and a big rewrite's grounding overran the
    limit by tens of seconds (coast+z3 on Shelf, #13). Now it stops between candidate
    batches: a timeout. 4096 timesteps: ~16 s of grounding here (one relaxation round per
    timestep, each linear since the rounds are semi-naive)."""
    import time

    from coast_z3.domains import toy
    from coast_z3.refine import coast_queue
    from coast_z3.streams.problem import load

    start = time.monotonic()
    result = coast_queue.refine_coast(load(toy.benchmark_problem(5)), "pysat", max_time=1.0,
                                      timesteps=4096)
    assert result.status is RefinementStatus.TIMEOUT, result.reason
    assert "grounding" in result.reason
    assert time.monotonic() - start < 10  # the limit and the optimistic task, not 16 s


def test_coast_asks_the_backend_registry_whether_a_planner_plans_lifted():
    from coast_z3.planners import LIFTED, backend_info, create_planner, lifted_solver

    assert LIFTED in backend_info("fd").features and LIFTED in backend_info("fd-lama").features
    assert LIFTED not in backend_info("pysat").features
    assert lifted_solver("pysat", create_planner("pysat")) is None
    fd = create_planner("fd")
    assert lifted_solver("fd", fd) == fd.solve_lifted
