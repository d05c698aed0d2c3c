"""``solve``: the PDDLStream-compatible entry point of the refinement loop.

Takes a :class:`PDDLProblem` and returns a :class:`Solution` that unpacks like PDDLStream's
``(plan, cost, certificate)`` and carries ``stats``. PDDLStream's own keywords are accepted so
that ported code runs unchanged; those that mean something here are mapped, the rest recorded
in ``stats["ignored_options"]``.
"""

from __future__ import annotations

import os
from typing import Any

from ..constraints.model import ConstraintSet
from ..errors import OptionError, UnknownBackend
from ..planners import backend_info
from ..streams.language import INF, Certificate, PDDLProblem, PlanConstraints, Solution
from ..streams.problem import load, named_problem
from .defaults import DEFAULT_FEEDBACK_SIZE, DEFAULT_MAX_FAILURES, DEFAULT_MAX_TIME_S
from .loop import refine
from .methods import IncrementalMethod, VizCoastMethod
from .phases import PhaseClock
from .result import RefinementResult, RefinementStatus, stats_json
from .runner import run_refinement

METHODS = ("incremental", "viz-coast", "coast", "exhaustive")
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
                        "ground_streams", "hierarchy", "max_memory", "max_effort",
                        "temp_dir", "clean", "fail_fast", "max_restarts",
                        "iteration_time", "start_complexity"}
#: PDDLStream's algorithm names (``algorithm=``, ``solve_focused`` ...) -> our methods
#: PDDLStream's incremental algorithm evaluates streams before planning, as ``exhaustive``
#: does; its focused family plans first, as ``incremental`` does
ALGORITHM_METHODS = {"incremental": "exhaustive", "focused": "incremental",
                     "binding": "incremental", "adaptive": "incremental"}
#: what ``max_time=INF`` (PDDLStream's default: no limit) means here
NO_LIMIT_S = 3600.0


def _planner_name(planner: str, stats: dict[str, Any]) -> str:
    try:
        backend_info(planner)
        return planner
    except UnknownBackend:
        if planner in FD_SEARCH_NAMES:
            # PDDLStream's Fast Downward searches pick the search, not the program: here the
            # default backend plans (on PDDLStream's examples the SAT backends plan the
            # optimistic tasks in well under a second where Fast Downward, grounding their
            # quantified preconditions and axioms itself, takes tens; planner="fd" asks for it)
            stats["planner_mapped_from"] = planner
            return "auto"
        raise


