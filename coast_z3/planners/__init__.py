"""Task-planning backends behind one protocol, registered by name."""

from .base import (
    ACTION_COSTS,
    CONDITIONAL_EFFECTS,
    CONSTRAINTS,
    DERIVED_PREDICATES,
    LIFTED,
    NEGATIVE_PRECONDITIONS,
    OPTIMAL,
    RAW_Z3,
    BackendInfo,
    LiftedPlan,
    LiftedPlanner,
    PlanResult,
    PlanStatus,
    TaskPlanner,
    backend_info,
    backend_options,
    backends,
    create_planner,
    lifted_solver,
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

register(BackendInfo(
    name="auto",
    module="coast_z3.planners.auto:auto_planner",
    description="the default: pysat (measured 2.6x faster than z3 on the same encodings), "
                "z3 when the constraints include raw Z3 callbacks",
    features=_SAT_FEATURES | {RAW_Z3},
    requires=("z3",),
))

_FD_FEATURES = frozenset({NEGATIVE_PRECONDITIONS, CONDITIONAL_EFFECTS, DERIVED_PREDICATES,
                          ACTION_COSTS, CONSTRAINTS, LIFTED})
register(BackendInfo(
    name="fd",
    module="coast_z3.planners.fd:fd_planner",
    description="Fast Downward (up-fast-downward wheel) with COAST's search: eager weighted "
                "A* w=2, FF, preferred operators; forbid/never/always constraints as PDDL",
    features=_FD_FEATURES,
    requires=("up_fast_downward",),
))
register(BackendInfo(
    name="fd-lama",
    module="coast_z3.planners.fd:fd_lama_planner",
    description="Fast Downward lama-first; constraints as for fd",
    features=_FD_FEATURES,
    requires=("up_fast_downward",),
))

__all__ = [
    "BackendInfo", "LiftedPlan", "LiftedPlanner", "PlanResult", "PlanStatus", "TaskPlanner",
    "backend_info", "backend_options", "backends", "create_planner", "lifted_solver",
    "register", "solve_task", "task_features",
]
