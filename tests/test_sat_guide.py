"""The greedy guide of the SAT planners (issue 17): a plan from a greedy search under the
constraints is taken as it is when it keeps every declarative constraint; with a raw Z3
callback the solver checks it at its length with its actions assumed, and the plan returned
keeps every constraint, raw Z3 callbacks included."""

import pytest

from coast_z3.constraints import (
    ConstraintBuilder,
    ConstraintSet,
    constraints_from_source,
    violations,
)
from coast_z3.domains import classical
from coast_z3.pddl import ground, parse_domain, parse_problem, validate_plan
from coast_z3.pddl.formula import And, Lit, Or, StepFact
from coast_z3.planners import PlanStatus, create_planner
from coast_z3.planners.sat.guide import GreedyGuide, extra_preconditions
from coast_z3.planners.sat.planner import SatSession
from coast_z3.planners.sat.solvers import SOLVERS


def _long(blocks=8, seed=1):
    domain = parse_domain(classical.domain_text("shelf"))
    problem = parse_problem(classical.shelf_long(blocks, seed), domain)
    rules = constraints_from_source(classical.SHELF_CORRIDOR, domain, problem)
    return domain, problem, rules, ground(domain, problem)


def _session(task, rules, solver="pysat"):
    session = SatSession(task, solver, "exists")
    session.sync(rules)
    return session


def test_extra_preconditions_read_only_negated_facts_of_the_state():
    a, b = StepFact(3, 0), StepFact(5, 0)
    assert extra_preconditions(Lit(a, False)) == (3,)
    assert extra_preconditions(Or((Lit(a, False), Lit(b, False)))) == (3, 5)
    assert extra_preconditions(Or((Lit(a, False), Lit(b, True)))) is None
    assert extra_preconditions(And((Lit(a, False), Lit(b, False)))) is None
    assert extra_preconditions(Lit(StepFact(3, 1), False)) is None  # the next state


def test_guide_plan_keeps_the_corridor_and_its_heuristic_sees_the_rule():
    domain, problem, rules, task = _long()
    session = _session(task, rules)
    grounded = [act.emitter.c for act in session.active.values()]
    guide = GreedyGuide(task, grounded, session.helper.simplify)
    plan = guide.search(2000)
    assert plan is not None and guide.evaluations <= 2001
    actions = [task.actions[a] for a in plan]
    assert validate_plan(domain, problem, actions).valid
    assert not violations(rules, task, actions)
    assert len(plan) >= 16  # 8-1 needs 16 steps under the corridor rule, 2 without it
    init = task.initial_state()
    # the rewritten rule makes "the tiles in front free" preconditions of the relaxation;
    # without the rewriting the delete relaxation sees two steps (pick red, place it)
    assert guide.relaxed.ff(init) > 2
    assert GreedyGuide(task, grounded).relaxed.ff(init) == 2


def test_guide_search_honours_a_budget_and_refuses_ordering_constraints():
    domain, problem, rules, task = _long()
    session = _session(task, rules)
    grounded = [act.emitter.c for act in session.active.values()]
    assert GreedyGuide(task, grounded, session.helper.simplify).search(3) is None
    c = ConstraintBuilder(domain, problem)
    c.before(c.action("pick", b="red"), c.action("place", b="?b"), id="red-first")
    ordered = rules.with_constraints(*c.build().constraints)
    session = _session(task, ordered)
    grounded = [act.emitter.c for act in session.active.values()]
    assert GreedyGuide(task, grounded, session.helper.simplify).search(2000) is None


@pytest.mark.parametrize("solver", ["z3", "pysat"])
def test_guided_search_needs_fewer_conflicts_and_its_plan_validates(solver):
    domain, problem, rules, task = _long(7, 3)
    guided = create_planner(solver)
    guided.round_budget = 50  # (z3 meets 568 conflicts here: guide it early)
    plain = create_planner(solver, guide=False)
    guided_result, plain_result = guided.solve(task, rules), plain.solve(task, rules)
    for result in (guided_result, plain_result):
        assert result.status is PlanStatus.SOLVED
        assert validate_plan(domain, problem, result.plan).valid
        assert not violations(rules, task, result.plan)
    assert guided_result.stats["guide_expansions"] > 0
    assert plain_result.stats["guide_expansions"] == 0
    assert guided_result.stats["conflicts"] < plain_result.stats["conflicts"]


