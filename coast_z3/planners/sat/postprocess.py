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
    """Ground constraints evaluated on the states of a sequential plan: per state
    (:meth:`state_ok`: state invariants, counts), per step (:meth:`step_ok`: the action's
    forbids, transition invariants) and over the whole plan (:meth:`ok`, with ``before``).
    The greedy guide (:mod:`.guide`) checks its successors with the same two methods."""

    def __init__(self, task: GroundTask, constraints: Sequence[GroundConstraint],
                 opaque: bool = False) -> None:
        self.task = task
        self.opaque = opaque  # constraints we cannot evaluate: never change the plan
        self.forbid: dict[int, list] = defaultdict(list)
        self.state_invariants: list = []
        self.step_invariants: list = []  # over a state and its successor
        self.counts: list[GroundCount] = []
        self.befores: list[GroundBefore] = []
        for c in constraints:
            if isinstance(c, GroundForbid):
                for a, when in c.instances:
                    self.forbid[a].append(when)
            elif isinstance(c, GroundInvariant):
                for x in c.formulas:
                    (self.step_invariants if facts_of(x, 1) else
                     self.state_invariants).append(x)
            elif isinstance(c, GroundCount):
                self.counts.append(c)
            elif isinstance(c, GroundBefore):
                self.befores.append(c)

    def state_ok(self, s: frozenset[int]) -> bool:
        if not all(evaluate(x, s) for x in self.state_invariants):
            return False
        for c in self.counts:
            for bound, formulas in c.entries:
                n = sum(evaluate(x, s) for x in formulas)
                if (n > bound) if c.at_most else (n < bound):
                    return False
        return True

    def step_ok(self, a: int, s: frozenset[int], t: frozenset[int]) -> bool:
        """Action ``a`` from state ``s`` to ``t``."""
        if any(evaluate(x, s, t) for x in self.forbid.get(a, ())):
            return False
        return all(evaluate(x, s, t) for x in self.step_invariants)

    def ok(self, plan: Sequence[int], states: Sequence[frozenset[int]]) -> bool:
        if not all(self.step_ok(a, states[t], states[t + 1]) for t, a in enumerate(plan)):
            return False
        if not all(self.state_ok(s) for s in states):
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
