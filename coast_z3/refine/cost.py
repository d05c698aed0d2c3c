"""The cost of a refined plan, on real values.

The planner saw unit costs (as PDDLStream's optimistic search does); the refined plan's cost
is computed here from the domain's ``increase (total-cost)`` effects, with stream.pddl
``:function``s evaluated by their Python functions on the sampled values. The re-validation
on real facts (:mod:`coast_z3.refine.replay`) reads the same cost terms.
"""

from __future__ import annotations

from typing import Any

from ..errors import StreamFunctionError
from ..pddl.model import AndEffect, FunctionTerm, IncreaseCost, When
from ..streams.language import Action
from ..streams.problem import LoadedProblem


def cost_amounts(action) -> list:
    """The amounts of an action schema's ``increase (total-cost)`` effects."""
    found, stack = [], [action.effect]
    while stack:
        effect = stack.pop()
        if isinstance(effect, AndEffect):
            stack.extend(effect.effects)
        elif isinstance(effect, When):
            stack.append(effect.effect)
        elif isinstance(effect, IncreaseCost):
            found.append(effect.amount)
    return found


def object_value(loaded: LoadedProblem, name: str) -> Any:
    """The value behind an object name (a constant in a cost term), or the name itself."""
    try:
        return loaded.session.value(name)
    except KeyError:
        return name


def function_value(loaded: LoadedProblem, name: str, values: list) -> float:
    """A stream.pddl ``:function`` on real values; a function given a value in init
    (``Equal(('Cost',), 2.0)``) that value; other functions: PDDLStream's unit 1."""
    if name in {f.name for f in loaded.streams.functions}:
        try:
            return float(loaded.stream_map[name](*values))
        except Exception as exc:  # the user's function: say which one, on what
            raise StreamFunctionError(f"function {name!r} raised {type(exc).__name__}: "
                                      f"{exc} on inputs {values!r}") from exc
    if loaded.numeric:
        term = FunctionTerm(name, tuple(loaded.session.intern(v) for v in values))
        return loaded.numeric.get(term, 1.0)
    return 1.0


def plan_cost(loaded: LoadedProblem, plan: list[Action]) -> float:
    """The cost of a refined plan: each action's ``(increase (total-cost) ...)`` terms, a
    stream.pddl ``:function`` evaluated by its Python function on the real values (the
    planner saw unit costs, as PDDLStream's optimistic search does), a number as it is; in a
    domain without action costs every action costs 1."""
    amounts = cost_amounts
    # with action costs an action without a cost effect costs 0 (PDDL); without, 1 each
    uses_costs = any(amounts(a) for a in loaded.domain.actions)
    total = 0.0
    for step in plan:
        action = loaded.domain.action(step.name)
        assert action is not None  # a refined plan has the domain's own actions
        binding = dict(zip((p.name for p in action.parameters), step.args))
        if not uses_costs:
            total += 1.0
        for amount in amounts(action):
            if isinstance(amount, FunctionTerm):
                values = [binding[a] if a in binding else object_value(loaded, a)
                          for a in amount.args]
                total += function_value(loaded, amount.name, values)
            else:
                total += float(amount)
    return total
