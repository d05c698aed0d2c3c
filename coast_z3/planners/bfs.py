"""Breadth-first search over the ground task: the simplest complete and optimal backend.

It exists to test the front end and as a reference for the other backends on small tasks, not
for speed. States are Python integers used as bit sets over the fact ids (applicability and
successors are a few big-integer operations); with non-unit action costs the search is
uniform-cost (Dijkstra), so the first plan found is optimal either way.
"""

from __future__ import annotations

import heapq
import time
from collections import deque
from typing import Any

from ..pddl.task import GroundAction, GroundTask
from .base import PlanResult, PlanStatus


def _mask(ids) -> int:
    value = 0
    for i in ids:
        value |= 1 << i
    return value


class _BitTask:
    """The ground task compiled to bit masks."""

    def __init__(self, task: GroundTask) -> None:
        self.task = task
        self.derived_mask = _mask(task.derived)
        self.keep_mask = ~self.derived_mask
        self.actions = [
            (_mask(a.pre_pos), _mask(a.pre_neg), _mask(a.add), _mask(a.delete),
             [(_mask(c.cond_pos), _mask(c.cond_neg), _mask(c.add), _mask(c.delete))
              for c in a.conditional])
            for a in task.actions
        ]
        self.layers = [
            [(1 << task.axioms[i].head, _mask(task.axioms[i].body_pos),
              _mask(task.axioms[i].body_neg)) for i in layer]
            for layer in task.axiom_layers
        ]
        self.goal_pos = _mask(task.goal_pos)
        self.goal_neg = _mask(task.goal_neg)

    def close(self, state: int) -> int:
        state &= self.keep_mask
        for layer in self.layers:
            changed = True
            while changed:
                changed = False
                for head, pos, neg in layer:
                    if not state & head and state & pos == pos and not state & neg:
                        state |= head
                        changed = True
        return state

    def successors(self, state: int):
        for index, (pos, neg, add, delete, conditional) in enumerate(self.actions):
            if state & pos != pos or state & neg:
                continue
            for cpos, cneg, cadd, cdel in conditional:
                if state & cpos == cpos and not state & cneg:
                    add |= cadd
                    delete |= cdel
            successor = (state & ~delete) | add
            if self.layers:
                successor = self.close(successor)
            yield index, successor

    def is_goal(self, state: int) -> bool:
        return state & self.goal_pos == self.goal_pos and not state & self.goal_neg


class BreadthFirstPlanner:
    """Breadth-first / uniform-cost search; ``max_states`` bounds memory on large tasks."""

    name = "bfs"

    def __init__(self, max_states: int = 2_000_000) -> None:
        self.max_states = max_states

    def solve(self, task: GroundTask, constraints: Any = None, *, deadline: float | None = None,
              seed: int = 0) -> PlanResult:
        del seed  # the search is deterministic
        if constraints is not None:
            return PlanResult(PlanStatus.ERROR, reason="the bfs backend does not take constraints")
        start = time.perf_counter()
        bits = _BitTask(task)
        init = bits.close(_mask(task.init))
        unit = not task.uses_costs or all(a.cost == 1.0 for a in task.actions)
        parents: dict[int, tuple[int, int] | None] = {init: None}
        expanded = 0
        status, goal_state = PlanStatus.UNSOLVABLE, None
        reason = "the search space was exhausted: no plan exists"
        costs = {init: 0.0}
        if unit:
            frontier: Any = deque([init])
        else:
            frontier = [(0.0, 0, init)]
        tie = 0
        while frontier:
            if unit:
                state = frontier.popleft()
            else:
                g, _, state = heapq.heappop(frontier)
                if g > costs[state]:
                    continue
            if bits.is_goal(state):
                status, goal_state = PlanStatus.SOLVED, state
                break
            expanded += 1
            if expanded % 512 == 0 and deadline is not None and time.monotonic() > deadline:
                status, reason = PlanStatus.TIMEOUT, f"time limit reached after {expanded} " \
                    "expansions"
                break
            if len(parents) > self.max_states:
                status, reason = PlanStatus.ERROR, f"more than {self.max_states} states: the " \
                    "task is too large for breadth-first search; use another planner"
                break
            for action, successor in bits.successors(state):
                if unit:
                    if successor not in parents:
                        parents[successor] = (state, action)
                        if bits.is_goal(successor):
                            frontier.appendleft(successor)  # found: pop it next
                        else:
                            frontier.append(successor)
                else:
                    g2 = costs[state] + task.actions[action].cost
                    if g2 < costs.get(successor, float("inf")):
                        costs[successor] = g2
                        parents[successor] = (state, action)
                        tie += 1
                        heapq.heappush(frontier, (g2, tie, successor))
        stats = {"expanded": expanded, "generated": len(parents),
                 "search_time_s": time.perf_counter() - start}
        if goal_state is None:
            return PlanResult(status, reason=reason, stats=stats)
        plan: list[GroundAction] = []
        node = parents[goal_state]
        while node is not None:
            previous, action = node
            plan.append(task.actions[action])
            node = parents[previous]
        plan.reverse()
        cost = sum(a.cost for a in plan) if task.uses_costs else float(len(plan))
        return PlanResult(PlanStatus.SOLVED, tuple(plan), cost,
                          reason=f"optimal plan of {len(plan)} step(s)", stats=stats)
