"""Symmetry breaking and exactly-one invariants in the SAT encodings (issue 17): sound (the
step-optimal length does not change), switched off for constraints it would break, and the
corridor rule's "some block on f" rewritten to "f not free" only where that is equivalent."""

import random

import pytest

from coast_z3.constraints import ConstraintBuilder, constraints_from_source
from coast_z3.constraints.grounding import ConstraintGrounder, evaluate
from coast_z3.domains import classical
from coast_z3.pddl import ground, parse_domain, parse_problem, validate_plan
from coast_z3.pddl.formula import Lit, Or
from coast_z3.pddl.invariants import mutex_groups
from coast_z3.planners import PlanStatus
from coast_z3.planners.sat.encoding import Encoding
from coast_z3.planners.sat.planner import SatPlanner, SatSession


def _shelf(problem_text):
    domain = parse_domain(classical.domain_text("shelf"))
    problem = parse_problem(problem_text, domain)
    return domain, problem, ground(domain, problem)


def _names(task, pairs):
    return {(str(task.actions[a]), str(task.actions[b])) for a, b in pairs}


@pytest.mark.parametrize("semantics", ["seq", "exists"])
def test_pick_and_place_back_are_inverse_pairs(semantics):
    _, _, task = _shelf(classical.shelf(4, 0))
    enc = Encoding(task, semantics, mutex_groups(task))
    names = _names(task, enc.inverse_pairs)
    assert ("(pick b1 t11)", "(place b1 t11)") in names
    assert ("(place b1 t11)", "(pick b1 t11)") in names
    assert ("(pick b1 t11)", "(place b1 t12)") not in names  # moves it: not an inverse
    assert len(names) == len(task.actions)  # one inverse each, in both encodings (one hand)


def test_parallel_actions_get_no_inverse_pairs_under_exists_step():
    """Gripper's two hands pick in one ∃-step step: dropping a pick and its drop at the next
    step could remove what the other actions of those steps relied on."""
    domain = parse_domain(classical.domain_text("gripper"))
    task = ground(domain, parse_problem(classical.gripper(2), domain))
    groups = mutex_groups(task)
    assert Encoding(task, "seq", groups).inverse_pairs
    assert not Encoding(task, "exists", groups).inverse_pairs


HARMLESS = {  # an eagerly emitted constraint that no plan can break: switches symmetry on
    "blocksworld": lambda c: c.never(c.fact("holding", "b1") & c.fact("handempty")),
    "gripper": lambda c: c.never(c.fact("at", "ball1", "rooma") & c.fact("at", "ball1", "roomb")),
}


@pytest.mark.parametrize("solver", ["z3", "pysat"])
@pytest.mark.parametrize("problem", ["shelf-5", "shelf-long-5", "blocksworld-5", "gripper-3"])
def test_symmetry_breaking_keeps_the_step_optimal_length(solver, problem):
    if problem.startswith("shelf"):
        text = (classical.shelf(5, 1) if problem == "shelf-5"
                else classical.shelf_long(5, 2, columns=3))
        domain, problem_model, task = _shelf(text)
        rules = constraints_from_source(classical.SHELF_CORRIDOR, domain, problem_model)
        eager = None
    else:
        name, n = problem.split("-")
        domain = parse_domain(classical.domain_text(name))
        problem_model = parse_problem(getattr(classical, name)(int(n)), domain)
        task = ground(domain, problem_model)
        c = ConstraintBuilder(domain, problem_model)
        HARMLESS[name](c)
        rules = c.build()
        eager = rules.constraints[0]
    lengths = []
    for symmetry in (True, False):
        planner = SatPlanner(solver, "seq", "linear", symmetry=symmetry)
        if eager is not None:
            session, _ = planner.session_for(task)
            session.add(eager, lazy=False)
        result = planner.solve(task, rules)
        assert result.status is PlanStatus.SOLVED
        assert validate_plan(domain, problem_model, result.plan).valid
        assert result.stats["symmetry"] is symmetry
        lengths.append(result.stats["horizon"])
    assert lengths[0] == lengths[1]


def test_symmetry_is_off_under_an_ordering_constraint_and_on_under_forbid():
    domain, problem, task = _shelf(classical.shelf(4, 0))
    session = SatSession(task, "pysat", "seq")
    session.sync(constraints_from_source(classical.SHELF_CORRIDOR, domain, problem))
    assert not session.symmetry_on()  # lazy: nothing emitted yet, nothing to break
    assert session.solve(2, None) is False  # the 2-step plan breaks the corridor: emitted
    assert session.symmetry_on()
    c = ConstraintBuilder(domain, problem)
    c.before(c.action("pick", "b1"), c.action("pick", "red"), id="b1-first")
    session.add(c.build().constraints[0])
    assert not session.symmetry_on()
    assert session.solve(10, None)
    plan = [task.actions[a] for a in session.plan(10)]
    picks = [a.args[0] for a in plan if a.name == "pick"]
    assert "b1" in picks and picks.index("b1") < picks.index("red")
    session.remove("b1-first")
    assert session.symmetry_on()


def test_an_unsat_core_never_names_the_symmetry_literal():
    domain, problem, task = _shelf(classical.shelf(4, 0))
    c = ConstraintBuilder(domain, problem)
    c.never(c.fact("holding", "red"), id="no-red")
    result = SatPlanner("pysat", max_horizon=6).solve(task, c.build())
    assert result.status is PlanStatus.UNSOLVABLE_WITHIN_HORIZON
    ids = [r["id"] for r in result.diagnostics["conflicting_constraints"]]
    assert ids == ["no-red"]


def test_exactly_one_groups_rewrite_the_corridor_rule_equivalently():
    domain, problem, task = _shelf(classical.shelf_long(8, 0))
    rules = constraints_from_source(classical.SHELF_CORRIDOR, domain, problem)
    session = SatSession(task, "pysat", "exists")
    tiles = {task.facts[g[0]].args[0] for g in session.encoding.exactly_one
             if task.facts[g[0]].predicate == "free"}
    assert len(tiles) == 12  # every tile: free, or one block on it
    grounder = ConstraintGrounder(task, rules.source)
    formulas = [when for c in rules.constraints for _, when in grounder.ground(c).instances]
    simple = [session.helper.simplify(x) for x in formulas]
    free = {f for f in range(task.num_facts) if task.facts[f].predicate == "free"}
    for x in simple:  # only "not free" literals are left
        parts = x.parts if isinstance(x, Or) else (x,)
        assert all(isinstance(p, Lit) and not p.positive and p.atom.fact in free
                   for p in parts)
    rng = random.Random(0)
    state = task.initial_state()
    for _ in range(300):  # equivalent in every state of a random walk
        for x, y in zip(formulas, simple):
            assert evaluate(x, state) == evaluate(y, state)
        state = task.apply(rng.choice([a for a in task.actions if task.applicable(a, state)]),
                           state)
