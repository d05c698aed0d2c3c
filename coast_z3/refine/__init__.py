"""The refinement loop: optimistic task plan, stream plan, sampling, learned constraints.

Landed: the ``incremental`` method (a state-action block per refinement failure on the live
SAT planner) and ``viz-coast`` (temporary blocks, a feedback cache, a revision hook). COAST's
prefix blocks and its Fast Downward rewrite, and adaptive sampling budgets, are still to come.
"""

from .loop import RefinementFailure, RefinementResult, refine, refine_incremental
from .methods import METHODS, IncrementalMethod, VizCoastMethod

__all__ = ["METHODS", "IncrementalMethod", "RefinementFailure", "RefinementResult",
           "VizCoastMethod", "refine", "refine_incremental"]
