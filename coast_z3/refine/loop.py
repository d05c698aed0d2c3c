"""Plan, refine, learn: the ``incremental`` method on one ground optimistic task.

The optimistic task is ground once; its objects are the interned values and the optimistic
outputs of stream instances. Each iteration asks the planner (the same live SAT session every
time) for a plan under the constraints learned so far, computes its stream plan, and samples
it in order, binding optimistic outputs to real values. A stream instance that yields nothing
within its attempts is a *refinement failure*: the action that first relies on one of its
certified facts, in the symbolic state where the plan applies it, is blocked (``forbid(action,
when=that state)``), and the planner is asked again. Success returns the plan over real values.
"""

from __future__ import annotations

import heapq
import itertools
import logging
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

from ..constraints.builder import ConstraintBuilder
from ..constraints.model import ConstraintSet
from ..errors import ConstraintError, StreamFunctionError
from ..pddl.ground import ground
from ..pddl.model import Atom, FunctionTerm, Problem, TypedName
from ..pddl.validate import validate_plan
from ..planners import create_planner
from ..streams.generator import WildOutput, get_next
from ..streams.language import Action
from ..streams.optimistic import StreamResult, is_rule, relied_atoms, stream_plan
from ..streams.problem import LoadedProblem, optimistic_problem
from .methods import IncrementalMethod, Method
from .phases import PhaseClock

#: ``coast-z3 -v`` shows the loop at INFO: each plan, stream failure and constraint learned
LOG = logging.getLogger("coast_z3.refine")


def plan_text(plan, limit: int = 8) -> str:
    """A symbolic plan in one line, for the log."""
    steps = [f"({name} {' '.join(args)})" for name, args in plan[:limit]]
    more = f" ... ({len(plan)} steps)" if len(plan) > limit else ""
    return " ".join(steps) + more


@dataclass(frozen=True, slots=True)
class RefinementFailure:
    """Why a plan did not refine: the stream instance that produced nothing, where it was
    needed, and the symbolic state there (what the learned block is built from)."""

    stream: str
    inputs: tuple[Any, ...]
    step: int
    action: tuple[str, tuple[str, ...]]
    state: frozenset[Atom]
    reason: str
    plan: tuple[tuple[str, tuple[str, ...]], ...] = ()  # the symbolic plan that failed
    # the partial bindings when it failed: optimistic object -> the real value bound to it
    bindings: tuple[tuple[str, Any], ...] = ()
    # the part of ``state`` the failed instance depends on (see :func:`relevant_state`):
    # what the learned state-action block is conditioned on
    relevant: frozenset[Atom] = frozenset()


@dataclass
class RefinementResult:
    plan: list[Action] | None
    status: str  # "solved", "unsolvable", "timeout", "failure-limit", "interrupted", "error"
    reason: str
    failures: list[RefinementFailure] = field(default_factory=list)
    stats: dict[str, Any] = field(default_factory=dict)


