"""What a method learns from a refinement failure: the constraint it adds to the planner.

``incremental`` (IDTMP-like) keeps every state-action block. ``viz-coast`` adds each block as
*temporary* and records the failure in a feedback cache of size ``k``; when the cache is full
it calls the revision hook with the cached failures and the current constraints (the VLM layer
fills the hook: it revises the constraints file). The hook returns the new constraint set, or
None; without a hook, or when it returns None, the temporary blocks are dropped and blocks
from then on are kept, as in ``incremental``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Protocol

from ..constraints.model import Constraint, ConstraintSet

ReviseHook = Callable[[list, ConstraintSet], "ConstraintSet | None"]


class Method(Protocol):
    name: str

    def learn(self, failure, block: Constraint, constraints: ConstraintSet) -> ConstraintSet:
        """The constraints to plan with after ``failure`` (``block`` forbids its action in
        its state)."""


class IncrementalMethod:
    name = "incremental"

    def learn(self, failure, block: Constraint, constraints: ConstraintSet) -> ConstraintSet:
        del failure
        return constraints.with_constraints(block)


class VizCoastMethod:
    name = "viz-coast"

    def __init__(self, feedback_size: int = 5, revise: ReviseHook | None = None) -> None:
        if feedback_size < 1:
            raise ValueError("feedback_size must be at least 1")
        self.feedback_size = feedback_size
        self.revise = revise
        self.cache: list = []
        self.temporary: list[str] = []
        self.permanent = False
        self.revisions = 0

    def learn(self, failure, block: Constraint, constraints: ConstraintSet) -> ConstraintSet:
        if self.permanent:
            return constraints.with_constraints(block)
        temporary = replace(block, id=f"tmp-{block.id}")
        self.cache.append(failure)
        self.temporary.append(temporary.id)
        constraints = constraints.with_constraints(temporary)
        if len(self.cache) < self.feedback_size:
            return constraints
        revised = self.revise(list(self.cache), constraints) if self.revise else None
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
        return revised.without(*[c for c in revised.ids() if c.startswith("tmp-")])


METHODS: dict[str, Callable[..., Method]] = {"incremental": IncrementalMethod,
                                             "viz-coast": VizCoastMethod}
