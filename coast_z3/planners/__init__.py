"""Task-planning backends behind one protocol, registered by name."""

from .base import (
    CONDITIONAL_EFFECTS,
    CONSTRAINTS,
    DERIVED_PREDICATES,
    NEGATIVE_PRECONDITIONS,
    OPTIMAL,
    RAW_Z3,
    BackendInfo,
    PlanResult,
    PlanStatus,
    TaskPlanner,
    backend_info,
    backends,
    create_planner,
    register,
    solve_task,
    task_features,
)

register(BackendInfo(
    name="bfs",
    module="coast_z3.planners.bfs:BreadthFirstPlanner",
    description="breadth-first (uniform-cost with action costs) search; optimal, for small "
                "tasks and tests",
    features=frozenset({NEGATIVE_PRECONDITIONS, CONDITIONAL_EFFECTS, DERIVED_PREDICATES,
                        "action-costs", OPTIMAL}),
))

_SAT_FEATURES = frozenset({NEGATIVE_PRECONDITIONS, CONDITIONAL_EFFECTS, DERIVED_PREDICATES,
                           CONSTRAINTS})
register(BackendInfo(
    name="z3",
    module="coast_z3.planners.sat.planner:z3_planner",
    description="Z3 SMT planner: ∃-step (Madagascar) or sequential (SATPlan) encoding, "
                "incremental horizon on one solver",
    features=_SAT_FEATURES | {RAW_Z3},
    requires=("z3",),
))
register(BackendInfo(
    name="pysat",
    module="coast_z3.planners.sat.planner:pysat_planner",
    description="the same encodings on CaDiCaL through python-sat (pure propositional)",
    features=_SAT_FEATURES,
    requires=("pysat",),
))

__all__ = [
    "BackendInfo", "PlanResult", "PlanStatus", "TaskPlanner", "backend_info", "backends",
    "create_planner", "register", "solve_task", "task_features",
]