def test_no_guide_on_parallel_tasks_or_easy_ones():
    domain = parse_domain(classical.domain_text("gripper"))
    task = ground(domain, parse_problem(classical.gripper(10), domain))
    assert not SatSession(task, "pysat", "exists").encoding.sequential  # two grippers
    assert SatSession(task, "pysat", "seq").encoding.sequential
    assert create_planner("pysat").solve(task).stats["guide_expansions"] == 0
    _, _, rules, long_task = _long()
    assert SatSession(long_task, "pysat", "exists").encoding.sequential  # one hand
    domain = parse_domain(classical.domain_text("shelf"))
    problem = parse_problem(classical.shelf(4, seed=0), domain)
    easy = create_planner("pysat").solve(ground(domain, problem))
    assert easy.status.solved and easy.stats["guide_expansions"] == 0


def test_a_raw_callback_that_refuses_the_guide_plan_is_kept():
    """The guide cannot see raw Z3 callbacks: the solver's check of its plan fails, the
    horizon is not recorded as unsatisfiable, and the search goes on to a plan that keeps
    the callback."""
    domain, problem, rules, task = _long(7, 3)
    session = _session(task, rules)
    grounded = [act.emitter.c for act in session.active.values()]
    plan = GreedyGuide(task, grounded, session.helper.simplify).search(2000)
    first = task.actions[plan[0]]
    c = ConstraintBuilder(domain, problem)

    @c.z3
    def not_first(step, v):
        import z3

        return z3.Not(v.action(first.name, *first.args)) if step == 0 else True

    raw = ConstraintSet(rules.constraints, c.build().callbacks, rules.source)
    planner = create_planner("z3")
    planner.round_budget = 50
    result = planner.solve(task, raw)
    assert result.status is PlanStatus.SOLVED, result.reason
    assert result.plan[0] != first
    assert validate_plan(domain, problem, result.plan).valid
    assert not violations(rules, task, result.plan)
    assert result.stats["guide_expansions"] > 0
    assert result.stats["guide_plans_taken"] == 0  # only the solver can evaluate the callback
    assert not planner.session.known_unsat(len(plan))


@pytest.mark.parametrize("solver", ["z3", "pysat"])
def test_a_guide_plan_that_keeps_the_constraints_is_taken_without_a_solver_call(solver):
    domain, problem, rules, task = _long(7, 3)
    results = {}
    for take in (True, False):
        planner = create_planner(solver)
        planner.round_budget = 50
        planner.take_guided = take
        results[take] = result = planner.solve(task, rules)
        assert result.status is PlanStatus.SOLVED, result.reason
        assert validate_plan(domain, problem, result.plan).valid
        assert not violations(rules, task, result.plan)
        assert result.stats["guide_plans_taken"] == (1 if take else 0)
        # taken: the horizons up to the plan's length are never encoded
        assert (planner.session.encoding.horizon < result.stats["horizon"]) is take
    taken, checked = results[True], results[False]
    assert taken.stats["horizon"] == checked.stats["horizon"]
    assert [a.name for a in taken.plan] == [a.name for a in checked.plan]
    assert taken.stats["solver_calls"] == checked.stats["solver_calls"] - 1


def test_take_refuses_a_plan_that_breaks_a_constraint_or_the_goal():
    domain, problem, rules, task = _long(7, 3)
    session = _session(task, rules)
    grounded = [act.emitter.c for act in session.active.values()]
    plan = GreedyGuide(task, grounded, session.helper.simplify).search(2000)
    assert not session.take(plan[:-1])  # the goal is not reached
    unguarded = GreedyGuide(task, []).search(2000)  # the plan without the corridor rule
    assert violations(rules, task, [task.actions[a] for a in unguarded])
    assert not session.take(unguarded)
    assert session.plans_taken == 0
    assert session.take(plan) and session.plan(len(plan)) == plan


@pytest.mark.parametrize("solver", ["z3", "pysat"])
@pytest.mark.parametrize("odd", [True, False])
def test_phases_steer_the_model(solver, odd):
    s = SOLVERS[solver]()
    s.add([[1, 2, 3, 4, 5, 6]], 6)  # any nonempty assignment is a model
    s.set_phases([v if (v % 2 == 1) == odd else -v for v in range(1, 7)])
    assert s.solve([], None)
    assert s.true_among(range(1, 7)) == ({1, 3, 5} if odd else {2, 4, 6})


