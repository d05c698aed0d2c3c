"""``pddlstream.algorithms.meta``: ``solve`` with PDDLStream's keywords."""

from coast_z3.refine.solve import solve

__all__ = ["solve"]
