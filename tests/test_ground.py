"""Grounding: compared with a brute-force grounder, and with the lifted semantics state by state."""

import dataclasses
import itertools
import random
import time

import pytest
from conftest import SMALL_CASES, load_case
from test_parser import FULL, PROBLEM

from coast_z3.domains import classical
from coast_z3.errors import GroundingError, PDDLSemanticError
from coast_z3.pddl import Simulator, ground, parse_domain, parse_problem
from coast_z3.pddl.model import (
    Add,
    And,
    AndEffect,
    Atom,
    Delete,
    Equal,
    Exists,
    Falsity,
    ForAll,
    ForAllEffect,
    Imply,
    IncreaseCost,
    Not,
    Or,
    Truth,
    When,
)
from coast_z3.pddl.task import AUX_PREFIX

# --------------------------------------------------------------------------- brute force


class BruteForce:
    """Relaxed reachability over the full cross product: slow, obvious, independent."""

    def __init__(self, domain, problem):
        self.domain, self.problem = domain, problem
        self.sim = Simulator(domain, problem)
        changed = set()
        for action in domain.actions:
            self._effects(action.effect, {}, changed_predicates=changed)
        self.fluent = changed
        self.init = set(problem.init)
        self.reached = set(problem.init)
        self.constant: set[Atom] = set()

    def _effects(self, effect, binding, changed_predicates=None, out=None, relaxed=False):
        if isinstance(effect, AndEffect):
            for part in effect.effects:
                self._effects(part, binding, changed_predicates, out, relaxed)
        elif isinstance(effect, (Add, Delete)):
            if changed_predicates is not None:
                changed_predicates.add(effect.atom.predicate)
            if out is not None:
                atom = Atom(effect.atom.predicate,
                            tuple(binding.get(t, t) for t in effect.atom.args))
                out.append((isinstance(effect, Add), atom))
        elif isinstance(effect, When):
            if changed_predicates is not None:
                self._effects(effect.effect, binding, changed_predicates, None)
            if out is not None and self.relaxed(effect.condition, binding, True):
                self._effects(effect.effect, binding, None, out, relaxed)
        elif isinstance(effect, ForAllEffect):
            if out is None:
                self._effects(effect.effect, binding, changed_predicates, None)
                return
            for inner in self.bindings(effect.variables, binding):
                self._effects(effect.effect, inner, None, out, relaxed)
        else:
            assert isinstance(effect, IncreaseCost)

    def bindings(self, variables, binding):
        for values in itertools.product(*(self.sim.objects_of(v.types) for v in variables)):
            inner = dict(binding)
            inner.update(zip([v.name for v in variables], values))
            yield inner

    def relaxed(self, cond, b, positive):
        if isinstance(cond, Atom):
            atom = Atom(cond.predicate, tuple(b.get(t, t) for t in cond.args))
            if atom in self.constant:
                return positive
            if cond.predicate not in self.fluent and cond.predicate not in \
                    self.domain.derived_predicates:
                return (atom in self.init) == positive
            return atom in self.reached if positive else True
        if isinstance(cond, Equal):
            return (b.get(cond.left, cond.left) == b.get(cond.right, cond.right)) == positive
        if isinstance(cond, Not):
            return self.relaxed(cond.operand, b, not positive)
        if isinstance(cond, (And, Or)):
            parts = [self.relaxed(c, b, positive) for c in cond.operands]
            return all(parts) if isinstance(cond, And) == positive else any(parts)
        if isinstance(cond, Imply):
            return self.relaxed(Or((Not(cond.antecedent), cond.consequent)), b, positive)
        if isinstance(cond, (Exists, ForAll)):
            parts = [self.relaxed(cond.body, inner, positive)
                     for inner in self.bindings(cond.variables, b)]
            return any(parts) if isinstance(cond, Exists) == positive else all(parts)
        if isinstance(cond, Truth):
            return positive
        if isinstance(cond, Falsity):
            return not positive
        raise TypeError(cond)

    def instances(self):
        for action in self.domain.actions:
            for binding in self.bindings(action.parameters, {}):
                yield action, binding

    def run(self):
        changed = True
        while changed:
            changed = False
            new = set()
            for action, binding in self.instances():
                if self.relaxed(action.precondition, binding, True):
                    out = []
                    self._effects(action.effect, binding, out=out)
                    new.update(atom for add, atom in out if add)
            for axiom in self.domain.axioms:
                for binding in self.bindings(axiom.parameters, {}):
                    if self.relaxed(axiom.condition, binding, True):
                        new.add(Atom(axiom.name, tuple(binding[p.name]
                                                       for p in axiom.parameters)))
            if not new <= self.reached:
                self.reached |= new
                changed = True
        reachable = [(a, b) for a, b in self.instances()
                     if self.relaxed(a.precondition, b, True)]
        deleted = set()
        for action, binding in reachable:
            out = []
            self._effects(action.effect, binding, out=out)
            deleted.update(atom for add, atom in out if not add)
        self.constant = {a for a in self.init if a.predicate in self.fluent and a not in deleted}
        return {(a.name, tuple(b[p.name] for p in a.parameters)) for a, b in reachable
                if self.relaxed(a.precondition, b, True)}


