"""COAST: prefix-specific blocks as a rewrite of the PDDL model, and COAST's refinement loop.

**The rewrite.** A refinement failure at step ``k`` of plan ``a_0 .. a_n`` blocks the failed
continuation of the failed prefix, and nothing else. Two encodings of that block:

- ``timesteps`` (default; COAST's own mechanism, Vu et al., ``coast/constraint.py``): timestep
  objects ``coast-t0 ..`` and a clock ``(coast-at t)``; every action takes the timesteps it
  goes from and to, and logs itself with them, ``(coast-log-<action> args t_i t_i+1)``. The
  block is a conditional effect of ``a_{k-1}`` (its arguments and timestep matched by
  equality, the earlier logs as its condition) that adds ``(coast-fail-<a_k> args_k t_k
  t_k+1)``, and ``a_k`` has the precondition ``(not (coast-fail-<a_k> ..))``; a failure at
  step 0 puts the fail fact into the initial state. The timesteps bound the plan length, so
  the loop grows them when a set has no plan that short (:func:`refine_coast`).
- ``flags`` (ours): block ``j`` gets 0-ary *prefix* flags ``coast-log-j-0 ..
  coast-log-j-k``: ``coast-log-j-i`` holds while the plan so far is exactly ``a_0 ..
  a_{i-1}`` (the first is in the initial state; action ``a_i``, its arguments matched by
  equality, moves the flag from ``i`` to ``i + 1``; every action clears the flags it does not
  advance); the last step of the prefix sets ``(coast-fail-j args_k)`` instead, and ``a_k``
  gets the precondition ``(not (coast-fail-j params))``. Same blocks, no timestep arguments
  (the task is no bigger than the original) and no bound on the plan length; measured
  against COAST's in docs/benchmarks.md.

Arguments that are optimistic objects (stream outputs, ``#p1``) are not matched: as in COAST,
where stream outputs are not part of the symbolic plan, the block means "this action
sequence, whatever the samples", and COAST's re-enqueued older constraint sets (below) keep
the method probabilistically complete. The rewrite is plain PDDL on our parsed model (COAST
edits PDDL text), so the same domain serves Fast Downward (``coast+fd``) and the SAT planners
(``coast+z3``: COAST's overhead on the Z3 planner, a new task per constraint set). The
refinement itself always sees the domain's own actions (the optimistic task ground once).

**The loop** (COAST's "improved" algorithm, Vu et al.): a priority queue of constraint sets,
least-visited first, then the one with more blocks, then the newest. Each iteration takes one,
plans under it, computes the stream plan and samples it with COAST's binding queue
(best-first over partial bindings: least-sampled instance first, then fewer results to go,
then newest) until the budget ``search_sample_ratio x`` (cumulative planning time) minus the
cumulative sampling time is spent, each instance at least once. Success returns the plan.
Otherwise the set goes back into the queue unchanged
(more samples later) together with the set plus the new block.
"""

from __future__ import annotations

import heapq
import itertools
import time
from dataclasses import replace
from typing import Any

from ..constraints.to_pddl import move_to_constants
from ..errors import GroundingTimeout
from ..pddl.ground import ground
from ..pddl.model import (
    Action,
    Add,
    And,
    AndEffect,
    Atom,
    Condition,
    Delete,
    Domain,
    Effect,
    Equal,
    Exists,
    Not,
    Predicate,
    Problem,
    TypedName,
    When,
)
from ..planners import backend_options, create_planner, lifted_solver
from ..streams.problem import LoadedProblem, optimistic_problem
from .loop import LOG as TRACE
from .loop import (
    RefinementFailure,
    RefinementResult,
    _Samplers,
    backend_stats,
    plan_text,
    record_solution,
    refine_plan,
)
from .phases import PhaseClock

