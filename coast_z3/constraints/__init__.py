"""Constraints over the lifted domain: what users and the VLM write, as declarative data.

A constraints file is Python with ``def constraints(c):``; ``c`` is a
:class:`ConstraintBuilder`. Loading it yields a frozen :class:`ConstraintSet`, which the
planners compile (SAT clauses with tracking literals, or PDDL for Fast Downward).
"""

from ..errors import ConstraintError
from .builder import ConstraintBuilder
from .check import Violation, violations
from .loader import constraints_from_source, load_constraints
from .model import (
    ActionPattern,
    Always,
    AtLeast,
    AtMost,
    Before,
    Constraint,
    ConstraintSet,
    Forbid,
    Never,
    Z3Callback,
)

__all__ = [
    "ActionPattern", "Always", "AtLeast", "AtMost", "Before", "Constraint", "ConstraintBuilder",
    "ConstraintError", "ConstraintSet", "Forbid", "Never", "Violation", "Z3Callback",
    "constraints_from_source", "load_constraints", "violations",
]
