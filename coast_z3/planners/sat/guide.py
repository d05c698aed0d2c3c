"""A quick greedy plan to guide the SAT search: its length is a horizon known to be
satisfiable, and its actions and states are the solver's phases at that horizon.

Why: on long sequential tasks (the corridor-constrained shelf, 16-32 steps) the SAT planners
spend seconds at horizons near the optimum, and even a satisfiable horizon with slack takes
CaDiCaL ~1 s (docs/benchmarks.md). A greedy best-first search with the FF heuristic finds a
plan in a few hundred expansions when the heuristic sees the constraints, and CDCL whose
phases follow a model finds that model without conflicts. A plan that keeps every
declarative constraint is returned as it is (``SatSession.take``); with a raw Z3 callback,
which only the solver can evaluate, the solver checks it with its actions assumed.

The constraints are honoured in the search itself (a successor that breaks a forbid, an
invariant or a count is not generated; ``before`` is history-dependent, so the search is not
run then), and the heuristic sees a ``forbid`` whose condition is a disjunction of negated
facts as extra preconditions: the exactly-one rewriting (``ConstraintClauses.simplify``) turns
the corridor rule's "some block on a tile in front" into "a tile in front not free", so the
relaxed plan must free the corridor first. Without that the delete relaxation is blind to the
rule (two steps: pick red, place it).
"""

from __future__ import annotations

import heapq
import time
from collections.abc import Callable, Sequence

from ...constraints.grounding import GroundConstraint
from ...pddl.formula import Formula, Lit, Or
from ...pddl.task import GroundTask
from .postprocess import PlanChecker

_INF = 1 << 30


def extra_preconditions(when: Formula) -> tuple[int, ...] | None:
    """The facts an action needs true when ``forbid(action, when)`` holds and ``when`` is a
    negated fact or a disjunction of negated facts of the current state; None otherwise."""
    parts = when.parts if type(when) is Or else (when,)
    out = []
    for x in parts:
        if type(x) is not Lit or x.positive or x.atom.offset != 0:
            return None
        out.append(x.atom.fact)
    return tuple(out)


class Relaxation:
    """The delete relaxation of the task with the forbid preconditions; FF's heuristic.
    Its operators: one per action, one per conditional effect (with its action's
    precondition), then one per axiom, from index :attr:`first_axiom` on (the horizon's
    lower bound, :mod:`.bounds`, reads them too)."""

    def __init__(self, task: GroundTask, extra: dict[int, set[int]] | None = None) -> None:
        extra = extra or {}
        pre: list[tuple[int, ...]] = []
        add: list[tuple[int, ...]] = []
        cost: list[int] = []
        for i, a in enumerate(task.actions):
            base = set(a.pre_pos) | extra.get(i, set())
            pre.append(tuple(sorted(base)))
            add.append(tuple(a.add))
            cost.append(1)
            for c in a.conditional:  # each conditional effect, its own relaxed operator
                pre.append(tuple(sorted(base | set(c.cond_pos))))
                add.append(tuple(c.add))
                cost.append(0)  # counted with its action's unconditional operator
        self.first_axiom = len(pre)
        for ax in task.axioms:
            pre.append(tuple(ax.body_pos))
            add.append((ax.head,))
            cost.append(0)
        self.pre, self.add, self.cost = pre, add, cost
        self.pre_of: list[list[int]] = [[] for _ in range(task.num_facts)]
        for op, p in enumerate(pre):
            for f in p:
                self.pre_of[f].append(op)
        self.free = [op for op, p in enumerate(pre) if not p]
        self.goal = tuple(task.goal_pos)

    def ff(self, state: frozenset[int]) -> int:
        """FF's relaxed plan length from ``state`` (``_INF`` when the goal is unreachable)."""
        pre, add, pre_of = self.pre, self.add, self.pre_of
        unsat = [len(p) for p in pre]
        supporter: dict[int, int] = {f: -1 for f in state}
        layer = list(state)
        for op in self.free:
            for f in add[op]:
                if f not in supporter:
                    supporter[f] = op
                    layer.append(f)
        goal = self.goal
        while layer and not all(g in supporter for g in goal):
            nxt: list[int] = []
            for f in layer:
                for op in pre_of[f]:
                    unsat[op] -= 1
                    if unsat[op] == 0:
                        for g in add[op]:
                            if g not in supporter:
                                supporter[g] = op
                                nxt.append(g)
            layer = nxt
        if not all(g in supporter for g in goal):
            return _INF
        used: set[int] = set()
        stack = [g for g in goal]
        seen: set[int] = set()
        while stack:
            f = stack.pop()
            if f in seen:
                continue
            seen.add(f)
            op = supporter[f]
            if op >= 0 and op not in used:
                used.add(op)
                stack.extend(pre[op])
        return sum(self.cost[op] for op in used)


class GreedyGuide:
    """Greedy best-first search (FF heuristic) over the ground task under ground
    constraints. ``simplify`` rewrites a forbid condition for the heuristic (see module)."""

    def __init__(self, task: GroundTask, constraints: Sequence[GroundConstraint],
                 simplify: Callable[[Formula], Formula] | None = None) -> None:
        self.task = task
        # the constraints checked on every successor, as on a plan (postprocess)
        self.checker = PlanChecker(task, constraints)
        self.usable = not self.checker.befores
        extra: dict[int, set[int]] = {}
        for a, whens in self.checker.forbid.items():
            for when in whens:
                facts = extra_preconditions(simplify(when) if simplify else when)
                if facts is not None:
                    extra.setdefault(a, set()).update(facts)
        self.relaxed = Relaxation(task, extra)
        self.expansions = 0
        self.evaluations = 0

    def search(self, max_evaluations: int, deadline: float | None = None
               ) -> list[int] | None:
        """A plan (action indices) found within ``max_evaluations`` of the heuristic (the
        search's cost in Python: each is a relaxed exploration of the whole task), or None.
        Eager evaluation: lazy (a successor valued by its parent until taken) needed 10-20x
        the expansions on the long shelf tasks (1,200-5,000 against 130-210)."""
        if not self.usable:
            return None
        task = self.task
        init = task.initial_state()
        checker = self.checker
        if not checker.state_ok(init):
            return None
        h0 = self.relaxed.ff(init)
        self.evaluations += 1
        if h0 >= _INF:
            return None
        parent: dict[frozenset[int], tuple[frozenset[int] | None, int]] = {init: (None, -1)}
        tick = 0
        heap: list[tuple[int, int, frozenset[int]]] = [(h0, tick, init)]
        actions = task.actions
        while heap:
            _, _, s = heapq.heappop(heap)
            if task.goal_reached(s):
                plan: list[int] = []
                node: frozenset[int] | None = s
                while node is not None:
                    prev, index = parent[node]
                    if index >= 0:
                        plan.append(index)
                    node = prev
                plan.reverse()
                return plan
            self.expansions += 1
            if self.evaluations > max_evaluations or (
                    deadline is not None and time.monotonic() > deadline):
                return None
            for i, action in enumerate(actions):
                if not task.applicable(action, s):
                    continue
                t = task.apply(action, s)
                if t in parent:
                    continue
                if not checker.step_ok(i, s, t) or not checker.state_ok(t):
                    continue
                h = self.relaxed.ff(t)
                self.evaluations += 1
                if h >= _INF:
                    continue
                parent[t] = (s, i)
                tick += 1
                heapq.heappush(heap, (h, tick, t))
        return None
