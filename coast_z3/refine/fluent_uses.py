"""A fluent stream result relied on in several states is sampled once per state.

A fluent stream (a grasp, a placement or a motion that must avoid the objects where they
are) reads the facts of the state it is used in. The optimistic plan may rely on one such
result at two steps whose states differ, and evaluating it only where it is first used is
unsound:

- Cooking picks the same ingredient from the middle plate at step 13 and again at step 24,
  after another ingredient was put beside it at step 21; both picks used the one trajectory
  computed in step 13's state, and the second one pushed the neighbour off in physics
  although our own collision checker rejects it there.
- Cooking 23 places an ingredient on the middle plate at one optimistic pose twice: the pose
  was sampled for the empty plate, and at the second place neighbours stand beside it, so
  every place motion to it was refused (no room for the fingers) and the plan failed three
  times over a pose that a fresh sample in that state would have avoided.

:func:`split_fluent_uses` gives each further state its own copy of the result, with fresh
optimistic outputs, so that each is sampled with its own state's facts (PDDLStream does the
same when it binds fluent streams). Where the copy's outputs go depends on what carries them:

- *A leaf result* (a motion: no stream takes its outputs, no effect mentions them): only the
  steps in that state take the copy's outputs.
- *A carried result* (a placement: the place step's effect puts the object at the pose, the
  next pick takes it from there; motion streams take the pose as input): the copy's outputs
  replace the original's from the relying step on, in the steps and in the states, until a
  step of another state relies on the result again. Each stream that takes the outputs
  (plan-place, plan-pick) gets a copy too for the steps that see the renamed outputs, with
  fresh outputs of its own; those copies are then leaves, split per state like any other.

The renamed plan is as valid as the original: each renamed step holds on the copies'
certified facts, and the renamed objects flow through the states exactly as the originals
did. Copies go last in the stream plan: a later state holds objects (a placement, a
configuration) that results further down the plan bind. A carried result whose consumers'
outputs are carried in turn (a chain of copies) is left as it is.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from ..pddl.model import Atom
from ..streams.optimistic import StreamResult, relied_atoms
from ..streams.problem import LoadedProblem
from .sampling import depends_on

Step = tuple[str, tuple[str, ...]]


@dataclass(frozen=True, slots=True)
class FluentSplit:
    """The plan, stream plan and states with the per-state copies; ``origin`` maps each
    copy's object to the optimistic object of the plan it stands for (a refinement failure
    is learned over the plan's own objects)."""

    plan: list[Step]
    ordered: list[StreamResult]
    states: list[set[Atom]]
    origin: Mapping[str, str]

    def original(self, name: str) -> str:
        """The plan's own object that ``name`` (perhaps a copy's) stands for."""
        return self.origin.get(name, name)


def _renamed(atom: Atom, rename: Mapping[str, str]) -> Atom:
    return Atom(atom.predicate, tuple(rename.get(x, x) for x in atom.args))


def _copy(result: StreamResult, rename: Mapping[str, str], suffix: str,
          step: int | None) -> tuple[StreamResult, dict[str, str]]:
    """``result`` over renamed inputs with fresh outputs (``output@suffix``); the full
    renaming it implies (inputs and outputs)."""
    full = dict(rename)
    full.update({o: f"{o}@{suffix}" for o in result.outputs})
    copy = dataclasses.replace(
        result, inputs=tuple(full.get(x, x) for x in result.inputs),
        outputs=tuple(full[o] for o in result.outputs),
        certified=tuple(_renamed(a, full) for a in result.certified),
        domain=tuple(_renamed(a, full) for a in result.domain), step=step)
    return copy, full


