"""SAT/SMT planning with an incremental horizon on one persistent solver.

Step ``k``'s clauses are added once; the goal at a horizon is an assumption literal, so clauses
the solver learned at horizon ``h`` keep pruning at ``h + 1``. Schedules: ``linear`` (every
horizon 0, 1, 2, ...) and ``geometric`` (horizons grow by a factor, Rintanen's observation that
skipping many short unsatisfiable horizons pays; a plan found at a longer horizon is no longer,
since steps may be empty).
"""

from __future__ import annotations

import math
import time
from typing import Any

from ...pddl.invariants import mutex_groups
from ...pddl.task import GroundTask
from ..base import PlanResult, PlanStatus
from .encoding import Encoding
from .solvers import SOLVERS


def horizons(schedule: str, max_horizon: int, rate: float = 1.4, start: int = 1):
    """The horizons a schedule tries, always ending with ``max_horizon``."""
    if schedule == "linear":
        yield from range(0, max_horizon + 1)
        return
    if schedule != "geometric":
        raise ValueError(f"unknown horizon schedule {schedule!r}; use 'linear' or 'geometric'")
    yield 0
    h = float(start)
    last = 0
    while last < max_horizon:
        nxt = min(max_horizon, max(last + 1, math.ceil(h)))
        yield nxt
        last = nxt
        h *= rate


class SatPlanner:
    """The ``z3`` and ``pysat`` backends: same encodings, different solvers."""

    def __init__(self, solver: str = "z3", encoding: str = "exists", schedule: str = "linear",
                 max_horizon: int = 200, mutexes: bool = True) -> None:
        if solver not in SOLVERS:
            raise ValueError(f"unknown SAT solver {solver!r}; use one of {sorted(SOLVERS)}")
        if encoding not in ("seq", "exists"):
            raise ValueError(f"unknown encoding {encoding!r}; use 'seq' or 'exists'")
        self.name = solver
        self.solver_name = solver
        self.encoding = encoding
        self.schedule = schedule
        self.max_horizon = max_horizon
        self.use_mutexes = mutexes
        list(horizons(schedule, 1))  # validate the schedule name now, not mid-search

    def solve(self, task: GroundTask, constraints: Any = None, *, deadline: float | None = None,
              seed: int = 0) -> PlanResult:
        del seed  # the encodings are deterministic; solver seeds come with the constraint API
        if constraints is not None:
            return PlanResult(PlanStatus.ERROR, reason="constraints are not supported yet by "
                              f"the {self.name} backend")
        start = time.perf_counter()
        t0 = time.perf_counter()
        groups = mutex_groups(task) if self.use_mutexes else ()
        invariant_s = time.perf_counter() - t0
        encoding = Encoding(task, self.encoding, groups)
        if any(encoding.constant_value.get(f) is False for f in task.goal_pos) or any(
                encoding.constant_value.get(f) is True for f in task.goal_neg):
            return PlanResult(PlanStatus.UNSOLVABLE, reason="the goal is unreachable even when "
                              "delete effects are ignored (relaxed reachability)")
        solver = SOLVERS[self.solver_name]()
        encode_s = solve_s = 0.0
        clauses = 0
        t0 = time.perf_counter()
        initial = encoding.initial()
        solver.add(initial, encoding.vars.count)
        clauses += len(initial)
        encode_s += time.perf_counter() - t0
        stats: dict[str, Any] = {"encoding": self.encoding, "solver": self.solver_name,
                                 "schedule": self.schedule, "mutex_groups": len(groups),
                                 "invariant_time_s": invariant_s}
        status, reason = PlanStatus.UNSOLVABLE_WITHIN_HORIZON, ""
        calls = 0
        for horizon in horizons(self.schedule, self.max_horizon):
            t0 = time.perf_counter()
            while encoding.horizon < horizon:
                step = encoding.extend()
                solver.add(step, encoding.vars.count)
                clauses += len(step)
            goal, goal_clauses = encoding.goal(horizon)
            solver.add(goal_clauses, encoding.vars.count)
            clauses += len(goal_clauses)
            encode_s += time.perf_counter() - t0
            if deadline is not None and time.monotonic() > deadline:
                status, reason = PlanStatus.TIMEOUT, f"time limit reached at horizon {horizon}"
                break
            t0 = time.perf_counter()
            answer = solver.solve([goal], deadline)
            solve_s += time.perf_counter() - t0
            calls += 1
            if answer is None:
                status, reason = PlanStatus.TIMEOUT, f"time limit reached at horizon {horizon}"
                break
            if answer:
                t0 = time.perf_counter()
                true = solver.true_among(encoding.action_variables(horizon))
                plan = tuple(task.actions[a] for a in encoding.decode(true, horizon))
                stats["extract_time_s"] = time.perf_counter() - t0
                stats.update(horizon=horizon, variables=encoding.vars.count, clauses=clauses,
                             encode_time_s=encode_s, solve_time_s=solve_s, solver_calls=calls,
                             search_time_s=time.perf_counter() - start)
                cost = (sum(a.cost for a in plan) if task.uses_costs else float(len(plan)))
                return PlanResult(PlanStatus.SOLVED, plan, cost,
                                  reason=f"plan of {len(plan)} action(s) at horizon {horizon}",
                                  stats=stats)
        else:
            reason = f"no plan within horizon {self.max_horizon}"
        stats.update(horizon=encoding.horizon, variables=encoding.vars.count, clauses=clauses,
                     encode_time_s=encode_s, solve_time_s=solve_s, solver_calls=calls,
                     search_time_s=time.perf_counter() - start)
        return PlanResult(status, reason=reason, stats=stats)


def z3_planner(encoding: str = "exists", schedule: str = "linear", max_horizon: int = 200,
               mutexes: bool = True) -> SatPlanner:
    return SatPlanner("z3", encoding, schedule, max_horizon, mutexes)


def pysat_planner(encoding: str = "exists", schedule: str = "linear", max_horizon: int = 200,
                  mutexes: bool = True) -> SatPlanner:
    return SatPlanner("pysat", encoding, schedule, max_horizon, mutexes)
