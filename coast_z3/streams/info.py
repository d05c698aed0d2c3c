"""Per-stream options PDDLStream code passes in ``stream_info``. Accepted and kept; the
refinement loop reads ``p_success`` and ``overhead`` to order the stream plan (planned)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass
class PartialInputs:
    inputs: str = ""
    unique: bool = False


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


@dataclass
class FunctionInfo:
    opt_fn: Any = None
    eager: bool = False
    p_success: float | None = None
    overhead: float | None = None
    effort: float | None = None
    verbose: bool = True
