"""The constraint API: files, errors with lines, JSON, semantics on every SAT backend."""

from __future__ import annotations

import itertools
import textwrap

import pytest
from conftest import load_case

from coast_z3.constraints import (
    ConstraintBuilder,
    ConstraintError,
    ConstraintSet,
    constraints_from_source,
    load_constraints,
    violations,
)
from coast_z3.domains import classical
from coast_z3.errors import PlannerError
from coast_z3.pddl import ground, parse_domain, parse_problem, validate_plan
from coast_z3.planners import PlanStatus, create_planner, solve_task
from coast_z3.planners.sat.constraint_clauses import at_most_k
from coast_z3.planners.sat.encoding import Vars

BACKENDS = [("z3", "seq"), ("z3", "exists"), ("pysat", "seq"), ("pysat", "exists")]


def shelf(blocks=5, seed=0, boxed=True):
    domain = parse_domain(classical.domain_text("shelf"), "shelf.pddl")
    problem = parse_problem(classical.shelf(blocks, seed, boxed=boxed), domain, "shelf-p.pddl")
    return domain, problem


def write(tmp_path, body: str, name="rules.py"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(body).lstrip("\n"), encoding="utf-8")
    return str(path)


# ------------------------------------------------------------------ errors name file and line

ERRORS = [
    ('c.never(c.fact("onn", "?b", "?t"))', "unknown predicate 'onn'", "on/2"),
    ('c.never(c.fact("on", "?b"))', "takes 2 argument(s)", "?b - block"),
    ('c.forbid(c.action("grab", b="?b"))', "unknown action 'grab'", "pick(?b ?t)"),
    ('c.forbid(c.action("pick", block="?b"))', "no parameter 'block'", "?b, ?t"),
    ('c.forbid(c.action("pick", "?b", "?t"), when=c.fact("on", "?o", "?t"))',
     "?o used in 'when' but never bound", "c.exists"),
    ('c.never(c.exists("?x - tile", c.fact("holding", "?x")))', "type mismatch", "block"),
    ('c.never(c.fact("on", "t11", "?t"))', "object 't11' is a tile", "not a block"),
    ('c.never(c.fact("on", "purple", "?t"))', "unknown object 'purple'", "red"),
    ('c.at_most(-1, "?b", c.fact("holding", "?b"))', "non-negative integer", ""),
    ('c.never(c.exists("b", c.fact("holding", "?b")))', "is not a variable", ""),
    ('c.never(c.fact("on", "?b", "?t") and c.fact("red", "?b"))', "no truth value", "&"),
]


@pytest.mark.parametrize("call,message,offer", ERRORS, ids=[e[1][:24] for e in ERRORS])
def test_errors_name_the_line_and_what_the_domain_offers(tmp_path, call, message, offer):
    path = write(tmp_path, f'''
        """A docstring."""
        VERSION = 1


        def constraints(c):
            c.never(c.fact("holding", "red"), reason="fine")
            {call}
    ''')
    domain, problem = shelf()
    with pytest.raises(ConstraintError) as info:
        load_constraints(path, domain, problem)
    error = info.value
    assert error.filename == path and error.line == 7, str(error)
    assert message in error.message and offer in error.message, error.message
    assert str(error).startswith(f"{path}:7:")


def test_syntax_and_runtime_errors_and_missing_entry(tmp_path):
    domain, problem = shelf()
    with pytest.raises(ConstraintError) as info:
        load_constraints(write(tmp_path, "def constraints(c):\n    c.never(\n"), domain)
    assert "syntax error" in info.value.message and info.value.line in (2, 3)
    with pytest.raises(ConstraintError) as info:
        load_constraints(write(tmp_path, "def constraints(c):\n\n    x = undefined_name\n"),
                         domain)
    assert info.value.line == 3 and "NameError" in info.value.message
    with pytest.raises(ConstraintError, match="no function 'constraints"):
        load_constraints(write(tmp_path, "x = 1\n"), domain)
    with pytest.raises(ConstraintError, match="VERSION = 7") as info:
        load_constraints(write(tmp_path, "VERSION = 7\ndef constraints(c):\n    pass\n"), domain)
    assert info.value.line == 1
    with pytest.raises(ConstraintError, match="cannot read"):
        load_constraints(tmp_path / "missing.py", domain)


