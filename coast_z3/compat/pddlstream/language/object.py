"""``pddlstream.language.object``: the placeholder values of debug stream maps."""

from __future__ import annotations

from collections import namedtuple
from itertools import count
from typing import Any


class DebugValue:
    """A fresh placeholder output of stream ``stream`` on ``input_values`` (``stream_map=
    DEBUG``); numbered per output parameter, like PDDLStream's ``@p0``, ``@p1``, ..."""

    _counters: dict[str, Any] = {}

    def __init__(self, stream: str, input_values: tuple, output_parameter: str,
                 index: int | None = None) -> None:
        self.stream = stream
        self.input_values = tuple(input_values)
        self.output_parameter = output_parameter
        if index is None:
            index = next(self._counters.setdefault(output_parameter, count()))
        self.index = index

    def __repr__(self) -> str:
        return f"@{self.output_parameter.lstrip('?')}{self.index}"


class SharedDebugValue(namedtuple("SharedDebugValue", ["stream", "output_parameter"])):
    """One placeholder per (stream, output parameter) (``stream_map=SHARED_DEBUG``)."""

    def __repr__(self) -> str:
        return f"&{self.output_parameter.lstrip('?')}"


UniqueOptValue = namedtuple("UniqueOptValue", ["instance", "sequence_index", "output"])
SharedOptValue = namedtuple("SharedOptValue", ["stream", "inputs", "input_objects", "output"])

__all__ = ["DebugValue", "SharedDebugValue", "SharedOptValue", "UniqueOptValue"]
