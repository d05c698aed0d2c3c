"""Where a solve's wall time goes: one clock, one bucket per phase.

Every second of :func:`coast_z3.solve` falls into one phase, so the buckets sum to
``total_time_s`` (``other_time_s`` is what is left: the loop's own bookkeeping, a few
percent at most). A phase is timed where it happens, and a phase nested in another (the
stream calls inside a plan's refinement) is taken out of the outer one, never counted twice.

=================  ===========================================================================
``load``           parsing domain.pddl and stream.pddl, checking the stream map, interning
                   the initial facts and the goal
``constraints``    reading and checking a constraints file (the sandboxed child included)
``instantiation``  optimistic stream instantiation (the optimistic objects and facts)
``grounding``      grounding the optimistic task; for COAST also each rewritten set
``planning``       the task planner's calls (its own encoding, solving and plan decoding)
``sampling``       calls of the stream functions (drawing samples, running tests)
``refinement``     the rest of refining a plan: its stream plan, the binding bookkeeping and
                   the re-check of the refined plan on real facts
``learning``       turning a refinement failure into a constraint and adding it
``feedback``       the constraint writer's hooks (a VLM's revise / relax / repair: prompting
                   and loading the file it writes)
=================  ===========================================================================
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager

from ..errors import OptionError

PHASES = ("load", "constraints", "instantiation", "grounding", "planning", "sampling",
          "refinement", "learning", "feedback")


class PhaseClock:
    """Wall seconds per phase since the clock was made (see the module docstring)."""

    def __init__(self) -> None:
        self.start = time.perf_counter()
        self.seconds = dict.fromkeys(PHASES, 0.0)

    @contextmanager
    def phase(self, name: str) -> Iterator[None]:
        """Time the block as phase ``name``."""
        began = time.perf_counter()
        try:
            yield
        finally:
            self.add(name, time.perf_counter() - began)

    def add(self, name: str, seconds: float) -> None:
        if name not in self.seconds:
            raise OptionError(f"unknown phase {name!r}; phases: {', '.join(PHASES)}")
        self.seconds[name] += seconds

    def move(self, source: str, target: str, seconds: float) -> None:
        """Re-book ``seconds`` of ``source`` as ``target`` (a nested phase timed inside)."""
        self.add(source, -seconds)
        self.add(target, seconds)

    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def stats(self) -> dict[str, float]:
        """``<phase>_time_s`` for every phase, ``total_time_s`` and ``other_time_s``."""
        total = self.elapsed()
        out = {f"{name}_time_s": seconds for name, seconds in self.seconds.items()}
        out["total_time_s"] = total
        out["other_time_s"] = total - sum(self.seconds.values())
        return out
