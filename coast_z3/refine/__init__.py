"""The refinement loop: optimistic task plan, stream plan, sampling, learned constraints.

First slice: the ``incremental`` method (a state-action block per refinement failure on the
live SAT planner). COAST's prefix blocks, VIZ-COAST's temporary blocks and feedback cache,
adaptive sampling budgets and the PDDLStream ``solve`` surface are still to come.
"""

from .loop import RefinementFailure, RefinementResult, refine_incremental

__all__ = ["RefinementFailure", "RefinementResult", "refine_incremental"]