def solve(problem: PDDLProblem, method: str | None = None, planner: str | None = "auto",
          constraints: str | os.PathLike | ConstraintSet | PlanConstraints | None = None,
          max_time: float = DEFAULT_MAX_TIME_S,
          max_refinement_failures: int = DEFAULT_MAX_FAILURES, seed: int = 0,
          feedback_size: int = DEFAULT_FEEDBACK_SIZE, revise: Any = None, feedback: Any = None,
          coast_encoding: str | None = None, algorithm: str | None = None,
          stream_errors: str = "raise", shared_outputs: bool | None = False,
          **pddlstream_kwargs: Any) -> Solution:
    """Plan and refine ``problem``; see the module docstring for the keywords.

    ``method`` is ``incremental``, ``viz-coast``, ``coast`` (COAST's loop and prefix blocks,
    :mod:`coast_z3.refine.coast`) or a baseline name, ``coast+fd`` / ``coast+z3``, which also
    picks the planner.

    ``method="viz-coast"`` takes ``feedback`` (the VLM side: an object with ``revise``,
    ``relax`` and ``repair``, e.g. :class:`coast_z3.vlm.VisualReasoner`) or a bare ``revise``
    hook; ``feedback_size`` is the paper's K.

    ``coast_encoding`` (the COAST methods only): ``timesteps``, COAST's own auxiliary PDDL
    (timestep objects, log and fail predicates; the default of the paper's baselines
    ``coast+fd`` and ``coast+z3``), ``flags``, our prefix flags (no bound on the plan length),
    or ``relevant`` (the default of ``coast``): flags whose prefixes count only the steps that
    can touch the failure, so that a ``move`` slipped in between does not evade a block (see
    docs/architecture.md).

    ``algorithm`` (PDDLStream's name) picks the method when ``method`` is not given
    (``ALGORITHM_METHODS``). ``constraints`` may be PDDLStream's :class:`PlanConstraints`:
    its skeletons are tried first, then ``exact=False`` lets the loop search on; ``max_cost``
    rejects dearer plans. A stream function that raises is a :class:`StreamFunctionError`
    naming the stream, its inputs and the traceback (``stream_errors="raise"``, as PDDLStream
    lets the exception through); ``stream_errors="sample"`` counts it as a failed sample.

    ``shared_outputs`` (the ``incremental`` and ``viz-coast`` loops): PDDLStream's optimistic
    outputs, shared by a stream's instances until a plan relies on them
    (:func:`coast_z3.streams.problem.shared_output_streams`); the ``pddlstream`` compat
    layer turns it on, as PDDLStream's own default. Off, every instance has its own; None
    (a caller that passes on no choice: the bench, the VLM layer) is the default."""
    if shared_outputs is None:
        shared_outputs = False  # the signature's default: change both together
    clock = PhaseClock()
    if method is None:
        if algorithm is not None and algorithm not in ALGORITHM_METHODS:
            raise OptionError(f"unknown PDDLStream algorithm {algorithm!r}; available: "
                             f"{', '.join(ALGORITHM_METHODS)}")
        method = ALGORITHM_METHODS[algorithm] if algorithm else "incremental"
    if stream_errors not in ("raise", "sample"):
        raise OptionError(f"stream_errors= is 'raise' or 'sample', not {stream_errors!r}")
    if planner is None:
        planner = "auto"
    if max_time is None or max_time == INF:
        max_time = NO_LIMIT_S
    plan_constraints = None
    if isinstance(constraints, PlanConstraints):
        plan_constraints, constraints = constraints, None
    baseline = method in COMBINATIONS  # the paper's COAST: COAST's own encoding by default
    if method in COMBINATIONS:
        fixed = COMBINATIONS[method][1]
        if planner not in (None, "auto", fixed):  # never drop a choice silently
            raise OptionError(f"method {method!r} fixes its planner ({fixed}); for COAST's "
                             f"loop with {planner!r} use method='coast', planner={planner!r}")
        method, planner = COMBINATIONS[method]
    if method not in METHODS:
        raise OptionError(f"unknown method {method!r}; available: "
                         f"{', '.join(METHODS + tuple(COMBINATIONS))}")
    stats: dict[str, Any] = {"method": method}
    if algorithm is not None:
        stats["algorithm"] = algorithm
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
        loaded = load(problem, seed=seed, stream_info=pddlstream_kwargs.get("stream_info"),
                      shared_outputs=shared_outputs)
    rules = None
    if isinstance(constraints, ConstraintSet):
        rules = constraints
    elif constraints is not None:
        from ..constraints.loader import load_constraints

        with clock.phase("constraints"):
            rules = load_constraints(constraints, loaded.domain, named_problem(loaded))
    if method != "viz-coast" and (feedback is not None or revise is not None):
        raise OptionError(f"feedback= and revise= belong to method='viz-coast', not {method!r}")
    if method != "coast" and coast_encoding is not None:
        raise OptionError(f"coast_encoding= belongs to method='coast', not {method!r}")
    if coast_encoding is None:
        coast_encoding = "timesteps" if baseline else "relevant"
    skeleton_run = None
    if plan_constraints is not None:
        stats["plan_constraints"] = {"skeletons": None if plan_constraints.skeletons is None
                                     else len(plan_constraints.skeletons),
                                     "exact": plan_constraints.exact,
                                     "max_cost": plan_constraints.max_cost}
        if plan_constraints.skeletons:
            from .plan_constraints import try_skeletons

            skeleton_run = try_skeletons(loaded, plan_constraints, max_time=max_time,
                                         max_failures=max_refinement_failures,
                                         fail_fast=stream_errors == "raise")
            stats.update(skeleton_run.stats)
    if skeleton_run is not None and (skeleton_run.refined is not None or (
            plan_constraints is not None and plan_constraints.exact)):
        refined = skeleton_run.refined
        if refined is None:
            result = RefinementResult(None, RefinementStatus.UNSOLVABLE, skeleton_run.reason)
        else:
            result = RefinementResult(refined.plan, RefinementStatus.SOLVED, skeleton_run.reason)
            stats.update(preimage=refined.preimage, cost=refined.cost)
    elif method == "coast":
        from .coast_queue import refine_coast

        if rules is not None and len(rules):
            raise OptionError("method='coast' learns its own prefix blocks; it takes no "
                             "constraints file (use viz-coast)")
        ratio = float(pddlstream_kwargs.get("search_sample_ratio", 1.0))
        stats["ignored_options"] = [o for o in stats["ignored_options"]
                                    if o != "search_sample_ratio"]
        result = refine_coast(loaded, name, max_time=max_time,
                              max_failures=max_refinement_failures, search_sample_ratio=ratio,
                              encoding=coast_encoding, fail_fast=stream_errors == "raise",
                              clock=clock)
    elif method == "exhaustive":
        from .exhaustive import Exhaustive

        if rules is not None and len(rules):
            raise OptionError("method='exhaustive' plans over real facts only; it takes no "
                              "constraints file (use viz-coast)")
        result = run_refinement(loaded, Exhaustive(INF if plan_constraints is None
                                                   else plan_constraints.max_cost),
                                name, max_time=max_time,
                                max_failures=max_refinement_failures,
                                fail_fast=stream_errors == "raise", clock=clock)
    else:
        chosen = (VizCoastMethod(feedback_size, revise, feedback) if method == "viz-coast"
                  else IncrementalMethod())
        stats["shared_outputs"] = shared_outputs  # a row says which way it planned
        given = pddlstream_kwargs.get("search_sample_ratio")
        if given is not None:
            stats["ignored_options"] = [o for o in stats["ignored_options"]
                                        if o != "search_sample_ratio"]
        result = refine(loaded, chosen, name, max_time=max_time,
                        max_failures=max_refinement_failures, constraints=rules,
                        fail_fast=stream_errors == "raise", clock=clock,
                        search_sample_ratio=None if given is None else float(given))
    if result.stats is not None:
        stats.update(stats_json(result.stats))
    if "backend" in stats:  # auto: report the backend that planned
        stats["planner_requested"] = stats["planner"]
        stats["planner"] = stats.pop("backend")
    stats.update(status=result.status.json_status, reason=result.reason)
    max_cost = INF if plan_constraints is None else plan_constraints.max_cost
    if result.plan is not None and stats.get("cost") is not None and stats["cost"] > max_cost:
        stats.update(status=RefinementStatus.OVER_MAX_COST.json_status,
                     reason=f"the plan found costs {stats['cost']}, "
                     f"more than PlanConstraints(max_cost={max_cost})")
        return Solution(None, INF, Certificate([], []), stats)
    if result.plan is None:
        return Solution(None, INF, Certificate([], []), stats)
    all_facts = ([tuple(f) for f in problem.init] + stats.get("preimage", [])
                 + [tuple(f) for f in stats.get("wild_facts", [])])
    certificate = Certificate(all_facts, stats.get("preimage", []))
    cost = stats.get("cost")
    return Solution(result.plan, float(len(result.plan)) if cost is None else cost,
                    certificate, stats)
