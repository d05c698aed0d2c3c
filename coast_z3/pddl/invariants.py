"""Mutex groups from invariant synthesis: sets of facts of which at most one is ever true.

Why: a SAT planner without them explores states that can never occur (a block on two blocks,
a hand holding two things); adding "at most one of these" clauses at every step prunes them
and is the single largest speed-up for SAT planning (blocksworld-16 ∃-step: 117 s to 4.4 s in
NOTES.md). The ∃-step encoding also uses them to skip interference clauses between actions
whose preconditions can never hold together.

The method follows the idea of Helmert's monotonicity invariants (2009), in our own form:

* A *candidate* is a set of *parts*. Each part is a fluent predicate with some argument
  positions bound to the candidate's *free parameters* and at most one *counted* position.
  For one value of the free parameters, the candidate names a group of ground facts, e.g.
  ``{(on ?x *), (ontable ?x), (holding ?x)}`` for every block ``?x``.
* Candidates are *verified on the ground task* rather than by lifted unification: group the
  task's facts by free-parameter values, check the initial state has at most one true fact per
  group, and check every ground action is *balanced*: whenever it makes a group member true
  that it does not require already, it also deletes a member that it requires, and it makes at
  most one member newly true. By induction no reachable state then has two true members. The
  ground task holds every relaxed-reachable action, so this is sound for all reachable states.
* An unbalanced action suggests how to grow the candidate: each fact it requires and deletes
  becomes a possible new part (the "refinement" step of Helmert's algorithm). Growing stops at
  a few parts and a bounded number of candidates, so synthesis is cheap even when it finds
  nothing.
"""

from __future__ import annotations

from collections import defaultdict, deque
from dataclasses import dataclass

from .task import AUX_PREFIX, GroundTask


@dataclass(frozen=True, slots=True, order=True)
class Part:
    """One predicate of a candidate: ``free[i]`` is the argument position of free parameter i;
    ``counted`` is the position that ranges over all objects (or -1 for none)."""

    predicate: str
    free: tuple[int, ...]
    counted: int


@dataclass(frozen=True, slots=True)
class Invariant:
    """A verified candidate: for each value of the free parameters, at most one fact is true."""

    parts: tuple[Part, ...]

    def __str__(self) -> str:
        def show(part: Part) -> str:
            arity = len(part.free) + (part.counted >= 0)
            args = ["*"] * arity
            for i, position in enumerate(part.free):
                args[position] = f"?p{i}"
            return "(" + " ".join([part.predicate, *args]) + ")"

        return "{" + ", ".join(show(p) for p in self.parts) + "}"


@dataclass(frozen=True, slots=True)
class MutexGroups:
    invariants: tuple[Invariant, ...]
    groups: tuple[tuple[int, ...], ...]  # fact ids, each group of size >= 2, no duplicates
    candidates_checked: int


def _key(part: Part, args: tuple[str, ...]) -> tuple[str, ...]:
    return tuple(args[i] for i in part.free)


