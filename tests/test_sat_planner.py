"""The SAT/SMT planners: encodings, horizon schedules, recursive axioms, ∃-step linearisation."""

import pytest
from conftest import SMALL_CASES, load_case

from coast_z3.errors import PlannerError
from coast_z3.pddl import ground, parse_domain, parse_problem, validate_plan
from coast_z3.planners import PlanStatus, create_planner
from coast_z3.planners.sat.encoding import Encoding, Vars, at_most_one
from coast_z3.planners.sat.planner import horizons

SOLVERS = ["z3", "pysat"]
ENCODINGS = ["seq", "exists"]

# A robot moves between rooms through doors that it opens; where it can go is a recursive
# derived predicate over fluent facts. Rooms r2 and r3 are joined by an open door, but neither
# is reachable from r1 until a door is opened: Clark completion alone would let (reach r2) and
# (reach r3) support each other and "solve" the task with no action.
DOORS = """(define (domain doors) (:requirements :adl :derived-predicates)
  (:types room)
  (:predicates (at ?r - room) (door ?a ?b - room) (open ?a ?b - room) (reach ?r - room)
               (visited ?r - room))
  (:derived (reach ?r - room) (at ?r))
  (:derived (reach ?r - room) (exists (?s - room) (and (reach ?s) (open ?s ?r))))
  (:action open-door :parameters (?a ?b - room)
    :precondition (and (door ?a ?b) (at ?a) (not (open ?a ?b)))
    :effect (and (open ?a ?b) (open ?b ?a)))
  (:action go :parameters (?a ?b - room)
    :precondition (and (at ?a) (reach ?b) (not (= ?a ?b)))
    :effect (and (at ?b) (not (at ?a)) (visited ?b))))"""
DOORS_PROBLEM = """(define (problem d1) (:domain doors) (:objects r1 r2 r3 r4 - room)
  (:init (at r1) (door r1 r2) (door r2 r1) (door r2 r3) (door r3 r2) (open r2 r3) (open r3 r2)
         (door r3 r4) (door r4 r3))
  (:goal (and (visited r3) (reach r2))))"""


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("encoding", ENCODINGS)
@pytest.mark.parametrize("case", sorted(SMALL_CASES))
def test_plans_validate(solver, encoding, case):
    domain, problem = load_case(case, seed=1)
    planner = create_planner(solver, encoding=encoding)
    result = planner.solve(ground(domain, problem))
    assert result.status is PlanStatus.SOLVED, result.reason
    assert validate_plan(domain, problem, result.plan).valid


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("encoding", ENCODINGS)
def test_recursive_derived_predicates_are_founded(solver, encoding):
    domain = parse_domain(DOORS)
    problem = parse_problem(DOORS_PROBLEM, domain)
    task = ground(domain, problem)
    result = create_planner(solver, encoding=encoding).solve(task)
    assert result.status is PlanStatus.SOLVED
    check = validate_plan(domain, problem, result.plan)
    assert check.valid, check.message
    assert [a.name for a in result.plan][0] == "open-door"


@pytest.mark.parametrize("solver", SOLVERS)
def test_sequential_is_length_optimal_and_exists_is_shorter(solver):
    domain, problem = load_case("gripper-2")
    task = ground(domain, problem)
    seq = create_planner(solver, encoding="seq").solve(task)
    par = create_planner(solver, encoding="exists").solve(task)
    bfs = create_planner("bfs").solve(task)
    assert len(seq.plan) == len(bfs.plan) == seq.stats["horizon"]
    assert par.stats["horizon"] < seq.stats["horizon"]


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("schedule", ["linear", "geometric", "interleaved"])
@pytest.mark.parametrize("case", sorted(SMALL_CASES))
def test_schedules_find_valid_plans(schedule, case, solver):
    domain, problem = load_case(case, seed=3)
    task = ground(domain, problem)
    result = create_planner(solver, schedule=schedule).solve(task)
    assert validate_plan(domain, problem, result.plan).valid
    if schedule == "linear":  # step-optimal with the sequential encoding
        seq = create_planner(solver, schedule="linear", encoding="seq").solve(task)
        optimal = create_planner("bfs").solve(task)
        assert len(seq.plan) == len(optimal.plan) or task.uses_costs


def test_interleaved_schedule_solves_what_linear_cannot_in_time():
    """Gripper with 20 balls: the linear schedule is stuck proving short horizons
    unsatisfiable; interleaving horizons finds a plan (and elimination trims it)."""
    import time

    from coast_z3.domains import classical

    domain = parse_domain(classical.domain_text("gripper"))
    problem = parse_problem(classical.gripper(20), domain)
    task = ground(domain, problem)
    stuck = create_planner("pysat", schedule="linear").solve(task,
                                                             deadline=time.monotonic() + 2)
    assert stuck.status is PlanStatus.TIMEOUT
    result = create_planner("pysat").solve(task, deadline=time.monotonic() + 30)
    assert result.status is PlanStatus.SOLVED
    assert validate_plan(domain, problem, result.plan).valid
    assert len(result.plan) <= 70  # 59 is optimal; elimination removes the idle moves


