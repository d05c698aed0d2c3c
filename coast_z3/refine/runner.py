"""One refinement run: what every refinement strategy shares, in one place.

A run owns the deadline, the phase clock, the samplers (kept across every plan it refines),
the failures met, the planner and the common counts; it builds the optimistic task, refines
a task plan with the phases booked, records a failure against the failure limit, and at the
end turns its counters into the frozen :class:`RefinementStats` of the result. Ctrl-C ends a
run with status ``interrupted`` and the stats so far, whatever the strategy.

A :class:`Strategy` is what differs: which task plan to refine next and what a failure
changes. :class:`coast_z3.refine.loop.MethodLoop` plans under one growing constraint set and
lets a :class:`~coast_z3.refine.methods.Method` learn (``incremental``, ``viz-coast``);
:class:`coast_z3.refine.coast_queue.CoastQueue` is COAST's priority queue of constraint sets
with its binding queue.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Any, Protocol

from ..errors import GroundingTimeout
from ..pddl.ground import ground
from ..pddl.model import Atom, Problem
from ..pddl.task import GroundAction, GroundTask
from ..planners import create_planner
from ..streams.optimistic import OptimisticFacts
from ..streams.problem import LoadedProblem, optimistic_problem
from .defaults import DEFAULT_ATTEMPTS, DEFAULT_MAX_FAILURES, DEFAULT_MAX_LEVEL, DEFAULT_MAX_TIME_S
from .phases import PhaseClock
from .refinement import PlanRefinement, RefinementFailure, refine_plan
from .result import (
    CoastStats,
    FeedbackStats,
    LoopStats,
    RefinementResult,
    RefinementStats,
    RefinementStatus,
)
from .sampling import Samplers

#: ``coast-z3 -v`` shows the loop at INFO: each plan, stream failure and constraint learned
LOG = logging.getLogger("coast_z3.refine")

def plan_text(plan: list[tuple[str, tuple[str, ...]]], limit: int = 8) -> str:
    """A symbolic plan in one line, for the log."""
    steps = [f"({name} {' '.join(args)})" for name, args in plan[:limit]]
    more = f" ... ({len(plan)} steps)" if len(plan) > limit else ""
    return " ".join(steps) + more


@dataclass(frozen=True, slots=True)
class Outcome:
    """How a strategy ended: the status, why, and on success the refinement that worked."""

    status: RefinementStatus
    reason: str
    refined: PlanRefinement | None = None


class Strategy(Protocol):
    """Which plans a run refines and what a refinement failure changes."""

    #: the method name the stats report (``incremental``, ``viz-coast``, ``coast``)
    name: str

    def prepare(self, run: RefinementRun) -> None:
        """Build what the strategy plans on (the optimistic task, the planner); a Ctrl-C
        here is not caught, as nothing has been tried yet."""

    def run(self, run: RefinementRun) -> Outcome:
        """Plan and refine until solved or a limit is reached."""

    def stats(self) -> LoopStats | CoastStats:
        """The strategy's own counts, when the run finishes."""

    def feedback_stats(self) -> FeedbackStats | None:
        """The constraint writer's calls, if the strategy has one."""