CASES = sorted(SMALL_CASES) + ["full"]


def _load(name, seed=0):
    if name == "full":
        domain = parse_domain(FULL)
        return domain, parse_problem(PROBLEM, domain)
    return load_case(name, seed)


@pytest.mark.parametrize("name", CASES)
@pytest.mark.parametrize("seed", [0, 1])
def test_same_actions_as_brute_force(name, seed):
    domain, problem = _load(name, seed)
    task = ground(domain, problem)
    ours = {(a.name, a.args) for a in task.actions}
    assert ours == BruteForce(domain, problem).run()


# --------------------------------------------------------------------------- semantics


def _lifted_applicable(sim: Simulator, domain) -> set:
    found = set()
    for action in domain.actions:
        for values in itertools.product(*(sim.objects_of(p.types) for p in action.parameters)):
            if sim.why_not((action.name, values)) is None:
                found.add((action.name, tuple(values)))
    return found


@pytest.mark.parametrize("name", CASES)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_ground_semantics_match_lifted_on_random_walks(name, seed):
    domain, problem = _load(name, seed)
    task = ground(domain, problem)
    sim = Simulator(domain, problem)
    rng = random.Random(seed)
    state = task.initial_state()
    for _ in range(25):
        basic = {task.facts[f] for f in state if f not in task.derived}
        assert basic | task.static_atoms == sim.state | task.static_atoms
        assert basic >= sim.state - task.static_atoms
        derived = {task.facts[f] for f in state if f in task.derived
                   and not task.facts[f].predicate.startswith(AUX_PREFIX)}
        lifted_derived = {a for a in sim.derived_atoms() if a in task.fact_index}
        assert derived == lifted_derived
        assert task.goal_reached(state) == (sim.goal_failure() is None)
        applicable = [a for a in task.actions if task.applicable(a, state)]
        assert {(a.name, a.args) for a in applicable} == _lifted_applicable(sim, domain)
        if not applicable:
            break
        action = rng.choice(applicable)
        state = task.apply(action, state)
        assert sim.apply((action.name, action.args)) is None


# --------------------------------------------------------------------------- details


def test_static_facts_are_pruned():
    domain, problem = load_case("logistics-2-2")
    task = ground(domain, problem)
    assert all(f.predicate != "in-city" for f in task.facts)
    assert Atom("in-city", ("apt1", "city1")) in task.static_atoms
    # no drive between cities: in-city is static and joins the parameters
    for action in task.actions:
        if action.name == "drive":
            _, start, end, city = action.args
            assert Atom("in-city", (start, city)) in task.static_atoms
            assert Atom("in-city", (end, city)) in task.static_atoms


def test_never_deleted_fluents_become_constant():
    text = """(define (domain c) (:predicates (p) (q) (r))
      (:action a :parameters () :precondition (and (p) (not (r))) :effect (and (p) (q)))
      (:action b :parameters () :precondition (r) :effect (r)))"""
    domain = parse_domain(text)
    task = ground(domain, parse_problem("(define (problem x) (:domain c) (:init (p)) "
                                        "(:goal (q)))", domain))
    assert Atom("p", ()) in task.static_atoms
    assert [a.name for a in task.actions] == ["a"]  # b needs (r), which is never reached
    assert task.actions[0].pre_pos == () and task.actions[0].pre_neg == ()


def test_disjunction_becomes_auxiliary_axioms():
    text = """(define (domain o) (:predicates (p) (q) (g))
      (:action set-p :parameters () :precondition () :effect (and (p) (not (q))))
      (:action set-q :parameters () :precondition () :effect (and (q) (not (p))))
      (:action finish :parameters () :precondition (or (p) (q)) :effect (g)))"""
    domain = parse_domain(text)
    task = ground(domain, parse_problem("(define (problem x) (:domain o) (:goal (g)))", domain))
    finish = next(a for a in task.actions if a.name == "finish")
    (aux,) = finish.pre_pos
    assert task.facts[aux].predicate.startswith(AUX_PREFIX) and aux in task.derived
    bodies = sorted(tuple(task.facts[f].predicate for f in x.body_pos)
                    for x in task.axioms if x.head == aux)
    assert bodies == [("p",), ("q",)]


def test_unreachable_goal_is_never_satisfied():
    text = """(define (domain u) (:predicates (p) (q))
      (:action a :parameters () :precondition () :effect (p)))"""
    domain = parse_domain(text)
    task = ground(domain, parse_problem("(define (problem x) (:domain u) (:goal (q)))", domain))
    assert not task.goal_reached(task.initial_state())
    (goal,) = task.goal_pos
    assert goal in task.derived and not any(x.head == goal for x in task.axioms)