class _Samplers:
    """One generator per (stream, real inputs), kept across iterations (no resampling of
    what already failed or succeeded unless asked for more)."""

    def __init__(self, loaded: LoadedProblem, attempts: int, fail_fast: bool = False,
                 deadline: float | None = None) -> None:
        self.loaded = loaded
        self.attempts = attempts
        self.fail_fast = fail_fast
        self.deadline = deadline
        self.errors: list[dict[str, Any]] = []
        self.generators: dict[tuple, Iterator] = {}
        self.enumerated: set[tuple] = set()
        self.outputs: dict[tuple, list[tuple]] = {}
        self.calls = 0
        self.discarded = 0
        self.time_s = 0.0
        # per stream: [draws, draws that produced output, seconds]
        self.per_stream: dict[str, list] = {}
        self.wild_facts: list[tuple[str, tuple]] = []

    def _unwrap(self, stream: str, output) -> tuple:
        """An output tuple; a ``WildOutput`` gives its values, and its extra facts are kept
        (``wild_facts``: true facts about real values, reported with the solution)."""
        if isinstance(output, WildOutput):
            self.wild_facts.extend((stream, tuple(fact)) for fact in output.facts)
            return tuple(output.values)
        return tuple(output)

    def record(self, stream: str, produced: bool, seconds: float) -> None:
        entry = self.per_stream.setdefault(stream, [0, 0, 0.0])
        entry[0] += 1
        entry[1] += int(produced)
        entry[2] += seconds

    def expected_cost(self, result: StreamResult) -> tuple[bool, float]:
        """COAST's stream order: streams that have failed before first, cheapest expected
        cost (success rate x mean time) first among them; untried streams count as sure."""
        draws, successes, seconds = self.per_stream.get(result.stream.name, (0, 0, 0.0))
        if not draws:
            return (True, 0.0)
        rate = successes / draws
        return (rate >= 1.0, rate * seconds / draws)

    def summary(self) -> dict[str, Any]:
        """What sampling did, for a result's stats (every refinement loop reports this)."""
        return {"sampling_time_s": self.time_s, "stream_errors": self.errors,
                "streams": self.report(), "wild_facts": [fact for _, fact in self.wild_facts],
                "stream_calls": self.calls, "samples_discarded": self.discarded}

    def report(self) -> dict[str, dict[str, float]]:
        return {name: {"attempts": d, "successes": k, "time_s": round(t, 6)}
                for name, (d, k, t) in sorted(self.per_stream.items())}

    @staticmethod
    def key(stream: str, inputs: tuple[str, ...], fluents: frozenset[Atom] | None) -> tuple:
        return (stream, inputs) if fluents is None else (stream, inputs, fluents)

    def first(self, stream: str, inputs: tuple[str, ...],
              fluents: frozenset[Atom] | None = None, index: int = 0) -> tuple | None:
        """Output tuple number ``index`` of the instance, drawing (up to ``attempts`` times)
        until there is one. Outputs are kept: a pose that collides in one state may be fine
        in the next. A fluent stream gets ``fluents=``: the state's facts over its declared
        predicates, as value tuples; each distinct fluent state is its own instance."""
        if is_rule(stream):
            return ()  # a :rule's facts follow from its premises: nothing to evaluate
        key = self.key(stream, inputs, fluents)
        if len(self.outputs.get(key, ())) > index:
            return self.outputs[key][index]
        if key in self.enumerated:
            return None
        values = [self.loaded.session.value(x) for x in inputs]
        start = time.perf_counter()
        try:
            generator = self.generators.get(key)
            if generator is None:
                fn: Callable = self.loaded.stream_map[stream]
                if fluents is None:
                    generator = iter(fn(*values))
                else:
                    value = self.loaded.session.value
                    facts = [(a.predicate, *(value(x) for x in a.args))
                             for a in sorted(fluents, key=str)]
                    generator = iter(fn(*values, fluents=facts))
                self.generators[key] = generator
            for _ in range(self.attempts):
                if self.deadline is not None and time.monotonic() > self.deadline:
                    return None  # a generator that never yields is bounded by the budget
                self.calls += 1
                drawn = time.perf_counter()
                batch, done = get_next(generator)
                if isinstance(batch, WildOutput):  # a whole step as one WildOutput: its
                    # values are the step's output tuples (PDDLStream's list-fn shape)
                    self.wild_facts.extend((stream, tuple(f)) for f in batch.facts)
                    batch = list(batch.values)
                self.record(stream, bool(batch), time.perf_counter() - drawn)
                if batch is None:
                    batch = []
                if not isinstance(batch, (list, tuple)):
                    raise TypeError(f"a stream function must yield lists of output tuples, "
                                    f"got {type(batch).__name__}")
                if batch:
                    self.outputs.setdefault(key, []).extend(self._unwrap(stream, o)
                                                            for o in batch)
                    if len(self.outputs[key]) > index:
                        return self.outputs[key][index]
                    continue
                if done:
                    self.enumerated.add(key)
                    return None
            return None
        except Exception as exc:  # the user's stream code: report it, count a failed sample
            if self.fail_fast:
                raise StreamFunctionError(f"stream {stream!r} raised {type(exc).__name__}: "
                                          f"{exc} on inputs {values!r}") from exc
            self.errors.append({"stream": stream, "inputs": repr(values),
                                "error": f"{type(exc).__name__}: {exc}"})
            self.enumerated.add(key)
            return None
        finally:
            self.time_s += time.perf_counter() - start


