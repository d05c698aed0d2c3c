"""Plan, refine, learn: the loop of the ``incremental`` and ``viz-coast`` methods.

The optimistic task is ground once; its objects are the interned values and the optimistic
outputs of stream instances. Each iteration asks the planner (the same live SAT session every
time) for a plan under the constraints learned so far, computes its stream plan, and samples
it in order, binding optimistic outputs to real values. A stream instance that yields nothing
within its attempts is a *refinement failure*: the action that first relies on one of its
certified facts, in the symbolic state where the plan applies it, is blocked (``forbid(action,
when=that state)``), and the planner is asked again. Success returns the plan over real values.

:class:`MethodLoop` is that loop as a strategy of the refinement runner
(:mod:`coast_z3.refine.runner`, which owns the deadline, samplers, stats and Ctrl-C); the
method (:mod:`coast_z3.refine.methods`) decides what each failure teaches.
"""

from __future__ import annotations

from typing import Any

from ..constraints.builder import ConstraintBuilder
from ..constraints.model import ConstraintSet
from ..errors import ConstraintError
from ..pddl.model import Atom
from ..streams.optimistic import refine_shared, stream_plan
from ..streams.problem import LoadedProblem
from .defaults import (
    DEFAULT_ATTEMPTS,
    DEFAULT_MAX_FAILURES,
    DEFAULT_MAX_LEVEL,
    DEFAULT_MAX_LEVELS,
    DEFAULT_MAX_TIME_S,
)
from .methods import IncrementalMethod, Method
from .phases import PhaseClock
from .refinement import RefinementFailure, known_false_facts
from .replay import plan_states
from .result import (
    NO_PLAN,
    FeedbackStats,
    LoopStats,
    RefinementResult,
    RefinementStatus,
    no_plan_left,
)
from .runner import (
    LOG,
    Outcome,
    RefinementRun,
    plan_text,
    run_refinement,
)
from .unfold import unfold

#: optimistic output sets one stream instance may get (see MethodLoop._fresh_copies)
MAX_COPIES = 3
#: refinements of shared results one plan gets renamed through before it is planned again
MAX_UNFOLDS = 4

__all__ = ["MethodLoop", "RefinementFailure", "RefinementResult", "refine",
           "refine_incremental"]