def test_missing_cost_value_is_a_grounding_error():
    domain = parse_domain(classical.domain_text("briefcase"))
    text = classical.briefcase(3, 1, 0)
    text = "\n".join(line for line in text.splitlines() if "(length l1 l2)" not in line)
    with pytest.raises(GroundingError, match=r"\(length l1 l2\) has no value"):
        ground(domain, parse_problem(text, domain))


def test_unstratifiable_axioms_are_rejected():
    text = """(define (domain s) (:predicates (a) (b))
      (:derived (a) (not (b))) (:derived (b) (not (a))))"""
    domain = parse_domain(text)
    with pytest.raises(PDDLSemanticError, match="not stratifiable"):
        ground(domain, parse_problem("(define (problem x) (:domain s) (:goal (a)))", domain))


def test_costs_from_functions():
    domain = parse_domain(classical.domain_text("briefcase"))
    problem = parse_problem(classical.briefcase(3, 1, 4), domain)
    task = ground(domain, problem)
    lengths = dict(problem.init_numeric)
    for action in task.actions:
        if action.name == "move":
            assert action.cost == next(v for k, v in lengths.items() if k.args == action.args)
        else:
            assert action.cost == 1.0


def test_grounding_thirty_blocks_makes_every_reachable_action():
    domain = parse_domain(classical.domain_text("blocksworld"))
    problem = parse_problem(classical.blocksworld(30, 0), domain)
    task = ground(domain, problem)
    # pick/put per block, stack/unstack per ordered pair (x = y is relaxed-reachable: no =)
    assert len(task.actions) == 2 * 30 + 2 * 30 * 30
    # its speed is measured in benchmarks/frontend.py (a wall-clock bound here failed at load 9)


def _unsafe_pose_task(blocks: int):
    """The toy line's optimistic task: an axiom whose parameters only its ``exists`` binds."""
    from coast_z3.domains import toy
    from coast_z3.streams.problem import load, optimistic_problem

    loaded = load(toy.problem(blocks, 0))
    problem, _ = optimistic_problem(loaded)
    return loaded.domain, problem


def test_an_axiom_is_joined_on_the_atoms_inside_its_exists():
    # (:derived (UnsafePose ?b ?p) (exists (?b2 ?p2) (and (Pose ?b ?p) ...))): before, ?b and
    # ?p were enumerated over every object pair (2361 candidates at 8 blocks, 0.5 s)
    domain, problem = _unsafe_pose_task(8)
    task = ground(domain, problem)
    objects = len(problem.objects) + len(domain.constants)
    assert task.stats.candidate_actions < objects * 4


def _count_bindings(monkeypatch, cls, method: str) -> list:
    """Wrap a binding generator of ``cls``: the list fills with every binding it yields."""
    seen: list = []
    original = getattr(cls, method)

    def counting(self, variables, binding):
        for found in original(self, variables, binding):
            seen.append(found)
            yield found

    monkeypatch.setattr(cls, method, counting)
    return seen


def test_the_validator_tries_an_axiom_on_the_atoms_inside_its_exists(monkeypatch):
    from coast_z3.pddl import validate

    domain, problem = _unsafe_pose_task(6)
    tried = _count_bindings(monkeypatch, validate._Evaluator, "bindings")
    derived = Simulator(domain, problem).derived_atoms()
    assert not derived  # optimistically every pose is collision-free
    objects = len(problem.objects) + len(domain.constants)
    assert len(tried) < objects  # was objects squared: every (?b, ?p) pair


IMPLY_DOMAIN = """(define (domain imply-guard) (:requirements :strips :adl)
  (:predicates (pose ?b ?p) (atpose ?b ?p) (cfree ?b ?p ?b2 ?p2) (holding ?b) (free))
  (:action place :parameters (?b ?p)
    :precondition (and (holding ?b) (pose ?b ?p)
                       (forall (?b2 ?p2) (imply (and (pose ?b2 ?p2) (atpose ?b2 ?p2))
                                                (cfree ?b ?p ?b2 ?p2))))
    :effect (and (atpose ?b ?p) (not (holding ?b)))))"""


def _imply_problem(n: int) -> str:
    objects = " ".join([f"b{i}" for i in range(n)] + [f"p{i}" for i in range(n)])
    init = [f"(pose b{i} p{i})" for i in range(n)] + [f"(atpose b{i} p{i})" for i in range(1, n)]
    init += ["(holding b0)"] + [f"(cfree b0 p0 b{i} p{i})" for i in range(2, n)]
    return (f"(define (problem g) (:domain imply-guard) (:objects {objects}) "
            f"(:init {' '.join(init)}) (:goal (atpose b0 p0)))")