def _instance_key(loaded: LoadedProblem, plan, states, result: StreamResult,
                  bindings: dict[str, str], samplers: _Samplers
                  ) -> tuple[tuple, tuple[str, ...], frozenset[Atom] | None]:
    """The sampler key of ``result`` under ``bindings``, with what it is made of: the real
    inputs and, for a fluent stream, the facts over its fluent predicates in the state where
    it is used (None otherwise)."""
    inputs = tuple(bindings.get(x, x) for x in result.inputs)
    fluents = None
    if result.stream.fluents:
        at = states[_first_use(loaded, plan, result, states)]
        fluents = frozenset(Atom(a.predicate, tuple(bindings.get(x, x) for x in a.args))
                            for a in at if a.predicate in result.stream.fluents)
    return samplers.key(result.stream.name, inputs, fluents), inputs, fluents


def backend_stats(task_planner) -> dict[str, str]:
    """``{"backend": ...}`` when the planner chose one (``auto``), else nothing."""
    backend = getattr(task_planner, "last_backend", None)
    return {} if backend is None else {"backend": backend}


def _bind(loaded: LoadedProblem, plan, states, ordered: list[StreamResult],
          samplers: _Samplers, resamples: int, budget_s: float | None = None,
          choice: dict[tuple, int] | None = None
          ) -> tuple[dict[str, str], StreamResult | None]:
    """Bind the stream plan's optimistic outputs to real values, in order. When a result
    fails and one of its inputs was sampled in this pass, the pass is retried with that
    instance's next output (drawn if needed): a colliding pose is a bad sample here, not yet
    a reason to block the action. Retries stop after ``resamples`` passes or, with
    ``budget_s`` (COAST's adaptive sampling), when that many seconds are spent (one pass at
    least). ``choice`` (which output of each instance to use next) may persist across calls,
    so a plan refined again continues with new samples. Returns the bindings and the result
    that failed (None: success)."""
    choice = {} if choice is None else choice
    failed: StreamResult | None = None
    bindings: dict[str, str] = {}
    cause: tuple[dict[str, str], StreamResult] | None = None  # the first failure: reported
    began = time.perf_counter()
    for passes in itertools.count(1):
        bindings = {}
        used: dict[str, tuple] = {}  # optimistic output -> the sampler key that bound it
        failed = None
        for result in ordered:
            key, inputs, fluents = _instance_key(loaded, plan, states, result, bindings,
                                                 samplers)
            outputs = samplers.first(result.stream.name, inputs, fluents,
                                     choice.get(key, 0) + result.copy)
            if outputs is None or len(outputs) != len(result.outputs):
                failed = result
                break
            for name, value in zip(result.outputs, outputs):
                bindings[name] = loaded.session.intern(value)
                used[name] = key
        if failed is None:
            return bindings, None
        if cause is None:
            cause = (bindings, failed)
        producers = [used[x] for x in failed.inputs if x in used]
        if not producers:
            break
        choice[producers[-1]] = choice.get(producers[-1], 0) + 1  # its next sample
        samplers.discarded += 1
        if budget_s is None and passes >= max(1, resamples):
            break
        if budget_s is not None and time.perf_counter() - began > budget_s:
            break
        if samplers.deadline is not None and time.monotonic() > samplers.deadline:
            break
    return cause if cause is not None else (bindings, failed)


