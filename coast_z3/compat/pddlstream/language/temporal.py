"""``pddlstream.language.temporal``: the plan-timing helpers examples use to replay plans.

Durative actions (temporal PDDL) are not planned here (docs/pddlstream.md)."""

from __future__ import annotations

from .constants import DurativeAction


def get_end(action: DurativeAction) -> float:
    return action.start + action.duration


def compute_start(plan) -> float:
    return min((a.start for a in plan), default=0.0)


def compute_end(plan) -> float:
    return max((get_end(a) for a in plan), default=0.0)


def compute_duration(plan) -> float:
    return compute_end(plan) - compute_start(plan)


def retime_plan(plan, duration: float = 1):
    """A sequential plan as durative actions, one after the other, ``duration`` each."""
    if plan is None:
        return None
    return [DurativeAction(name, args, i * duration, duration)
            for i, (name, args) in enumerate(plan)]


def apply_start(plan, new_start: float):
    if not plan:
        return plan
    delta = new_start - compute_start(plan)
    return [DurativeAction(a.name, a.args, a.start + delta, a.duration) for a in plan]


def reverse_plan(plan):
    if plan is None:
        return None
    makespan = compute_duration(plan)
    return [DurativeAction(a.name, a.args, makespan - get_end(a), a.duration) for a in plan]


__all__ = ["apply_start", "compute_duration", "compute_end", "compute_start", "get_end",
           "retime_plan", "reverse_plan"]
