"""``pddlstream.algorithms.common``: ``SOLUTIONS``, the solutions of the last ``solve``.

PDDLStream keeps them in a module-level list that scripts read after solving (``[(s.cost,
s.time) for s in SOLUTIONS]``); the compatibility ``solve`` refills it, as PDDLStream does.
coast-z3's own ``solve`` keeps no global state (the solution is in its return value)."""

from __future__ import annotations

from collections import namedtuple

Solution = namedtuple("Solution", ["plan", "cost", "time"])
SOLUTIONS: list = []


def record(plan, cost: float, seconds: float) -> None:
    """Replace ``SOLUTIONS`` by this run's solution (none when ``plan`` is None)."""
    SOLUTIONS[:] = [] if plan is None else [Solution(plan, cost, seconds)]


__all__ = ["SOLUTIONS", "Solution"]
