"""COAST's prefix blocks as a rewrite of the model: it parses, and it blocks exactly the failed
continuation of the failed prefix."""

from __future__ import annotations

from coast_z3.domains import classical
from coast_z3.pddl import ground, parse_domain, parse_problem
from coast_z3.pddl.task import GroundTask
from coast_z3.pddl.writer import domain_to_pddl, problem_to_pddl
from coast_z3.refine.coast import coast_rewrite


def _applicable_sequence(task: GroundTask, steps) -> bool:
    index = {(a.name, a.args): a for a in task.actions}
    state = task.initial_state()
    for step in steps:
        action = index.get(step)
        if action is None or not task.applicable(action, state):
            return False
        state = task.apply(action, state)
    return True


def _setup():
    domain = parse_domain(classical.domain_text("blocksworld"))
    problem = parse_problem(classical.blocksworld(3, seed=0), domain)
    return domain, problem


def test_rewrite_parses_and_blocks_the_failed_continuation_only():
    domain, problem = _setup()
    task = ground(domain, problem)
    # any two-step prefix that is applicable, and a third step that continues it
    first = next(a for a in task.actions if task.applicable(a, task.initial_state()))
    s1 = task.apply(first, task.initial_state())
    second = next(a for a in task.actions if task.applicable(a, s1))
    s2 = task.apply(second, s1)
    third = next(a for a in task.actions if task.applicable(a, s2))
    plan = ((first.name, first.args), (second.name, second.args), (third.name, third.args))
    new_domain, new_problem = coast_rewrite(domain, problem, [(plan, 2)])
    # real PDDL: printed, read back, printed the same
    again = parse_domain(domain_to_pddl(new_domain))
    assert domain_to_pddl(again) == domain_to_pddl(new_domain)
    again_problem = parse_problem(problem_to_pddl(new_problem), again)
    rewritten = ground(again, again_problem)
    assert _applicable_sequence(task, plan)
    assert not _applicable_sequence(rewritten, plan)  # the failed continuation is blocked
    assert _applicable_sequence(rewritten, plan[:2])  # the prefix itself is still allowed
    # another continuation of the same prefix stays possible
    others = [a for a in task.actions if task.applicable(a, s2) and a is not third]
    for other in others:
        assert _applicable_sequence(rewritten, plan[:2] + ((other.name, other.args),))


def test_failure_at_the_first_step_goes_into_the_initial_state():
    domain, problem = _setup()
    task = ground(domain, problem)
    first = next(a for a in task.actions if task.applicable(a, task.initial_state()))
    plan = ((first.name, first.args),)
    new_domain, new_problem = coast_rewrite(domain, problem, [(plan, 0)])
    rewritten = ground(new_domain, new_problem)
    assert not _applicable_sequence(rewritten, plan)
    assert any(str(a).startswith("(coast-fail-") for a in new_problem.init)


def test_the_block_holds_only_right_after_the_prefix_at_the_start():
    """The prefix is the plan's beginning: the same actions later in a plan are not blocked
    (an earlier version set the flag wherever the prefix's last action occurred)."""
    domain, problem = _setup()
    task = ground(domain, problem)
    s0 = task.initial_state()
    first = next(a for a in task.actions if task.applicable(a, s0))
    s1 = task.apply(first, s0)
    second = next(a for a in task.actions if task.applicable(a, s1))
    plan = ((first.name, first.args), (second.name, second.args))
    rewritten = ground(*coast_rewrite(domain, problem, [(plan, 1)]))
    assert not _applicable_sequence(rewritten, plan)
    # undo the first action and do it again: now it is step 2, and the continuation is fine
    undo = next(a for a in task.actions if task.applicable(a, s1)
                and task.apply(a, s1) == s0)
    later = ((first.name, first.args), (undo.name, undo.args), (first.name, first.args),
             (second.name, second.args))
    assert _applicable_sequence(task, later)
    assert _applicable_sequence(rewritten, later)


def test_optimistic_arguments_are_wildcards():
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
    rewritten = ground(*coast_rewrite(loaded.domain, problem, [(plan, 1)]))
    for pose in poses:  # every sample of the failed placement is blocked after the prefix
        assert not _applicable_sequence(rewritten, (("pick", pick.args),
                                                    ("place", ("red", pose, "goal"))))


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
    from coast_z3.refine.loop import _Samplers, refine_plan
    from coast_z3.refine.skeleton import ground_skeleton, parse_skeleton
    from coast_z3.streams.problem import load, optimistic_problem

    loaded = load(toy.benchmark_problem(0))
    problem, facts = optimistic_problem(loaded)
    task = ground(loaded.domain, problem)

    def plan_of(text):
        return ground_skeleton(task, parse_skeleton(text, loaded.domain)).actions

    samplers = _Samplers(loaded, attempts=10)
    blocked = plan_of("(pick red v0)\n(place red ? goal)")
    attempt = refine_plan(loaded, task, facts, blocked, samplers, 10, budget_s=0.05,
                          choice={}, binding_queue=True)
    assert attempt.failure is not None and attempt.failure.stream == "test-cfree"
    assert samplers.per_stream["sample-pose"][0] > 1  # it kept sampling within the budget
    moved = plan_of("(pick b1 v1)\n(place b1 ? table)\n(pick red v0)\n(place red ? goal)")
    good = refine_plan(loaded, task, facts, moved, samplers, 10, budget_s=0.05, choice={},
                       binding_queue=True)
    assert good.failure is None and [a.name for a in good.plan] == ["pick", "place"] * 2
