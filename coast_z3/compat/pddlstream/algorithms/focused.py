"""``pddlstream.algorithms.focused``: the focused entry points, each ``solve`` with its
algorithm name (mapped to a coast-z3 method, docs/pddlstream.md)."""

from .meta import solve


def solve_focused(problem, **kwargs):
    kwargs.setdefault("algorithm", "focused")
    return solve(problem, **kwargs)


def solve_focused_original(problem, fail_fast=False, **kwargs):
    kwargs.setdefault("algorithm", "focused")
    return solve(problem, **kwargs)


def solve_binding(problem, fail_fast=False, **kwargs):
    kwargs.setdefault("algorithm", "binding")
    return solve(problem, **kwargs)


def solve_adaptive(problem, **kwargs):
    kwargs.setdefault("algorithm", "adaptive")
    return solve(problem, **kwargs)


__all__ = ["solve_adaptive", "solve_binding", "solve_focused", "solve_focused_original"]
