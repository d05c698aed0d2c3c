"""``pddlstream.language.external``: the ``defer_fn`` policies of ``StreamInfo``.

coast-z3 plans first and samples the whole stream plan of a task plan, so there is no deferred
evaluation to choose: the policies exist, are accepted by ``StreamInfo(defer_fn=...)``, keep
PDDLStream's answers when called, and do not change the search (docs/pddlstream.md)."""

from __future__ import annotations

from typing import Any

from coast_z3.streams.info import DEBUG, DEBUG_MODES, SHARED_DEBUG  # noqa: F401


def never_defer(*args: Any, **kwargs: Any) -> bool:
    return False


def defer_shared(*args: Any, **kwargs: Any) -> bool:
    return True


def defer_unique(result: Any, *args: Any, **kwargs: Any) -> bool:
    refined = getattr(result, "is_refined", None)
    return bool(refined()) if callable(refined) else False


def get_defer_any_unbound(unique: bool = False):
    def defer_any_unbound(result: Any, bound_objects=frozenset(), *args: Any, **kwargs: Any):
        return False
    return defer_any_unbound


def get_defer_all_unbound(inputs: str = "", unique: bool = False):
    def defer_all_unbound(result: Any, bound_objects=frozenset(), *args: Any, **kwargs: Any):
        return False
    return defer_all_unbound


__all__ = ["DEBUG", "DEBUG_MODES", "SHARED_DEBUG", "defer_shared", "defer_unique",
           "get_defer_all_unbound", "get_defer_any_unbound", "never_defer"]
