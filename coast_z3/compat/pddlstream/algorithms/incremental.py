"""``pddlstream.algorithms.incremental``: ``solve_incremental`` is our ``incremental`` method."""

from .meta import solve


def solve_incremental(problem, **kwargs):
    kwargs.setdefault("algorithm", "incremental")
    return solve(problem, **kwargs)


__all__ = ["solve_incremental"]
