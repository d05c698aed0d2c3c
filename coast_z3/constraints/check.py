"""Check a sequential plan against a constraint set, on the lifted conditions.

This is the reference semantics of constraints, written independently of the grounding and of
the clauses: tests hold every planner's plans to it, and the refinement loop can use it to say
which constraint a candidate plan breaks. States are the plan's states one action at a time, so
a linearised ∃-step plan is checked in every intermediate state.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

from ..pddl.model import Atom, TypedName, bind_terms
from ..pddl.task import GroundAction, GroundTask
from .model import (
    ActionPattern,
    Always,
    AndCond,
    AtLeast,
    AtMost,
    Before,
    Cond,
    ConstCond,
    ConstraintSet,
    EqualCond,
    ExistsCond,
    FactCond,
    ForAllCond,
    Forbid,
    Never,
    NextCond,
    NotCond,
    OrCond,
    uses_next,
)


@dataclass(frozen=True, slots=True)
class Violation:
    constraint: str
    step: int  # the state index (0 = initial state); for actions, the step the action takes
    detail: str

    def __str__(self) -> str:
        return f"{self.constraint} at step {self.step}: {self.detail}"


class _Evaluator:
    def __init__(self, task: GroundTask) -> None:
        self.task = task

    def atoms(self, state: frozenset[int]) -> set[Atom]:
        return {self.task.facts[f] for f in state} | set(self.task.static_atoms)

    def holds(self, cond: Cond, binding: dict[str, str], now: set[Atom],
              after: set[Atom] | None) -> bool:
        if isinstance(cond, FactCond):
            return Atom(cond.predicate, tuple(binding.get(a, a) for a in cond.args)) in now
        if isinstance(cond, EqualCond):
            return binding.get(cond.left, cond.left) == binding.get(cond.right, cond.right)
        if isinstance(cond, NotCond):
            return not self.holds(cond.body, binding, now, after)
        if isinstance(cond, NextCond):
            assert after is not None
            return self.holds(cond.body, binding, after, None)
        if isinstance(cond, AndCond):
            return all(self.holds(x, binding, now, after) for x in cond.items)
        if isinstance(cond, OrCond):
            return any(self.holds(x, binding, now, after) for x in cond.items)
        if isinstance(cond, (ExistsCond, ForAllCond)):
            results = (self.holds(cond.body, b, now, after)
                       for b in self.bindings(cond.variables, binding))
            return any(results) if isinstance(cond, ExistsCond) else all(results)
        if isinstance(cond, ConstCond):
            return cond.value
        raise TypeError(cond)

    def bindings(self, variables: tuple[TypedName, ...], base: dict[str, str]):
        for values in itertools.product(*(self.task.objects_of(v.types) for v in variables)):
            binding = dict(base)
            binding.update(zip((v.name for v in variables), values))
            yield binding

    @staticmethod
    def match(pattern: ActionPattern, action: GroundAction,
              base: dict[str, str]) -> dict[str, str] | None:
        if pattern.name != action.name:
            return None
        return bind_terms(pattern.args, action.args, base)


def violations(constraints: ConstraintSet, task: GroundTask,
               plan: Sequence[GroundAction]) -> list[Violation]:
    """Every (constraint, step) the plan breaks; the plan itself must be applicable."""
    ev = _Evaluator(task)
    states = [task.initial_state()]
    for action in plan:
        states.append(task.apply(action, states[-1]))
    atoms = [ev.atoms(s) for s in states]
    found: list[Violation] = []
    for c in constraints.constraints:
        if isinstance(c, Forbid):
            for t, action in enumerate(plan):
                binding = ev.match(c.action, action, {})
                if binding is not None and (c.when is None or ev.holds(
                        c.when, binding, atoms[t], atoms[t + 1])):
                    found.append(Violation(c.id, t, f"{action} is forbidden here"))
        elif isinstance(c, (Never, Always)):
            transitions = uses_next(c.condition)
            for t in range(len(states) - (1 if transitions else 0)):
                after = atoms[t + 1] if transitions else None
                for binding in ev.bindings(c.variables, {}):
                    value = ev.holds(c.condition, binding, atoms[t], after)
                    if value == isinstance(c, Never):
                        found.append(Violation(c.id, t, f"{c.kind} broken for {binding}"))
                        break
        elif isinstance(c, (AtMost, AtLeast)):
            for t in range(len(states)):
                for outer in ev.bindings(c.variables, {}):
                    n = sum(ev.holds(c.condition, b, atoms[t], None)
                            for b in ev.bindings(c.counted, outer))
                    if (n > c.count) if isinstance(c, AtMost) else (n < c.count):
                        found.append(Violation(c.id, t, f"{n} bindings hold for {outer}"))
                        break
        elif isinstance(c, Before):
            for t, action in enumerate(plan):
                binding = ev.match(c.second, action, {})
                if binding is None:
                    continue
                shared = {v.name: binding[v.name] for v in c.variables if v.name in binding}
                if not any(ev.match(c.first, earlier, shared) is not None
                           for earlier in plan[:t]):
                    found.append(Violation(c.id, t, f"{action} before any {c.first}"))
    return found
