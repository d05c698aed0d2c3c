"""``pddlstream.algorithms.search``: ``solve_from_pddl`` plans a classical PDDL problem.

It parses both texts, grounds them and asks a coast-z3 backend (``planner=``: a backend name
or one of PDDLStream's Fast Downward search names: the default backend, as in ``solve``); returns
``(plan, cost)`` with the plan as ``(name, args)`` pairs, or ``(None, inf)``."""

from __future__ import annotations

from collections import namedtuple
from typing import Any

from coast_z3.errors import UnknownBackend
from coast_z3.pddl.ground import ground
from coast_z3.pddl.parser import parse_domain, parse_problem
from coast_z3.planners import backend_info, create_planner
from coast_z3.refine.solve import FD_SEARCH_NAMES
from coast_z3.streams.language import INF

ABSTRIPSLayer = namedtuple("ABSTRIPSLayer", ["pos_pre", "neg_pre", "pos_eff", "neg_eff",
                                             "horizon"])


def _backend(planner: str | None) -> str:
    if planner is None:
        return "auto"
    try:
        backend_info(planner)
        return planner
    except UnknownBackend:
        if planner in FD_SEARCH_NAMES:
            return "auto"  # as solve() maps PDDLStream's Fast Downward search names
        raise


def solve_from_pddl(domain_pddl: str, problem_pddl: str, planner: str | None = None,
                    max_planner_time: float = 60.0, **kwargs: Any):
    domain = parse_domain(domain_pddl, "domain.pddl")
    problem = parse_problem(problem_pddl, domain, "problem.pddl")
    task = ground(domain, problem)
    import time

    result = create_planner(_backend(planner)).solve(
        task, deadline=time.monotonic() + max_planner_time)
    if not result.status.solved or result.plan is None:
        return None, INF
    plan = [(a.name, tuple(a.args)) for a in result.plan]
    cost = getattr(result, "cost", None)
    return plan, float(len(plan) if cost is None else cost)


__all__ = ["ABSTRIPSLayer", "solve_from_pddl"]