LOG, FAIL = "coast-log-", "coast-fail-"
AT, NEXT, TIMESTEP = "coast-at", "coast-next", "coast-t"
T1, T2 = "?coast-t1", "?coast-t2"
ENCODINGS = ("timesteps", "flags")
#: timesteps a constraint set starts with at least (COAST's domain files have 25)
MIN_TIMESTEPS = 16
Step = tuple[str, tuple[str, ...]]
Block = tuple[tuple[Step, ...], int]


def _is_optimistic(name: str) -> bool:
    return name.startswith("#")


def timestep(i: int) -> str:
    """The name of timestep object ``i`` in the ``timesteps`` rewrite."""
    return f"{TIMESTEP}{i}"


def coast_rewrite(domain: Domain, problem: Problem, blocks: list[Block],
                  wildcard=_is_optimistic, *, encoding: str = "timesteps",
                  timesteps: int | None = None) -> tuple[Domain, Problem]:
    """``domain`` and ``problem`` with COAST's prefix blocks (see the module docstring).

    ``encoding="timesteps"`` is COAST's own mechanism (timestep objects, ``log``/``fail``
    predicates, conditional effects; plans have ``timesteps`` actions at most: every action
    takes two more arguments, the timesteps it goes from and to). ``"flags"`` is ours:
    0-ary prefix flags, no bound on the plan length and no timestep arguments."""
    if encoding == "timesteps":
        needed = _steps_needed(blocks)
        if timesteps is None:
            timesteps = max(MIN_TIMESTEPS, 2 * needed)
        if timesteps < needed:
            raise ValueError(f"{timesteps} timestep(s) cannot hold a block at step "
                             f"{needed - 1}")
        return _rewrite_timesteps(domain, problem, blocks, wildcard, timesteps)
    if encoding == "flags":
        return _rewrite_flags(domain, problem, blocks, wildcard)
    raise ValueError(f"unknown COAST encoding {encoding!r}; choose from {', '.join(ENCODINGS)}")


def _steps_needed(blocks: list[Block] | tuple[Block, ...]) -> int:
    """Timesteps a set of blocks needs at least: each names the step after its failed one."""
    return max((k + 1 for _, k in blocks), default=1)


def _schema(domain: Domain, name: str) -> Action:
    action = domain.action(name)
    if action is None:
        raise ValueError(f"a COAST block names an unknown action {name!r}")
    return action


