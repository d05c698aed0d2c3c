"""COAST's refinement loop as a strategy of the refinement runner: a queue of constraint sets.

COAST's "improved" algorithm (Vu et al.): a priority queue of constraint sets of prefix
blocks, least-visited first, then the one with more blocks, then the newest. Each iteration
takes one, plans under it (the PDDL rewrite of :mod:`coast_z3.refine.coast`), computes the
stream plan and samples it with COAST's binding queue (:func:`coast_z3.refine.sampling.
bind_queue`: best-first over partial bindings) until the budget ``search_sample_ratio x``
(cumulative planning time) minus the cumulative sampling time is spent, each instance at
least once. Success returns the plan. Otherwise the set goes back into the queue unchanged
(more samples later) together with the set plus the new block.

It is a strategy, not a :class:`~coast_z3.refine.methods.Method`: a method turns a failure
into the next constraint set of one growing set, while COAST keeps a queue of sets and
re-enqueues the old one. The deadline, samplers, failure limit, stats and Ctrl-C are the
runner's (:mod:`coast_z3.refine.runner`), as for the methods.
"""

from __future__ import annotations

import heapq
import itertools
import time
from typing import Any

from ..errors import OptionError
from ..pddl.ground import ground
from ..planners import backend_options, lifted_solver
from ..planners.base import PlanStatus
from ..streams.problem import LoadedProblem
from .coast import (
    ENCODINGS,
    MIN_TIMESTEPS,
    Block,
    Relevance,
    coast_rewrite,
    steps_needed,
    strip_timesteps,
)
from .defaults import (
    DEFAULT_ATTEMPTS,
    DEFAULT_MAX_FAILURES,
    DEFAULT_MAX_LEVEL,
    DEFAULT_MAX_TIME_S,
    DEFAULT_MAX_TIMESTEPS,
    DEFAULT_SEARCH_SAMPLE_RATIO,
)
from .phases import PhaseClock
from .refinement import RefinementFailure
from .result import NO_PLAN, CoastStats, RefinementResult, RefinementStatus, no_plan_left
from .runner import (
    LOG,
    Outcome,
    RefinementRun,
    plan_text,
    run_refinement,
)


def prefix_block(failure: RefinementFailure, loaded: LoadedProblem | None = None,
                 encoding: str = "timesteps") -> Block:
    """The prefix block a refinement failure teaches: the plan and the step that failed (and,
    for the ``relevant`` encoding, what the failure can depend on)."""
    if encoding != "relevant":
        return (tuple(failure.plan), failure.step)
    fluents: frozenset[str] = frozenset()
    if loaded is not None:
        stream = next((s for s in loaded.streams.streams if s.name == failure.stream), None)
        fluents = frozenset(stream.fluents) if stream is not None else frozenset()
    return (tuple(failure.plan), failure.step, Relevance(frozenset(failure.objects), fluents))