class MethodLoop:
    """One growing constraint set on one optimistic task; ``method`` learns from failures.

    When the learned blocks leave no plan, the loop goes back to the constraints it started
    with (COAST's re-enqueued older sets, in the form that fits one live SAT session) and
    samples on; when no optimistic plan is left and the last instantiation level still made
    new results, one more level is instantiated (up to ``max_levels``). With shared optimistic
    outputs (``loaded.shared_outputs``, PDDLStream's default) a plan is renamed onto the
    instances it relies on before it is refined (:meth:`_unshare`)."""

    def __init__(self, method: Method, constraints: ConstraintSet | None = None,
                 max_levels: int = DEFAULT_MAX_LEVELS,
                 search_sample_ratio: float | None = None) -> None:
        self.method = method
        #: PDDLStream's ``search_sample_ratio``: when given, a plan is resampled past the
        #: fixed number of passes for up to this times the mean planning time of a plan
        #: (the replan a failure would cost)
        self.search_sample_ratio = search_sample_ratio
        self.name = method.name
        self.base = constraints if constraints is not None else ConstraintSet()
        self.constraints = self.base  # what the planner plans under now
        self.max_levels = max_levels
        self.names: dict = {}  # the optimistic objects of each instance, stable across levels
        self.known_false: frozenset[Atom] = frozenset()
        self.restarts = 0
        self.raised_level: int | None = None
        #: optimistic output sets per stream instance (one unless a fresh copy was given)
        self.copies: dict[tuple[str, tuple[str, ...]], int] = {}
        #: the sampled instances behind the failures since the last fresh copies
        self.behind_failures: set[tuple[str, tuple[str, ...]]] = set()
        self.fresh_copies = 0
        #: with shared optimistic outputs (``loaded.shared_outputs``): the instances given
        #: outputs of their own so far; None: every instance has its own from the start
        self.refined: frozenset[tuple[str, tuple[str, ...]]] | None = None
        self.shared_refinements = 0  # plans whose shared instances were refined
        self.unshared_after_no_plan = False  # no plan over shared objects: sharing dropped
        self.instances_refined = 0
        self.unfolded = 0  # of which renamed onto the refined instances (not planned again)

    def _instantiate(self, run: RefinementRun) -> None:
        """The optimistic task at ``self.level`` without the facts known false."""
        _, self.facts, self.task = run.optimistic(self.level, names=self.names,
                                                  exclude=self.known_false,
                                                  copies=self.copies, refined=self.refined)

    def _unshare(self, run: RefinementRun, actions: list) -> list | None:
        """With shared optimistic outputs: the plan over objects of its own instances, or
        None to plan again. While the plan relies on shared results, the chain of them gets
        outputs of its own, the task is instantiated again and the plan renamed onto them
        (:func:`coast_z3.refine.unfold.unfold`); a plan over shared objects cannot be
        sampled as it is, one object standing for the outputs of several instances (two
        motions with the same control). When no renaming is found, the loop plans again
        over the refined task, as PDDLStream does."""
        if self.refined is None:
            return actions
        for renamed in range(MAX_UNFOLDS + 1):
            with run.clock.phase("refinement"):
                ordered = stream_plan(run.loaded.domain, [(a.name, a.args) for a in actions],
                                      self.facts, plan_states(self.task, actions),
                                      goal=run.loaded.goal)
                chain, stands_for = refine_shared(ordered, self.facts, run.loaded.session,
                                                  self.names)
            if not chain:
                return actions
            if renamed == MAX_UNFOLDS:
                return None  # renamed often enough: plan over what is refined
            if self.refined.issuperset(chain):
                # refined already, yet the plan relies on shared results: their own outputs
                # are beyond the level bound. Deeper, or (at the last level) every instance
                # with outputs of its own from now on
                if self.level < self.max_levels:
                    self.level += 1
                    self.raised_level = self.level
                else:
                    self.refined = None
                LOG.info("the plan relies on shared results refined beyond the level bound: "
                         "%s", "one level deeper" if self.refined is not None
                         else "outputs of their own for every instance from now on")
                self._instantiate(run)
                return None
            self.refined = self.refined | frozenset(chain)
            self.instances_refined = len(self.refined)
            self.shared_refinements += 1
            self._instantiate(run)
            with run.clock.phase("refinement"):
                unfolded = unfold(self.task, actions, stands_for)
            LOG.info("plan over shared optimistic outputs: %d instance(s) get their own; "
                     "%s", len(chain), "plan again" if unfolded is None else "renamed")
            if unfolded is None:
                return None
            self.unfolded += 1
            actions = unfolded
        return None

    def _note_samplers(self, run: RefinementRun, attempt) -> None:
        """Remember the instances that can still give new samples behind a failure: the
        failed one and, through what cannot (a fluent stream, a function or a list that has
        given all: inverse kinematics, a collision-free motion), the instances that made its
        inputs (the placement the configuration was solved for)."""
        producers = {o: r for r in attempt.ordered for o in r.outputs}
        samplers = run.samplers
        stack, seen = [attempt.failed], set()
        while stack:
            result = stack.pop()
            if result is None or id(result) in seen:
                continue
            seen.add(id(result))
            inputs = tuple(attempt.origin.get(x, x) for x in result.inputs)
            # over optimistic inputs: the instances that made them first
            if not any(run.loaded.session.is_optimistic(x) for x in inputs) \
                    and samplers.can_give_more(result, inputs):
                self.behind_failures.add((result.stream.name, inputs))
            else:
                stack.extend(producers.get(x) for x in result.inputs)

    def _fresh_copies(self, run: RefinementRun) -> bool:
        """Give each instance behind the failures one more optimistic output set (up to
        ``MAX_COPIES``); True when one got it. Why: the learned blocks are on optimistic
        objects, and once they cover every plan over the objects there are, no plan is left
        however deep the instantiation goes (PDDLStream's idtmp: four blocked motions
        between the four placements' configurations, then "unsolvable"); a fresh
        placement is sampled anew and its motions are not blocked."""
        grown = False
        for key in sorted(self.behind_failures):
            if self.copies.get(key, 1) < MAX_COPIES:
                self.copies[key] = self.copies.get(key, 1) + 1
                grown = True
        self.behind_failures.clear()
        if grown:
            self.fresh_copies += 1
            self._instantiate(run)
        return grown

    def prepare(self, run: RefinementRun) -> None:
        self.level = run.max_level
        if run.loaded.shared_outputs:
            self.refined = frozenset()
        self._instantiate(run)
        run.optimistic_results = len(self.facts.results)
        run.start_planner()

    def stats(self) -> LoopStats:
        return LoopStats(len(self.constraints.constraints), self.restarts, self.raised_level,
                         len(self.known_false), self.fresh_copies, self.shared_refinements,
                         self.unfolded, self.instances_refined, self.unshared_after_no_plan)

    def feedback_stats(self) -> FeedbackStats | None:
        return self.method.feedback_stats()

    def run(self, run: RefinementRun) -> Outcome:
        method, clock, loaded = self.method, run.clock, run.loaded
        retryable = False  # a failure since the last restart that more samples could undo
        choice: dict[tuple, int] | None = None  # persistent sample choice, after a restart
        goal_retries: dict[tuple, int] = {}  # symbolic plan -> goal-only failures resampled
        while True:
            if run.out_of_time():
                return run.timeout()
            try:
                with clock.phase("planning"):
                    planned = run.task_planner.solve(self.task, self.constraints,
                                                     deadline=run.deadline)
            except ConstraintError as error:  # the constraints do not apply to this task
                with clock.phase("feedback"):
                    fixed = method.repair(error, self.constraints)
                if fixed is None:
                    raise
                self.constraints = fixed
                continue
            run.planner_calls += 1
            if not planned.status.solved:
                unsolvable = no_plan_left(planned.status)
                if unsolvable and self.refined is not None:
                    # shared objects stand for many: a constraint or a negative precondition
                    # over one (two blocks never at one pose) can rule out every plan the
                    # instances' own objects allow; from now on every instance has its own.
                    # Before the constraint writer is asked to relax: the constraints may
                    # be right, and a VLM would be told to weaken them (session 10)
                    self.refined = None
                    self.unshared_after_no_plan = True
                    LOG.info("no plan over shared optimistic outputs: every instance gets "
                             "outputs of its own")
                    self._instantiate(run)
                    continue
                if unsolvable:
                    with clock.phase("feedback"):
                        relaxed = method.relax(planned.reason, list(planned.diagnostics.get(
                            "conflicting_constraints", ())), self.constraints)
                    if relaxed is not None:
                        self.constraints = relaxed
                        continue
                if unsolvable and retryable and self.constraints is not self.base:
                    # the learned blocks leave no plan: one of them may come from unlucky
                    # samples, so go back to the constraints we started with, as COAST goes
                    # back to older sets, and sample on from where sampling stopped
                    # (probabilistic completeness; failures and time still bound the loop)
                    self.constraints = self.base
                    choice = {} if choice is None else choice
                    method.reset()
                    self.restarts += 1
                    retryable = False
                    continue
                if unsolvable and self._fresh_copies(run):
                    continue  # fresh samples for what failed: plans the blocks do not cover
                if unsolvable and self.level < self.max_levels and \
                        any(r.level == self.level - 1 for r in self.facts.results):
                    self.level += 1  # the instantiation was cut at its level bound: go deeper
                    self._instantiate(run)
                    self.raised_level = self.level
                    continue
                return Outcome(NO_PLAN[planned.status], f"no optimistic plan: {planned.reason}")
            LOG.info("plan %d: %s", run.planner_calls,
                     plan_text([(a.name, a.args) for a in planned.plan]))
            actions = self._unshare(run, list(planned.plan))
            if actions is None:
                continue  # the plan relied on shared results: plan over their own
            budget = None
            if self.search_sample_ratio is not None:  # what a replan costs, on average
                budget = self.search_sample_ratio * run.clock.seconds["planning"] / max(
                    1, run.planner_calls)
            attempt = run.refine(self.task, self.facts, actions, choice=choice,
                                 budget_s=budget)
            if attempt.failure is None:
                return run.solved(attempt)
            limit = run.failed(attempt)
            self._note_samplers(run, attempt)
            retryable = retryable or attempt.retryable
            plan = attempt.symbolic
            step = attempt.failure.step
            symbolic = attempt.failure.relevant
            if limit is not None:
                return limit
            with clock.phase("learning"):
                false = known_false_facts(loaded, attempt.failed, run.samplers)
                goal_only = (not false and plan and attempt.retryable and attempt.goal_only
                             and goal_retries.get(tuple(plan), 0) < 3)
            if false:  # a test said no on real values: drop the fact, not an action
                self.known_false |= false
                LOG.info("known false on real values: %s", ", ".join(map(str, sorted(
                    false, key=str))))
                self._instantiate(run)
                continue
            if not plan:
                return Outcome(RefinementStatus.UNSOLVABLE, "the goal holds only "
                               f"optimistically and {attempt.failure.reason}")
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
                         reason=run.failures[-1].reason, id=f"block-{len(run.failures)}")
                self.constraints = method.learn(run.failures[-1], c.build().constraints[0],
                                                self.constraints)
            clock.move("learning", "feedback", method.feedback_time_s - asked)
            LOG.info("learned: never (%s %s) when %s", name, " ".join(args),
                     " and ".join(map(str, sorted(symbolic, key=str))) or "always")
            run.constraints_learned += 1


