"""The refinement layer: optimistic task plan, stream plan, sampling, learned constraints.

One runner (:mod:`.runner`: deadline, samplers, stats, Ctrl-C) runs a strategy: the method
loop (:mod:`.loop`) of ``incremental`` (a state-action block per refinement failure on the
live SAT planner) and ``viz-coast`` (temporary blocks, a feedback cache, the VLM's revise,
relax and repair), or COAST's queue of constraint sets (:mod:`.coast_queue`) with its prefix
blocks as a PDDL rewrite (:mod:`.coast`, two encodings) and its adaptive sampling budget.
"""

import importlib
from typing import Any

# imported on first use (PEP 562): a PDDLStream script solving with the method loop does not
# pay for COAST's queue and its PDDL rewrite at start-up (the tiny examples take ~0.3 s in
# all, interpreter included)
_LAZY = {"refine_coast": ".coast_queue", "refine": ".loop", "refine_incremental": ".loop",
         "METHODS": ".methods", "IncrementalMethod": ".methods", "Method": ".methods",
         "VizCoastMethod": ".methods", "RefinementFailure": ".refinement",
         "RefinementResult": ".result", "RefinementStats": ".result",
         "RefinementStatus": ".result", "stats_json": ".result"}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_LAZY])
