"""``solve``: the PDDLStream-compatible entry point of the refinement loop.

Takes a :class:`PDDLProblem` and returns a :class:`Solution` that unpacks like PDDLStream's
``(plan, cost, certificate)`` and carries ``stats``. PDDLStream's own keywords are accepted so
that ported code runs unchanged; those that mean something here are mapped, the rest recorded
in ``stats["ignored_options"]``.
"""

from __future__ import annotations

import os
from typing import Any

from ..constraints.loader import load_constraints
from ..constraints.model import ConstraintSet
from ..errors import UnknownBackend
from ..planners import backend_info
from ..streams.language import INF, Certificate, PDDLProblem, Solution
from ..streams.problem import load, named_problem
from .coast import refine_coast
from .loop import refine
from .methods import IncrementalMethod, VizCoastMethod
from .phases import PhaseClock

METHODS = ("incremental", "viz-coast", "coast")
#: the paper's baseline names: a method with its planner
COMBINATIONS = {"coast+fd": ("coast", "fd"), "coast+z3": ("coast", "z3")}
#: Fast Downward search names PDDLStream code passes as ``planner=``: all mean "use FD" here
FD_SEARCH_NAMES = {"ff-astar", "ff-wastar1", "ff-wastar2", "ff-wastar3", "ff-wastar4",
                   "ff-eager", "ff-lazy", "ff-ehc", "lmcut-astar", "max-astar", "add-astar",
                   "dijkstra", "goal-lazy", "ff-astar1", "ff-astar2", "cea-wastar3",
                   "lama", "lama-first"}
_PDDLSTREAM_KEYWORDS = {"max_planner_time", "unit_costs", "success_cost", "verbose", "debug",
                        "stream_info", "initial_complexity", "max_skeletons", "max_iterations",
                        "search_sample_ratio", "unit_efforts", "effort_weight", "bind",
                        "max_failures", "visualize", "algorithm", "complexity_step",
                        "max_complexity", "replan_actions", "use_unique", "max_solutions",
                        "search_sampling_ratio", "postprocess", "reorder", "simultaneous",
                        "ground_streams"}


def _planner_name(planner: str, stats: dict[str, Any]) -> str:
    try:
        backend_info(planner)
        return planner
    except UnknownBackend:
        if planner in FD_SEARCH_NAMES:
            stats["planner_mapped_from"] = planner
            return "fd-lama" if planner.startswith("lama") else "fd"
        raise


def solve(problem: PDDLProblem, method: str = "incremental", planner: str = "auto",
          constraints: str | os.PathLike | ConstraintSet | None = None,
          max_time: float = 600.0, max_refinement_failures: int = 100, seed: int = 0,
          feedback_size: int = 5, revise: Any = None, feedback: Any = None,
          coast_encoding: str = "timesteps", **pddlstream_kwargs: Any) -> Solution:
    """Plan and refine ``problem``; see the module docstring for the keywords.

    ``method`` is ``incremental``, ``viz-coast``, ``coast`` (COAST's loop and prefix blocks,
    :mod:`coast_z3.refine.coast`) or a baseline name, ``coast+fd`` / ``coast+z3``, which also
    picks the planner.

    ``method="viz-coast"`` takes ``feedback`` (the VLM side: an object with ``revise``,
    ``relax`` and ``repair``, e.g. :class:`coast_z3.vlm.VisualReasoner`) or a bare ``revise``
    hook; ``feedback_size`` is the paper's K.

    ``coast_encoding`` (method ``coast`` only): ``timesteps``, COAST's own auxiliary PDDL
    (timestep objects, log and fail predicates), or ``flags``, our prefix flags (no bound on
    the plan length; see docs/architecture.md)."""
    clock = PhaseClock()
    if method in COMBINATIONS:
        method, planner = COMBINATIONS[method]
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; available: "
                         f"{', '.join(METHODS + tuple(COMBINATIONS))}")
    stats: dict[str, Any] = {"method": method}
    name = _planner_name(planner, stats)
    stats["planner"] = name
    unknown = sorted(set(pddlstream_kwargs) - _PDDLSTREAM_KEYWORDS)
    if unknown:
        raise TypeError(f"solve() got unexpected keyword(s) {', '.join(unknown)}")
    if "max_planner_time" in pddlstream_kwargs:
        stats["max_planner_time"] = pddlstream_kwargs["max_planner_time"]
    stats["ignored_options"] = sorted(pddlstream_kwargs)
    if "max_failures" in pddlstream_kwargs:
        max_refinement_failures = int(pddlstream_kwargs["max_failures"])
    with clock.phase("load"):
        loaded = load(problem, seed=seed)
    rules = None
    if isinstance(constraints, ConstraintSet):
        rules = constraints
    elif constraints is not None:
        with clock.phase("constraints"):
            rules = load_constraints(constraints, loaded.domain, named_problem(loaded))
    if method != "viz-coast" and (feedback is not None or revise is not None):
        raise ValueError(f"feedback= and revise= belong to method='viz-coast', not {method!r}")
    if method != "coast" and coast_encoding != "timesteps":
        raise ValueError(f"coast_encoding= belongs to method='coast', not {method!r}")
    if method == "coast":
        if rules is not None and len(rules):
            raise ValueError("method='coast' learns its own prefix blocks; it takes no "
                             "constraints file (use viz-coast)")
        ratio = float(pddlstream_kwargs.get("search_sample_ratio", 1.0))
        stats["ignored_options"] = [o for o in stats["ignored_options"]
                                    if o != "search_sample_ratio"]
        result = refine_coast(loaded, name, max_time=max_time,
                              max_failures=max_refinement_failures, search_sample_ratio=ratio,
                              encoding=coast_encoding, clock=clock)
    else:
        chosen = (VizCoastMethod(feedback_size, revise, feedback) if method == "viz-coast"
                  else IncrementalMethod())
        result = refine(loaded, chosen, name, max_time=max_time,
                        max_failures=max_refinement_failures, constraints=rules, clock=clock)
    stats.update(result.stats)
    if "backend" in stats:  # auto: report the backend that planned
        stats["planner_requested"] = stats["planner"]
        stats["planner"] = stats.pop("backend")
    stats.update(status=result.status, reason=result.reason)
    if result.plan is None:
        return Solution(None, INF, Certificate([], []), stats)
    all_facts = ([tuple(f) for f in problem.init] + stats.get("preimage", [])
                 + [tuple(f) for f in stats.get("wild_facts", [])])
    certificate = Certificate(all_facts, stats.get("preimage", []))
    cost = stats.get("cost")
    return Solution(result.plan, float(len(result.plan)) if cost is None else cost,
                    certificate, stats)