def test_duplicate_ids_and_untrusted_callbacks():
    domain, problem = shelf()
    c = ConstraintBuilder(domain, problem)
    c.never(c.fact("holding", "red"), id="x")
    with pytest.raises(ConstraintError, match="used twice"):
        c.never(c.fact("holding", "b1"), id="x")
    untrusted = ConstraintBuilder(domain, problem, trusted=False)
    with pytest.raises(ConstraintError, match="trusted"):
        untrusted.z3(lambda step, v: True)


def test_unknown_object_without_problem_is_caught_when_grounding():
    domain, problem = shelf()
    c = ConstraintBuilder(domain)  # no problem: object names cannot be checked yet
    c.forbid(c.action("pick", "purple"))
    with pytest.raises(ConstraintError, match="unknown object 'purple'"):
        create_planner("pysat").solve(ground(domain, problem), c.build())


# ------------------------------------------------------------------ data

def test_json_round_trip_and_inferred_types():
    domain, problem = shelf()
    cs = constraints_from_source(classical.SHELF_CORRIDOR, domain, problem, filename="f.py")
    c = ConstraintBuilder(domain, problem)
    c.at_most(1, "?b", c.fact("on", "?b", "?t"), reason="one per tile")
    c.always(c.implies(c.fact("holding", "?b"), c.next(~c.fact("holding", "?b")) |
                       c.next(c.fact("holding", "?b"))))
    c.before(c.action("pick", b="?b"), c.action("place", b="?b"))
    c.never(c.forall("?t", c.fact("free", "?t")) | c.equal("red", "b1"))
    full = cs.with_constraints(*c.build().constraints[:0]).with_constraints(
        *[x for x in c.build().constraints])
    again = ConstraintSet.from_json(full.to_json())
    assert again == full and again.ids() == ["corridor-pick", "corridor-place", "c1", "c2",
                                             "c3", "c4"]
    pick = again.get("corridor-pick")
    assert {v.name: v.types for v in pick.variables} == {"?b": ("block",), "?t": ("tile",)}
    assert pick.line == 6 and pick.reason == "the approach to ?t is blocked"
    assert again.get("c1").variables[0].name == "?t"  # per tile: the non-counted variable
    with pytest.raises(ValueError, match="already in the set"):
        full.with_constraints(full.constraints[0])
    assert full.without("c1").ids() == ["corridor-pick", "corridor-place", "c2", "c3", "c4"]


# ------------------------------------------------------------------ semantics


def _solve(backend, task, cs, **options):
    solver, encoding = backend
    return create_planner(solver, encoding=encoding, **options).solve(task, cs)


@pytest.mark.parametrize("backend", BACKENDS, ids=lambda b: "-".join(b))
def test_shelf_corridor_plans_keep_the_corridor(backend):
    domain, problem = shelf(6, seed=1)
    task = ground(domain, problem)
    cs = constraints_from_source(classical.SHELF_CORRIDOR, domain, problem)
    free = _solve(backend, task, None)
    assert violations(cs, task, free.plan), "without the constraint the red block is grabbed"
    result = _solve(backend, task, cs)
    assert result.status is PlanStatus.SOLVED
    assert validate_plan(domain, problem, result.plan).valid
    assert violations(cs, task, result.plan) == []
    assert len(result.plan) > len(free.plan)


def _gripper_rules(domain, problem):
    c = ConstraintBuilder(domain, problem)
    c.forbid(c.action("move", to="?r"), when=c.exists("?b", c.fact("carry", "?b", "left")),
             reason="never move with the left hand full")
    c.never(c.exists("?b", c.fact("carry", "?b", "left")) & c.fact("at-robby", "roomb"))
    c.at_most(1, "?b", c.exists("?g", c.fact("carry", "?b", "?g")))
    c.at_least(1, "?g", c.fact("free", "?g"))
    c.before(c.action("pick", "?b"), c.action("drop", "?b"))
    c.forbid(c.action("drop"), when=c.next(c.fact("at", "ball1", "rooma")))
    return c.build()


