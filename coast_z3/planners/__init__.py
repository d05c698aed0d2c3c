"""Task-planning backends behind one protocol, registered by name."""

from .base import (
    CONDITIONAL_EFFECTS,
    DERIVED_PREDICATES,
    NEGATIVE_PRECONDITIONS,
    OPTIMAL,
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

__all__ = [
    "BackendInfo", "PlanResult", "PlanStatus", "TaskPlanner", "backend_info", "backends",
    "create_planner", "register", "solve_task", "task_features",
]
