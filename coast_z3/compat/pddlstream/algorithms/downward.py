"""``pddlstream.algorithms.downward``: the cost-scale helpers examples call.

PDDLStream multiplies costs by a scale before handing them to Fast Downward (integers only);
coast-z3 keeps one scale per process for scripts that read it (``effort_weight = 1 /
get_cost_scale()``) and scales internally where Fast Downward needs integers."""

from __future__ import annotations

MAX_FD_COST = 1e8
DEFAULT_MAX_TIME = 30
DEFAULT_PLANNER = "ff-astar2"
_scale = [1e3]


def get_cost_scale() -> float:
    return _scale[0]


def set_cost_scale(cost_scale: float) -> None:
    _scale[0] = cost_scale


__all__ = ["DEFAULT_MAX_TIME", "DEFAULT_PLANNER", "MAX_FD_COST", "get_cost_scale",
           "set_cost_scale"]