class _Checker:
    """Verifies candidates against one ground task; keeps its per-predicate indexes."""

    def __init__(self, task: GroundTask) -> None:
        self.task = task
        self.by_predicate: dict[str, list[int]] = defaultdict(list)
        for f, atom in enumerate(task.facts):
            if f not in task.derived:
                self.by_predicate[atom.predicate].append(f)
        self.static_by_predicate: dict[str, list[tuple[str, ...]]] = defaultdict(list)
        for atom in task.static_atoms:
            self.static_by_predicate[atom.predicate].append(atom.args)
        self.arity = {task.facts[fs[0]].predicate: len(task.facts[fs[0]].args)
                      for fs in self.by_predicate.values()}

    def members(self, parts: tuple[Part, ...]) -> dict[int, list[tuple[tuple[str, ...], Part]]]:
        """Fact id -> the (group key, part) pairs it belongs to."""
        result: dict[int, list[tuple[tuple[str, ...], Part]]] = defaultdict(list)
        facts = self.task.facts
        for part in parts:
            for f in self.by_predicate.get(part.predicate, ()):
                result[f].append((_key(part, facts[f].args), part))
        return result

    def check(self, parts: tuple[Part, ...]) -> tuple[bool, list[tuple[Part, ...]]]:
        """(verified, refinements to try when not verified)."""
        task = self.task
        members = self.members(parts)
        # initial state, static atoms count as always true
        count: dict[tuple[str, ...], int] = defaultdict(int)
        for f in task.init:
            for key, _ in members.get(f, ()):
                count[key] += 1
        for part in parts:
            for args in self.static_by_predicate.get(part.predicate, ()):
                count[_key(part, args)] += 1
        if any(n > 1 for n in count.values()):
            return False, []
        for action in task.actions:
            required = set(action.pre_pos)
            added: dict[tuple[str, ...], list[int]] = defaultdict(list)
            no_condition: tuple[int, ...] = ()
            effects = [(action.add, action.delete, no_condition)]
            effects += [(e.add, e.delete, e.cond_pos) for e in action.conditional]
            unconditional_deletes = set(action.delete) - set(action.add)
            for adds, _, _ in effects:
                for f in adds:
                    if f in required:
                        continue  # already true: nothing becomes newly true
                    for key, _ in members.get(f, ()):
                        if f not in added[key]:
                            added[key].append(f)
            for key, facts in added.items():
                if len(facts) > 1:
                    return False, []
                (f,) = facts
                conditions = set(required)
                deletes = set(unconditional_deletes)
                for adds, dels, cond in effects[1:]:
                    if f in adds:
                        conditions.update(cond)
                        deletes.update(d for d in dels if d not in action.add)
                balanced = any(k == key for d in conditions & deletes
                               for k, _ in members.get(d, ()))
                if not balanced:
                    return False, self._refinements(parts, key, conditions & deletes)
        return True, []

    def _refinements(self, parts: tuple[Part, ...], key: tuple[str, ...],
                     candidates: set[int]) -> list[tuple[Part, ...]]:
        used = {p.predicate for p in parts}
        result: list[tuple[Part, ...]] = []
        for d in sorted(candidates):
            atom = self.task.facts[d]
            if atom.predicate in used or d in self.task.derived:
                continue
            if len(atom.args) - len(key) not in (0, 1):
                continue
            for free in _mappings(atom.args, key):
                rest = [i for i in range(len(atom.args)) if i not in free]
                part = Part(atom.predicate, free, rest[0] if rest else -1)
                result.append(tuple(sorted(parts + (part,))))
        return result


def _mappings(args: tuple[str, ...], key: tuple[str, ...]) -> list[tuple[int, ...]]:
    """Every way of placing the key's values at distinct positions of ``args``."""
    results: list[tuple[int, ...]] = []

    def extend(prefix: tuple[int, ...]) -> None:
        if len(prefix) == len(key):
            results.append(prefix)
            return
        value = key[len(prefix)]
        for i, arg in enumerate(args):
            if arg == value and i not in prefix:
                extend(prefix + (i,))

    extend(())
    return results


def _initial_candidates(checker: _Checker) -> list[tuple[Part, ...]]:
    result: list[tuple[Part, ...]] = []
    for predicate in sorted(checker.by_predicate):
        if predicate.startswith(AUX_PREFIX):
            continue
        arity = checker.arity[predicate]
        for counted in [-1, *range(arity)]:
            free = tuple(i for i in range(arity) if i != counted)
            result.append((Part(predicate, free, counted),))
    return result


def synthesise(task: GroundTask, max_parts: int = 4, max_candidates: int = 2000) -> MutexGroups:
    """Verified invariants of ``task`` and the ground mutex groups they give."""
    checker = _Checker(task)
    queue = deque(_initial_candidates(checker))
    seen = set(queue)
    invariants: list[Invariant] = []
    checked = 0
    while queue and checked < max_candidates:
        parts = queue.popleft()
        checked += 1
        ok, refinements = checker.check(parts)
        if ok:
            invariants.append(Invariant(parts))
            continue
        for refined in refinements:
            if len(refined) <= max_parts and refined not in seen:
                seen.add(refined)
                queue.append(refined)
    groups: list[tuple[int, ...]] = []
    known: set[frozenset[int]] = set()
    for invariant in invariants:
        by_key: dict[tuple[str, ...], list[int]] = defaultdict(list)
        for f, entries in checker.members(invariant.parts).items():
            for key, _ in entries:
                if f not in by_key[key]:
                    by_key[key].append(f)
        for key in sorted(by_key):
            group = frozenset(by_key[key])
            if len(group) < 2 or group in known:
                continue
            known.add(group)
            groups.append(tuple(sorted(group)))
    # a group contained in a larger one adds nothing
    groups = [g for g in groups
              if not any(len(h) > len(g) and set(g) <= set(h) for h in groups)]
    return MutexGroups(tuple(invariants), tuple(groups), checked)


def mutex_groups(task: GroundTask) -> tuple[tuple[int, ...], ...]:
    """The ground mutex groups of ``task`` (fact ids), for at-most-one clauses."""
    return synthesise(task).groups
