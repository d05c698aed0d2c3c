"""``pddlstream.algorithms.incremental``."""

from coast_z3.refine.solve import solve


def solve_incremental(problem, **kwargs):
    return solve(problem, method="incremental", **kwargs)


__all__ = ["solve_incremental"]
