"""``auto``, the default backend: the measured choice between the two SAT back ends.

``z3`` and ``pysat`` run the same encodings (same plans, same unsat cores); on the planner
benchmark CaDiCaL through PySAT is 2.6-2.8x faster than Z3's SAT core at the median
(docs/benchmarks.md), and Z3 is needed only for raw Z3 callbacks. So ``auto`` plans with
``pysat`` and switches to ``z3`` for a constraint set with callbacks (or when PySAT is not
installed). Each inner planner keeps its live session, so replanning stays incremental.
``last_backend`` says which one answered; results carry it as ``stats["backend"]``.
"""

from __future__ import annotations

import importlib.util
from dataclasses import replace
from typing import Any

from ..constraints.model import ConstraintSet
from ..pddl.task import GroundTask
from .base import PlanResult


class AutoPlanner:
    name = "auto"

    def __init__(self, **options: Any) -> None:
        from .sat.planner import SatPlanner

        SatPlanner("pysat", **options)  # bad options fail now, with the SAT planner's message
        self.options = options
        self._planners: dict[str, Any] = {}
        self.last_backend: str | None = None
        self._has_pysat = importlib.util.find_spec("pysat") is not None

    def choose(self, constraints: ConstraintSet | None) -> str:
        if constraints is not None and constraints.callbacks:
            return "z3"
        return "pysat" if self._has_pysat else "z3"

    def solve(self, task: GroundTask, constraints: ConstraintSet | None = None, *,
              deadline: float | None = None, seed: int = 0) -> PlanResult:
        from .sat.planner import SatPlanner

        backend = self.choose(constraints)
        planner = self._planners.get(backend)
        if planner is None:
            planner = self._planners[backend] = SatPlanner(backend, **self.options)
        self.last_backend = backend
        result = planner.solve(task, constraints, deadline=deadline, seed=seed)
        return replace(result, stats={**dict(result.stats), "backend": backend})


def auto_planner(encoding: str = "exists", schedule: str = "interleaved",
                 max_horizon: int = 200, mutexes: bool = True, step: int = 5,
                 symmetry: bool = True) -> AutoPlanner:
    return AutoPlanner(encoding=encoding, schedule=schedule, max_horizon=max_horizon,
                       mutexes=mutexes, step=step, symmetry=symmetry)
