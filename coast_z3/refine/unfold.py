"""A task plan over shared optimistic objects, renamed to the objects of its own instances.

With shared optimistic outputs (PDDLStream's default) one object stands for the outputs of
every instance of a stream: a plan's two motions both take ``#control1``. Before such a plan
is sampled, the instances it relies on get outputs of their own
(:func:`coast_z3.streams.optimistic.refine_shared`), and each shared object then stands for
a few of them. Rather than plan again over the refined task (a long plan found again from
scratch, and perhaps over other shared instances), the same plan is renamed: step by step,
each argument becomes one of the objects it stands for, such that the step is an action of
the refined task and applicable in the state the renamed prefix reaches, and the goal holds
at the end. A depth-first search over those choices.

A shared object can also hide a step: PDDLStream's kitchen placed one cup at the shared
grasp pose and picked the next cup from it without moving, since both grasp poses were one
object. So where no renaming of a step is applicable, one action of the task that makes a
missing precondition true may be inserted before it (the move between the two poses). The
result is a plan of the refined task, checked step by step; when none is found within the
search budget, the loop plans again.
"""

from __future__ import annotations

import itertools
from collections import defaultdict
from collections.abc import Mapping, Sequence

from ..pddl.task import GroundAction, GroundTask

#: renamed steps tried (inserted ones included) before the loop plans again instead
MAX_NODES = 20_000
#: renamings of one step tried at most (the product of its arguments' candidates)
MAX_STEP_OPTIONS = 4_096
#: longer plans are planned again rather than renamed (the search recurses once a step)
MAX_STEPS = 300


def unfold(task: GroundTask, plan: Sequence[GroundAction],
           stands_for: Mapping[str, Sequence[str]], max_nodes: int = MAX_NODES,
           insert: bool = True) -> list[GroundAction] | None:
    """``plan`` with each argument renamed to one of the objects ``stands_for`` gives it
    (itself when it gives none), valid in ``task``; with ``insert``, one action may be put
    before a step whose renamings all miss a precondition (see the module docstring). None
    when no such plan is found within ``max_nodes`` steps tried."""
    if len(plan) > MAX_STEPS:
        return None
    index = {(a.name, a.args): a for a in task.actions}
    options: list[list[GroundAction]] = []
    for action in plan:
        choices = [list(stands_for.get(x, (x,))) for x in action.args]
        size = 1
        for c in choices:
            size *= len(c)
        if size > MAX_STEP_OPTIONS:
            return None
        found = [index[(action.name, combo)] for combo in itertools.product(*choices)
                 if (action.name, combo) in index]
        if not found:
            return None
        options.append(found)
    adders: dict[int, list[GroundAction]] = defaultdict(list)
    if insert:
        for action in task.actions:
            for fact in action.add:
                adders[fact].append(action)
    budget = [max_nodes]

    def bridges(state: frozenset[int], step: int):
        """Actions applicable in ``state`` after which a renaming of ``step`` is: each
        adds a precondition some renaming misses."""
        seen: set[int] = set()
        for option in options[step]:
            for fact in option.pre_pos:
                if fact in state:
                    continue
                for bridge in adders.get(fact, ()):
                    if id(bridge) in seen or not task.applicable(bridge, state):
                        continue
                    seen.add(id(bridge))
                    yield bridge

    def search(step: int, state: frozenset[int], chosen: list[GroundAction]
               ) -> list[GroundAction] | None:
        if step == len(plan):
            return chosen if task.goal_reached(state) else None
        applicable = [o for o in options[step] if task.applicable(o, state)]
        for option in applicable:
            budget[0] -= 1
            if budget[0] < 0:
                return None
            found = search(step + 1, task.apply(option, state), chosen + [option])
            if found is not None:
                return found
        if applicable or not insert:
            return None
        for bridge in bridges(state, step):
            after = task.apply(bridge, state)
            for option in options[step]:
                if not task.applicable(option, after):
                    continue
                budget[0] -= 1
                if budget[0] < 0:
                    return None
                found = search(step + 1, task.apply(option, after),
                               chosen + [bridge, option])
                if found is not None:
                    return found
        return None

    return search(0, task.initial_state(), [])
