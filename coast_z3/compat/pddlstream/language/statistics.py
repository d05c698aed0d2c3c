"""``pddlstream.language.statistics``: PDDLStream's learned stream statistics (no-ops here:
coast-z3 keeps per-run sampling statistics in ``solution.stats["streams"]`` and stores none)."""

from __future__ import annotations

from typing import Any


def load_data(pddl_name: str) -> dict:
    return {}


def compute_plan_effort(stream_plan, **kwargs: Any) -> float:
    return float(len(stream_plan or ()))


__all__ = ["compute_plan_effort", "load_data"]
