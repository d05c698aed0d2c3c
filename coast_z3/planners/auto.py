"""``auto``, the default backend: the measured choice between the two SAT back ends.

``z3`` and ``pysat`` run the same encodings (same plans, same unsat cores); on the planner
benchmark CaDiCaL through PySAT is 2.6-2.8x faster than Z3's SAT core at the median
(docs/benchmarks.md), and Z3 is needed only for raw Z3 callbacks. So ``auto`` plans with
``pysat`` and switches to ``z3`` for a constraint set with callbacks (or when PySAT is not
installed). Each inner planner keeps its live session, so replanning stays incremental.
``last_backend`` says which one answered; results carry it as ``stats["backend"]``.

The SAT planners must prove every shorter horizon unsatisfiable first, which costs little on
the short plans they win on and a great deal on long ones (PDDLStream's kitchen example: 28
steps, no plan after 300 s at horizon 35; Fast Downward's lama-first finds one in seconds).
So when the SAT backend has planned ``fallback_after_s`` seconds without an answer, and the
constraints are ones Fast Downward can take (none, or compiled to PDDL; never raw Z3
callbacks or counting), ``fd-lama`` is asked for the rest of the time; its plan, or its proof
that none exists, is the answer (``stats["backend"] == "fd-lama"``). If it fails, the SAT
backend goes on until the deadline. A call that ends within ``fallback_after_s`` never
meets Fast Downward, so the short plans keep the SAT planners' speed.
"""

from __future__ import annotations

import importlib.util
import time
from dataclasses import replace
from typing import Any

from ..constraints.model import ConstraintSet
from ..errors import CoastZ3Error
from ..pddl.task import GroundTask
from .base import PlanResult, PlanStatus

#: seconds the SAT backend plans alone before Fast Downward is asked (see the docstring)
FALLBACK_AFTER_S = 5.0


class AutoPlanner:
    name = "auto"

    def __init__(self, fallback_after_s: float | None = FALLBACK_AFTER_S,
                 **options: Any) -> None:
        from .sat.planner import SatPlanner

        SatPlanner("pysat", **options)  # bad options fail now, with the SAT planner's message
        if fallback_after_s is not None and fallback_after_s < 0:
            raise ValueError("fallback_after_s must be at least 0 (None: never)")
        self.fallback_after_s = fallback_after_s
        self._fd: Any = None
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
        after = self.fallback_after_s
        if (after is not None and backend == "pysat" and task.domain is not None
                and (deadline is None or deadline - time.monotonic() > after)):
            first = planner.solve(task, constraints, deadline=time.monotonic() + after,
                                  seed=seed)
            if first.status is not PlanStatus.TIMEOUT:
                return replace(first, stats={**dict(first.stats), "backend": backend})
            answer = self._ask_fd(task, constraints, deadline)
            if answer is not None:
                return answer
        result = planner.solve(task, constraints, deadline=deadline, seed=seed)
        return replace(result, stats={**dict(result.stats), "backend": backend})

    def _ask_fd(self, task: GroundTask, constraints: ConstraintSet | None,
                deadline: float | None) -> PlanResult | None:
        """Fast Downward's answer (a plan or a proof that there is none), or None when it
        cannot take these constraints or gives none."""
        from .fd import FastDownwardPlanner

        try:
            if self._fd is None:
                self._fd = FastDownwardPlanner("lama-first")
            answer = self._fd.solve(task, constraints, deadline=deadline)
        except CoastZ3Error:  # not installed, or constraints it cannot take (counting)
            return None
        if answer.status not in (PlanStatus.SOLVED, PlanStatus.UNSOLVABLE):
            return None
        self.last_backend = "fd-lama"
        return replace(answer, stats={**dict(answer.stats), "backend": "fd-lama"})


def auto_planner(encoding: str = "exists", schedule: str = "interleaved",
                 max_horizon: int = 200, mutexes: bool = True, step: int = 5,
                 symmetry: bool = True,
                 fallback_after_s: float | None = FALLBACK_AFTER_S) -> AutoPlanner:
    return AutoPlanner(fallback_after_s, encoding=encoding, schedule=schedule,
                       max_horizon=max_horizon, mutexes=mutexes, step=step, symmetry=symmetry)