@pytest.mark.parametrize("backend", BACKENDS, ids=lambda b: "-".join(b))
def test_every_constraint_kind_holds_in_every_intermediate_state(backend):
    domain, problem = load_case("gripper-2", seed=0)
    task = ground(domain, problem)
    cs = _gripper_rules(domain, problem)
    result = _solve(backend, task, cs, max_horizon=30)
    assert result.status is PlanStatus.SOLVED, result.reason
    assert validate_plan(domain, problem, result.plan).valid
    assert violations(cs, task, result.plan) == []


# ∃-step traps: in one step, the order would put the action that changes a condition first.
TRAPS = """(define (domain trap) (:requirements :strips :negative-preconditions)
  (:predicates (p) (q) (r) (done-a) (done-b))
  (:action a :parameters () :precondition (not (done-a)) :effect (and (p) (done-a)))
  (:action b :parameters () :precondition (not (done-b)) :effect (and (q) (done-b)))
  (:action c :parameters () :precondition (r) :effect (not (r))))"""


@pytest.mark.parametrize("solver", ["z3", "pysat"])
@pytest.mark.parametrize("rule", ["forbid", "never", "next"])
def test_exists_step_keeps_constraints_between_parallel_actions(solver, rule):
    domain = parse_domain(TRAPS)
    problem = parse_problem("(define (problem t) (:domain trap) (:init (r)) "
                            "(:goal (and (done-a) (done-b) (not (r)))))", domain)
    task = ground(domain, problem)
    c = ConstraintBuilder(domain, problem)
    if rule == "forbid":  # b after a in the order: b would run in a state with p
        c.forbid(c.action("b"), when=c.fact("p"))
    elif rule == "never":  # a then b: p and q hold together after a... then c removes r
        c.never(c.fact("p") & c.fact("q") & c.fact("r"))
    else:  # a before c in the order: right after a, r still holds (the step's end has not r)
        c.forbid(c.action("a"), when=c.next(c.fact("r")))
    cs = c.build()
    unconstrained = create_planner(solver, encoding="exists").solve(task)
    assert unconstrained.stats["horizon"] == 1  # everything fits in one parallel step
    result = create_planner(solver, encoding="exists").solve(task, cs)
    assert result.status is PlanStatus.SOLVED, result.reason
    assert violations(cs, task, result.plan) == [], [str(a) for a in result.plan]


@pytest.mark.parametrize("backend", BACKENDS, ids=lambda b: "-".join(b))
def test_unsat_core_names_the_conflicting_constraints(backend):
    domain, problem = shelf(3, seed=0)
    task = ground(domain, problem)
    c = ConstraintBuilder(domain, problem)
    c.forbid(c.action("place", "b1", "t11"), reason="irrelevant", id="unrelated")
    c.never(c.fact("holding", "red"), reason="do not touch the red block", id="hands-off")
    result = _solve(backend, task, c.build(), max_horizon=6)
    assert result.status is PlanStatus.UNSOLVABLE_WITHIN_HORIZON
    core = result.diagnostics["conflicting_constraints"]
    assert [x["id"] for x in core if x["id"] == "hands-off"] == ["hands-off"]
    assert core[0]["reason"] and "hands-off" in result.reason
    plain = _solve(backend, task, ConstraintSet(), max_horizon=1)
    assert plain.diagnostics["conflicting_constraints"] == []
    assert "even without constraints" in plain.reason


@pytest.mark.parametrize("solver", ["z3", "pysat"])
def test_live_planner_adds_and_removes_constraints(solver):
    domain, problem = shelf(6, seed=2)
    task = ground(domain, problem)
    planner = create_planner(solver)
    cs = constraints_from_source(classical.SHELF_CORRIDOR, domain, problem)
    first = planner.solve(task, cs)
    assert first.status is PlanStatus.SOLVED and not first.stats["reused_session"]
    blocked = next(a for a in first.plan if a.name == "place")  # other tiles remain free
    c = ConstraintBuilder(domain, problem)
    c.forbid(c.action(blocked.name, *blocked.args), id="block-first")
    more = cs.with_constraints(*c.build().constraints)
    second = planner.solve(task, more)
    assert second.stats["reused_session"] and second.stats["constraints_added"] == 1
    assert second.status is PlanStatus.SOLVED and blocked not in second.plan
    assert violations(more, task, second.plan) == []
    # horizons proven unsatisfiable under a subset of the constraints are not asked again
    assert second.stats["solver_calls"] < first.stats["solver_calls"]
    third = planner.solve(task, cs)
    assert third.stats["constraints_removed"] == 1 and third.status is PlanStatus.SOLVED
    assert violations(cs, task, third.plan) == []
    fourth = planner.solve(task, None)
    assert fourth.stats["constraints"] == 0 and violations(cs, task, fourth.plan)