def _bind_queue(loaded: LoadedProblem, plan, states, ordered: list[StreamResult],
                samplers: _Samplers, budget_s: float, next_index: dict[tuple, int]
                ) -> tuple[dict[str, str], StreamResult | None]:
    """COAST's binding queue: best-first over partial bindings of the stream plan.

    An entry is (bindings so far, the index of the next result to sample). The entry whose
    next instance has been sampled least goes first, then the one with fewer results to go,
    then the newest (COAST's ``PrioritizedBindings``). Popping samples that instance once
    more (``next_index`` per instance, kept across calls: a plan met again gets new samples);
    an output is pushed one step further, and the entry goes back for another sample while
    its instance can still produce. It stops at a complete binding, an empty queue, or when
    ``budget_s`` is spent once every instance of the plan has been tried. Returns the bindings
    and, on failure, the deepest result that could not be bound."""
    if not ordered:
        return {}, None
    counter = itertools.count()
    tries: dict[tuple, int] = {}
    queue: list[tuple] = []
    deepest: tuple[int, StreamResult] | None = None
    began = time.perf_counter()

    def key_of(index: int, bindings: dict[str, str]) -> tuple:
        return _instance_key(loaded, plan, states, ordered[index], bindings, samplers)[0]

    def push(index: int, bindings: dict[str, str]) -> None:
        key = key_of(index, bindings)
        heapq.heappush(queue, (tries.get(key, 0), len(ordered) - index, -next(counter),
                               index, bindings))

    push(0, {})
    while queue:
        _, _, _, index, bindings = heapq.heappop(queue)
        result = ordered[index]
        key, inputs, fluents = _instance_key(loaded, plan, states, result, bindings, samplers)
        if tries.get(key, 0) and time.perf_counter() - began > budget_s:
            break  # out of budget, and this instance has had its chance
        if samplers.deadline is not None and time.monotonic() > samplers.deadline:
            break
        tries[key] = tries.get(key, 0) + 1
        draw = next_index.get(key, 0) if result.stream.outputs else 0
        next_index[key] = draw + 1
        outputs = samplers.first(result.stream.name, inputs, fluents, draw)
        if outputs is not None and len(outputs) == len(result.outputs):
            grown = dict(bindings)
            for name, value in zip(result.outputs, outputs):
                grown[name] = loaded.session.intern(value)
            if index + 1 == len(ordered):
                return grown, None
            push(index + 1, grown)
        elif deepest is None or index >= deepest[0]:
            deepest = (index, result)
            samplers.discarded += 1
        if result.stream.outputs and key not in samplers.enumerated:
            push(index, bindings)  # this instance may still give something else
    failed = deepest[1] if deepest is not None else ordered[0]
    return {}, failed


def _states(task, plan) -> list[set[Atom]]:
    """The facts true before each step (and after the last), static ones included."""
    static = set(task.static_atoms)
    state = task.initial_state()
    states = [{task.facts[f] for f in state} | static]
    for action in plan:
        state = task.apply(action, state)
        states.append({task.facts[f] for f in state} | static)
    return states


def _check_refined(loaded: LoadedProblem, plan, ordered: list[StreamResult],
                   bindings: dict[str, str]) -> None:
    """Re-check the refined plan with the lifted validator on real facts only: the initial
    facts plus what the sampled stream results certify, over real objects."""
    real_facts = set(loaded.init)
    for result in ordered:
        for atom in result.certified:
            real_facts.add(Atom(atom.predicate, tuple(bindings.get(a, a) for a in atom.args)))
    used = {a for f in real_facts for a in f.args}
    steps = [(name, tuple(bindings.get(a, a) for a in args)) for name, args in plan]
    used.update(a for _, args in steps for a in args)
    constants = {c.name for c in loaded.domain.constants}
    numeric: dict[FunctionTerm, float] = {FunctionTerm("total-cost"): 0.0}
    for name, args in steps:  # cost terms on real values, for the validator's arithmetic
        action = loaded.domain.require_action(name)
        binding = dict(zip((p.name for p in action.parameters), args))
        for amount in _cost_amounts(action):
            if isinstance(amount, FunctionTerm):
                term = FunctionTerm(amount.name, tuple(binding.get(a, a) for a in amount.args))
                numeric[term] = _function_value(
                    loaded, amount.name, [loaded.session.value(a) for a in term.args])
    problem = Problem("refined", loaded.domain.name,
                      tuple(TypedName(o) for o in sorted(used) if o not in constants),
                      tuple(sorted(real_facts, key=str)), tuple(numeric.items()),
                      goal=loaded.goal)
    check = validate_plan(loaded.domain, problem, steps)
    if not check.valid:
        raise RuntimeError(f"internal error: the refined plan does not validate on real "
                           f"facts: {check.message}")


