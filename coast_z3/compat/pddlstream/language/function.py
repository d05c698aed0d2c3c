"""``pddlstream.language.function``: ``FunctionInfo``, ``PredicateInfo``, ``add_opt_function``."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from coast_z3.streams.info import FunctionInfo, PredicateInfo  # noqa: F401


def add_opt_function(name: str, base_fn: Callable, stream_map: dict, stream_info: dict,
                     constant: float = 0.0, coefficient: float = 1.0,
                     **info_kwargs: Any) -> tuple[dict, dict]:
    """Register ``name`` as ``constant + coefficient * base_fn(...)``, ``constant`` its
    optimistic value (PDDLStream's helper for cost functions); returns both maps, as PDDLStream."""
    def fn(*args):
        return constant + coefficient * base_fn(*args)

    stream_map[name] = fn
    stream_info[name] = FunctionInfo(opt_fn=lambda *args, **kwargs: constant, **info_kwargs)
    return stream_map, stream_info


__all__ = ["FunctionInfo", "PredicateInfo", "add_opt_function"]
