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