def test_raw_z3_callbacks(tmp_path):
    domain, problem = shelf(4, seed=0)
    task = ground(domain, problem)
    path = write(tmp_path, '''
        import z3

        def constraints(c):
            @c.z3
            def no_red_at_first(step, v):
                """the red block stays put for two steps"""
                if step < 2:
                    return z3.Not(z3.Or([v.action("pick", "red", t) for t in
                                         ["t11", "t12", "t13", "t14", "t21", "t22", "t23",
                                          "t24", "t31", "t32", "t33", "t34"]]))
                return True
    ''')
    cs = load_constraints(path, domain, problem)
    assert cs.callbacks[0].reason == "the red block stays put for two steps"
    result = create_planner("z3").solve(task, cs)
    assert result.status is PlanStatus.SOLVED
    assert all(a.args[0] != "red" for a in result.plan[:2]), [str(a) for a in result.plan]
    with pytest.raises(PlannerError, match="raw-z3"):
        solve_task("pysat", task, cs)
    with pytest.raises(ValueError, match="cannot be rebuilt"):
        ConstraintSet.from_json(cs.to_json())


def test_a_raw_z3_callback_with_integer_variables_is_a_clear_error(tmp_path):
    """Z3's SAT solver gives up on integer variables (under the constraint's guard even
    Z3's finite-domain solver would); the planner says so at once instead of answering
    "unknown" at every horizon until its deadline. A sum of z3.If terms is fine."""
    domain, problem = shelf(4, seed=0)
    task = ground(domain, problem)
    source = '''
        import z3

        TILES = ["t11", "t12", "t13", "t14", "t21", "t22", "t23", "t24", "t31", "t32",
                 "t33", "t34"]

        def constraints(c):
            @c.z3
            def red_waits(step, v):
                """the red block stays put for two steps, counted"""
                if step >= 2:
                    return True
                picks = z3.Sum([z3.If(v.action("pick", "red", t), 1, 0) for t in TILES])
                return COUNT
    '''
    summed = load_constraints(write(tmp_path, source.replace("COUNT", "picks == 0"),
                                    "sum.py"), domain, problem)
    result = create_planner("z3").solve(task, summed)
    assert result.status is PlanStatus.SOLVED
    assert validate_plan(domain, problem, result.plan).valid
    assert all(a.args[0] != "red" for a in result.plan[:2]), [str(a) for a in result.plan]
    counted = load_constraints(write(tmp_path, source.replace(
        "COUNT", "z3.And(z3.Int(f'n{step}', picks.ctx) == picks, z3.Int(f'n{step}', "
        "picks.ctx) == 0)"), "int.py"), domain, problem)
    with pytest.raises(PlannerError, match=r"raw Z3 constraints c1 \(line \d+\): Z3's SAT solver cannot"):
        create_planner("z3").solve(task, counted)


def test_raw_z3_callback_errors_are_reported(tmp_path):
    domain, problem = shelf(3, seed=0)
    task = ground(domain, problem)
    cs = load_constraints(write(tmp_path, '''
        def constraints(c):
            c.z3(lambda step, v: "not a formula")
    '''), domain, problem)
    with pytest.raises(PlannerError, match="must return a z3 Boolean"):
        create_planner("z3").solve(task, cs)


def test_sequential_counter_is_exact():
    from pysat.solvers import Solver

    for n, k in [(3, 1), (4, 2), (5, 3), (6, 2)]:
        vars_ = Vars()
        lits = vars_.block(n)
        clauses = at_most_k(lits, k, vars_.new)
        for bits in itertools.product([0, 1], repeat=n):
            with Solver(name="cadical195", bootstrap_with=clauses) as solver:
                assumptions = [v if b else -v for v, b in zip(lits, bits)]
                assert solver.solve(assumptions=assumptions) == (sum(bits) <= k)


