"""Refine a plan someone else wrote (the VLM-only baseline): parse, ground, sample.

A written plan names actions and the objects it knows; arguments that streams will produce
(poses, grasps, trajectories) are written ``?``. Grounding finds, step by step, a ground
action of the optimistic task that matches the step and is applicable, backtracking over the
choices for ``?`` (depth-first, bounded), and checks that the goal holds at the end. The
ground plan is then refined exactly as the planner's plans are (:func:`refine_plan`). Every
way this can go wrong is reported in words a model can act on: the line that does not parse,
the step whose precondition fails and which fact is missing, the goal that is not reached,
or the stream that produced nothing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..errors import PlanFormatError
from ..pddl.ground import ground
from ..pddl.model import Domain
from ..pddl.task import GroundAction, GroundTask
from ..streams.language import Action
from ..streams.problem import LoadedProblem, optimistic_problem
from .defaults import DEFAULT_ATTEMPTS, DEFAULT_MAX_LEVEL
from .refinement import RefinementFailure, refine_plan
from .result import SamplingStats
from .sampling import Samplers

WILDCARD = "?"


@dataclass(frozen=True, slots=True)
class SkeletonStep:
    name: str
    args: tuple[str | None, ...]  # None: any object (a value a stream will produce)
    line: int

    def __str__(self) -> str:
        return f"({' '.join((self.name, *(a or WILDCARD for a in self.args)))})"


def parse_skeleton(text: str, domain: Domain, filename: str = "<plan>") -> list[SkeletonStep]:
    """One ``(action arg ...)`` per line, ``;`` comments; ``?`` (or ``?name``) is a wildcard.
    Unknown actions and wrong arities are :class:`PlanFormatError` at their line."""
    steps = []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split(";", 1)[0].strip()
        if not line:
            continue
        if line[0].isdigit():  # "1. (pick a)" numbering is common in replies
            line = line.split(maxsplit=1)[-1] if " " in line else ""
        if not (line.startswith("(") and line.endswith(")")):
            raise PlanFormatError(f"expected '(action arg ...)', got {raw.strip()!r}",
                                  filename=filename, line=number)
        name, *args = line[1:-1].split()
        name = name.lower()
        action = domain.action(name)
        if action is None:
            raise PlanFormatError(f"unknown action {name!r}; the domain has: "
                                  + ", ".join(a.name for a in domain.actions),
                                  filename=filename, line=number)
        if len(args) != len(action.parameters):
            raise PlanFormatError(
                f"action {name!r} takes {len(action.parameters)} argument(s) "
                f"({' '.join(p.name for p in action.parameters)}), got {len(args)}",
                filename=filename, line=number)
        steps.append(SkeletonStep(name, tuple(None if a.startswith(WILDCARD) else a.lower()
                                              for a in args), number))
    if not steps:
        raise PlanFormatError("the plan has no actions", filename=filename, line=1)
    return steps


@dataclass(frozen=True, slots=True)
class SkeletonGrounding:
    actions: list[GroundAction] | None
    reason: str = ""


def ground_skeleton(task: GroundTask, skeleton: list[SkeletonStep],
                    node_limit: int = 50_000) -> SkeletonGrounding:
    """A ground plan of ``task`` that follows ``skeleton`` and reaches the goal, or why not
    (at the deepest step any choice reached)."""
    by_name: dict[str, list[GroundAction]] = {}
    for action in task.actions:
        by_name.setdefault(action.name, []).append(action)
    deepest: list[Any] = [-1, ""]  # [step, why]: the deepest dead end so far
    nodes = [0]

    def matches(step: SkeletonStep, action: GroundAction) -> bool:
        return all(want is None or want == got for want, got in zip(step.args, action.args))

    def search(index: int, state: frozenset[int], chosen: list[GroundAction]
               ) -> list[GroundAction] | None:
        nodes[0] += 1
        if nodes[0] > node_limit:
            return None
        if index == len(skeleton):
            if task.goal_reached(state):
                return list(chosen)
            if index > deepest[0]:
                deepest[:] = [index, "the plan ends without reaching the goal"]
            return None
        step = skeleton[index]
        candidates = [a for a in by_name.get(step.name, ()) if matches(step, a)]
        applicable = [a for a in candidates if task.applicable(a, state)]
        if not applicable and index >= deepest[0]:
            deepest[:] = [index, _why_not(task, step, candidates, state, index)]
        for action in applicable:
            chosen.append(action)
            found = search(index + 1, task.apply(action, state), chosen)
            chosen.pop()
            if found is not None:
                return found
        return None

    found = search(0, task.initial_state(), [])
    if found is not None:
        return SkeletonGrounding(found)
    if nodes[0] > node_limit:
        return SkeletonGrounding(None, f"no grounding found within {node_limit} choices")
    return SkeletonGrounding(None, deepest[1])


def _why_not(task: GroundTask, step: SkeletonStep, candidates: list[GroundAction],
             state: frozenset[int], index: int) -> str:
    where = f"step {index} {step} (line {step.line})"
    if not candidates:
        return f"{where}: no such action exists for these objects"
    missing = [task.fact_name(f) for f in candidates[0].pre_pos if f not in state]
    present = [task.fact_name(f) for f in candidates[0].pre_neg if f in state]
    why = ", ".join([f"{m} is false" for m in missing] + [f"{p} is true" for p in present])
    return f"{where} is not applicable in the state the plan reaches there: {why}"


@dataclass(frozen=True, slots=True)
class SkeletonOutcome:
    status: str  # solved, format, no-grounding, refinement-failure
    reason: str
    plan: list[Action] | None = None
    preimage: list[tuple] | None = None
    failure: RefinementFailure | None = None


class SkeletonRefiner:
    """The optimistic task of one problem, ground once, and its samplers, kept across the
    plans tried on it (as the refinement loop keeps them across iterations)."""

    def __init__(self, loaded: LoadedProblem, *, max_level: int = DEFAULT_MAX_LEVEL,
                 attempts: int = DEFAULT_ATTEMPTS,
                 deadline: float | None = None) -> None:
        self.loaded = loaded
        problem, self.facts = optimistic_problem(loaded, max_level)
        self.task = ground(loaded.domain, problem)
        self.samplers = Samplers(loaded, attempts, deadline=deadline)
        self.attempts = attempts

    def try_plan(self, text: str, filename: str = "<plan>") -> SkeletonOutcome:
        try:
            skeleton = parse_skeleton(text, self.loaded.domain, filename)
        except PlanFormatError as error:
            return SkeletonOutcome("format", str(error))
        grounding = ground_skeleton(self.task, skeleton)
        if grounding.actions is None:
            return SkeletonOutcome("no-grounding", grounding.reason)
        attempt = refine_plan(self.loaded, self.task, self.facts, grounding.actions,
                              self.samplers, self.attempts)
        if attempt.failure is not None:
            return SkeletonOutcome("refinement-failure", attempt.failure.reason,
                                   failure=attempt.failure)
        return SkeletonOutcome("solved", f"plan of {len(attempt.plan or ())} action(s)",
                               attempt.plan, attempt.preimage)

    @property
    def stats(self) -> SamplingStats:
        """What sampling did on the plans tried so far."""
        return self.samplers.summary()
