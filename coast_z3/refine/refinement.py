"""One task plan refined: its stream plan sampled; the plan over real values, or the
refinement failure a method learns from.

:func:`refine_plan` is the one place a task plan is refined: the refinement loops, the
skeletons of PDDLStream's ``PlanConstraints`` and the VLM-only baseline all call it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ..pddl.model import Atom
from ..streams.language import Action
from ..streams.optimistic import StreamResult, is_rule, stream_plan
from ..streams.problem import LoadedProblem
from .cost import plan_cost
from .fluent_uses import split_fluent_uses
from .replay import check_refined, plan_states, relying_step
from .sampling import Samplers, bind, bind_queue


@dataclass(frozen=True, slots=True)
class RefinementFailure:
    """Why a plan did not refine: the stream instance that produced nothing, where it was
    needed, and the symbolic state there (what the learned block is built from)."""

    stream: str
    inputs: tuple[Any, ...]
    step: int
    action: tuple[str, tuple[str, ...]]
    state: frozenset[Atom]
    reason: str
    plan: tuple[tuple[str, tuple[str, ...]], ...] = ()  # the symbolic plan that failed
    # the partial bindings when it failed: optimistic object -> the real value bound to it
    bindings: tuple[tuple[str, Any], ...] = ()
    # the part of ``state`` the failed instance depends on (see :func:`relevant_state`):
    # what the learned state-action block is conditioned on
    relevant: frozenset[Atom] = frozenset()
    # the failed instance's inputs as objects of the task (optimistic ones by their names):
    # what COAST's ``relevant`` prefix blocks count the plan's steps by
    objects: tuple[str, ...] = ()



@dataclass(frozen=True, slots=True)
class PlanRefinement:
    """One task plan's refinement: the plan over real values (``failure`` None), or the
    failure; also the symbolic plan, its stream plan and the result that failed."""

    symbolic: list[tuple[str, tuple[str, ...]]]
    ordered: list[StreamResult]
    plan: list[Action] | None = None
    preimage: list[tuple] = field(default_factory=list)
    failure: RefinementFailure | None = None
    failed: StreamResult | None = None
    cost: float | None = None
    retryable: bool = False  # more samples could still change the outcome
    goal_only: bool = False  # only the goal, no step's precondition, relies on ``failed``
    #: a per-state copy's object -> the plan's own (refine.fluent_uses); others: themselves
    origin: Mapping[str, str] = field(default_factory=dict)



def refine_plan(loaded: LoadedProblem, task, facts, actions, samplers: Samplers,
                attempts: int, *, budget_s: float | None = None,
                choice: dict[tuple, int] | None = None,
                binding_queue: bool = False) -> PlanRefinement:
    """Refine the ground optimistic plan ``actions``: its stream plan, sampled in order;
    on success the plan over real values (re-validated on real facts), otherwise the
    refinement failure (the stream, the step that first relies on it, the state there).
    ``budget_s`` and ``choice``: see :func:`bind`; ``binding_queue`` samples with COAST's
    binding queue instead (:func:`bind_queue`)."""
    plan = [(a.name, a.args) for a in actions]
    states = plan_states(task, actions)
    ordered = stream_plan(loaded.domain, plan, facts, states, priority=samplers.expected_cost,
                          goal=loaded.goal)
    # a fluent result relied on in several states: one copy per state (its own outputs)
    fluent_split = split_fluent_uses(loaded, plan, ordered, states)
    split, ordered, states = fluent_split.plan, fluent_split.ordered, fluent_split.states
    if binding_queue:  # COAST: best-first over partial bindings, within the budget
        bindings, failed = bind_queue(loaded, split, states, ordered, samplers,
                                       budget_s or 0.0, {} if choice is None else choice)
    else:
        bindings, failed = bind(loaded, split, states, ordered, samplers, attempts, budget_s,
                                 choice)
    if failed is None:
        check_refined(loaded, split, ordered, bindings)

        def real(terms):
            return tuple(loaded.session.value(bindings.get(a, a)) for a in terms)

        preimage = [(atom.predicate, *real(atom.args))
                    for result in ordered for atom in result.certified]
        refined = [Action(name, real(args)) for name, args in split]
        return PlanRefinement(plan, ordered, refined, preimage,
                              cost=plan_cost(loaded, refined))
    relying = (failed.step if failed.step is not None
               else relying_step(loaded, split, failed, states))
    step = max(0, len(plan) - 1) if relying is None else relying
    state = task.initial_state()
    for action in actions[:step]:
        state = task.apply(action, state)
    known = {pr.name for pr in loaded.domain.predicates}  # not a rewrite's auxiliaries
    symbolic = frozenset(task.facts[f] for f in state
                         if f not in task.derived and task.facts[f].predicate in known)
    # learned over the plan's own objects: a copy's stand for the ones it was made from
    objects = tuple(fluent_split.original(x) for x in failed.inputs)
    failure = RefinementFailure(
        failed.stream.name, tuple(loaded.session.value(bindings.get(x, x))
                                  for x in failed.inputs),
        step, plan[step] if plan else ("", ()), symbolic,
        f"{failed.stream.name} produced no output for {failed.inputs}", tuple(plan),
        tuple(sorted((name, loaded.session.value(obj)) for name, obj in bindings.items())),
        relevant_state(dataclasses.replace(failed, inputs=objects), symbolic), objects)
    # the failed instance and those that made its inputs: can any of them still sample?
    producers = {o: r for r in ordered for o in r.outputs}
    involved = [failed] + [producers[x] for x in failed.inputs if x in producers]
    retryable = any(samplers.can_give_more(r, tuple(bindings.get(x, x) for x in r.inputs))
                    for r in involved)
    return PlanRefinement(plan, ordered, failure=failure, failed=failed, retryable=retryable,
                          goal_only=relying is None, origin=dict(fluent_split.origin))



def relevant_state(failed: StreamResult, state: frozenset[Atom]) -> frozenset[Atom]:
    """The facts of ``state`` that the failed stream instance depends on: those that mention
    one of its inputs (the blocker's pose in a collision test, the configuration a motion
    starts from) and, for a fluent stream, every fact over its fluent predicates (what it was
    given). A block conditioned on these holds wherever the same instance would be asked
    again; conditioned on the whole state it held only in that exact state, so a plan that
    first moved an unrelated block met the same failure again: on the toy line with 7 blocks
    one ordering of the objects took 100 failures (every subset of the clutter moved before
    the blocker) where this takes a handful."""
    inputs = set(failed.inputs)
    fluents = set(failed.stream.fluents)
    return frozenset(a for a in state if a.predicate in fluents or inputs.intersection(a.args))



def known_false_facts(loaded: LoadedProblem, failed: StreamResult | None, samplers: Samplers
                 ) -> frozenset[Atom]:
    """The facts of a failed test on real inputs whose evaluation is final (its sampler is
    enumerated): they are false, whatever the plan."""
    if failed is None or failed.stream.outputs or failed.stream.fluents or is_rule(
            failed.stream.name):
        return frozenset()
    if any(loaded.session.is_optimistic(x) for x in failed.inputs):
        return frozenset()
    if samplers.key(failed.stream.name, failed.inputs, None) not in samplers.enumerated:
        return frozenset()
    return frozenset(failed.certified)
