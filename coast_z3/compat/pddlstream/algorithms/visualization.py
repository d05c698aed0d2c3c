"""``pddlstream.algorithms.visualization``: PDDLStream draws stream plans with graphviz.

Working no-ops here (docs/pddlstream.md): nothing is drawn and nothing is written."""

from __future__ import annotations

from typing import Any

VISUALIZATIONS_DIR = "visualizations/"


def log_plans(*args: Any, **kwargs: Any) -> None:
    return None


def create_visualizations(*args: Any, **kwargs: Any) -> None:
    return None


def visualize_stream_plan(*args: Any, **kwargs: Any) -> None:
    return None


def visualize_constraints(*args: Any, **kwargs: Any) -> None:
    return None


__all__ = ["VISUALIZATIONS_DIR", "create_visualizations", "log_plans",
           "visualize_constraints", "visualize_stream_plan"]
