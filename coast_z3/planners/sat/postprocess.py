"""Drop redundant actions from a plan (greedy action elimination, Nakhost and Müller 2010).

Why: a SAT plan found at a horizon longer than the shortest one (the geometric and
interleaved schedules, or any ∃-step plan) may contain actions that do nothing useful, such as
picking a block and putting it back. The refinement loop would then sample grasps and motions
for them. Elimination removes an action together with every later action that becomes
inapplicable without it, and keeps the removal when the rest still reaches the goal and keeps
every constraint; repeated until nothing more can go.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence

from ...constraints.grounding import (
    GroundBefore,
    GroundConstraint,
    GroundCount,
    GroundForbid,
    GroundInvariant,
    evaluate,
    facts_of,
)
from ...pddl.task import GroundTask


class PlanChecker:
    """Ground constraints evaluated on the states of a sequential plan."""

    def __init__(self, task: GroundTask, constraints: Sequence[GroundConstraint],
                 opaque: bool = False) -> None:
        self.task = task
        self.opaque = opaque  # constraints we cannot evaluate: never change the plan
        self.forbid: dict[int, list] = defaultdict(list)
        self.invariants: list = []
        self.counts: list[GroundCount] = []
        self.befores: list[GroundBefore] = []
        for c in constraints:
            if isinstance(c, GroundForbid):
                for a, when in c.instances:
                    self.forbid[a].append(when)
            elif isinstance(c, GroundInvariant):
                self.invariants.extend((x, bool(facts_of(x, 1))) for x in c.formulas)
            elif isinstance(c, GroundCount):
                self.counts.append(c)
            elif isinstance(c, GroundBefore):
                self.befores.append(c)

    def ok(self, plan: Sequence[int], states: Sequence[frozenset[int]]) -> bool:
        for t, a in enumerate(plan):
            if any(evaluate(x, states[t], states[t + 1]) for x in self.forbid.get(a, ())):
                return False
        for x, transition in self.invariants:
            if transition:
                if not all(evaluate(x, states[t], states[t + 1]) for t in range(len(plan))):
                    return False
            elif not all(evaluate(x, s) for s in states):
                return False
        for c in self.counts:
            for bound, formulas in c.entries:
                for s in states:
                    n = sum(evaluate(x, s) for x in formulas)
                    if (n > bound) if c.at_most else (n < bound):
                        return False
        for before in self.befores:
            for firsts, seconds in before.entries:
                first_set, second_set = set(firsts), set(seconds)
                seen = False
                for a in plan:
                    if a in second_set and not seen:
                        return False
                    seen = seen or a in first_set
        return True


def _run(task: GroundTask, plan: Sequence[int]) -> list[frozenset[int]] | None:
    states = [task.initial_state()]
    for a in plan:
        action = task.actions[a]
        if not task.applicable(action, states[-1]):
            return None
        states.append(task.apply(action, states[-1]))
    return states if task.goal_reached(states[-1]) else None


def eliminate_actions(task: GroundTask, plan: Sequence[int],
                      checker: PlanChecker | None = None) -> list[int]:
    """The plan without redundant actions (the input plan when it cannot be checked)."""
    current = list(plan)
    if checker is not None and checker.opaque:
        return current
    changed = True
    while changed:
        changed = False
        i = 0
        while i < len(current):
            candidate = current[:i]
            state = task.initial_state()
            for a in candidate:
                state = task.apply(task.actions[a], state)
            for a in current[i + 1:]:  # skip what no longer applies
                action = task.actions[a]
                if task.applicable(action, state):
                    candidate.append(a)
                    state = task.apply(action, state)
            if len(candidate) < len(current) and task.goal_reached(state):
                states = _run(task, candidate)
                if states is not None and (checker is None or checker.ok(candidate, states)):
                    current = candidate
                    changed = True
                    continue
            i += 1
    return current
