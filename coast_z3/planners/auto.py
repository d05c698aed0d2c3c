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
So when the SAT backend has spent ``fallback_after_conflicts`` conflicts without an
answer, and the constraints are ones Fast Downward can take (none, or compiled to PDDL;
never raw Z3 callbacks or counting), ``fd-lama`` is asked for the rest of the time; its plan,
or its proof that none exists, is the answer (``stats["backend"] == "fd-lama"``). If it
fails, the SAT backend goes on until the deadline. A call answered within the budget never
meets Fast Downward, so the short plans keep the SAT planners' speed.

Why conflicts and not seconds: the switch decides which plan a problem gets, and a timed
switch gave different plans for the same seed on a loaded and on a quiet machine (Cooking 28:
a 24-step SAT plan with two refinement failures in one run, lama's 26 steps with none in
another). A conflict budget ends at the same point everywhere. ``fallback_after_s`` caps the
SAT phase's wall time too, for formulas where conflicts come slowly; when it binds first the
run is no longer machine-independent (``stats["fallback_by"]`` says which limit ended it).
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

#: conflicts the SAT backend may meet alone before Fast Downward is asked (see the
#: docstring; a few seconds of CaDiCaL on the 30-step Cooking formulas)
FALLBACK_AFTER_CONFLICTS = 25_000
#: and its wall-clock cap, a safety for formulas where conflicts come slowly
FALLBACK_AFTER_S = 10.0


class AutoPlanner:
    name = "auto"

    def __init__(self, fallback_after_s: float | None = FALLBACK_AFTER_S,
                 fallback_after_conflicts: int | None = FALLBACK_AFTER_CONFLICTS,
                 **options: Any) -> None:
        from .sat.planner import SatPlanner

        SatPlanner("pysat", **options)  # bad options fail now, with the SAT planner's message
        if fallback_after_s is not None and fallback_after_s < 0:
            raise ValueError("fallback_after_s must be at least 0 (None: never)")
        if fallback_after_conflicts is not None and fallback_after_conflicts < 0:
            raise ValueError("fallback_after_conflicts must be at least 0 (None: no budget)")
        self.fallback_after_s = fallback_after_s
        self.fallback_after_conflicts = fallback_after_conflicts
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
                                  seed=seed, conflict_budget=self.fallback_after_conflicts)
            if first.status is not PlanStatus.TIMEOUT:
                return replace(first, stats={**dict(first.stats), "backend": backend})
            by = "conflicts" if first.stats.get("budget_spent") else "seconds"
            answer = self._ask_fd(task, constraints, deadline)
            if answer is not None:
                return replace(answer, stats={**dict(answer.stats), "fallback_by": by})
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
                 symmetry: bool = True, guide: bool = True,
                 fallback_after_s: float | None = FALLBACK_AFTER_S,
                 fallback_after_conflicts: int | None = FALLBACK_AFTER_CONFLICTS
                 ) -> AutoPlanner:
    return AutoPlanner(fallback_after_s, fallback_after_conflicts, encoding=encoding,
                       schedule=schedule, max_horizon=max_horizon, mutexes=mutexes, step=step,
                       symmetry=symmetry, guide=guide)