def _rewrite_timesteps(domain: Domain, problem: Problem, blocks: list[Block], wildcard,
                       horizon: int) -> tuple[Domain, Problem]:
    """COAST's mechanism on the model. Every action gains the parameters ``?coast-t1
    ?coast-t2`` with ``(coast-at ?coast-t1) (coast-next ?coast-t1 ?coast-t2)``, moves the
    clock and logs itself: ``(coast-log-<action> args.. t1 t2)``, a sticky fact that, with its
    timesteps, says exactly which action the plan took at which step. A failure of ``a_k``
    after ``a_0 .. a_{k-1}`` gives the effect of ``a_{k-1}`` (matched on its arguments and its
    timestep) the conditional effect: if every earlier step's log holds, add ``(coast-fail-
    <a_k> args_k t_k t_k+1)``; ``a_k`` has the precondition ``(not (coast-fail-<a_k> ..))``.
    A failure at the first step puts the fail fact into the initial state. Optimistic
    arguments are wildcards: left out of the fail fact (its predicate then names the kept
    positions, ``coast-fail-place-101``) and existentially quantified in the logs."""
    clock = [timestep(i) for i in range(horizon + 1)]
    predicates = list(domain.predicates) + [
        Predicate(AT, (TypedName("?t"),)), Predicate(NEXT, (TypedName("?t"), TypedName("?u")))]
    logs: dict[str, str] = {}
    for action in domain.actions:
        logs[action.name] = f"{LOG}{action.name}"
        predicates.append(Predicate(logs[action.name], action.parameters
                                    + (TypedName(T1), TypedName(T2))))
    fail_preds: dict[tuple[str, tuple[bool, ...]], str] = {}
    extra_pre: dict[str, list[Condition]] = {a.name: [] for a in domain.actions}
    extra_eff: dict[str, list[Effect]] = {a.name: [] for a in domain.actions}
    init = list(problem.init) + [Atom(AT, (clock[0],))] + [
        Atom(NEXT, (clock[i], clock[i + 1])) for i in range(horizon)]
    named: set[str] = set()
    quantified = False

    def fail_predicate(action: Action, mask: tuple[bool, ...]) -> str:
        key = (action.name, mask)
        if key not in fail_preds:
            suffix = "" if all(mask) else "-" + "".join("1" if m else "0" for m in mask)
            name = f"{FAIL}{action.name}{suffix}"
            fail_preds[key] = name
            kept = tuple(p for p, m in zip(action.parameters, mask) if m)
            predicates.append(Predicate(name, kept + (TypedName(T1), TypedName(T2))))
            extra_pre[action.name].append(Not(Atom(name, tuple(p.name for p in kept)
                                                   + (T1, T2))))
        return fail_preds[key]

    def logged(i: int, step: Step) -> Condition:
        nonlocal quantified
        action = _schema(domain, step[0])
        terms, free = [], []
        for n, (p, a) in enumerate(zip(action.parameters, step[1])):
            if wildcard(a):
                free.append(TypedName(f"?coast-w{n}", p.types))
                terms.append(free[-1].name)
            else:
                named.add(a)
                terms.append(a)
        atom = Atom(logs[action.name], tuple(terms) + (clock[i], clock[i + 1]))
        if not free:
            return atom
        quantified = True
        return Exists(tuple(free), atom)

    for plan, k in blocks:
        name, args = plan[k]
        blocked = _schema(domain, name)
        mask = tuple(not wildcard(a) for a in args)
        kept = tuple(a for a, m in zip(args, mask) if m)
        named.update(kept)
        fail = Atom(fail_predicate(blocked, mask), kept + (clock[k], clock[k + 1]))
        if k == 0:
            init.append(fail)
            continue
        last_name, last_args = plan[k - 1]
        last = _schema(domain, last_name)
        named.update(a for a in last_args if not wildcard(a))
        condition = And(tuple(Equal(p.name, a) for p, a in zip(last.parameters, last_args)
                              if not wildcard(a))
                        + (Equal(T1, clock[k - 1]),)
                        + tuple(logged(i, plan[i]) for i in range(k - 1)))
        extra_eff[last_name].append(When(condition, Add(fail)))
    actions = []
    for action in domain.actions:
        precondition = And((*_conjuncts(action.precondition), Atom(AT, (T1,)),
                            Atom(NEXT, (T1, T2)), *extra_pre[action.name]))
        effect = AndEffect((*_effects(action.effect), Delete(Atom(AT, (T1,))),
                            Add(Atom(AT, (T2,))),
                            Add(Atom(logs[action.name],
                                     tuple(p.name for p in action.parameters) + (T1, T2))),
                            *extra_eff[action.name]))
        actions.append(replace(action, parameters=action.parameters
                               + (TypedName(T1), TypedName(T2)),
                               precondition=precondition, effect=effect))
    extra = [":negative-preconditions", ":conditional-effects", ":equality"]
    if quantified:
        extra.append(":existential-preconditions")
    requirements = tuple(dict.fromkeys(domain.requirements + tuple(extra)))
    constants = domain.constants + tuple(TypedName(t) for t in clock)
    new_domain = replace(domain, requirements=requirements, predicates=tuple(predicates),
                         actions=tuple(actions), constants=constants)
    return move_to_constants(new_domain, replace(problem, init=tuple(init)), named)


def _conjuncts(condition: Condition) -> tuple[Condition, ...]:
    return condition.operands if isinstance(condition, And) else (condition,)


def _effects(effect: Effect) -> tuple[Effect, ...]:
    return effect.effects if isinstance(effect, AndEffect) else (effect,)