def test_pruned_existential_grounding_equals_plain_expansion():
    """exists over a conjunction is expanded variable by variable with early pruning; the
    same condition under a disjunction takes the plain path: both must agree everywhere."""
    import random

    from coast_z3.constraints.grounding import evaluate, ground_constraints

    domain, problem = shelf(6, seed=3)
    task = ground(domain, problem)
    c = ConstraintBuilder(domain, problem)
    body = (c.fact("in-front", "?f", "?t") & c.fact("on", "?o", "?f")
            & ~c.fact("red", "?o"))
    c.forbid(c.action("pick", t="?t"), when=c.exists("?o ?f", body))
    c.forbid(c.action("pick", t="?t"), when=c.exists("?o ?f", body | c.equal("b1", "b2")))
    c.never(c.exists("?b", c.fact("holding", "?b") & c.exists("?t", c.fact("free", "?t")
                                                              & c.fact("in-front", "?t", "t31"))))
    c.never(c.exists("?b", (c.fact("holding", "?b") & c.exists("?t", c.fact("free", "?t")
                     & c.fact("in-front", "?t", "t31"))) | c.equal("b1", "b2")))
    fast, plain, inv_fast, inv_plain = ground_constraints(c.build(), task)
    assert len(fast.instances) == len(plain.instances) > 0
    assert len(inv_fast.formulas) == len(inv_plain.formulas) > 0
    rng = random.Random(0)
    state = task.initial_state()
    for _ in range(40):
        for (a, x), (b, y) in zip(fast.instances, plain.instances):
            assert a == b and evaluate(x, state) == evaluate(y, state)
        assert [evaluate(x, state) for x in inv_fast.formulas] == [
            evaluate(x, state) for x in inv_plain.formulas]
        state = task.apply(rng.choice([a for a in task.actions if task.applicable(a, state)]),
                           state)


@pytest.mark.parametrize("solver", ["z3", "pysat"])
def test_a_changed_constraint_under_the_same_id_is_a_new_constraint(solver):
    domain, problem = shelf(3, seed=0)
    task = ground(domain, problem)
    planner = create_planner(solver, max_horizon=6)
    c = ConstraintBuilder(domain, problem)
    c.never(c.fact("holding", "red"), id="x")
    assert planner.solve(task, c.build()).status is PlanStatus.UNSOLVABLE_WITHIN_HORIZON
    c = ConstraintBuilder(domain, problem)
    c.never(c.fact("holding", "b1"), id="x")  # same id, other meaning: must not reuse cores
    result = planner.solve(task, c.build())
    assert result.status is PlanStatus.SOLVED and result.stats["constraints_removed"] == 1
    assert violations(c.build(), task, result.plan) == []


@pytest.mark.parametrize("solver", ["z3", "pysat"])
def test_constraints_of_the_first_call_are_lazy(solver):
    """Known before the first solve, a constraint's clauses wait until a plan breaks it: on
    the open shelf the corridor rule never binds (no clause, the same plan as without); on
    the boxed shelf the first plan breaks it, it is emitted and the plan keeps it."""
    domain, problem = shelf(6, seed=0, boxed=False)
    task = ground(domain, problem)
    cs = constraints_from_source(classical.SHELF_CORRIDOR, domain, problem)
    free = create_planner(solver).solve(task, cs)
    plain = create_planner(solver).solve(task, None)
    assert free.stats["constraints_emitted"] == 0 and free.stats["lazy_activations"] == 0
    assert free.stats["clauses"] == plain.stats["clauses"]
    assert [(a.name, a.args) for a in free.plan] == [(a.name, a.args) for a in plain.plan]
    domain, problem = shelf(6, seed=0)
    task = ground(domain, problem)
    cs = constraints_from_source(classical.SHELF_CORRIDOR, domain, problem)
    assert violations(cs, task, create_planner(solver).solve(task, None).plan)
    bound = create_planner(solver).solve(task, cs)
    assert bound.status is PlanStatus.SOLVED and violations(cs, task, bound.plan) == []
    assert bound.stats["lazy_activations"] >= 1
    assert bound.stats["constraints_emitted"] == bound.stats["lazy_activations"]