def refine_incremental(loaded: LoadedProblem, planner: str = "auto",
                       **options: Any) -> RefinementResult:
    """Solve ``loaded`` with the ``incremental`` method (see :func:`refine`)."""
    return refine(loaded, IncrementalMethod(), planner, **options)


def refine(loaded: LoadedProblem, method: Method, planner: str = "auto", *,
           max_time: float = DEFAULT_MAX_TIME_S, max_failures: int = DEFAULT_MAX_FAILURES,
           attempts: int = DEFAULT_ATTEMPTS, max_level: int = DEFAULT_MAX_LEVEL,
           constraints: ConstraintSet | None = None, fail_fast: bool = False,
           max_levels: int = DEFAULT_MAX_LEVELS, clock: PhaseClock | None = None,
           search_sample_ratio: float | None = None,
           **planner_options: Any) -> RefinementResult:
    """Plan and refine ``loaded``; ``method`` turns each refinement failure into constraints.
    ``constraints`` (over the domain's predicates and the problem's objects) hold from the
    first plan on. When no optimistic plan is left and the last instantiation level still
    made new results, one more level is instantiated (up to ``max_levels``), as PDDLStream
    raises its complexity bound: a goal five increments away needs five levels. ``clock``
    (the caller's, when it timed phases before) gets the time of each phase; the result's
    stats carry them (:mod:`coast_z3.refine.phases`). ``search_sample_ratio`` (PDDLStream's
    keyword): a plan is resampled past ``attempts`` passes for up to this times the mean
    planning time per plan, as PDDLStream's adaptive algorithm weighs sampling time against
    search time; without it the number of passes is fixed (deterministic)."""
    return run_refinement(loaded, MethodLoop(method, constraints, max_levels,
                                             search_sample_ratio), planner,
                          max_time=max_time, max_failures=max_failures, attempts=attempts,
                          max_level=max_level, fail_fast=fail_fast, clock=clock,
                          planner_options=planner_options)
