"""PDDLStream's problem and solution vocabulary: what user code imports and builds.

Facts and formulas are plain tuples over Python values, as in PDDLStream: ``("On", a, b)``,
``And(f1, f2)`` is ``("and", f1, f2)``, ``Exists(["?b"], body)`` is ``("exists", ["?b"], body)``.
The names and shapes match PDDLStream's so that an existing project only changes its imports.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Sequence
from typing import Any, NamedTuple

INF = math.inf
AND, OR, NOT, EQ, IMPLY = "and", "or", "not", "=", "imply"
EXISTS, FORALL, WHEN = "exists", "forall", "when"
MINIMIZE = "minimize"
PARAMETER = "?"
CONNECTIVES = (AND, OR, NOT, IMPLY)
QUANTIFIERS = (EXISTS, FORALL)
OPERATORS = CONNECTIVES + QUANTIFIERS + (WHEN,)
FAILED = None  # no plan found (within the limits)
INFEASIBLE = False  # proven infeasible


class PDDLProblem(NamedTuple):
    domain_pddl: str
    constant_map: dict
    stream_pddl: str | list[str] | None
    stream_map: dict
    init: list
    goal: Any


class Action(NamedTuple):
    name: str
    args: tuple


PDDLAction = Action


class Certificate(NamedTuple):
    all_facts: list
    preimage_facts: list


class Solution(tuple):
    """``(plan, cost, certificate)``, unpacked in three like PDDLStream's; ``plan`` is a list
    of :class:`Action` over real values, or None. coast-z3 adds ``stats``: planning and
    sampling time, refinement failures, planner calls, constraints learned, status, reason."""

    stats: dict

    def __new__(cls, plan: list | None, cost: float, certificate: Any,
                stats: dict | None = None):
        self = super().__new__(cls, (plan, cost, certificate))
        self.stats = dict(stats or {})  # a tuple subclass without __slots__ has a __dict__
        return self

    plan = property(lambda self: self[0])
    cost = property(lambda self: self[1])
    certificate = property(lambda self: self[2])

    def __repr__(self) -> str:
        return f"Solution(plan={self[0]!r}, cost={self[1]!r}, certificate={self[2]!r})"


#: the wildcard of a skeleton step's argument: any object
WILD = "*"


class PlanConstraints:
    """PDDLStream's plan constraints: ``skeletons`` (lists of ``(action, args)`` whose
    arguments are values, ``?x`` parameters bound consistently, or :data:`WILD`), ``exact``
    (the plan is exactly a skeleton, not a skeleton followed by more actions) and
    ``max_cost`` (plans costing more are not solutions). ``groups`` and ``hint`` are kept."""

    def __init__(self, skeletons: Sequence | None = None, groups: dict | None = None,
                 exact: bool = True, hint: bool = False, max_cost: float = INF) -> None:
        self.skeletons = None if skeletons is None else [
            list(getattr(s, "actions", s)) for s in skeletons]
        self.groups = dict(groups or {})
        self.exact = exact
        self.hint = hint
        self.max_cost = max_cost

    def __repr__(self) -> str:
        return (f"PlanConstraints(skeletons={self.skeletons!r}, exact={self.exact!r}, "
                f"max_cost={self.max_cost!r})")


def And(*expressions) -> tuple:
    return (AND, *expressions)


def Or(*expressions) -> tuple:
    return (OR, *expressions)


def Not(expression) -> tuple:
    return (NOT, expression)


def Imply(premise, conclusion) -> tuple:
    return (IMPLY, premise, conclusion)


def Equal(left, right) -> tuple:
    return (EQ, left, right)


def Minimize(expression) -> tuple:
    return (MINIMIZE, expression)


def Exists(parameters: Sequence[str], expression) -> tuple:
    return (EXISTS, list(parameters), expression)


def ForAll(parameters: Sequence[str], expression) -> tuple:
    return (FORALL, list(parameters), expression)


def Fact(predicate: str, args: Iterable) -> tuple:
    return (predicate, *args)


def get_prefix(expression: Sequence) -> Any:
    return expression[0]


def get_args(head: Sequence) -> tuple:
    return tuple(head[1:])


def is_parameter(expression: Any) -> bool:
    return isinstance(expression, str) and expression.startswith(PARAMETER)


def is_head(expression: Sequence) -> bool:
    return get_prefix(expression) not in OPERATORS


def is_plan(plan: Any) -> bool:
    return plan is not FAILED and plan is not INFEASIBLE


def get_length(plan: Any) -> float:
    return len(plan) if is_plan(plan) else INF


def str_from_plan(plan: Any) -> str:
    if not is_plan(plan):
        return str(plan)
    return "[" + ", ".join(f"{name}({', '.join(map(str, args))})" for name, args in plan) + "]"


def print_solution(solution: Solution) -> None:
    plan, cost, certificate = solution[:3]
    solved = is_plan(plan)
    print()
    print(f"Solved: {solved}")
    print(f"Cost: {cost}")
    print(f"Length: {get_length(plan)}")
    if certificate is not None and hasattr(certificate, "all_facts"):
        print(f"Facts: {len(certificate.all_facts)}")
    if not solved:
        return
    for i, (name, args) in enumerate(plan):
        print(f"{i + 1}) {name} {' '.join(map(str, args))}")


class SourceText(str):
    """File text that remembers its file: an error in a domain or stream file read with
    :func:`read` names that file (``mini_stream.pddl:4:2``), not the generic
    ``stream.pddl`` a bare string gets."""

    filename: str

    def __new__(cls, text: str, filename: str) -> SourceText:
        made = super().__new__(cls, text)
        made.filename = filename
        return made


def read(path: str) -> str:
    """The text of a file (PDDLStream projects read their domain.pddl with it); it carries
    the file's name for error messages (:class:`SourceText`)."""
    with open(path, encoding="utf-8") as handle:
        return SourceText(handle.read(), os.path.basename(path))
