"""``pddlstream.algorithms.constraints``: ``PlanConstraints`` (skeletons, ``exact``,
``max_cost``) and the skeleton wildcard ``WILD``."""

from coast_z3.streams.language import WILD, PlanConstraints  # noqa: F401

__all__ = ["WILD", "PlanConstraints"]
