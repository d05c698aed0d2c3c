"""``pddlstream.algorithms.focused``: the focused and adaptive entry points."""

from coast_z3.refine.solve import solve


def solve_focused(problem, **kwargs):
    return solve(problem, **kwargs)


def solve_adaptive(problem, **kwargs):
    return solve(problem, **kwargs)


__all__ = ["solve_adaptive", "solve_focused"]