class RefinementRun:
    """The state of one run that every strategy shares (see the module docstring)."""

    def __init__(self, loaded: LoadedProblem, planner: str, *, max_time: float,
                 max_failures: int, attempts: int, max_level: int, fail_fast: bool,
                 clock: PhaseClock | None, planner_options: dict[str, Any]) -> None:
        self.loaded = loaded
        self.clock = PhaseClock() if clock is None else clock
        self.max_time = max_time
        self.deadline = time.monotonic() + max_time
        self.max_failures = max_failures
        self.attempts = attempts
        self.max_level = max_level
        self.samplers = Samplers(loaded, attempts, fail_fast, self.deadline)
        self.failures: list[RefinementFailure] = []  # in the order met
        self.planner = planner
        self.planner_options = planner_options
        self.task_planner: Any = None
        self.planner_calls = 0
        self.constraints_learned = 0
        self.optimistic_results = 0

    def optimistic(self, level: int, *, names: dict | None = None,
                   exclude: frozenset[Atom] = frozenset(), copies: dict | None = None,
                   refined: frozenset[tuple[str, tuple[str, ...]]] | None = None
                   ) -> tuple[Problem, OptimisticFacts, GroundTask]:
        """The optimistic problem at ``level`` without the ``exclude``d facts (``copies``:
        optimistic output sets per instance; ``refined``: see :func:`optimistic_problem`),
        and its ground task (each replan that changes either pays this again)."""
        with self.clock.phase("instantiation"):
            problem, facts = optimistic_problem(self.loaded, level, copies=copies,
                                                names=names, exclude=exclude,
                                                refined=refined)
        with self.clock.phase("grounding"):
            return problem, facts, ground(self.loaded.domain, problem, deadline=self.deadline)

    def start_planner(self) -> None:
        with self.clock.phase("planning"):  # a backend's first use imports its solver
            self.task_planner = create_planner(self.planner, **self.planner_options)

    def out_of_time(self) -> bool:
        return time.monotonic() > self.deadline

    def timeout(self) -> Outcome:
        return Outcome(RefinementStatus.TIMEOUT, f"time limit of {self.max_time} s reached")

    def refine(self, task: GroundTask, facts: OptimisticFacts,
               actions: list[GroundAction] | tuple[GroundAction, ...],
               **options: Any) -> PlanRefinement:
        """:func:`refine_plan` on this run's samplers, the stream calls booked as sampling
        and the rest as refinement."""
        sampled = self.samplers.time_s
        with self.clock.phase("refinement"):
            attempt = refine_plan(self.loaded, task, facts, list(actions), self.samplers,
                                  self.attempts, **options)
        self.clock.move("refinement", "sampling", self.samplers.time_s - sampled)
        return attempt

    def failed(self, attempt: PlanRefinement, what: str = "") -> Outcome | None:
        """Record ``attempt``'s failure; the failure-limit outcome once there are
        ``max_failures`` of them, else None."""
        failure = attempt.failure
        assert failure is not None
        self.failures.append(failure)
        LOG.info("refinement failure %d: %s at step %d%s", len(self.failures), failure.reason,
                 failure.step, what)
        if len(self.failures) >= self.max_failures:
            return Outcome(RefinementStatus.FAILURE_LIMIT,
                           f"{len(self.failures)} refinement failures")
        return None

    def solved(self, attempt: PlanRefinement) -> Outcome:
        return Outcome(RefinementStatus.SOLVED,
                       f"plan of {len(attempt.symbolic)} action(s) after "
                       f"{len(self.failures)} refinement failure(s)", attempt)

    def finish(self, outcome: Outcome, strategy: Strategy) -> RefinementResult:
        """The result, with the stats built from the run's counters."""
        refined = outcome.refined
        phases = self.clock.stats()
        LOG.info("finished: %s (%s)", outcome.status.value, outcome.reason)
        stats = RefinementStats(
            strategy.name, self.planner_calls, self.optimistic_results,
            self.constraints_learned, len(self.failures), self.samplers.summary(), phases,
            strategy.stats(), getattr(self.task_planner, "last_backend", None),
            strategy.feedback_stats(),
            None if refined is None else tuple(refined.preimage),
            None if refined is None else refined.cost)
        return RefinementResult(None if refined is None else refined.plan, outcome.status,
                                outcome.reason, tuple(self.failures), stats)


def run_refinement(loaded: LoadedProblem, strategy: Strategy, planner: str, *,
                   max_time: float = DEFAULT_MAX_TIME_S,
                   max_failures: int = DEFAULT_MAX_FAILURES, attempts: int = DEFAULT_ATTEMPTS,
                   max_level: int = DEFAULT_MAX_LEVEL, fail_fast: bool = False,
                   clock: PhaseClock | None = None,
                   planner_options: dict[str, Any] | None = None) -> RefinementResult:
    """Run ``strategy`` on ``loaded`` within the limits (see the module docstring).
    ``clock`` (the caller's, when it timed phases before) gets the time of each phase."""
    run = RefinementRun(loaded, planner, max_time=max_time, max_failures=max_failures,
                        attempts=attempts, max_level=max_level, fail_fast=fail_fast,
                        clock=clock, planner_options=dict(planner_options or {}))
    grounding_timeout = Outcome(RefinementStatus.TIMEOUT,
                                f"time limit of {max_time} s reached while grounding")
    try:  # a Ctrl-C here is the caller's: nothing has been tried yet
        strategy.prepare(run)
    except GroundingTimeout:  # the optimistic task took longer to ground than the limit
        return run.finish(grounding_timeout, strategy)
    try:
        outcome = strategy.run(run)
    except GroundingTimeout:  # a task (COAST's timestep rewrite) took longer to ground
        outcome = grounding_timeout
    except KeyboardInterrupt:
        outcome = Outcome(RefinementStatus.INTERRUPTED,
                          "interrupted (Ctrl-C); the stats so far are kept")
    return run.finish(outcome, strategy)
