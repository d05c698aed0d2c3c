"""``pddlstream.language.stream``: ``StreamInfo``, ``PartialInputs``, ``WildOutput`` and the
debug stream maps (``stream_map=DEBUG`` or ``SHARED_DEBUG``: every stream yields one tuple of
placeholder values, every test holds; see docs/pddlstream.md)."""

from coast_z3.streams.generator import WildOutput  # noqa: F401
from coast_z3.streams.info import DEBUG, SHARED_DEBUG, PartialInputs, StreamInfo  # noqa: F401

from .object import DebugValue, SharedDebugValue  # noqa: F401

__all__ = ["DEBUG", "SHARED_DEBUG", "DebugValue", "PartialInputs", "SharedDebugValue",
           "StreamInfo", "WildOutput"]