def strip_timesteps(args: tuple[str, ...]) -> tuple[str, ...]:
    """An action's arguments in the ``timesteps`` rewrite, without the two timesteps."""
    return args[:-2]


def _rewrite_flags(domain: Domain, problem: Problem, blocks: list[Block],
                   wildcard) -> tuple[Domain, Problem]:
    """Our prefix-flag encoding (see the module docstring and docs/architecture.md)."""
    predicates = list(domain.predicates)
    extra_pre: dict[str, list[Condition]] = {a.name: [] for a in domain.actions}
    # per action schema: (condition, flag) pairs that advance a block's prefix
    advance: dict[str, list[tuple[Condition, Atom]]] = {a.name: [] for a in domain.actions}
    flags: list[Atom] = []
    init = list(problem.init)
    named: set[str] = set()

    def matches(step: Step) -> list[Condition]:
        name, args = step
        action = _schema(domain, name)
        named.update(a for a in args if not wildcard(a))
        return [Equal(p.name, a) for p, a in zip(action.parameters, args) if not wildcard(a)]

    for j, (plan, k) in enumerate(blocks):
        # prefix flags: coast-log-j-i holds while the plan so far is exactly a_0 .. a_{i-1};
        # the last one is the fail atom over a_k's matched arguments, so that the blocked
        # action's precondition is one negative literal: a (not (and flag (= ..) ..)) there
        # is a disjunction to Fast Downward, which splits the action once per disjunct and
        # per block (3^7 copies after 7 blocks: 200k unary operators, 7 s per call)
        name, args = plan[k]
        blocked = _schema(domain, name)
        kept = [(p, a) for p, a in zip(blocked.parameters, args) if not wildcard(a)]
        named.update(a for _, a in kept)
        fail = Predicate(f"{FAIL}{j}", tuple(TypedName(f"?x{n}") for n in range(len(kept))))
        fail_atom = Atom(fail.name, tuple(a for _, a in kept))
        prefix = [Atom(f"{LOG}{j}-{i}", ()) for i in range(k)] + [fail_atom]
        predicates += [Predicate(flag.predicate, ()) for flag in prefix[:-1]] + [fail]
        flags += prefix
        init.append(prefix[0])
        for i in range(k):
            condition = And((prefix[i], *matches(plan[i])))
            advance[plan[i][0]].append((condition, prefix[i + 1]))
        extra_pre[name].append(Not(Atom(fail.name, tuple(p.name for p, _ in kept))))
    actions = []
    for action in domain.actions:
        effects = [action.effect]
        advanced = {flag: condition for condition, flag in advance[action.name]}
        # every action clears every prefix flag and sets the ones it advances: an add wins
        # over a delete of the same atom (PDDL; our grounder, the SAT encodings and Fast
        # Downward all agree). Writing the delete as (when (not cond) ...) instead made Fast
        # Downward's translator split the negated conjunctions: 7 s per call on the toy.
        effects += [Delete(flag) for flag in flags]
        effects += [When(condition, Add(flag)) for flag, condition in advanced.items()]
        precondition = action.precondition
        if extra_pre[action.name]:
            precondition = And((precondition, *extra_pre[action.name]))
        actions.append(replace(action, precondition=precondition,
                               effect=AndEffect(tuple(effects))))
    requirements = tuple(dict.fromkeys(domain.requirements + (
        ":negative-preconditions", ":conditional-effects", ":equality")))
    new_domain = replace(domain, requirements=requirements, predicates=tuple(predicates),
                         actions=tuple(actions))
    return move_to_constants(new_domain, replace(problem, init=tuple(init)), named)


def _block(failure: RefinementFailure) -> Block:
    """The prefix block a refinement failure teaches: the plan and the step that failed."""
    return (tuple(failure.plan), failure.step)


