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

import logging
import time
from dataclasses import dataclass, field
from typing import Any

from ..constraints.builder import ConstraintBuilder
from ..constraints.model import ConstraintSet
from ..errors import ConstraintError
from ..pddl.ground import ground
from ..pddl.model import Atom
from ..planners import create_planner
from ..streams.language import Action
from ..streams.problem import LoadedProblem, optimistic_problem
from .methods import IncrementalMethod, Method
from .phases import PhaseClock
from .refinement import PlanRefinement, RefinementFailure, known_false_facts, refine_plan
from .sampling import Samplers

#: ``coast-z3 -v`` shows the loop at INFO: each plan, stream failure and constraint learned
LOG = logging.getLogger("coast_z3.refine")


def plan_text(plan, limit: int = 8) -> str:
    """A symbolic plan in one line, for the log."""
    steps = [f"({name} {' '.join(args)})" for name, args in plan[:limit]]
    more = f" ... ({len(plan)} steps)" if len(plan) > limit else ""
    return " ".join(steps) + more



@dataclass
class RefinementResult:
    plan: list[Action] | None
    status: str  # "solved", "unsolvable", "timeout", "failure-limit", "interrupted", "error"
    reason: str
    failures: list[RefinementFailure] = field(default_factory=list)
    stats: dict[str, Any] = field(default_factory=dict)



def backend_stats(task_planner) -> dict[str, str]:
    """``{"backend": ...}`` when the planner chose one (``auto``), else nothing."""
    backend = getattr(task_planner, "last_backend", None)
    return {} if backend is None else {"backend": backend}



def record_solution(stats: dict[str, Any], attempt: PlanRefinement,
                    failures: list[RefinementFailure]) -> str:
    """Put a refined plan's preimage and cost where ``solve`` reads them (both loops);
    returns the status reason."""
    stats["preimage"] = attempt.preimage
    stats["cost"] = attempt.cost
    return (f"plan of {len(attempt.plan)} action(s) after {len(failures)} refinement "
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
    samplers = Samplers(loaded, attempts, fail_fast, deadline)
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
                     plan_text([(a.name, a.args) for a in planned.plan]))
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
                false = known_false_facts(loaded, attempt.failed, samplers)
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