class _Splitter:
    """One pass over the stream plan (see the module docstring)."""

    def __init__(self, loaded: LoadedProblem, plan: Sequence[Step],
                 ordered: Sequence[StreamResult], states: Sequence[set[Atom]]) -> None:
        self.loaded = loaded
        self.plan = list(plan)
        self.states = [set(s) for s in states]
        self.ordered = list(ordered)
        self.copies: list[StreamResult] = []  # last: their states' objects are bound by then
        self.origin: dict[str, str] = {}
        self.orphans: set[StreamResult] = set()  # consumers no step relies on any more
        # what each step's precondition relies on: asked for every result, and costly where
        # derived predicates are walked in the state (PDDLStream's kitchen: 11 ms a step)
        self.relied = [self.relied_at(step) for step in range(len(self.plan))]

    def relied_at(self, step: int) -> set[Atom]:
        name, args = self.plan[step]
        return set(relied_atoms(self.loaded.domain, name, args, self.states[step]))

    def relying(self, result: StreamResult) -> list[int]:
        """The steps whose precondition relies on a fact ``result`` certifies."""
        certified = set(result.certified)
        return [step for step, relied in enumerate(self.relied)
                if not certified.isdisjoint(relied)]

    def rename_step(self, step: int, rename: Mapping[str, str]) -> None:
        name, args = self.plan[step]
        self.plan[step] = (name, tuple(rename.get(x, x) for x in args))
        self.relied[step] = self.relied_at(step)

    def groups(self, result: StreamResult) -> list[list[int]]:
        """The steps relying on ``result``, grouped by the facts over its fluent predicates
        there (the first group is the first step's)."""
        fluents = set(result.stream.fluents)
        groups: dict[frozenset[Atom], list[int]] = {}
        for step in self.relying(result):
            seen = frozenset(a for a in self.states[step] if a.predicate in fluents)
            groups.setdefault(seen, []).append(step)
        return list(groups.values())

    def carried(self, outputs: set[str]) -> bool:
        """Does a stream take one of ``outputs``, or a state mention one?"""
        if any(outputs.intersection(r.inputs) for r in self.ordered + self.copies):
            return True
        certified = {a for r in self.ordered + self.copies for a in r.certified}
        return any(outputs.intersection(a.args) for s in self.states for a in s
                   if a not in certified)

    def split_leaf(self, result: StreamResult, groups: list[list[int]]) -> StreamResult:
        """Copies of a leaf result for the groups after the first; the result itself, bound
        to the first group's state."""
        first, *others = groups
        for group in others:
            copy, rename = _copy(result, {}, str(group[0]), group[0])
            self.copies.append(copy)
            self.remember(rename)
            for step in group:
                self.rename_step(step, rename)
        return dataclasses.replace(result, step=first[0])

    def split_carried(self, index: int, groups: list[list[int]]) -> bool:
        """Copies of a carried result and of the streams that take its outputs; False (and
        nothing changed) where a consumer's outputs are carried in turn."""
        result = self.ordered[index]
        outputs = set(result.outputs)
        consumers = [r for r in self.ordered + self.copies if outputs.intersection(r.inputs)]
        for consumer in consumers:
            if self.carried(set(consumer.outputs)):
                return False
        group_of = {step: g for g, steps in enumerate(groups) for step in steps}
        # the version of the outputs each step sees: the group of the last relying step
        version: list[int | None] = []
        current: int | None = None
        for step in range(len(self.plan)):
            current = group_of.get(step, current)
            version.append(current)
        relies = list(self.relied)
        certified = {a for r in self.ordered + self.copies for a in r.certified}
        renames: dict[int, dict[str, str]] = {}
        for k, steps in enumerate(groups[1:], start=1):
            copy, renames[k] = _copy(result, {}, str(steps[0]), steps[0])
            self.copies.append(copy)
        self.ordered[index] = dataclasses.replace(result, step=groups[0][0])
        consumer_copies: dict[tuple[int, int], dict[str, str]] = {}
        added: set[Atom] = {a for c in self.copies for a in c.certified}
        kept: set[int] = set()  # the consumers a step of the first version still relies on
        for step, g in enumerate(version):
            if not g:
                kept.update(c for c, consumer in enumerate(consumers)
                            if relies[step].intersection(consumer.certified))
                continue
            rename = dict(renames[g])
            for c, consumer in enumerate(consumers):
                if not relies[step].intersection(consumer.certified):
                    continue
                if (c, g) not in consumer_copies:
                    copy, full = _copy(consumer, renames[g], str(groups[g][0]), None)
                    self.copies.append(copy)
                    added.update(copy.certified)
                    consumer_copies[c, g] = full
                rename.update(consumer_copies[c, g])
            self.rename_step(step, rename)
            self.remember(rename)
            # the state after a step of version g carries the renamed outputs on
            after = self.states[step + 1]
            self.states[step + 1] = {a if a in certified else _renamed(a, renames[g])
                                     for a in after}
        for state in self.states:  # the copies' certified facts hold everywhere
            state.update(added)
        if self.loaded.domain.axioms:  # what derived preconditions rely on reads the state
            self.relied = [self.relied_at(step) for step in range(len(self.plan))]
        # a consumer that only renamed steps relied on is no longer needed: sampled anyway,
        # it would be asked in the plan's last state and fail there for nothing
        self.orphans.update(consumers[c] for c, _ in consumer_copies if c not in kept)
        return True

    def remember(self, rename: Mapping[str, str]) -> None:
        for copy, original in ((v, k) for k, v in rename.items() if k != v):
            self.origin[copy] = self.origin.get(original, original)

    def run(self) -> FluentSplit:
        for index, result in enumerate(self.ordered):
            if not result.stream.fluents or result.step is not None:
                continue
            groups = self.groups(result)
            if len(groups) < 2:
                continue
            if not self.carried(set(result.outputs)):
                self.ordered[index] = self.split_leaf(result, groups)
            else:
                self.split_carried(index, groups)
        # the consumers' copies (no state yet) are leaves, relied on in states of their own
        for index, copy in enumerate(self.copies):  # grows meanwhile: its new ones have one
            if copy.step is None and copy.stream.fluents:
                groups = self.groups(copy)
                if len(groups) >= 2:
                    self.copies[index] = self.split_leaf(copy, groups)
        ordered = [r for r in self.ordered + self.copies if r not in self.orphans]
        # each result knows the first step relying on it: where a fluent one is sampled and
        # where a failure is charged, asked again and again during binding; one relied on
        # by the goal only keeps None
        for index, result in enumerate(ordered):
            if result.step is None:
                steps = self.relying(result)
                if steps:
                    ordered[index] = dataclasses.replace(result, step=steps[0])
        if self.copies:
            ordered = self.binding_order(ordered)
        return FluentSplit(self.plan, ordered, self.states, self.origin)

    def binding_order(self, results: list[StreamResult]) -> list[StreamResult]:
        """``results`` in an order that binds every object a result reads (its inputs and,
        for a fluent one, the objects of its state's fluent facts) before it, keeping the
        given order where that allows: a renamed state reads copies made last."""
        made = {o for r in results for o in r.outputs}
        needs = [set(depends_on(self.loaded, self.plan, self.states, r)).intersection(
            made).difference(r.outputs) for r in results]
        order: list[StreamResult] = []
        bound: set[str] = set()
        waiting = list(range(len(results)))
        while waiting:
            ready = next((i for i in waiting if needs[i] <= bound), waiting[0])  # a cycle:
            waiting.remove(ready)                                    # as given (cannot be)
            order.append(results[ready])
            bound.update(results[ready].outputs)
        return order


def split_fluent_uses(loaded: LoadedProblem, plan: Sequence[Step],
                      ordered: Sequence[StreamResult], states: Sequence[set[Atom]]
                      ) -> FluentSplit:
    """The plan, stream plan and states with one copy of a fluent result per further
    distinct state it is relied on in (see the module docstring); unchanged when there is
    none."""
    return _Splitter(loaded, plan, ordered, states).run()
