"""A task plan replayed: the states it passes through, which step relies on a stream
result, and the refined plan re-validated on real facts only.

The symbolic states (:func:`plan_states`) are where a fluent stream reads its facts and where
a refinement failure's block is conditioned; :func:`check_refined` is the independent check
that a refined plan holds on the facts the samples certified, not on the optimistic ones.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

from ..pddl.model import Atom, FunctionTerm, Problem, TypedName
from ..pddl.validate import validate_plan
from ..streams.optimistic import StreamResult, relied_atoms
from ..streams.problem import LoadedProblem
from .cost import cost_amounts, function_value


def plan_states(task, plan) -> list[set[Atom]]:
    """The facts true before each step (and after the last), static ones included."""
    static = set(task.static_atoms)
    state = task.initial_state()
    states = [{task.facts[f] for f in state} | static]
    for action in plan:
        state = task.apply(action, state)
        states.append({task.facts[f] for f in state} | static)
    return states



def check_refined(loaded: LoadedProblem, plan, ordered: list[StreamResult],
                   bindings: dict[str, str]) -> None:
    """Re-check the refined plan with the lifted validator on real facts only: the initial
    facts plus what the sampled stream results certify, over real objects."""
    real_facts = set(loaded.init)
    for result in ordered:
        for atom in result.certified:
            real_facts.add(Atom(atom.predicate, tuple(bindings.get(a, a) for a in atom.args)))
    used = {a for f in real_facts for a in f.args}
    steps = [(name, tuple(bindings.get(a, a) for a in args)) for name, args in plan]
    used.update(a for _, args in steps for a in args)
    constants = {c.name for c in loaded.domain.constants}
    numeric: dict[FunctionTerm, float] = {FunctionTerm("total-cost"): 0.0}
    for name, args in steps:  # cost terms on real values, for the validator's arithmetic
        action = loaded.domain.action(name)
        assert action is not None  # a refined plan has the domain's own actions
        binding = dict(zip((p.name for p in action.parameters), args))
        for amount in cost_amounts(action):
            if isinstance(amount, FunctionTerm):
                term = FunctionTerm(amount.name, tuple(binding.get(a, a) for a in amount.args))
                numeric[term] = function_value(
                    loaded, amount.name, [loaded.session.value(a) for a in term.args])
    problem = Problem("refined", loaded.domain.name,
                      tuple(TypedName(o) for o in sorted(used) if o not in constants),
                      tuple(sorted(real_facts, key=str)), tuple(numeric.items()),
                      goal=loaded.goal)
    check = validate_plan(loaded.domain, problem, steps)
    if not check.valid:
        raise RuntimeError(f"internal error: the refined plan does not validate on real "
                           f"facts: {check.message}")



def relying_steps(loaded: LoadedProblem, plan: Sequence[tuple[str, tuple[str, ...]]],
                  result: StreamResult, states: Sequence[set[Atom]]) -> Iterator[int]:
    """The steps whose precondition relies on a fact the result certifies (directly, or
    through a derived predicate in the state there), in plan order, lazily."""
    certified = set(result.certified)
    for step, (name, args) in enumerate(plan):
        if certified.intersection(relied_atoms(loaded.domain, name, args, states[step])):
            yield step


def relying_step(loaded: LoadedProblem, plan: Sequence[tuple[str, tuple[str, ...]]],
                 result: StreamResult, states: Sequence[set[Atom]]) -> int | None:
    """The first of :func:`relying_steps`; None when only the goal relies on the result."""
    return next(relying_steps(loaded, plan, result, states), None)


def first_use(loaded: LoadedProblem, plan: list[tuple[str, tuple[str, ...]]],
               result: StreamResult, states: list[set[Atom]]) -> int:
    """:func:`relying_step`, or the step that ends the plan when only the goal relies on
    the result."""
    if result.step is not None:
        return result.step
    step = relying_step(loaded, plan, result, states)
    return max(0, len(plan) - 1) if step is None else step