def _relying_step(loaded: LoadedProblem, plan: list[tuple[str, tuple[str, ...]]],
                  result: StreamResult, states: list[set[Atom]]) -> int | None:
    """The first step whose precondition relies on a fact the result certifies (directly,
    or through a derived predicate in the state there); None when only the goal does."""
    certified = set(result.certified)
    for step, (name, args) in enumerate(plan):
        if certified.intersection(relied_atoms(loaded.domain, name, args, states[step])):
            return step
    return None


def _first_use(loaded: LoadedProblem, plan: list[tuple[str, tuple[str, ...]]],
               result: StreamResult, states: list[set[Atom]]) -> int:
    """:func:`_relying_step`, or the step that ends the plan when only the goal relies on
    the result."""
    step = _relying_step(loaded, plan, result, states)
    return max(0, len(plan) - 1) if step is None else step


@dataclass(frozen=True, slots=True)
class PlanRefinement:
    """One task plan's refinement: the plan over real values (``failure`` None), or the
    failure; also the symbolic plan, its stream plan and the result that failed."""

    symbolic: list[tuple[str, tuple[str, ...]]]
    ordered: list[StreamResult]
    plan: list[Action] | None = None
    preimage: list[tuple] = field(default_factory=list)
    failure: RefinementFailure | None = None
    failed: StreamResult | None = None
    cost: float | None = None
    retryable: bool = False  # more samples could still change the outcome
    goal_only: bool = False  # only the goal, no step's precondition, relies on ``failed``


def _cost_amounts(action) -> list:
    """The amounts of an action schema's ``increase (total-cost)`` effects."""
    from ..pddl.model import AndEffect, IncreaseCost, When

    found, stack = [], [action.effect]
    while stack:
        effect = stack.pop()
        if isinstance(effect, AndEffect):
            stack.extend(effect.effects)
        elif isinstance(effect, When):
            stack.append(effect.effect)
        elif isinstance(effect, IncreaseCost):
            found.append(effect.amount)
    return found


def _object_value(loaded: LoadedProblem, name: str) -> Any:
    """The value behind an object name (a constant in a cost term), or the name itself."""
    try:
        return loaded.session.value(name)
    except KeyError:
        return name


def _function_value(loaded: LoadedProblem, name: str, values: list) -> float:
    """A stream.pddl ``:function`` on real values; a function given a value in init
    (``Equal(('Cost',), 2.0)``) that value; other functions: PDDLStream's unit 1."""
    if name in {f.name for f in loaded.streams.functions}:
        return float(loaded.stream_map[name](*values))
    if loaded.numeric:
        term = FunctionTerm(name, tuple(loaded.session.intern(v) for v in values))
        return loaded.numeric.get(term, 1.0)
    return 1.0


def plan_cost(loaded: LoadedProblem, plan: list[Action]) -> float:
    """The cost of a refined plan: each action's ``(increase (total-cost) ...)`` terms, a
    stream.pddl ``:function`` evaluated by its Python function on the real values (the
    planner saw unit costs, as PDDLStream's optimistic search does), a number as it is; in a
    domain without action costs every action costs 1."""
    amounts = _cost_amounts
    # with action costs an action without a cost effect costs 0 (PDDL); without, 1 each
    uses_costs = any(amounts(a) for a in loaded.domain.actions)
    total = 0.0
    for step in plan:
        action = loaded.domain.require_action(step.name)
        binding = dict(zip((p.name for p in action.parameters), step.args))
        if not uses_costs:
            total += 1.0
        for amount in amounts(action):
            if isinstance(amount, FunctionTerm):
                values = [binding[a] if a in binding else _object_value(loaded, a)
                          for a in amount.args]
                total += _function_value(loaded, amount.name, values)
            else:
                total += float(amount)
    return total