def test_z3_parameters_are_set_and_a_wrong_one_fails_at_once():
    """The SAT core's parameters (Z3Solver.PARAMS) reach the solver: with or without them
    the same clauses give the same answers, and a misspelt name is an error at the first
    call, not a silent default."""
    import z3

    from coast_z3.planners.sat.solvers import Z3Solver

    clauses = [[1, 2], [-1, 2], [1, -2], [-1, -2, 3]]
    for params in (None, {}):
        s = Z3Solver(params=params)
        s.add(clauses, 3)
        assert s.solve([], None) is True and s.true_among([1, 2, 3]) == {1, 2, 3}
        assert s.solve([-3], None) is False and s.failed_assumptions() == [-3]
    wrong = Z3Solver(params={"sat.no_such_parameter": 1})
    wrong.add(clauses, 3)
    with pytest.raises(z3.Z3Exception):
        wrong.solve([], None)


@pytest.mark.parametrize("seed", range(4))
def test_z3s_bare_sat_core_answers_as_its_finite_domain_solver_and_cadical(seed):
    """Z3's SAT solver on its own (``core="sat"``, the benchmark's reference) against QF_FD
    (the z3 backend's default: the same solver behind Z3's rewriting layers) and CaDiCaL, on
    an incremental session of random 3-CNF chunks near the threshold, each checked under
    assumptions: the same answers, models that satisfy every clause, and failed assumptions
    that are unsat on their own."""
    import random

    from coast_z3.planners.sat.solvers import PySatSolver, Z3Solver

    rng = random.Random(seed)
    solvers = [Z3Solver(core="sat"), Z3Solver(), PySatSolver()]
    assert solvers[0].core == "sat" and solvers[1].core == "fd"
    clauses: list[list[int]] = []
    num_vars = 0
    for _ in range(8):
        num_vars += 15
        chunk = [[rng.choice((-1, 1)) * rng.randint(1, num_vars) for _ in range(3)]
                 for _ in range(60)]
        clauses += chunk
        assumptions = [rng.choice((-1, 1)) * rng.randint(1, num_vars) for _ in range(4)]
        answers = []
        for s in solvers:
            s.add(chunk, num_vars)
            answer = s.solve(assumptions, None)
            answers.append(answer)
            if answer:
                true = s.true_among(range(1, num_vars + 1))
                assert all(any((lit > 0) == (abs(lit) in true) for lit in c) for c in clauses)
                assert all((a > 0) == (abs(a) in true) for a in assumptions)
            else:
                core = s.failed_assumptions()
                assert set(core) <= set(assumptions)
                check = PySatSolver()
                check.add(clauses, num_vars)
                assert check.solve(core, None) is False
        assert answers[0] == answers[1] == answers[2]


def test_z3_model_reads_call_z3_unchecked_and_still_raise_its_errors():
    """true_among calls Z3's C functions without the wrappers' check after each call; an
    error one of them leaves is raised at the end all the same."""
    import z3

    from coast_z3.planners.sat.solvers import Z3Solver, _raise_z3_error, _unchecked

    assert _unchecked(z3.Z3_get_symbol_int) is not z3.Z3_get_symbol_int
    ctx = z3.Context()
    _unchecked(z3.Z3_get_symbol_int)(ctx.ref(), z3.Z3_mk_string_symbol(ctx.ref(), "x"))
    with pytest.raises(z3.Z3Exception):
        _raise_z3_error(ctx.ref())
    s = Z3Solver()
    s.add([[1, -2], [2, 3], [-3]], 3)
    assert s.solve([], None)
    assert s.true_among([1, 2, 3]) == {1, 2} == s.true_among([3, 2, 1])