def test_a_universal_over_an_implied_conjunction_joins_its_static_guard(monkeypatch):
    # continuous_tamp's place: (forall (?b2 ?p2) (imply (and (Pose ?b2 ?p2) (AtPose ...)) ...))
    # is (or (or (not Pose) (not AtPose)) CFree) in NNF: the guard sat one level down, and
    # every object pair was enumerated (1.2 s of a 1.5 s solve, re-paid on each replan)
    import importlib

    grounding = importlib.import_module("coast_z3.pddl.ground")  # the module, not ground()
    domain = parse_domain(IMPLY_DOMAIN)
    problem = parse_problem(_imply_problem(30), domain)
    pairs = _count_bindings(monkeypatch, grounding._Grounder, "_quantified")
    task = ground(domain, problem)
    assert len(pairs) < 30 * 30 / 4  # the pose atoms per candidate, not 60 x 60 objects
    # b1 at p1 collides (no cfree) and never moves: the placement is impossible
    assert not [a for a in task.actions if a.name == "place" and a.args == ("b0", "p0")]
    free = problem.init + (Atom("cfree", ("b0", "p0", "b1", "p1")),)
    task = ground(domain, dataclasses.replace(problem, init=free))
    assert [a.args for a in task.actions if a.name == "place"] == [("b0", "p0")]


def test_grounding_stops_at_its_deadline():
    """A deadline is checked between batches of candidate bindings (COAST's timestep
    rewrite of 2048 timesteps takes ~8 s to ground here: it must not overrun a time limit)."""
    from coast_z3.domains import toy
    from coast_z3.errors import GroundingTimeout
    from coast_z3.refine.coast import coast_rewrite
    from coast_z3.streams.problem import load, optimistic_problem

    loaded = load(toy.benchmark_problem(5))
    problem, _ = optimistic_problem(loaded)
    rewritten = coast_rewrite(loaded.domain, problem, [], timesteps=2048)
    start = time.monotonic()
    with pytest.raises(GroundingTimeout, match="deadline"):
        ground(*rewritten, deadline=start + 0.2)
    assert time.monotonic() - start < 10
    small = coast_rewrite(loaded.domain, problem, [], timesteps=4)
    assert ground(*small, deadline=time.monotonic() + 60).actions  # in time: the task


def test_each_grounding_pass_is_timed():
    domain = parse_domain(FULL)
    task = ground(domain, parse_problem(PROBLEM, domain))
    times = task.stats.pass_times
    assert list(times) == ["normalize", "relax", "instantiate", "prune", "index"]
    assert all(t >= 0 for t in times.values())
    assert sum(times.values()) <= task.stats.time_s + 1e-6


def _ground_both(domain, problem, monkeypatch):
    from coast_z3.pddl.ground import _Grounder

    tasks = {}
    for semi in (False, True):
        monkeypatch.setattr(_Grounder, "semi_naive", semi)
        tasks[semi] = ground(domain, problem)
    return tasks[False], tasks[True]


def _signature(task):
    return ({(a.name, a.args, a.pre_pos, a.pre_neg, a.add, a.delete) for a in task.actions},
            task.facts, task.init, task.goal_pos, task.goal_neg)


@pytest.mark.parametrize("name", CASES)
def test_semi_naive_rounds_ground_the_same_task(name, monkeypatch):
    """Semi-naive relaxation (a round joins only through the atoms the last round reached)
    gives exactly the task of full rounds."""
    domain, problem = _load(name, 1)
    full, semi = _ground_both(domain, problem, monkeypatch)
    assert _signature(full) == _signature(semi)
    assert full.stats.bindings_enumerated >= semi.stats.bindings_enumerated


def test_a_timestep_rewrite_grounds_in_linear_work(monkeypatch):
    """COAST's timestep rewrite reaches one clock atom per round; full rounds re-joined every
    binding each round (quadratic: 128 timesteps of the toy took 18 s, 0.6 s semi-naive).
    The candidate bindings looked at must grow about linearly with the timesteps, and the
    task be the same."""
    from coast_z3.domains import toy
    from coast_z3.refine.coast import coast_rewrite
    from coast_z3.streams.problem import load, optimistic_problem

    loaded = load(toy.benchmark_problem(5))
    problem, _ = optimistic_problem(loaded)
    counts = {}
    for n in (16, 32):
        full, semi = _ground_both(*coast_rewrite(loaded.domain, problem, [], timesteps=n),
                                  monkeypatch)
        assert _signature(full) == _signature(semi)
        counts[n] = (full.stats.bindings_enumerated, semi.stats.bindings_enumerated)
    assert counts[32][1] < 2.5 * counts[16][1]  # linear, semi-naive
    assert counts[32][0] > 3 * counts[16][0]  # quadratic, full rounds
