"""``pddlstream.language.constants``: the vocabulary, with PDDLStream's shapes.

``Output(*values)`` is a plain tuple, as in PDDLStream (``WildOutput`` is the pair with extra
facts); ``print_solution`` prints the same lines PDDLStream prints (``Solved: True``, ...).
"""

from __future__ import annotations

import os
from collections import namedtuple
from typing import Any

from coast_z3.streams.language import (  # noqa: F401
    AND,
    CONNECTIVES,
    EQ,
    EXISTS,
    FAILED,
    FORALL,
    IMPLY,
    INF,
    INFEASIBLE,
    MINIMIZE,
    NOT,
    OPERATORS,
    OR,
    PARAMETER,
    QUANTIFIERS,
    WHEN,
    Action,
    And,
    Certificate,
    Equal,
    Exists,
    Fact,
    ForAll,
    Imply,
    Minimize,
    Not,
    Or,
    PDDLAction,
    PDDLProblem,
    PlanConstraints,
    Solution,
    get_args,
    get_length,
    get_prefix,
    is_head,
    is_parameter,
    is_plan,
    read,
)

from ..utils import str_from_object

MAXIMIZE = "maximize"
INCREASE = "increase"
TYPE = "-"
OBJECT = "object"
TOTAL_COST = "total-cost"
TOTAL_TIME = "total-time"
OBJECTIVES = (MINIMIZE, MAXIMIZE, INCREASE)
SUCCEEDED = True
NOT_PLAN = [FAILED, INFEASIBLE]

OptPlan = namedtuple("OptPlan", ["action_plan", "preimage_facts"])
Assignment = namedtuple("Assignment", ["args"])
DurativeAction = namedtuple("DurativeAction", ["name", "args", "start", "duration"])
StreamAction = namedtuple("StreamAction", ["name", "inputs", "outputs"])
FunctionAction = namedtuple("FunctionAction", ["name", "inputs"])
Head = namedtuple("Head", ["function", "args"])
Evaluation = namedtuple("Evaluation", ["head", "value"])


def Output(*values: Any) -> tuple:
    """One output tuple of a stream (PDDLStream's helper: just the tuple)."""
    return tuple(values)


def Type(param: str, ty: str) -> tuple:
    return (param, TYPE, ty)


def concatenate(*sequences) -> tuple:
    return tuple(item for sequence in sequences for item in sequence)


def get_parameter_name(expression: Any) -> Any:
    return expression[len(PARAMETER):] if is_parameter(expression) else expression


def get_function(term: tuple) -> Any:
    return term[1] if get_prefix(term) in (EQ, MINIMIZE, NOT) else term


def partition_facts(facts) -> tuple[list, list, list]:
    """(positive facts, negated facts' bodies, function heads of ``=``/``minimize``)."""
    functions, negated, positive = [], [], []
    for fact in facts:
        prefix = get_prefix(fact)
        if prefix in (EQ, MINIMIZE):
            functions.append(get_function(fact))
        elif prefix == NOT:
            negated.append(get_function(fact))
        else:
            positive.append(fact)
    return positive, negated, functions


def is_cost(objective: tuple) -> bool:
    return get_prefix(objective) == MINIMIZE


def get_costs(objectives) -> list:
    return [o for o in objectives if is_cost(o)]


def get_constraints(objectives) -> list:
    return [o for o in objectives if not is_cost(o)]


def str_from_action(action) -> str:
    name, args = action[:2]
    return f"{name}{str_from_object(tuple(args))}"


def str_from_plan(plan) -> str:
    if not is_plan(plan):
        return str(plan)
    return str_from_object([str_from_action(a) for a in plan])


def print_plan(plan) -> None:
    if not is_plan(plan):
        return
    step = 1
    for action in plan:
        if isinstance(action, DurativeAction):
            name, args, start, duration = action
            print(f"{start:.2f} - {start + duration:.2f}) {name} "
                  + " ".join(map(str_from_object, args)))
        elif isinstance(action, (StreamAction, FunctionAction)):
            print(f"    {action.name}({', '.join(map(str_from_object, action.inputs))})")
        else:
            name, args = action[:2]
            print(f"{step:2}) {name} " + " ".join(map(str_from_object, args)))
            step += 1


def print_solution(solution) -> None:
    """The lines PDDLStream prints for a solution (``Solved:``, ``Cost:``, ``Length:``, ...)."""
    plan, cost, certificate = solution[:3]
    deferred = 0 if plan is None else sum(
        isinstance(a, (StreamAction, FunctionAction)) for a in plan)
    facts = getattr(certificate, "all_facts", certificate)
    print()
    print(f"Solved: {is_plan(plan)}")
    print(f"Cost: {cost:.3f}")
    print(f"Length: {get_length(plan) - deferred}")
    print(f"Deferred: {deferred}")
    print(f"Evaluations: {len(facts) if facts is not None else 0}")
    print_plan(plan)


DOMAIN_FILE, PROBLEM_FILE, STREAM_FILE = "domain.pddl", "problem.pddl", "stream.pddl"
PDDL_FILES = [DOMAIN_FILE, PROBLEM_FILE]
PDDLSTREAM_FILES = [DOMAIN_FILE, STREAM_FILE]


def read_relative(file: str, relative_path: str) -> str:
    return read(os.path.abspath(os.path.join(os.path.dirname(file), relative_path)))


def read_relative_dir(file: str, relative_dir: str = "./", filenames=()) -> list[str]:
    return [read_relative(file, os.path.join(relative_dir, name)) for name in filenames]


def read_pddl_pair(file: str, **kwargs) -> list[str]:
    return read_relative_dir(file, filenames=PDDL_FILES, **kwargs)


def read_pddlstream_pair(file: str, **kwargs) -> list[str]:
    return read_relative_dir(file, filenames=PDDLSTREAM_FILES, **kwargs)
