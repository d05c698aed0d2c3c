"""PDDLStream's ``PlanConstraints``: skeletons tried before the refinement loop plans.

A skeleton is a list of ``(action, args)`` whose arguments are Python values (interned as the
problem's objects), ``?x`` parameters (one object for every occurrence of the name in the
skeleton) or ``WILD`` (any object). Each skeleton is ground on the optimistic task by a
depth-first search over its steps (applicable in the state reached, consistent parameters, goal
reached after the last step) and each grounding is refined like a planner's plan, with more
samples on each retry, until the time or failure budget is spent. With ``exact=True`` (the
default, as in PDDLStream) only the skeletons' plans count; with ``exact=False`` the normal
loop runs when none of them refines.
"""

from __future__ import annotations

import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from ..pddl.ground import ground
from ..pddl.task import GroundAction, GroundTask
from ..streams.language import WILD, PlanConstraints
from ..streams.problem import LoadedProblem, optimistic_problem
from .defaults import DEFAULT_ATTEMPTS, DEFAULT_MAX_FAILURES, DEFAULT_MAX_LEVEL
from .refinement import PlanRefinement, refine_plan
from .result import stats_json
from .sampling import Samplers

#: one skeleton argument: ("object", name), ("param", "?x") or ("wild", None)
Arg = tuple[str, Any]


@dataclass(frozen=True, slots=True)
class SkeletonRun:
    """What trying the skeletons gave: the refinement that worked (None: none did), why."""

    refined: PlanRefinement | None
    reason: str
    tried: int
    stats: dict[str, Any]


def _args(loaded: LoadedProblem, args: Sequence[Any]) -> tuple[Arg, ...]:
    out: list[Arg] = []
    for value in args:
        if isinstance(value, str) and value == WILD:
            out.append(("wild", None))
        elif isinstance(value, str) and value.startswith("?"):
            out.append(("param", value.lower()))
        else:
            out.append(("object", loaded.session.intern(value)))
    return tuple(out)


def groundings(task: GroundTask, steps: Sequence[tuple[str, tuple[Arg, ...]]],
               node_limit: int = 50_000) -> Iterator[list[GroundAction]]:
    """Ground plans of ``task`` following ``steps`` to the goal, depth first."""
    by_name: dict[str, list[GroundAction]] = {}
    for action in task.actions:
        by_name.setdefault(action.name, []).append(action)
    nodes = [0]

    def match(args: tuple[Arg, ...], action: GroundAction, params: dict[str, str]
              ) -> dict[str, str] | None:
        if len(args) != len(action.args):
            return None
        bound = dict(params)
        for (kind, want), got in zip(args, action.args):
            if kind == "object" and want != got:
                return None
            if kind == "param" and bound.setdefault(want, got) != got:
                return None
        return bound

    def search(index: int, state, params: dict[str, str], chosen: list[GroundAction]):
        nodes[0] += 1
        if nodes[0] > node_limit:
            return
        if index == len(steps):
            if task.goal_reached(state):
                yield list(chosen)
            return
        name, args = steps[index]
        for action in by_name.get(name, ()):
            bound = match(args, action, params)
            if bound is None or not task.applicable(action, state):
                continue
            chosen.append(action)
            yield from search(index + 1, task.apply(action, state), bound, chosen)
            chosen.pop()

    yield from search(0, task.initial_state(), {}, [])


def try_skeletons(loaded: LoadedProblem, constraints: PlanConstraints, *, max_time: float,
                  max_failures: int = DEFAULT_MAX_FAILURES, attempts: int = DEFAULT_ATTEMPTS,
                  max_level: int = DEFAULT_MAX_LEVEL,
                  fail_fast: bool = True) -> SkeletonRun:
    """Refine the skeletons' groundings in turn, resampling, within the budgets."""
    start = time.perf_counter()
    deadline = time.monotonic() + max_time
    problem, facts = optimistic_problem(loaded, max_level)
    task = ground(loaded.domain, problem)
    samplers = Samplers(loaded, attempts, fail_fast, deadline)
    skeletons = [[(str(name).lower(), _args(loaded, args)) for name, args in skeleton]
                 for skeleton in constraints.skeletons or ()]
    failures, tried, reason = 0, 0, "no skeleton can be ground on the optimistic task"
    choice: dict[tuple, int] = {}

    def stats() -> dict[str, Any]:
        return {**stats_json(samplers.summary()), "skeletons": len(skeletons),
                "skeleton_plans": tried, "skeleton_failures": failures,
                "skeleton_time_s": time.perf_counter() - start}

    while failures < max_failures and time.monotonic() < deadline:
        progress = False
        for steps in skeletons:
            for actions in groundings(task, steps):
                tried += 1
                attempt = refine_plan(loaded, task, facts, actions, samplers, attempts,
                                      choice=choice)
                if attempt.failure is None:
                    return SkeletonRun(attempt, "a skeleton refined", tried, stats())
                failures += 1
                reason = attempt.failure.reason
                progress = progress or attempt.retryable
                if failures >= max_failures or time.monotonic() > deadline:
                    break
        if not progress:
            break
    return SkeletonRun(None, f"no skeleton refined: {reason}", tried, stats())
