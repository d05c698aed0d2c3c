"""Ground a constraint set against a ground task: formulas over fact ids and action indices.

The result is still solver-independent; the SAT planner turns it into guarded clauses step by
step, and tests evaluate it against plans. A *formula* is a :mod:`coast_z3.pddl.formula`
formula whose atoms are :class:`~coast_z3.pddl.formula.StepFact` (a fact id, and offset 1 for
the successor state). Static atoms become constants here, and atoms the task can never reach are
``False``, so a constraint over static geometry (``in-front``) costs nothing per step.
"""

from __future__ import annotations

import itertools
from collections import defaultdict
from collections.abc import Iterator
from dataclasses import dataclass

from ..errors import ConstraintError
from ..pddl.formula import Formula as _Formula
from ..pddl.formula import Lit, StepFact, conjoin, disjoin, literals, negate
from ..pddl.formula import evaluate as _evaluate
from ..pddl.model import Atom, TypedName, bind_terms
from ..pddl.task import GroundTask
from .model import (
    ActionPattern,
    Always,
    AndCond,
    AtLeast,
    AtMost,
    Before,
    Cond,
    ConstCond,
    Constraint,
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
    free_variables,
)

Formula = _Formula[StepFact]  # over facts of the current (offset 0) or next (1) state


def facts_of(x: Formula, offset: int | None = None) -> set[int]:
    """Fact ids a formula reads (at ``offset`` only, when given)."""
    return {lit.atom.fact for lit in literals(x) if offset is None or lit.atom.offset == offset}


def evaluate(x: Formula, state: frozenset[int], successor: frozenset[int] | None = None) -> bool:
    def value(atom: StepFact) -> bool:
        if atom.offset == 1:
            if successor is None:
                raise ValueError("formula reads the successor state, none given")
            return atom.fact in successor
        return atom.fact in state

    return _evaluate(x, value)


@dataclass(frozen=True, slots=True)
class GroundForbid:
    id: str
    instances: tuple[tuple[int, Formula], ...]  # (action index, when formula)


@dataclass(frozen=True, slots=True)
class GroundInvariant:
    """Each formula holds in every state (in every transition when it reads offset 1)."""

    id: str
    formulas: tuple[Formula, ...]


@dataclass(frozen=True, slots=True)
class GroundCount:
    """Per entry: at most (or at least) ``bound`` of the formulas hold in every state."""

    id: str
    entries: tuple[tuple[int, tuple[Formula, ...]], ...]
    at_most: bool


@dataclass(frozen=True, slots=True)
class GroundBefore:
    """Per entry: a ``second`` action only at a step after some ``first`` action."""

    id: str
    entries: tuple[tuple[tuple[int, ...], tuple[int, ...]], ...]


GroundConstraint = GroundForbid | GroundInvariant | GroundCount | GroundBefore


