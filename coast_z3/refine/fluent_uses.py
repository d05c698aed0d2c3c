"""A fluent stream result relied on in several states is sampled once per state.

A fluent stream (a grasp or a motion that must avoid the objects where they are) reads the
facts of the state it is used in. The optimistic plan may rely on one such result at two
steps whose states differ: Cooking picks the same ingredient from the middle plate at step 13
and again at step 24, after another ingredient was put beside it at step 21, and both picks
used the one trajectory computed in step 13's state; the second one pushed the neighbour off
in physics although our own collision checker rejects it there. Evaluating the result only
where it is first used is unsound.

:func:`split_fluent_uses` gives each further state its own copy of the result, with fresh
optimistic outputs that only the steps in that state take as arguments, so that each is
sampled with its own state's facts (PDDLStream does the same when it binds fluent streams).
The copies go last in the stream plan: a later state holds objects (a placement, a
configuration) that results further down the plan bind.
A copy is made only where that is well defined: the result's outputs feed no other stream
(a copy would need copies of its consumers too) and no relying step's effects mention them
(a later step would then need the copy's outputs as well).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from ..pddl.model import Atom
from ..streams.optimistic import StreamResult
from ..streams.problem import LoadedProblem
from .replay import relying_steps

Step = tuple[str, tuple[str, ...]]


def split_fluent_uses(loaded: LoadedProblem, plan: Sequence[Step],
                      ordered: Sequence[StreamResult], states: Sequence[set[Atom]]
                      ) -> tuple[list[Step], list[StreamResult]]:
    """The plan and stream plan with one copy of a fluent result per further distinct state
    it is relied on in (see the module docstring); unchanged when there is none."""
    plan = list(plan)
    out: list[StreamResult] = []
    copies: list[StreamResult] = []  # last: the objects of their states are bound by then
    consumed = {x for r in ordered for x in r.inputs}
    for result in ordered:
        out.append(result)
        if not result.stream.fluents or result.step is not None:
            continue
        if consumed.intersection(result.outputs):
            continue
        steps = list(relying_steps(loaded, plan, result, states))
        if len(steps) < 2:
            continue
        fluents = set(result.stream.fluents)
        groups: dict[frozenset[Atom], list[int]] = {}
        for step in steps:
            seen = frozenset(a for a in states[step] if a.predicate in fluents)
            groups.setdefault(seen, []).append(step)
        if len(groups) < 2:
            continue
        outputs = set(result.outputs)
        if any(outputs.intersection(a.args) for step in steps
               for a in states[step + 1] - states[step]):
            continue  # an effect of a relying step carries an output on
        first, *others = groups.values()
        out[-1] = dataclasses.replace(result, step=first[0])
        for group in others:
            rename = {o: f"{o}@{group[0]}" for o in result.outputs}
            certified = tuple(Atom(a.predicate, tuple(rename.get(x, x) for x in a.args))
                              for a in result.certified)
            copies.append(dataclasses.replace(result, outputs=tuple(rename[o] for o in
                                                                 result.outputs),
                                           certified=certified, step=group[0]))
            for step in group:
                name, args = plan[step]
                plan[step] = (name, tuple(rename.get(x, x) for x in args))
    return plan, out + copies
