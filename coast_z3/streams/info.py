"""Per-stream options PDDLStream code passes in ``stream_info``. Accepted and kept; COAST's
loop orders the stream plan by measured cost, so ``p_success``, ``overhead`` and ``defer_fn``
(PDDLStream's deferral policy: coast-z3 samples a plan's whole stream plan) are recorded, and a
function's ``opt_fn`` is used where PDDLStream uses it: as the value under a debug stream map.

``stream_map=DEBUG`` / ``SHARED_DEBUG`` (PDDLStream's debug modes): no Python function is
called; each stream yields one tuple of placeholder values and each test holds."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

DEBUG = "debug"
SHARED_DEBUG = "shared_debug"
DEBUG_MODES = (DEBUG, SHARED_DEBUG)


@dataclass
class PartialInputs:
    inputs: str = ""
    unique: bool = False
    num: int = 1


@dataclass
class StreamInfo:
    opt_gen_fn: Any = field(default_factory=PartialInputs)
    eager: bool = False
    p_success: float | None = None
    overhead: float | None = None
    negate: bool = False
    effort: float | None = None
    simultaneous: bool = False
    verbose: bool = True
    defer_fn: Any = None
    eager_skeleton: bool = False


@dataclass
class FunctionInfo:
    opt_fn: Any = None
    eager: bool = False
    p_success: float | None = None
    overhead: float | None = None
    effort: float | None = None
    verbose: bool = True
    defer_fn: Any = None
    eager_skeleton: bool = False


@dataclass
class PredicateInfo(FunctionInfo):
    """Options of an external ``:predicate`` (PDDLStream's subclass of ``FunctionInfo``)."""