class CoastQueue:
    """COAST's queue of constraint sets (see the module docstring)."""

    name = "coast"

    def __init__(self, encoding: str = "timesteps", *, timesteps: int | None = None,
                 max_timesteps: int = DEFAULT_MAX_TIMESTEPS,
                 search_sample_ratio: float = DEFAULT_SEARCH_SAMPLE_RATIO) -> None:
        if encoding not in ENCODINGS:
            raise OptionError(f"unknown COAST encoding {encoding!r}; choose from "
                              f"{', '.join(ENCODINGS)}")
        if encoding != "timesteps" and timesteps is not None:
            raise OptionError("timesteps= belongs to encoding='timesteps'")
        self.encoding = encoding
        self.timesteps = timesteps
        self.max_timesteps = max_timesteps
        self.search_sample_ratio = search_sample_ratio
        self.tasks: dict[tuple[Block, ...], Any] = {}  # ground (SAT) or lifted (FD) per set
        self.horizon: dict[tuple[Block, ...], int] = {}
        self.visits: dict[tuple[Block, ...], int] = {}
        self.order = itertools.count()
        self.queue: list[tuple[int, int, int, tuple[Block, ...]]] = [
            (0, 0, next(self.order), ())]
        self.longest = 0
        self.queue_pops = 0
        self.unsolvable_sets = 0
        self.timestep_growths = 0

    def prepare(self, run: RefinementRun) -> None:
        # the refinement sees the domain's own actions: the rewrite's auxiliaries (timestep
        # arguments, logs, flags) mean nothing to streams and must not reach the plan
        self.problem, self.facts, self.base = run.optimistic(run.max_level)
        run.optimistic_results = len(self.facts.results)
        self.by_key = {(a.name, a.args): a for a in self.base.actions}
        planner, planner_options = run.planner, run.planner_options
        if "invariant_time_limit" in backend_options(planner):
            # Fast Downward's invariant synthesis runs for minutes on the rewritten domains
            # (0-ary prefix flags under conditional effects; 7 s -> timeouts on the toy)
            planner_options.setdefault("invariant_time_limit", 1.0)
        run.start_planner()
        task_planner = run.task_planner
        lifted = lifted_solver(planner, task_planner)  # Fast Downward grounds for itself
        self.lifted = lifted

    def stats(self) -> CoastStats:
        return CoastStats(self.encoding, self.queue_pops, self.unsolvable_sets,
                          len(self.queue), self.timestep_growths)

    def feedback_stats(self) -> None:
        return None

    def _base_plan(self, steps) -> list:
        strip = strip_timesteps if self.encoding == "timesteps" else (lambda args: args)
        try:
            return [self.by_key[(name, strip(args))] for name, args in steps]
        except KeyError as missing:  # the rewrite only adds preconditions: cannot happen
            raise RuntimeError(f"the rewritten task planned {missing}, which the optimistic "
                               "task does not have") from None

    def _plan_under(self, run: RefinementRun, blocks: tuple[Block, ...]
                    ) -> tuple[PlanStatus, str, list | None]:
        """(status, reason, plan over the optimistic task's actions or None) for ``blocks``,
        growing the timesteps while the planner finds no plan that short."""
        tasks, horizon, lifted = self.tasks, self.horizon, self.lifted
        while True:
            task: Any = tasks.get(blocks)  # a ground task, or (domain, problem) for FD
            if task is None:
                if self.encoding == "timesteps":
                    horizon[blocks] = max(steps_needed(blocks), horizon.get(blocks)
                                          or self.timesteps
                                          or max(MIN_TIMESTEPS, 2 * self.longest))
                with run.clock.phase("grounding"):
                    task = coast_rewrite(run.loaded.domain, self.problem, list(blocks),
                                         encoding=self.encoding, timesteps=horizon.get(blocks))
                    if lifted is None:
                        task = ground(*task, deadline=run.deadline)
                tasks[blocks] = task
            with run.clock.phase("planning"):
                if lifted is not None:
                    planned = lifted(*task, deadline=run.deadline)
                    steps = planned.steps
                else:
                    planned = run.task_planner.solve(task, None, deadline=run.deadline)
                    steps = None if planned.plan is None else tuple(
                        (a.name, a.args) for a in planned.plan)
            run.planner_calls += 1
            status = planned.status
            # only "no plan that short" asks for more timesteps; a timeout or an error is final
            if (not no_plan_left(status) or self.encoding != "timesteps"
                    or horizon[blocks] >= self.max_timesteps):
                return status, planned.reason, (None if steps is None
                                                else self._base_plan(steps))
            horizon[blocks] = min(self.max_timesteps, 2 * horizon[blocks])
            del tasks[blocks]
            self.timestep_growths += 1

    def _push(self, blocks: tuple[Block, ...]) -> None:
        # least-visited first, then more blocks, then the newest (COAST's priority)
        heapq.heappush(self.queue, (self.visits.get(blocks, 0), -len(blocks),
                                    -next(self.order), blocks))

    def run(self, run: RefinementRun) -> Outcome:
        sampling_spent = 0.0
        choice: dict[tuple, int] = {}  # persists: a plan sampled again continues with new samples
        while self.queue:
            if run.out_of_time():
                return run.timeout()
            _, _, _, blocks = heapq.heappop(self.queue)
            self.visits[blocks] = self.visits.get(blocks, 0) + 1
            self.queue_pops += 1
            status, reason, plan = self._plan_under(run, blocks)
            if plan is None:
                if NO_PLAN.get(status) in (RefinementStatus.TIMEOUT, RefinementStatus.ERROR):
                    return Outcome(NO_PLAN[status], f"planner: {reason}")
                self.unsolvable_sets += 1
                continue  # this set is exhausted; the older ones stay in the queue
            budget = self.search_sample_ratio * run.clock.seconds["planning"] - sampling_spent
            t0 = time.perf_counter()
            self.longest = max(self.longest, len(plan))
            LOG.info("set of %d block(s), plan %d: %s", len(blocks), run.planner_calls,
                     plan_text([(a.name, a.args) for a in plan]))
            attempt = run.refine(self.base, self.facts, plan, budget_s=max(0.0, budget),
                                 choice=choice, binding_queue=True)
            sampling_spent += time.perf_counter() - t0
            if attempt.failure is None:
                return run.solved(attempt)
            limit = run.failed(attempt, "; blocked that prefix")
            if limit is not None:
                return limit
            run.constraints_learned += 1
            with run.clock.phase("learning"):
                self._push(blocks)  # the same set again later: other samples may work
                new = prefix_block(attempt.failure, run.loaded, self.encoding)
                if new not in blocks:
                    self._push(blocks + (new,))
        return Outcome(RefinementStatus.UNSOLVABLE,
                       "every constraint set in COAST's queue is unsolvable")


def refine_coast(loaded: LoadedProblem, planner: str = "fd", *,
                 max_time: float = DEFAULT_MAX_TIME_S, max_failures: int = DEFAULT_MAX_FAILURES,
                 attempts: int = DEFAULT_ATTEMPTS, max_level: int = DEFAULT_MAX_LEVEL,
                 search_sample_ratio: float = DEFAULT_SEARCH_SAMPLE_RATIO,
                 encoding: str = "timesteps", timesteps: int | None = None,
                 max_timesteps: int = DEFAULT_MAX_TIMESTEPS, fail_fast: bool = False,
                 clock: PhaseClock | None = None, **planner_options: Any) -> RefinementResult:
    """Plan and refine ``loaded`` with COAST's loop (see the module docstring).

    ``encoding``: see :func:`coast_z3.refine.coast.coast_rewrite`. With ``"timesteps"`` a
    constraint set starts with ``timesteps`` timestep objects (default: ``MIN_TIMESTEPS`` or
    twice the longest plan seen) and doubles them, up to ``max_timesteps``, when the planner
    finds no plan that short: COAST fixes the number in its domain files, which a library
    cannot know."""
    strategy = CoastQueue(encoding, timesteps=timesteps, max_timesteps=max_timesteps,
                          search_sample_ratio=search_sample_ratio)
    return run_refinement(loaded, strategy, planner, max_time=max_time,
                          max_failures=max_failures, attempts=attempts, max_level=max_level,
                          fail_fast=fail_fast, clock=clock, planner_options=planner_options)
