"""``pddlstream.utils``: the helpers PDDLStream examples import."""

from coast_z3.streams.generator import negate_test  # noqa: F401
from coast_z3.streams.language import INF, read  # noqa: F401