def test_action_elimination_respects_constraints():
    from coast_z3.constraints import ConstraintBuilder
    from coast_z3.constraints.grounding import ground_constraints
    from coast_z3.domains import classical
    from coast_z3.planners.sat.postprocess import PlanChecker, eliminate_actions

    domain = parse_domain(classical.domain_text("shelf"))
    problem = parse_problem(classical.shelf(4, 0, boxed=False), domain)
    task = ground(domain, problem)
    index = {str(a): i for i, a in enumerate(task.actions)}
    b1 = next(a.args[1] for a in problem.init if a.predicate == "on" and a.args[0] == "b1")
    red = next(a.args[1] for a in problem.init if a.predicate == "on" and a.args[0] == "red")
    plan = [index[f"(pick b1 {b1})"], index[f"(place b1 {b1})"], index[f"(pick red {red})"],
            index["(place red t22)"]]
    assert eliminate_actions(task, plan) == plan[2:]
    c = ConstraintBuilder(domain, problem)
    c.before(c.action("pick", "b1"), c.action("pick", "red"))
    checker = PlanChecker(task, ground_constraints(c.build(), task))
    assert eliminate_actions(task, plan, checker) == plan
    assert eliminate_actions(task, plan, PlanChecker(task, (), opaque=True)) == plan


def test_horizon_schedules():
    assert list(horizons("linear", 4)) == [0, 1, 2, 3, 4]
    geometric = list(horizons("geometric", 20))
    assert geometric[0] == 0 and geometric[-1] == 20
    assert all(b > a for a, b in zip(geometric, geometric[1:]))
    assert len(geometric) < 12
    with pytest.raises(PlannerError, match="unknown horizon schedule"):
        create_planner("z3", schedule="bogus")


def test_unsolvable_within_horizon_and_unreachable_goal():
    from test_planners import UNSOLVABLE

    domain = parse_domain(UNSOLVABLE)
    problem = parse_problem("(define (problem x) (:domain u) (:goal (and (p) (q))))", domain)
    result = create_planner("z3", max_horizon=6).solve(ground(domain, problem))
    assert result.status is PlanStatus.UNSOLVABLE_WITHIN_HORIZON
    assert "up to 6 steps" in result.reason and "not a proof" in result.reason
    problem = parse_problem("(define (problem y) (:domain u) (:goal (and (q) (not (r)))))",
                            domain)
    result = create_planner("pysat").solve(ground(domain, problem))
    assert result.status is not PlanStatus.SOLVED


def test_unreachable_goal_is_reported_at_once():
    domain = parse_domain("""(define (domain u2) (:predicates (p) (q))
      (:action a :parameters () :precondition () :effect (p)))""")
    problem = parse_problem("(define (problem x) (:domain u2) (:goal (q)))", domain)
    result = create_planner("z3").solve(ground(domain, problem))
    assert result.status is PlanStatus.UNSOLVABLE and "relaxed" in result.reason


def test_conditional_add_wins_over_delete():
    text = """(define (domain cw) (:requirements :conditional-effects)
      (:predicates (p) (q) (g))
      (:action flip :parameters () :precondition ()
        :effect (and (not (p)) (when (q) (p)) (g))))"""
    domain = parse_domain(text)
    problem = parse_problem("(define (problem x) (:domain cw) (:init (p) (q)) "
                            "(:goal (and (g) (p))))", domain)
    for solver in SOLVERS:
        for encoding in ENCODINGS:
            result = create_planner(solver, encoding=encoding).solve(ground(domain, problem))
            assert result.status is PlanStatus.SOLVED and len(result.plan) == 1


def test_exists_step_orders_disablers_after_the_disabled():
    # a deletes what b needs: in one step b must come first
    text = """(define (domain ord) (:predicates (p) (x) (y))
      (:action a :parameters () :precondition () :effect (and (not (p)) (x)))
      (:action b :parameters () :precondition (p) :effect (y)))"""
    domain = parse_domain(text)
    problem = parse_problem("(define (problem o) (:domain ord) (:init (p)) "
                            "(:goal (and (x) (y))))", domain)
    task = ground(domain, problem)
    for solver in SOLVERS:
        result = create_planner(solver, encoding="exists").solve(task)
        assert result.stats["horizon"] == 1
        assert [a.name for a in result.plan] == ["b", "a"]
        assert validate_plan(domain, problem, result.plan).valid


