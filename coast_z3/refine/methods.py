"""What a method learns from a refinement failure: the constraint it adds to the planner.

``incremental`` (IDTMP-like) keeps every state-action block. ``viz-coast`` adds each block as
*temporary* and records the failure in a feedback cache of size ``k``; when the cache is full
it calls the revision hook with the cached failures and the current constraints (the VLM layer
fills the hook: it revises the constraints file). The hook returns the new constraint set, or
None; without a hook, or when it returns None, the temporary blocks are dropped and blocks
from then on are kept, as in ``incremental``.

``feedback`` is the whole VLM side (:class:`Feedback`, e.g. the visual reasoner): besides
``revise`` the loop calls ``relax`` when the planner finds no plan and ``repair`` when the
planner cannot apply the constraints; a method without ``feedback`` has neither, and the
loop ends there as it always did.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING, Protocol

from ..constraints.model import Constraint, ConstraintSet
from ..errors import ConstraintError, OptionError
from .defaults import DEFAULT_FEEDBACK_SIZE
from .result import FeedbackStats

if TYPE_CHECKING:
    from .refinement import RefinementFailure

ReviseHook = Callable[[list, ConstraintSet], "ConstraintSet | None"]


class Feedback(Protocol):
    """What the refinement loop can ask of a constraint writer (the VLM layer)."""

    def revise(self, failures: list, constraints: ConstraintSet) -> ConstraintSet | None: ...

    def relax(self, reason: str, conflicting: list, constraints: ConstraintSet
              ) -> ConstraintSet | None: ...

    def repair(self, error: Exception, constraints: ConstraintSet) -> ConstraintSet | None: ...


class Method(Protocol):
    """What the refinement loop asks of a method: ``learn`` turns a failure into the next
    constraint set; the other hooks have defaults here (a subclass keeps what it does not
    override), so the loop calls every hook directly.

    ``relax`` is asked when the planner proves there is no plan, ``repair`` when the planner
    cannot apply the constraints, ``reset`` when the loop goes back to the constraints it
    started with; ``feedback_stats`` reports the constraint writer's calls."""

    name: str
    #: seconds spent in the constraint writer's hooks during ``learn`` (the VLM's revision)
    feedback_time_s: float = 0.0

    def learn(self, failure: RefinementFailure, block: Constraint,
              constraints: ConstraintSet) -> ConstraintSet:
        """The constraints to plan with after ``failure`` (``block`` forbids its action in
        its state)."""
        ...

    def relax(self, reason: str, conflicting: list, constraints: ConstraintSet
              ) -> ConstraintSet | None:
        """No plan under ``constraints``: a less restrictive set, or None (the loop goes on
        without: restart, deeper instantiation, or unsolvable)."""
        del reason, conflicting, constraints
        return None

    def repair(self, error: ConstraintError, constraints: ConstraintSet
               ) -> ConstraintSet | None:
        """The planner cannot apply ``constraints``: a fixed set, or None (the loop
        re-raises ``error``)."""
        del error, constraints
        return None

    def reset(self) -> None:
        """The loop went back to the constraints it started with."""
        return None

    def feedback_stats(self) -> FeedbackStats | None:
        """The constraint writer's calls, for the stats (None: the method has none)."""
        return None


class IncrementalMethod(Method):
    name = "incremental"

    def learn(self, failure: RefinementFailure, block: Constraint,
              constraints: ConstraintSet) -> ConstraintSet:
        del failure
        return constraints.with_constraints(block)


class VizCoastMethod(Method):
    name = "viz-coast"

    def __init__(self, feedback_size: int = DEFAULT_FEEDBACK_SIZE, revise: ReviseHook | None = None,
                 feedback: Feedback | None = None) -> None:
        if feedback_size < 1:
            raise OptionError("feedback_size must be at least 1")
        if revise is not None and feedback is not None:
            raise OptionError("give revise= or feedback=, not both")
        self.feedback_size = feedback_size
        self.feedback = feedback
        self.revise = feedback.revise if feedback is not None else revise
        self.relaxations = 0
        self.repairs = 0
        self.cache: list = []
        self.temporary: list[str] = []
        self.permanent = False
        self.revisions = 0
        self.feedback_time_s = 0.0

    def learn(self, failure: RefinementFailure, block: Constraint,
              constraints: ConstraintSet) -> ConstraintSet:
        if self.permanent:
            return constraints.with_constraints(block)
        temporary = replace(block, id=f"tmp-{block.id}")
        self.cache.append(failure)
        self.temporary.append(temporary.id)
        constraints = constraints.with_constraints(temporary)
        if len(self.cache) < self.feedback_size:
            return constraints
        asked = time.perf_counter()
        revised = self.revise(list(self.cache), constraints) if self.revise else None
        self.feedback_time_s += time.perf_counter() - asked
        self.revisions += 1
        self.cache.clear()
        base = constraints.without(*self.temporary)
        self.temporary.clear()
        if revised is None:
            self.permanent = True
            return base
        if not isinstance(revised, ConstraintSet):
            raise TypeError(f"the revision hook returned {type(revised).__name__}, not a "
                            "ConstraintSet or None")
        return _strip_temporary(revised)

    def reset(self) -> None:
        """The loop went back to its first constraints: forget the temporary blocks."""
        self.cache.clear()
        self.temporary.clear()

    def relax(self, reason: str, conflicting: list, constraints: ConstraintSet
              ) -> ConstraintSet | None:
        """No plan: a less restrictive set from ``feedback``, or None (the loop stops)."""
        if self.feedback is None:
            return None
        relaxed = self.feedback.relax(reason, conflicting, constraints)
        if relaxed is None:
            return None
        self.relaxations += 1
        return self._restart(relaxed)

    def repair(self, error: ConstraintError, constraints: ConstraintSet
               ) -> ConstraintSet | None:
        """The planner could not apply the constraints: a fixed set, or None (re-raise)."""
        if self.feedback is None:
            return None
        repaired = self.feedback.repair(error, constraints)
        if repaired is None:
            return None
        self.repairs += 1
        return self._restart(repaired)

    def feedback_stats(self) -> FeedbackStats:
        return FeedbackStats(self.revisions, self.relaxations, self.repairs)

    def _restart(self, constraints: ConstraintSet) -> ConstraintSet:
        """A new file from the writer replaces the temporary blocks and the cache."""
        self.reset()
        return _strip_temporary(constraints)


def _strip_temporary(constraints: ConstraintSet) -> ConstraintSet:
    return constraints.without(*[c for c in constraints.ids() if c.startswith("tmp-")])


METHODS: dict[str, Callable[..., Method]] = {"incremental": IncrementalMethod,
                                             "viz-coast": VizCoastMethod}