@pytest.mark.parametrize("seed", range(3))
def test_clauses_asserted_one_by_one_arrive_as_z3s_dimacs_reader_orders_them(seed):
    """Z3Solver asserts a small chunk through the C API in the order Z3's DIMACS reader
    would give: compared with what the reader itself asserts (the combined solver lists
    its assertions), and chunks it would simplify (a unit, a repeated variable) stay on
    the DIMACS path."""
    import random

    import z3

    from coast_z3.planners.sat.solvers import _as_read_from_dimacs

    def literal(term) -> int:
        if z3.is_not(term):
            return -literal(term.children()[0])
        return int(str(term).split("!")[1])

    rng = random.Random(seed)
    for _ in range(60):
        n = rng.randint(5, 30)
        clauses = [[v * rng.choice((-1, 1)) for v in rng.sample(range(1, n + 1),
                                                                   rng.choice((2, 2, 3, 4)))]
                   for _ in range(rng.randint(1, 40))]
        flat = [x for c in clauses for x in (*c, 0)]
        reader = z3.SolverFor("QF_BV", ctx=z3.Context())
        reader.from_string(f"p cnf {n} {len(clauses)}\n" + " ".join(map(str, flat)))
        read = [[literal(t) for t in (a.children() if z3.is_or(a) else [a])]
                for a in reader.assertions()]
        assert _as_read_from_dimacs(flat) == read
    assert _as_read_from_dimacs([1, 2, 0, 3, 0]) is None  # a unit
    assert _as_read_from_dimacs([1, -1, 2, 0]) is None  # a tautology


@pytest.mark.parametrize("encoding", ["seq", "exists"])
def test_small_chunks_through_the_c_api_leave_z3s_search_unchanged(monkeypatch, encoding):
    """Every chunk Z3Solver may assert one by one (forced here for all of them) gives the
    same plans, solver calls and conflicts as the DIMACS reader, replans included."""
    from coast_z3.planners.sat.solvers import Z3Solver

    domain = parse_domain(classical.domain_text("shelf"))
    problem = parse_problem(classical.shelf(5, seed=0), domain)
    rules = constraints_from_source(classical.SHELF_CORRIDOR, domain, problem)
    task = ground(domain, problem)
    runs = {}
    asserted = []
    one_by_one = Z3Solver._assert_clauses
    monkeypatch.setattr(Z3Solver, "_assert_clauses",
                        lambda self, clauses: (asserted.append(len(clauses)),
                                               one_by_one(self, clauses)))
    for cost in (0.0, 1e9):
        monkeypatch.setattr(Z3Solver, "ASSERT_US_PER_CLAUSE", cost)
        planner = create_planner("z3", encoding=encoding)
        first = planner.solve(task, rules)
        pick = next(a for a in first.plan if a.name == "pick")
        state = task.initial_state()
        for a in first.plan[:first.plan.index(pick)]:
            state = task.apply(a, state)
        c = ConstraintBuilder(domain, problem)  # a refinement failure learned, as in COAST
        on = [task.facts[f] for f in sorted(state) if task.facts[f].predicate == "on"]
        c.forbid(c.action(pick.name, *pick.args),
                 when=c.all_of(*(c.fact(x.predicate, *x.args) for x in on)), id="learned")
        second = planner.solve(task, rules.with_constraints(*c.build().constraints))
        assert second.status is PlanStatus.SOLVED and second.stats["reused_session"]
        runs[cost] = [([str(a) for a in r.plan], r.stats["solver_calls"], r.stats["conflicts"])
                      for r in (first, second)]
    assert runs[0.0] == runs[1e9]
    assert len(asserted) >= 3  # the session's chunks, the learned constraint's among them


def test_a_z3_planner_passes_its_parameters_and_pysat_refuses_them():
    from coast_z3.planners.base import PlannerError

    domain = parse_domain(classical.domain_text("shelf"))
    task = ground(domain, parse_problem(classical.shelf(4, seed=0), domain))
    own = create_planner("z3", z3_params={})
    assert own.solve(task).status is PlanStatus.SOLVED
    with pytest.raises(PlannerError, match="unknown Z3 SAT parameter 'sat.no_such_one'"):
        create_planner("z3", z3_params={"sat.no_such_one": 1})
    with pytest.raises(PlannerError, match="takes int"):
        create_planner("z3", z3_params={"sat.burst_search": True})
    assert create_planner("z3", z3_params={"sat.restart": "luby", "elim_vars": False})
    with pytest.raises(PlannerError, match="z3_params"):
        create_planner("pysat", z3_params={})
