"""The task-planner protocol, its result type, and the backend registry.

Backends register by name with the features they support; :func:`solve_task` checks a task's
features against them before calling, so an unsupported feature is a clear error rather than a
wrong plan. Backends are imported lazily from their registered module path, so a one-shot
``coast-z3 plan`` loads only the backend it uses, and a broken optional backend is reported by
name instead of being silently skipped.
"""

from __future__ import annotations

import enum
import importlib
import importlib.util
import inspect
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

from ..errors import PlannerError, UnknownBackend
from ..pddl.model import Domain, Problem
from ..pddl.task import GroundAction, GroundTask


class PlanStatus(enum.Enum):
    SOLVED = "solved"
    UNSOLVABLE_WITHIN_HORIZON = "unsolvable_within_horizon"
    UNSOLVABLE = "unsolvable"
    TIMEOUT = "timeout"
    ERROR = "error"

    @property
    def solved(self) -> bool:
        return self is PlanStatus.SOLVED

    @property
    def json_status(self) -> str:
        """The command line contract's status word."""
        if self is PlanStatus.UNSOLVABLE_WITHIN_HORIZON:
            return "unsolvable"
        return self.value


@dataclass(frozen=True, slots=True)
class PlanResult:
    """What a backend returns: a status with its reason, the plan when solved, and stats.

    ``diagnostics`` explains a failure in data: for the SAT backends, when no plan exists
    within the horizon, ``conflicting_constraints`` lists the constraints in the unsat core
    (id, kind, reason, line), which is what the VLM's "relax" prompt quotes."""

    status: PlanStatus
    plan: tuple[GroundAction, ...] | None = None
    cost: float | None = None
    reason: str = ""
    stats: Mapping[str, Any] = field(default_factory=dict)
    diagnostics: Mapping[str, Any] = field(default_factory=dict)


class TaskPlanner(Protocol):
    """A task-planning backend: one instance may be called many times (the refinement loop)."""

    name: str

    def solve(self, task: GroundTask, constraints: Any = None, *, deadline: float | None = None,
              seed: int = 0) -> PlanResult:
        """Plan for ``task``; ``deadline`` is a :func:`time.monotonic` instant."""
        ...


@dataclass(frozen=True)
class LiftedPlan:
    """A backend's answer on a lifted domain and problem (:meth:`LiftedPlanner.solve_lifted`):
    the plan as ``(action name, arguments)`` steps, there being no ground task to index."""

    status: PlanStatus
    steps: tuple[tuple[str, tuple[str, ...]], ...] | None
    reason: str = ""
    stats: Mapping[str, Any] = field(default_factory=dict)


@runtime_checkable
class LiftedPlanner(TaskPlanner, Protocol):
    """A backend that also plans on a lifted domain and problem, grounding for itself (the
    :data:`LIFTED` capability): a caller that builds a new domain for every call (COAST's
    rewrite) then need not ground each one in Python."""

    def solve_lifted(self, domain: Domain, problem: Problem, *,
                     deadline: float | None = None) -> LiftedPlan:
        ...


# Task features a backend may or may not support.
NEGATIVE_PRECONDITIONS = "negative-preconditions"
CONDITIONAL_EFFECTS = "conditional-effects"
DERIVED_PREDICATES = "derived-predicates"
ACTION_COSTS = "action-costs"
CONSTRAINTS = "constraints"
RAW_Z3 = "raw-z3-callbacks"
OPTIMAL = "optimal"
# a capability rather than a task feature: the backend is a LiftedPlanner (solve_lifted)
LIFTED = "lifted"
ALL_FEATURES = (NEGATIVE_PRECONDITIONS, CONDITIONAL_EFFECTS, DERIVED_PREDICATES, ACTION_COSTS,
                CONSTRAINTS, RAW_Z3, OPTIMAL, LIFTED)


@dataclass(frozen=True, slots=True)
class BackendInfo:
    name: str
    module: str  # "package.module:factory"
    description: str
    features: frozenset[str]
    requires: tuple[str, ...] = ()  # importable modules the backend needs

    def available(self) -> tuple[bool, str]:
        """Whether the backend's requirements are installed, and why not. Found, not
        imported: importing z3 or Fast Downward's package just to list backends costs time
        (and ``up_fast_downward`` imports unified_planning)."""
        for module in self.requires:
            try:
                found = importlib.util.find_spec(module) is not None
            except (ImportError, ValueError) as error:
                return False, f"needs the {module!r} module ({error})"
            if not found:
                return False, f"needs the {module!r} module (not installed)"
        return True, ""


