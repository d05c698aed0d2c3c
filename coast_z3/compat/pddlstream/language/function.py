"""``pddlstream.language.function``."""

from coast_z3.streams.info import FunctionInfo  # noqa: F401
