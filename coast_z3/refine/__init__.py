"""The refinement layer: optimistic task plan, stream plan, sampling, learned constraints.

One runner (:mod:`.runner`: deadline, samplers, stats, Ctrl-C) runs a strategy: the method
loop (:mod:`.loop`) of ``incremental`` (a state-action block per refinement failure on the
live SAT planner) and ``viz-coast`` (temporary blocks, a feedback cache, the VLM's revise,
relax and repair), or COAST's queue of constraint sets (:mod:`.coast_queue`) with its prefix
blocks as a PDDL rewrite (:mod:`.coast`, two encodings) and its adaptive sampling budget.
"""

from .coast_queue import refine_coast
from .loop import refine, refine_incremental
from .methods import METHODS, IncrementalMethod, Method, VizCoastMethod
from .refinement import RefinementFailure
from .result import RefinementResult, RefinementStats, RefinementStatus, stats_json

__all__ = ["METHODS", "IncrementalMethod", "Method", "RefinementFailure", "RefinementResult",
           "RefinementStats", "RefinementStatus", "VizCoastMethod", "refine", "refine_coast",
           "refine_incremental", "stats_json"]