def test_ladder_at_most_one_is_exact():
    from itertools import product

    from pysat.solvers import Solver

    for n in (2, 5, 6, 9):
        vars_ = Vars()
        lits = vars_.block(n)
        clauses = at_most_one(lits, vars_)
        for bits in product([0, 1], repeat=n):
            with Solver(name="cadical195", bootstrap_with=clauses) as solver:
                assumptions = [v if b else -v for v, b in zip(lits, bits)]
                assert solver.solve(assumptions=assumptions) == (sum(bits) <= 1)


def test_encoding_rejects_unknown_semantics():
    domain, problem = load_case("gripper-2")
    with pytest.raises(ValueError, match="unknown encoding"):
        Encoding(ground(domain, problem), "forall")


def _random_state(task, rng, steps):
    state = task.initial_state()
    for _ in range(steps):
        options = [a for a in task.actions if task.applicable(a, state)]
        if not options:
            break
        state = task.apply(rng.choice(options), state)
    return state


def _one_step_from(task, state, mutexes):
    """The ∃-step encoding of one step whose start is ``state`` (not the initial state)."""
    encoding = Encoding(task, "exists", mutexes)
    facts0 = encoding.initial()
    basic0 = {encoding.steps[0].facts[f] for f in encoding.basic}
    clauses = [c for c in facts0 if not (len(c) == 1 and abs(c[0]) in basic0)]
    clauses += [[encoding.steps[0].facts[f] if f in state else -encoding.steps[0].facts[f]]
                for f in encoding.basic]
    clauses += encoding.extend()
    return encoding, clauses


@pytest.mark.parametrize("pair_factor,solitary_above", [(0, 10**9), (10**9, 10**9), (2, 0)],
                         ids=["chains", "pairs", "solitary"])
@pytest.mark.parametrize("case", sorted(SMALL_CASES))
def test_every_exists_step_is_executable_in_its_order(case, pair_factor, solitary_above,
                                                      monkeypatch):
    """Enumerate the one-step models from random reachable states: each set of parallel
    actions, run one by one in the encoding's order, is applicable and reaches the model's
    successor state."""
    import random

    from pysat.solvers import Solver

    from coast_z3.pddl.invariants import mutex_groups

    monkeypatch.setattr(Encoding, "pair_factor", pair_factor)
    monkeypatch.setattr(Encoding, "solitary_above", solitary_above)
    domain, problem = load_case(case, seed=2)
    task = ground(domain, problem)
    rng = random.Random(case)
    multi_action_steps = 0
    for trial in range(4):
        state = _random_state(task, rng, trial * 3)
        encoding, clauses = _one_step_from(task, state, mutex_groups(task))
        actions = encoding.steps[0].actions
        after = encoding.steps[1].facts
        with Solver(name="cadical195", bootstrap_with=clauses) as solver:
            for _ in range(60):
                if not solver.solve():
                    break
                model = {lit for lit in solver.get_model() if lit > 0}
                chosen = [a for a in encoding.decode(model, 1)]
                current = state
                for a in chosen:
                    assert task.applicable(task.actions[a], current), (
                        [str(task.actions[x]) for x in chosen], str(task.actions[a]))
                    current = task.apply(task.actions[a], current)
                assert {f for f in encoding.basic if after[f] in model} == {
                    f for f in current if f not in task.derived}
                multi_action_steps += len(chosen) > 1
                solver.add_clause([-v for v in actions if v in model] +
                                  [v for v in actions if v not in model])
    assert multi_action_steps > 0 or case.startswith("blocksworld")  # one hand: sequential


def _one_step_models(task, state, mutexes):
    """Every set of actions one ∃-step may take from ``state`` (enumerated with CaDiCaL)."""
    from pysat.solvers import Solver

    encoding, clauses = _one_step_from(task, state, mutexes)
    actions = encoding.steps[0].actions
    found = set()
    with Solver(name="cadical195", bootstrap_with=clauses) as solver:
        while solver.solve():
            model = {lit for lit in solver.get_model() if lit > 0}
            found.add(frozenset(a for a, v in enumerate(actions) if v in model))
            solver.add_clause([-v for v in actions if v in model] +
                              [v for v in actions if v not in model])
    return found, encoding


