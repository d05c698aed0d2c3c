"""COAST: prefix-specific blocks as a rewrite of the PDDL model, and COAST's refinement loop.

**The rewrite.** A refinement failure at step ``k`` of plan ``a_0 .. a_n`` blocks the failed
continuation of the failed prefix, and nothing else. Block ``j`` gets 0-ary *prefix* flags
``coast-log-j-0 .. coast-log-j-k``: ``coast-log-j-i`` holds while the plan so far is exactly
``a_0 .. a_{i-1}`` (the first is in the initial state; action ``a_i``, its arguments matched
by equality, moves the flag from ``i`` to ``i + 1``; every action clears the flags it does not
advance); the last step of the prefix sets ``(coast-fail-j args_k)`` instead (over ``a_k``'s
matched arguments), and ``a_k`` gets the precondition ``(not (coast-fail-j params))``: it is
impossible right after the failed prefix and nowhere else. Arguments that are optimistic
objects (stream outputs, ``#p1``) are not matched: as in COAST, where stream outputs are not
part of the symbolic plan, the block means "this action sequence, whatever the samples", and
COAST's re-enqueued older constraint sets (below) keep the method probabilistically complete.
COAST's own logs are sticky facts over action arguments, which also fire when the prefix's
actions recur later in a plan; the flags hold only along the exact prefix (architecture.md).
The rewrite is plain PDDL on our parsed model (COAST edits PDDL text), so the same domain
serves Fast Downward (``coast+fd``) and the SAT planners (``coast+z3``: COAST's overhead on
the Z3 planner, a new task per constraint set).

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
from ..pddl.ground import ground
from ..pddl.model import (
    Add,
    And,
    AndEffect,
    Atom,
    Condition,
    Delete,
    Domain,
    Equal,
    Not,
    Predicate,
    Problem,
    TypedName,
    When,
)
from ..planners import create_planner
from ..streams.problem import LoadedProblem, optimistic_problem
from .loop import RefinementFailure, RefinementResult, _Samplers, backend_stats, refine_plan

LOG, FAIL = "coast-log-", "coast-fail-"
Step = tuple[str, tuple[str, ...]]
Block = tuple[tuple[Step, ...], int]


def _is_optimistic(name: str) -> bool:
    return name.startswith("#")


def coast_rewrite(domain: Domain, problem: Problem, blocks: list[Block],
                  wildcard=_is_optimistic) -> tuple[Domain, Problem]:
    """``domain`` and ``problem`` with COAST's prefix blocks (see the module docstring)."""
    predicates = list(domain.predicates)
    extra_pre: dict[str, list[Condition]] = {a.name: [] for a in domain.actions}
    # per action schema: (condition, flag) pairs that advance a block's prefix
    advance: dict[str, list[tuple[Condition, Atom]]] = {a.name: [] for a in domain.actions}
    flags: list[Atom] = []
    init = list(problem.init)
    named: set[str] = set()

    def matches(step: Step) -> list[Condition]:
        name, args = step
        action = domain.action(name)
        if action is None:
            raise ValueError(f"a COAST block names an unknown action {name!r}")
        named.update(a for a in args if not wildcard(a))
        return [Equal(p.name, a) for p, a in zip(action.parameters, args) if not wildcard(a)]

    for j, (plan, k) in enumerate(blocks):
        # prefix flags: coast-log-j-i holds while the plan so far is exactly a_0 .. a_{i-1};
        # the last one is the fail atom over a_k's matched arguments, so that the blocked
        # action's precondition is one negative literal: a (not (and flag (= ..) ..)) there
        # is a disjunction to Fast Downward, which splits the action once per disjunct and
        # per block (3^7 copies after 7 blocks: 200k unary operators, 7 s per call)
        name, args = plan[k]
        blocked = domain.action(name)
        if blocked is None:
            raise ValueError(f"a COAST block names an unknown action {name!r}")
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
                 search_sample_ratio: float = 1.0, **planner_options: Any
                 ) -> RefinementResult:
    """Plan and refine ``loaded`` with COAST's loop (see the module docstring)."""
    start = time.perf_counter()
    deadline = time.monotonic() + max_time
    problem, facts = optimistic_problem(loaded, max_level)
    samplers = _Samplers(loaded, attempts, deadline=deadline)
    failures: list[RefinementFailure] = []
    tasks: dict[tuple[Block, ...], Any] = {}
    visits: dict[tuple[Block, ...], int] = {}
    stats: dict[str, Any] = {"planner_calls": 0, "planning_time_s": 0.0, "method": "coast",
                             "constraints_learned": 0, "optimistic_results": len(facts.results),
                             "queue_pops": 0, "unsolvable_sets": 0, "grounding_time_s": 0.0}
    if planner in ("fd", "fd-lama"):
        # Fast Downward's invariant synthesis runs for minutes on the rewritten domains
        # (0-ary prefix flags under conditional effects; 7 s -> timeouts on the toy)
        planner_options.setdefault("invariant_time_limit", 1.0)
    task_planner = create_planner(planner, **planner_options)
    order = itertools.count()
    queue: list[tuple[int, int, int, tuple[Block, ...]]] = [(0, 0, next(order), ())]
    sampling_spent = 0.0
    choice: dict[tuple, int] = {}  # persists: a plan sampled again continues with new samples

    def finish(plan, status, reason):
        stats.update(samplers.summary(), refinement_failures=len(failures),
                     total_time_s=time.perf_counter() - start, queue_left=len(queue))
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
            task = tasks.get(blocks)
            if task is None:
                t0 = time.perf_counter()
                task = ground(*coast_rewrite(loaded.domain, problem, list(blocks)))
                stats["grounding_time_s"] += time.perf_counter() - t0
                tasks[blocks] = task
            t0 = time.perf_counter()
            planned = task_planner.solve(task, None, deadline=deadline)
            stats["planning_time_s"] += time.perf_counter() - t0
            stats["planner_calls"] += 1
            if not planned.status.solved:
                if planned.status.json_status == "timeout":
                    return finish(None, "timeout", f"planner: {planned.reason}")
                stats["unsolvable_sets"] += 1
                continue  # this set is exhausted; the older ones stay in the queue
            budget = search_sample_ratio * stats["planning_time_s"] - sampling_spent
            t0 = time.perf_counter()
            attempt = refine_plan(loaded, task, facts, planned.plan, samplers, attempts,
                                  budget_s=max(0.0, budget), choice=choice,
                                  binding_queue=True)
            sampling_spent += time.perf_counter() - t0
            if attempt.failure is None:
                stats["preimage"] = attempt.preimage
                stats["cost"] = attempt.cost
                return finish(attempt.plan, "solved", f"plan of {len(attempt.plan)} action(s) "
                              f"after {len(failures)} refinement failure(s)")
            failures.append(attempt.failure)
            if len(failures) >= max_failures:
                return finish(None, "failure-limit", f"{len(failures)} refinement failures")
            stats["constraints_learned"] += 1
            push(blocks)  # the same set again later: other samples may work
            new = _block(attempt.failure)
            if new not in blocks:
                push(blocks + (new,))
        return finish(None, "unsolvable", "every constraint set in COAST's queue is "
                                          "unsolvable")
    except KeyboardInterrupt:
        return finish(None, "interrupted", "interrupted (Ctrl-C); the stats so far are kept")
