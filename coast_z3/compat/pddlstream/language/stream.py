"""``pddlstream.language.stream``."""

from coast_z3.streams.generator import WildOutput  # noqa: F401
from coast_z3.streams.info import PartialInputs, StreamInfo  # noqa: F401
