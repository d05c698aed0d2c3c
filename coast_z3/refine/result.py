"""What a refinement run returns: its status, the failures it met and its stats.

The status is an enum (:class:`RefinementStatus`); its value is the word the command line and
``solve().stats["status"]`` print, so control flow compares members and only output turns
them into words. The stats are frozen dataclasses built once, when a run finishes, from the
counters it kept; :func:`stats_json` is the one place they become the JSON dict that
``Solution.stats`` and ``coast-z3 solve --json`` carry (same keys as before they were typed: a
key that means "this happened" is left out when it did not, as ``restarts`` always was).
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..planners.base import PlanStatus

if TYPE_CHECKING:  # refinement imports sampling, which reports in SamplingStats
    from ..streams.language import Action
    from .refinement import RefinementFailure


class RefinementStatus(enum.Enum):
    """How a refinement run ended; the value is the command line contract's word."""

    SOLVED = "solved"
    UNSOLVABLE = "unsolvable"
    TIMEOUT = "timeout"
    FAILURE_LIMIT = "failure-limit"
    INTERRUPTED = "interrupted"
    ERROR = "error"
    #: the plan found costs more than ``PlanConstraints(max_cost=)`` allows (``solve`` only)
    OVER_MAX_COST = "over-max-cost"

    @property
    def solved(self) -> bool:
        return self is RefinementStatus.SOLVED

    @property
    def json_status(self) -> str:
        """The word ``solve --json`` prints."""
        return self.value


#: a planner's status when it found no plan -> how the run ends (unsolvable within the horizon
#: is unsolvable to the loop: its planner already searched as far as it goes)
NO_PLAN: Mapping[PlanStatus, RefinementStatus] = {
    PlanStatus.UNSOLVABLE: RefinementStatus.UNSOLVABLE,
    PlanStatus.UNSOLVABLE_WITHIN_HORIZON: RefinementStatus.UNSOLVABLE,
    PlanStatus.TIMEOUT: RefinementStatus.TIMEOUT,
    PlanStatus.ERROR: RefinementStatus.ERROR,
}


def no_plan_left(status: PlanStatus) -> bool:
    """The planner proved there is no plan (as opposed to running out of time or failing)."""
    return NO_PLAN.get(status) is RefinementStatus.UNSOLVABLE


@dataclass(frozen=True, slots=True)
class StreamStats:
    """One stream's draws: how many, how many produced output, their seconds."""

    attempts: int
    successes: int
    time_s: float


@dataclass(frozen=True, slots=True)
class SamplingStats:
    """What sampling did (every refinement run reports it)."""

    time_s: float
    calls: int
    discarded: int  # samples a binding strategy drew and then dropped
    errors: tuple[Mapping[str, str], ...]  # stream functions that raised (not fail-fast)
    streams: Mapping[str, StreamStats]
    wild_facts: tuple[tuple[Any, ...], ...]  # facts a WildOutput reported about real values


@dataclass(frozen=True, slots=True)
class FeedbackStats:
    """A method's calls of its constraint writer (``viz-coast``'s VLM)."""

    revisions: int
    relaxations: int
    repairs: int


@dataclass(frozen=True, slots=True)
class LoopStats:
    """What the method loop (``incremental``, ``viz-coast``) did beyond the common counts."""

    constraints_at_end: int
    restarts: int = 0  # back to the given constraints after the learned blocks left no plan
    max_level: int | None = None  # the instantiation level, when the loop had to raise it
    facts_known_false: int = 0  # certified facts a test refuted on real values
    #: fresh optimistic outputs given to sampled instances after the blocks left no plan
    fresh_copies: int = 0
    #: plans over shared optimistic outputs whose instances got outputs of their own, of
    #: them those renamed onto those outputs (not planned again), and the instances refined
    shared_refinements: int = 0
    unfolded: int = 0
    instances_refined: int = 0
    #: no plan was left over shared objects, so every instance got outputs of its own
    unshared: bool = False


@dataclass(frozen=True, slots=True)
class CoastStats:
    """What COAST's queue did."""

    encoding: str
    queue_pops: int
    unsolvable_sets: int
    queue_left: int
    timestep_growths: int = 0


@dataclass(frozen=True, slots=True)
class RefinementStats:
    """The stats of one refinement run (see :func:`stats_json` for their JSON keys)."""

    method: str
    planner_calls: int
    optimistic_results: int
    constraints_learned: int
    refinement_failures: int
    sampling: SamplingStats
    phases: Mapping[str, float]  # PhaseClock.stats(): <phase>_time_s, total_time_s, other
    strategy: LoopStats | CoastStats
    backend: str | None = None  # the backend ``auto`` chose
    feedback: FeedbackStats | None = None
    preimage: tuple[tuple[Any, ...], ...] | None = None  # solved: the facts samples certified
    cost: float | None = None  # solved: the refined plan's cost


@dataclass(frozen=True, slots=True)
class RefinementResult:
    plan: list[Action] | None
    status: RefinementStatus
    reason: str
    failures: tuple[RefinementFailure, ...] = ()
    stats: RefinementStats | None = None  # None: no refinement run (a skeleton's plan)


def stats_json(stats: RefinementStats | SamplingStats) -> dict[str, Any]:
    """The JSON dict of a run's stats (or of its sampling alone), in the keys and order the
    command line and ``Solution.stats`` have always had."""
    if isinstance(stats, SamplingStats):
        return {"sampling_time_s": stats.time_s, "stream_errors": [dict(e) for e in stats.errors],
                "streams": {name: {"attempts": s.attempts, "successes": s.successes,
                                   "time_s": s.time_s} for name, s in stats.streams.items()},
                "wild_facts": list(stats.wild_facts), "stream_calls": stats.calls,
                "samples_discarded": stats.discarded}
    out: dict[str, Any] = {"planner_calls": stats.planner_calls,
                           "optimistic_results": stats.optimistic_results,
                           "method": stats.method,
                           "constraints_learned": stats.constraints_learned}
    strategy = stats.strategy
    if isinstance(strategy, CoastStats):
        out.update(queue_pops=strategy.queue_pops, unsolvable_sets=strategy.unsolvable_sets,
                   coast_encoding=strategy.encoding)
        if strategy.timestep_growths:
            out["timestep_growths"] = strategy.timestep_growths
    else:
        if strategy.restarts:
            out["restarts"] = strategy.restarts
        if strategy.max_level is not None:
            out["max_level"] = strategy.max_level
        if strategy.facts_known_false:
            out["facts_known_false"] = strategy.facts_known_false
        if strategy.fresh_copies:
            out["fresh_copies"] = strategy.fresh_copies
        if strategy.shared_refinements:
            out.update(shared_refinements=strategy.shared_refinements,
                       plans_unfolded=strategy.unfolded,
                       instances_refined=strategy.instances_refined)
        if strategy.unshared:
            out["unshared_after_no_plan"] = True
    if stats.preimage is not None:
        out.update(preimage=list(stats.preimage), cost=stats.cost)
    out.update(stats_json(stats.sampling), refinement_failures=stats.refinement_failures)
    if isinstance(strategy, CoastStats):
        out["queue_left"] = strategy.queue_left
    else:
        out["constraints_at_end"] = strategy.constraints_at_end
    out.update(stats.phases)
    if stats.backend is not None:
        out["backend"] = stats.backend
    if stats.feedback is not None:
        out.update(revisions=stats.feedback.revisions, relaxations=stats.feedback.relaxations,
                   repairs=stats.feedback.repairs)
    return out