def refine_plan(loaded: LoadedProblem, task, facts, actions, samplers: _Samplers,
                attempts: int, *, budget_s: float | None = None,
                choice: dict[tuple, int] | None = None,
                binding_queue: bool = False) -> PlanRefinement:
    """Refine the ground optimistic plan ``actions``: its stream plan, sampled in order;
    on success the plan over real values (re-validated on real facts), otherwise the
    refinement failure (the stream, the step that first relies on it, the state there).
    ``budget_s`` and ``choice``: see :func:`_bind`; ``binding_queue`` samples with COAST's
    binding queue instead (:func:`_bind_queue`)."""
    plan = [(a.name, a.args) for a in actions]
    states = _states(task, actions)
    ordered = stream_plan(loaded.domain, plan, facts, states, priority=samplers.expected_cost,
                          goal=loaded.goal)
    if binding_queue:  # COAST: best-first over partial bindings, within the budget
        bindings, failed = _bind_queue(loaded, plan, states, ordered, samplers,
                                       budget_s or 0.0, {} if choice is None else choice)
    else:
        bindings, failed = _bind(loaded, plan, states, ordered, samplers, attempts, budget_s,
                                 choice)
    if failed is None:
        _check_refined(loaded, plan, ordered, bindings)

        def real(terms):
            return tuple(loaded.session.value(bindings.get(a, a)) for a in terms)

        preimage = [(atom.predicate, *real(atom.args))
                    for result in ordered for atom in result.certified]
        refined = [Action(name, real(args)) for name, args in plan]
        return PlanRefinement(plan, ordered, refined, preimage,
                              cost=plan_cost(loaded, refined))
    relying = _relying_step(loaded, plan, failed, states)
    step = max(0, len(plan) - 1) if relying is None else relying
    state = task.initial_state()
    for action in actions[:step]:
        state = task.apply(action, state)
    known = {pr.name for pr in loaded.domain.predicates}  # not a rewrite's auxiliaries
    symbolic = frozenset(task.facts[f] for f in state
                         if f not in task.derived and task.facts[f].predicate in known)
    failure = RefinementFailure(
        failed.stream.name, tuple(loaded.session.value(bindings.get(x, x))
                                  for x in failed.inputs),
        step, plan[step] if plan else ("", ()), symbolic,
        f"{failed.stream.name} produced no output for {failed.inputs}", tuple(plan),
        tuple(sorted((name, loaded.session.value(obj)) for name, obj in bindings.items())),
        relevant_state(failed, symbolic))
    # the failed instance and those that made its inputs: can any of them still sample?
    producers = {o: r for r in ordered for o in r.outputs}
    involved = [failed] + [producers[x] for x in failed.inputs if x in producers]
    retryable = any(not r.stream.fluents and r.stream.outputs and samplers.key(
        r.stream.name, tuple(bindings.get(x, x) for x in r.inputs), None)
        not in samplers.enumerated for r in involved)
    return PlanRefinement(plan, ordered, failure=failure, failed=failed, retryable=retryable,
                          goal_only=relying is None)


def relevant_state(failed: StreamResult, state: frozenset[Atom]) -> frozenset[Atom]:
    """The facts of ``state`` that the failed stream instance depends on: those that mention
    one of its inputs (the blocker's pose in a collision test, the configuration a motion
    starts from) and, for a fluent stream, every fact over its fluent predicates (what it was
    given). A block conditioned on these holds wherever the same instance would be asked
    again; conditioned on the whole state it held only in that exact state, so a plan that
    first moved an unrelated block met the same failure again: on the toy line with 7 blocks
    one ordering of the objects took 100 failures (every subset of the clutter moved before
    the blocker) where this takes a handful."""
    inputs = set(failed.inputs)
    fluents = set(failed.stream.fluents)
    return frozenset(a for a in state if a.predicate in fluents or inputs.intersection(a.args))


def _known_false(loaded: LoadedProblem, failed: StreamResult | None, samplers: _Samplers
                 ) -> frozenset[Atom]:
    """The facts of a failed test on real inputs whose evaluation is final (its sampler is
    enumerated): they are false, whatever the plan."""
    if failed is None or failed.stream.outputs or failed.stream.fluents or is_rule(
            failed.stream.name):
        return frozenset()
    if any(loaded.session.is_optimistic(x) for x in failed.inputs):
        return frozenset()
    if samplers.key(failed.stream.name, failed.inputs, None) not in samplers.enumerated:
        return frozenset()
    return frozenset(failed.certified)