@pytest.mark.parametrize("case", ["blocksworld-4", "gripper-2"])
def test_the_solitary_shortcut_allows_exactly_the_steps_the_full_analysis_allows(
        case, monkeypatch):
    """On big tasks (COAST's timestep rewrite) the ∃-step analysis leaves out the actions
    that always run alone and keeps them alone by one linear constraint; the steps it admits
    must be exactly those of the full interference analysis, no fewer (no plan lost) and no
    more. blocksworld: every action solitary (the hand); gripper: none is."""
    import random

    from coast_z3.pddl.invariants import mutex_groups

    domain, problem = load_case(case, seed=2)
    task = ground(domain, problem)
    mutexes = mutex_groups(task)
    rng = random.Random(case)
    for trial in range(3):
        state = _random_state(task, rng, trial * 2)
        monkeypatch.setattr(Encoding, "solitary_above", 10**9)
        full, _ = _one_step_models(task, state, mutexes)
        monkeypatch.setattr(Encoding, "solitary_above", 0)
        short, encoding = _one_step_models(task, state, mutexes)
        assert short == full and len(full) > 1
        if case.startswith("blocksworld"):
            assert len(encoding._alone) == len(task.actions)
            assert all(len(step) <= 1 for step in short)


@pytest.mark.parametrize("solver", SOLVERS)
def test_deadline_is_kept_inside_one_hard_solver_call(solver):
    """The pigeonhole formula with 11 pigeons is far beyond a second for CDCL: the answer
    must come near the deadline (PySAT's CaDiCaL cannot be interrupted, so it solves in
    conflict-budget slices and looks at the clock in between)."""
    import time

    from coast_z3.planners.sat.solvers import SOLVERS as BACKENDS

    pigeons, holes = 11, 10
    var = {(p, h): p * holes + h + 1 for p in range(pigeons) for h in range(holes)}
    clauses = [[var[(p, h)] for h in range(holes)] for p in range(pigeons)]
    clauses += [[-var[(p, h)], -var[(q, h)]] for h in range(holes)
                for p in range(pigeons) for q in range(p + 1, pigeons)]
    backend = BACKENDS[solver]()
    backend.add(clauses, len(var))
    start = time.monotonic()
    assert backend.solve([], start + 0.5) is None
    assert time.monotonic() - start < 2.0


def test_the_deadline_holds_while_the_encoding_is_built():
    """The ∃-step order of a large task (COAST's Shelf rewrite, 10.8k actions) took 306 s to
    build with no deadline check, so coast+z3 ran minutes past its limit; the encoding now
    stops at the deadline, and the half-built session is not kept."""
    import time

    from coast_z3.domains import classical
    from coast_z3.pddl import ground, parse_domain, parse_problem
    from coast_z3.planners.base import PlanStatus
    from coast_z3.planners.sat.planner import SatPlanner

    domain = parse_domain(classical.domain_text("blocksworld"))
    task = ground(domain, parse_problem(classical.blocksworld(6, 0), domain))
    planner = SatPlanner("pysat")
    late = planner.solve(task, deadline=time.monotonic() - 1.0)
    assert late.status is PlanStatus.TIMEOUT and "encoding" in late.reason
    assert planner.solve(task).status is PlanStatus.SOLVED


def _transitions(task, semantics, mutexes, shift, start_symmetry_at=None):
    """Every clause and step variable of 9 transitions, goals asked between them as the
    planner does (they allocate variables between the steps)."""
    encoding = Encoding(task, semantics, mutexes)
    encoding.shift_steps = shift
    out = [encoding.initial()]
    for t in range(9):
        if t == start_symmetry_at:
            out.append(encoding.start_symmetry())
        out.append(encoding.extend())
        out.append(encoding.goal(t + 1)[1])
    return out, encoding.steps, encoding._nonempty, encoding.vars.count


@pytest.mark.parametrize("semantics", ENCODINGS)
@pytest.mark.parametrize("case", ["shelf", "gripper", "doors"])
@pytest.mark.parametrize("start_symmetry_at", [None, 0, 4])
def test_a_shifted_transition_is_the_encoded_one(semantics, case, start_symmetry_at):
    """Transitions made by shifting a checked one (Encoding.extend) are the very clauses and
    variables encoding each one from the task gives, symmetry clauses switched on before
    the first step or midway included."""
    from coast_z3.domains import classical
    from coast_z3.pddl.invariants import mutex_groups

    if case == "doors":
        domain = parse_domain(DOORS)
        task = ground(domain, parse_problem(DOORS_PROBLEM, domain))
    else:
        domain = parse_domain(classical.domain_text(case))
        text = classical.shelf(5, 1) if case == "shelf" else classical.gripper(3)
        task = ground(domain, parse_problem(text, domain))
    mutexes = mutex_groups(task)
    shifted = _transitions(task, semantics, mutexes, True, start_symmetry_at)
    encoded = _transitions(task, semantics, mutexes, False, start_symmetry_at)
    assert shifted == encoded
    encoding = Encoding(task, semantics, mutexes)
    encoding.initial()
    for _ in range(5):
        encoding.extend()
    assert encoding._template is not None and encoding._template.valid  # it was used