_REGISTRY: dict[str, BackendInfo] = {}


def register(info: BackendInfo) -> None:
    _REGISTRY[info.name] = info


def backends() -> tuple[BackendInfo, ...]:
    return tuple(_REGISTRY.values())


def backend_info(name: str) -> BackendInfo:
    info = _REGISTRY.get(name)
    if info is None:
        raise UnknownBackend(f"unknown planner {name!r}; available: "
                             f"{', '.join(sorted(_REGISTRY))}")
    return info


def create_planner(name: str, **options: Any) -> TaskPlanner:
    """Instantiate the backend registered as ``name`` with backend-specific ``options``."""
    info = backend_info(name)
    ok, why = info.available()
    if not ok:
        raise PlannerError(f"planner {name!r} is not available: {why}")
    module_name, _, factory_name = info.module.partition(":")
    module = importlib.import_module(module_name)
    factory: Callable[..., TaskPlanner] = getattr(module, factory_name)
    accepted = inspect.signature(factory).parameters
    if not any(p.kind is p.VAR_KEYWORD for p in accepted.values()):
        unknown = sorted(set(options) - set(accepted))
        if unknown:
            raise PlannerError(f"planner {name!r} does not take option(s) "
                               f"{', '.join(unknown)}; it takes {', '.join(accepted) or 'none'}")
    try:
        return factory(**options)
    except ValueError as error:  # a bad option value, e.g. an unknown encoding name
        raise PlannerError(f"planner {name!r}: {error}") from None


def backend_options(name: str) -> frozenset[str]:
    """The option names backend ``name``'s factory takes (imports its module)."""
    module_name, _, factory_name = backend_info(name).module.partition(":")
    factory = getattr(importlib.import_module(module_name), factory_name)
    return frozenset(p.name for p in inspect.signature(factory).parameters.values()
                     if p.kind is not p.VAR_KEYWORD)


def lifted_solver(name: str, planner: TaskPlanner) -> Callable[..., LiftedPlan] | None:
    """``planner.solve_lifted`` when backend ``name`` declares the :data:`LIFTED`
    capability, else None (the caller grounds and calls :meth:`TaskPlanner.solve`)."""
    if LIFTED not in backend_info(name).features:
        return None
    if not isinstance(planner, LiftedPlanner):
        raise PlannerError(f"planner {name!r} is registered as lifted but has no "
                           "solve_lifted method")
    return planner.solve_lifted


def task_features(task: GroundTask) -> frozenset[str]:
    """The features a task needs from a backend."""
    needed: set[str] = set()
    if any(a.pre_neg for a in task.actions) or task.goal_neg:
        needed.add(NEGATIVE_PRECONDITIONS)
    if any(a.conditional for a in task.actions):
        needed.add(CONDITIONAL_EFFECTS)
    if task.axioms or task.derived:
        needed.add(DERIVED_PREDICATES)
    if task.uses_costs and any(a.cost != 1.0 for a in task.actions):
        needed.add(ACTION_COSTS)
    return frozenset(needed)


def solve_task(name: str, task: GroundTask, constraints: Any = None, *,
               time_limit: float | None = None, seed: int = 0, **options: Any) -> PlanResult:
    """Check the task's features against backend ``name``, then plan."""
    info = backend_info(name)
    # a backend that ignores action costs still returns valid (if costlier) plans
    missing = task_features(task) - info.features - {ACTION_COSTS}
    if constraints is not None and CONSTRAINTS not in info.features:
        missing |= {CONSTRAINTS}
    if getattr(constraints, "callbacks", ()) and RAW_Z3 not in info.features:
        missing |= {RAW_Z3}
    if missing:
        raise PlannerError(f"planner {name!r} does not support {', '.join(sorted(missing))} "
                           "which this task needs")
    planner = create_planner(name, **options)
    deadline = None if time_limit is None else time.monotonic() + time_limit
    return planner.solve(task, constraints, deadline=deadline, seed=seed)