def record_solution(stats: dict[str, Any], attempt: PlanRefinement,
                    failures: list[RefinementFailure]) -> str:
    """Put a refined plan's preimage and cost where ``solve`` reads them (both loops);
    returns the status reason."""
    stats["preimage"] = attempt.preimage
    stats["cost"] = attempt.cost
    return (f"plan of {len(attempt.plan or ())} action(s) after {len(failures)} refinement "
            "failure(s)")


def refine_incremental(loaded: LoadedProblem, planner: str = "auto",
                       **options: Any) -> RefinementResult:
    """Solve ``loaded`` with the ``incremental`` method (see :func:`refine`)."""
    return refine(loaded, IncrementalMethod(), planner, **options)


def refine(loaded: LoadedProblem, method: Method, planner: str = "auto", *,
           max_time: float = 60.0, max_failures: int = 100, attempts: int = 10,
           max_level: int = 3, constraints: ConstraintSet | None = None,
           fail_fast: bool = False, max_levels: int = 12, clock: PhaseClock | None = None,
           **planner_options: Any) -> RefinementResult:
    """Plan and refine ``loaded``; ``method`` turns each refinement failure into constraints.
    ``constraints`` (over the domain's predicates and the problem's objects) hold from the
    first plan on. When no optimistic plan is left and the last instantiation level still
    made new results, one more level is instantiated (up to ``max_levels``), as PDDLStream
    raises its complexity bound: a goal five increments away needs five levels. ``clock``
    (the caller's, when it timed phases before) gets the time of each phase; the result's
    stats carry them (:mod:`coast_z3.refine.phases`)."""
    clock = PhaseClock() if clock is None else clock
    deadline = time.monotonic() + max_time
    names: dict = {}  # the optimistic objects of each instance, stable across re-instantiation
    level = max_level
    known_false: frozenset[Atom] = frozenset()

    def instantiate_and_ground():
        """The optimistic task at ``level`` without the facts known false (each replan that
        changes either pays this again)."""
        with clock.phase("instantiation"):
            problem, facts = optimistic_problem(loaded, level, names=names,
                                                exclude=known_false)
        with clock.phase("grounding"):
            return facts, ground(loaded.domain, problem)

    facts, task = instantiate_and_ground()
    with clock.phase("planning"):  # a backend's first use imports its solver
        task_planner = create_planner(planner, **planner_options)
    samplers = _Samplers(loaded, attempts, fail_fast, deadline)
    constraints = constraints if constraints is not None else ConstraintSet()
    base = constraints  # what the caller gave: a restart goes back to it
    retryable = False  # a failure since the last restart that more samples could undo
    choice: dict[tuple, int] | None = None  # persistent sample choice, after a restart
    failures: list[RefinementFailure] = []
    goal_retries: dict[tuple, int] = {}  # symbolic plan -> goal-only failures resampled
    stats: dict[str, Any] = {"planner_calls": 0, "optimistic_results": len(facts.results),
                             "method": method.name, "constraints_learned": 0}

    def finish(plan, status, reason):
        stats.update(samplers.summary(), refinement_failures=len(failures),
                     constraints_at_end=len(constraints.constraints))
        stats.update(clock.stats())
        LOG.info("finished: %s (%s)", status, reason)
        stats.update(backend_stats(task_planner))
        for counter in ("revisions", "relaxations", "repairs"):
            if hasattr(method, counter):
                stats[counter] = getattr(method, counter)
        return RefinementResult(plan, status, reason, failures, stats)

    try:
        while True:
            if time.monotonic() > deadline:
                return finish(None, "timeout", f"time limit of {max_time} s reached")
            try:
                with clock.phase("planning"):
                    planned = task_planner.solve(task, constraints, deadline=deadline)
            except ConstraintError as error:  # the constraints do not apply to this task
                repaired = getattr(method, "repair", None)
                with clock.phase("feedback"):
                    fixed = repaired(error, constraints) if repaired is not None else None
                if fixed is None:
                    raise
                constraints = fixed
                continue
            stats["planner_calls"] += 1
            if not planned.status.solved:
                relax = getattr(method, "relax", None)
                if relax is not None and planned.status.json_status == "unsolvable":
                    with clock.phase("feedback"):
                        relaxed = relax(planned.reason, list(planned.diagnostics.get(
                            "conflicting_constraints", ())), constraints)
                    if relaxed is not None:
                        constraints = relaxed
                        continue
                if planned.status.json_status == "unsolvable" and retryable and \
                        constraints is not base:
                    # the learned blocks leave no plan: one of them may come from unlucky
                    # samples, so go back to the constraints we started with, as COAST goes
                    # back to older sets, and sample on from where sampling stopped
                    # (probabilistic completeness; failures and time still bound the loop)
                    constraints = base
                    choice = {} if choice is None else choice
                    reset = getattr(method, "reset", None)
                    if reset is not None:
                        reset()
                    stats["restarts"] = stats.get("restarts", 0) + 1
                    retryable = False
                    continue
                if planned.status.json_status == "unsolvable" and level < max_levels and \
                        any(r.level == level - 1 for r in facts.results):
                    level += 1  # the instantiation was cut at its level bound: go deeper
                    facts, task = instantiate_and_ground()
                    stats["max_level"] = level
                    continue
                return finish(None, "unsolvable" if planned.status.json_status == "unsolvable"
                              else planned.status.json_status,
                              f"no optimistic plan: {planned.reason}")
            LOG.info("plan %d: %s", stats["planner_calls"],
                     plan_text([(a.name, a.args) for a in planned.plan or ()]))
            sampled = samplers.time_s
            with clock.phase("refinement"):
                attempt = refine_plan(loaded, task, facts, planned.plan, samplers, attempts,
                                      choice=choice)
            clock.move("refinement", "sampling", samplers.time_s - sampled)
            if attempt.failure is None:
                return finish(attempt.plan, "solved", record_solution(stats, attempt, failures))
            failures.append(attempt.failure)
            LOG.info("refinement failure %d: %s at step %d", len(failures),
                     attempt.failure.reason, attempt.failure.step)
            retryable = retryable or attempt.retryable
            plan = attempt.symbolic
            step = attempt.failure.step
            symbolic = attempt.failure.relevant
            if len(failures) >= max_failures:
                return finish(None, "failure-limit", f"{len(failures)} refinement failures")
            with clock.phase("learning"):
                false = _known_false(loaded, attempt.failed, samplers)
                goal_only = (not false and plan and attempt.retryable and attempt.goal_only
                             and goal_retries.get(tuple(plan), 0) < 3)
            if false:  # a test said no on real values: drop the fact, not an action
                known_false |= false
                LOG.info("known false on real values: %s", ", ".join(map(str, sorted(
                    false, key=str))))
                facts, task = instantiate_and_ground()
                stats["facts_known_false"] = len(known_false)
                continue
            if not plan:
                return finish(None, "unsolvable", "the goal holds only optimistically and "
                              f"{attempt.failure.reason}")
            if goal_only:
                # no action relies on it, only the goal: blocking the last step would also
                # block every longer plan through that state; sample on first
                goal_retries[tuple(plan)] = goal_retries.get(tuple(plan), 0) + 1
                choice = {} if choice is None else choice
                continue
            asked = method.feedback_time_s
            with clock.phase("learning"):
                c = ConstraintBuilder(loaded.domain)
                name, args = plan[step]
                state_facts = [c.fact(a.predicate, *a.args) for a in sorted(symbolic, key=str)]
                c.forbid(c.action(name, *args), when=c.all_of(*state_facts),
                         reason=failures[-1].reason, id=f"block-{len(failures)}")
                constraints = method.learn(failures[-1], c.build().constraints[0],
                                           constraints)
            clock.move("learning", "feedback", method.feedback_time_s - asked)
            LOG.info("learned: never (%s %s) when %s", name, " ".join(args),
                     " and ".join(map(str, sorted(symbolic, key=str))) or "always")
            stats["constraints_learned"] += 1
    except KeyboardInterrupt:
        return finish(None, "interrupted", "interrupted (Ctrl-C); the stats so far are kept")