def refine_coast(loaded: LoadedProblem, planner: str = "fd", *, max_time: float = 60.0,
                 max_failures: int = 100, attempts: int = 10, max_level: int = 3,
                 search_sample_ratio: float = 1.0, encoding: str = "timesteps",
                 timesteps: int | None = None, max_timesteps: int = 512,
                 fail_fast: bool = False, clock: PhaseClock | None = None,
                 **planner_options: Any) -> RefinementResult:
    """Plan and refine ``loaded`` with COAST's loop (see the module docstring).

    ``encoding``: see :func:`coast_rewrite`. With ``"timesteps"`` a constraint set starts
    with ``timesteps`` timestep objects (default: ``MIN_TIMESTEPS`` or twice the longest
    plan seen) and doubles them, up to ``max_timesteps``, when the planner finds no plan that
    short: COAST fixes the number in its domain files, which a library cannot know."""
    if encoding not in ENCODINGS:
        raise ValueError(f"unknown COAST encoding {encoding!r}; choose from "
                         f"{', '.join(ENCODINGS)}")
    if encoding != "timesteps" and timesteps is not None:
        raise ValueError("timesteps= belongs to encoding='timesteps'")
    clock = PhaseClock() if clock is None else clock
    deadline = time.monotonic() + max_time
    with clock.phase("instantiation"):
        problem, facts = optimistic_problem(loaded, max_level)
    samplers = _Samplers(loaded, attempts, fail_fast, deadline=deadline)
    failures: list[RefinementFailure] = []
    tasks: dict[tuple[Block, ...], Any] = {}  # ground (SAT) or lifted (FD) per set
    horizon: dict[tuple[Block, ...], int] = {}
    visits: dict[tuple[Block, ...], int] = {}
    stats: dict[str, Any] = {"planner_calls": 0, "method": "coast",
                             "constraints_learned": 0, "optimistic_results": len(facts.results),
                             "queue_pops": 0, "unsolvable_sets": 0, "coast_encoding": encoding}
    # the refinement sees the domain's own actions: the rewrite's auxiliaries (timestep
    # arguments, logs, flags) mean nothing to streams and must not reach the plan
    with clock.phase("grounding"):
        base = ground(loaded.domain, problem)
    by_key = {(a.name, a.args): a for a in base.actions}
    longest = 0
    if "invariant_time_limit" in backend_options(planner):
        # Fast Downward's invariant synthesis runs for minutes on the rewritten domains
        # (0-ary prefix flags under conditional effects; 7 s -> timeouts on the toy)
        planner_options.setdefault("invariant_time_limit", 1.0)
    with clock.phase("planning"):  # a backend's first use imports its solver
        task_planner = create_planner(planner, **planner_options)
    order = itertools.count()
    queue: list[tuple[int, int, int, tuple[Block, ...]]] = [(0, 0, next(order), ())]
    sampling_spent = 0.0
    choice: dict[tuple, int] = {}  # persists: a plan sampled again continues with new samples

    lifted = lifted_solver(planner, task_planner)  # Fast Downward grounds for itself

    def base_plan(steps) -> list:
        strip = strip_timesteps if encoding == "timesteps" else (lambda args: args)
        try:
            return [by_key[(name, strip(args))] for name, args in steps]
        except KeyError as missing:  # the rewrite only adds preconditions: cannot happen
            raise RuntimeError(f"the rewritten task planned {missing}, which the optimistic "
                               "task does not have") from None

    def plan_under(blocks):
        """(status, reason, plan over the optimistic task's actions or None) for ``blocks``,
        growing the timesteps while the planner finds no plan that short."""
        while True:
            task = tasks.get(blocks)
            if task is None:
                if encoding == "timesteps":
                    horizon[blocks] = max(_steps_needed(blocks), horizon.get(blocks)
                                          or timesteps or max(MIN_TIMESTEPS, 2 * longest))
                with clock.phase("grounding"):
                    task = coast_rewrite(loaded.domain, problem, list(blocks),
                                         encoding=encoding, timesteps=horizon.get(blocks))
                    if lifted is None:
                        task = ground(*task, deadline=deadline)
                tasks[blocks] = task
            with clock.phase("planning"):
                if lifted is not None:
                    planned = lifted(*task, deadline=deadline)
                    steps = planned.steps
                else:
                    planned = task_planner.solve(task, None, deadline=deadline)
                    steps = None if planned.plan is None else [(a.name, a.args)
                                                               for a in planned.plan]
            stats["planner_calls"] += 1
            status = planned.status
            # only "no plan that short" asks for more timesteps; a timeout or an error is final
            if (status.json_status != "unsolvable" or encoding != "timesteps"
                    or horizon[blocks] >= max_timesteps):
                return status, planned.reason, (None if steps is None else base_plan(steps))
            horizon[blocks] = min(max_timesteps, 2 * horizon[blocks])
            del tasks[blocks]
            stats["timestep_growths"] = stats.get("timestep_growths", 0) + 1

    def finish(plan, status, reason):
        stats.update(samplers.summary(), refinement_failures=len(failures),
                     queue_left=len(queue))
        stats.update(clock.stats())
        TRACE.info("finished: %s (%s)", status, reason)
        stats.update(backend_stats(task_planner))
        return RefinementResult(plan, status, reason, failures, stats)

    def push(blocks: tuple[Block, ...]) -> None:
        # least-visited first, then more blocks, then the newest (COAST's priority)
        heapq.heappush(queue, (visits.get(blocks, 0), -len(blocks), -next(order), blocks))

    try:
        while queue:
            if time.monotonic() > deadline:
                return finish(None, "timeout", f"time limit of {max_time} s reached")
            _, _, _, blocks = heapq.heappop(queue)
            visits[blocks] = visits.get(blocks, 0) + 1
            stats["queue_pops"] += 1
            status, reason, plan = plan_under(blocks)
            if plan is None:
                if status.json_status == "timeout":
                    return finish(None, "timeout", f"planner: {reason}")
                if status.json_status == "error":
                    return finish(None, "error", f"planner: {reason}")
                stats["unsolvable_sets"] += 1
                continue  # this set is exhausted; the older ones stay in the queue
            budget = search_sample_ratio * clock.seconds["planning"] - sampling_spent
            t0 = time.perf_counter()
            longest = max(longest, len(plan))
            TRACE.info("set of %d block(s), plan %d: %s", len(blocks), stats["planner_calls"],
                       plan_text([(a.name, a.args) for a in plan]))
            sampled = samplers.time_s
            with clock.phase("refinement"):
                attempt = refine_plan(loaded, base, facts, plan, samplers, attempts,
                                      budget_s=max(0.0, budget), choice=choice,
                                      binding_queue=True)
            clock.move("refinement", "sampling", samplers.time_s - sampled)
            sampling_spent += time.perf_counter() - t0
            if attempt.failure is None:
                return finish(attempt.plan, "solved", record_solution(stats, attempt, failures))
            failures.append(attempt.failure)
            TRACE.info("refinement failure %d: %s at step %d; blocked that prefix",
                       len(failures), attempt.failure.reason, attempt.failure.step)
            if len(failures) >= max_failures:
                return finish(None, "failure-limit", f"{len(failures)} refinement failures")
            stats["constraints_learned"] += 1
            with clock.phase("learning"):
                push(blocks)  # the same set again later: other samples may work
                new = _block(attempt.failure)
                if new not in blocks:
                    push(blocks + (new,))
        return finish(None, "unsolvable", "every constraint set in COAST's queue is "
                                          "unsolvable")
    except GroundingTimeout:  # a timestep rewrite can take longer to ground than the limit
        return finish(None, "timeout", f"time limit of {max_time} s reached while grounding")
    except KeyboardInterrupt:
        return finish(None, "interrupted", "interrupted (Ctrl-C); the stats so far are kept")
