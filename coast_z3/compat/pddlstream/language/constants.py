"""``pddlstream.language.constants``."""

from coast_z3.streams.language import *  # noqa: F403
from coast_z3.streams.language import (  # noqa: F401
    INF,
    Action,
    And,
    Certificate,
    Equal,
    Exists,
    ForAll,
    Imply,
    Minimize,
    Not,
    Or,
    PDDLAction,
    PDDLProblem,
    Solution,
    get_args,
    get_length,
    get_prefix,
    is_parameter,
    is_plan,
    print_solution,
    str_from_plan,
)