class ConstraintGrounder:
    """Grounds constraints against one task. Keep one per task: its indexes and its cache of
    ground ``forbid`` conditions (shared by constraints with the same condition, such as the
    corridor rule for pick and for place) then serve every constraint added later."""

    def __init__(self, task: GroundTask, source: str | None = None) -> None:
        self.task = task
        self.source = source
        self.by_name: dict[str, list[int]] = defaultdict(list)
        for i, action in enumerate(task.actions):
            self.by_name[action.name].append(i)
        self.objects = {o.name for o in task.objects}
        self.fluent_predicates = {atom.predicate for atom in task.facts}
        self._when_cache: dict[tuple[Cond | None, tuple[str, ...]], Formula] = {}

    def fail(self, constraint: Constraint, message: str) -> ConstraintError:
        return ConstraintError(f"constraint {constraint.id}: {message}", filename=self.source,
                               line=constraint.line)

    def check_terms(self, constraint: Constraint, terms) -> None:
        for term in terms:
            if term is not None and not term.startswith("?") and term not in self.objects:
                raise self.fail(constraint, f"unknown object {term!r} in this problem")

    def bindings(self, variables: tuple[TypedName, ...],
                 base: dict[str, str]) -> Iterator[dict[str, str]]:
        domains = [self.task.objects_of(v.types) for v in variables]
        for values in itertools.product(*domains):
            binding = dict(base)
            binding.update(zip((v.name for v in variables), values))
            yield binding

    def condition(self, cond: Cond | None, binding: dict[str, str], offset: int = 0) -> Formula:
        if cond is None:
            return True
        if isinstance(cond, FactCond):
            atom = Atom(cond.predicate, tuple(binding.get(a, a) for a in cond.args))
            fact = self.task.fact_id(atom)
            if fact is not None:
                return Lit(StepFact(fact, offset))
            return atom in self.task.static_atoms
        if isinstance(cond, EqualCond):
            return binding.get(cond.left, cond.left) == binding.get(cond.right, cond.right)
        if isinstance(cond, NotCond):
            return negate(self.condition(cond.body, binding, offset))
        if isinstance(cond, NextCond):
            return self.condition(cond.body, binding, 1)
        if isinstance(cond, (AndCond, OrCond)):
            conjunction = isinstance(cond, AndCond)
            items: list[Formula] = []
            for x in cond.items:  # stop at the first deciding constant (static atoms)
                value = self.condition(x, binding, offset)
                if value is (not conjunction):
                    return value
                items.append(value)
            return conjoin(items) if conjunction else disjoin(items)
        if isinstance(cond, ExistsCond):
            if isinstance(cond.body, AndCond):
                return self._exists_conjunction(cond, binding, offset)
            return disjoin([self.condition(cond.body, b, offset)
                         for b in self.bindings(cond.variables, binding)])
        if isinstance(cond, ForAllCond):
            return conjoin([self.condition(cond.body, b, offset)
                          for b in self.bindings(cond.variables, binding)])
        if isinstance(cond, ConstCond):
            return cond.value
        raise TypeError(f"not a condition: {cond!r}")

    def _exists_conjunction(self, cond: ExistsCond, binding: dict[str, str],
                            offset: int) -> Formula:
        """``exists vars (c1 and c2 ...)`` expanded one variable at a time, testing each
        conjunct as soon as its variables are bound: a false static conjunct such as
        ``(in-front ?f ?t)`` prunes every binding below it (12 tiles, not 12 x blocks)."""
        items = cond.body.items  # type: ignore[attr-defined]
        needs = [free_variables(x) for x in items]
        names = {v.name for v in cond.variables}
        static_first = sorted(cond.variables, key=lambda v: -sum(
            1 for x, n in zip(items, needs) if v.name in n and self._is_static(x)))
        order = list(static_first)
        outer = set(binding)
        pending_at: list[list[int]] = [[] for _ in range(len(order) + 1)]
        for i, need in enumerate(needs):
            inner = need & names
            level = max((j + 1 for j, v in enumerate(order) if v.name in inner), default=0)
            if not (need - names) <= outer:
                level = len(order)  # mentions a variable bound further out: evaluate last
            pending_at[level].append(i)
        alternatives: list[Formula] = []

        def expand(level: int, current: dict[str, str], parts: list[Formula]) -> bool:
            for i in pending_at[level]:
                value = self.condition(items[i], current, offset)
                if value is False:
                    return False
                if value is not True:
                    parts = parts + [value]
            if level == len(order):
                alternatives.append(conjoin(parts))
                return alternatives[-1] is True
            variable = order[level]
            for obj in self.task.objects_of(variable.types):
                current[variable.name] = obj
                if expand(level + 1, current, parts):
                    return True  # the disjunction is already true
            current.pop(variable.name, None)
            return False

        if expand(0, dict(binding), []):
            return True
        return disjoin(alternatives)

    def _is_static(self, cond: Cond) -> bool:
        return isinstance(cond, FactCond) and cond.predicate not in self.fluent_predicates

    def matches(self, pattern: ActionPattern,
                base: dict[str, str]) -> Iterator[tuple[int, dict[str, str]]]:
        for index in self.by_name.get(pattern.name, ()):
            binding = bind_terms(pattern.args, self.task.actions[index].args, base)
            if binding is not None:
                yield index, binding

    def ground(self, constraint: Constraint) -> GroundConstraint:
        if isinstance(constraint, Forbid):
            self.check_terms(constraint, constraint.action.args)
            instances: list[tuple[int, Formula]] = []
            # the condition depends only on the variables it mentions: ground it once per
            # binding of those (once per tile, not once per block and tile)
            used = sorted(free_variables(constraint.when))
            cache = self._when_cache
            for index, binding in self.matches(constraint.action, {}):
                key = (constraint.when, tuple(f"{v}={binding[v]}" for v in used))
                when = cache.get(key)
                if when is None:
                    when = cache[key] = self.condition(constraint.when, binding)
                if when is not False:
                    instances.append((index, when))
            return GroundForbid(constraint.id, tuple(instances))
        if isinstance(constraint, (Never, Always)):
            formulas = []
            for binding in self.bindings(constraint.variables, {}):
                value = self.condition(constraint.condition, binding)
                formulas.append(negate(value) if isinstance(constraint, Never) else value)
            return GroundInvariant(constraint.id, tuple(x for x in formulas if x is not True))
        if isinstance(constraint, (AtMost, AtLeast)):
            entries: list[tuple[int, tuple[Formula, ...]]] = []
            for outer in self.bindings(constraint.variables, {}):
                items = [self.condition(constraint.condition, b)
                         for b in self.bindings(constraint.counted, outer)]
                entries.append((constraint.count, tuple(x for x in items if x is not False)))
            return GroundCount(constraint.id, tuple(entries), isinstance(constraint, AtMost))
        if isinstance(constraint, Before):
            self.check_terms(constraint, constraint.first.args + constraint.second.args)
            pairs: list[tuple[tuple[int, ...], tuple[int, ...]]] = []
            for binding in self.bindings(constraint.variables, {}):
                firsts = tuple(i for i, _ in self.matches(constraint.first, binding))
                seconds = tuple(i for i, _ in self.matches(constraint.second, binding))
                if seconds:
                    pairs.append((firsts, seconds))
            return GroundBefore(constraint.id, tuple(pairs))
        raise TypeError(f"not a constraint: {constraint!r}")


def ground_constraints(constraints: ConstraintSet, task: GroundTask) -> list[GroundConstraint]:
    """Ground every declarative constraint of the set (callbacks are left to the planner)."""
    grounder = ConstraintGrounder(task, constraints.source)
    return [grounder.ground(c) for c in constraints.constraints]


__all__ = ["Formula", "GroundBefore", "GroundConstraint", "GroundCount", "GroundForbid",
           "GroundInvariant", "ConstraintGrounder", "StepFact", "evaluate", "facts_of",
           "ground_constraints"]
