"""COAST: prefix-specific blocks as a rewrite of the PDDL model, and COAST's refinement loop.

**The rewrite.** A refinement failure at step ``k`` of plan ``a_0 .. a_n`` blocks the failed
continuation of the failed prefix, and nothing else. Three encodings of that block:

- ``timesteps`` (default; COAST's own mechanism, Vu et al., ``coast/constraint.py``): timestep
  objects ``coast-t0 ..`` and a clock ``(coast-at t)``; every action takes the timesteps it
  goes from and to, and logs itself with them, ``(coast-log-<action> args t_i t_i+1)``. The
  block is a conditional effect of ``a_{k-1}`` (its arguments and timestep matched by
  equality, the earlier logs as its condition) that adds ``(coast-fail-<a_k> args_k t_k
  t_k+1)``, and ``a_k`` has the precondition ``(not (coast-fail-<a_k> ..))``; a failure at
  step 0 puts the fail fact into the initial state. The timesteps bound the plan length, so
  the loop grows them when a set has no plan that short (:mod:`coast_z3.refine.coast_queue`).
- ``flags`` (ours): block ``j`` gets 0-ary *prefix* flags ``coast-log-j-0 ..
  coast-log-j-k``: ``coast-log-j-i`` holds while the plan so far is exactly ``a_0 ..
  a_{i-1}`` (the first is in the initial state; action ``a_i``, its arguments matched by
  equality, moves the flag from ``i`` to ``i + 1``; every action clears the flags it does not
  advance); the last step of the prefix sets ``(coast-fail-j args_k)`` instead, and ``a_k``
  gets the precondition ``(not (coast-fail-j params))``. Same blocks, no timestep arguments
  (the task is no bigger than the original) and no bound on the plan length; measured
  against COAST's in docs/benchmarks.md.
- ``relevant`` (ours; ``coast``'s default): the flags, but a block's prefix counts only the
  steps that can touch its failure (their effects mention one of the failed instance's inputs
  or a fluent stream's predicates: :class:`Relevance`); the other steps neither advance nor
  clear it, so a ``move`` slipped in between does not evade the block (docs/architecture.md).

Arguments that are optimistic objects (stream outputs, ``#p1``) are not matched: as in COAST,
where stream outputs are not part of the symbolic plan, the block means "this action
sequence, whatever the samples", and COAST's re-enqueued older constraint sets (below) keep
the method probabilistically complete. The rewrite is plain PDDL on our parsed model (COAST
edits PDDL text), so the same domain serves Fast Downward (``coast+fd``) and the SAT planners
(``coast+z3``: COAST's overhead on the Z3 planner, a new task per constraint set). The
refinement itself always sees the domain's own actions (the optimistic task ground once).

**The loop** (COAST's queue of constraint sets and its binding queue) is a strategy of the
refinement runner: :mod:`coast_z3.refine.coast_queue`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from ..constraints.to_pddl import move_to_constants
from ..errors import OptionError
from ..pddl.model import (
    Action,
    Add,
    And,
    AndEffect,
    Atom,
    Condition,
    Delete,
    Domain,
    Effect,
    Equal,
    Exists,
    Not,
    Or,
    Predicate,
    Problem,
    TypedName,
    When,
    effect_atoms,
)

LOG, FAIL = "coast-log-", "coast-fail-"
AT, NEXT, TIMESTEP = "coast-at", "coast-next", "coast-t"
T1, T2 = "?coast-t1", "?coast-t2"
ENCODINGS = ("timesteps", "flags", "relevant")
#: timesteps a constraint set starts with at least (COAST's domain files have 25)
MIN_TIMESTEPS = 16
Step = tuple[str, tuple[str, ...]]


@dataclass(frozen=True, slots=True)
class Relevance:
    """What a refinement failure can depend on: the failed stream instance's inputs (its
    collision partner's pose, the configuration it starts from) and, for a fluent stream, the
    predicates of the facts it was given. An action whose effects mention none of them
    cannot have caused the failure, nor cured it (see the ``relevant`` encoding)."""

    objects: frozenset[str]
    predicates: frozenset[str] = frozenset()


#: (the failed plan, the failed step) or, for the ``relevant`` encoding, with its Relevance
Block = tuple[tuple[Step, ...], int] | tuple[tuple[Step, ...], int, Relevance]


def _is_optimistic(name: str) -> bool:
    return name.startswith("#")


def timestep(i: int) -> str:
    """The name of timestep object ``i`` in the ``timesteps`` rewrite."""
    return f"{TIMESTEP}{i}"


def coast_rewrite(domain: Domain, problem: Problem, blocks: list[Block],
                  wildcard=_is_optimistic, *, encoding: str = "timesteps",
                  timesteps: int | None = None) -> tuple[Domain, Problem]:
    """``domain`` and ``problem`` with COAST's prefix blocks (see the module docstring).

    ``encoding="timesteps"`` is COAST's own mechanism (timestep objects, ``log``/``fail``
    predicates, conditional effects; plans have ``timesteps`` actions at most: every action
    takes two more arguments, the timesteps it goes from and to). ``"flags"`` is ours:
    0-ary prefix flags, no bound on the plan length and no timestep arguments.
    ``"relevant"`` is the flags encoding whose prefixes count only the steps that can touch
    the failure (blocks carry their :class:`Relevance`; see the module docstring)."""
    if encoding == "timesteps":
        needed = steps_needed(blocks)
        if timesteps is None:
            timesteps = max(MIN_TIMESTEPS, 2 * needed)
        if timesteps < needed:
            raise OptionError(f"{timesteps} timestep(s) cannot hold a block at step "
                             f"{needed - 1}")
        return _rewrite_timesteps(domain, problem, blocks, wildcard, timesteps)
    if encoding in ("flags", "relevant"):
        return _rewrite_flags(domain, problem, blocks, wildcard)
    raise OptionError(f"unknown COAST encoding {encoding!r}; choose from {', '.join(ENCODINGS)}")


def steps_needed(blocks: list[Block] | tuple[Block, ...]) -> int:
    """Timesteps a set of blocks needs at least: each names the step after its failed one."""
    return max((block[1] + 1 for block in blocks), default=1)


def _schema(domain: Domain, name: str) -> Action:
    action = domain.action(name)
    if action is None:
        raise OptionError(f"a COAST block names an unknown action {name!r}")
    return action


def _rewrite_timesteps(domain: Domain, problem: Problem, blocks: list[Block], wildcard,
                       horizon: int) -> tuple[Domain, Problem]:
    """COAST's mechanism on the model. Every action gains the parameters ``?coast-t1
    ?coast-t2`` with ``(coast-at ?coast-t1) (coast-next ?coast-t1 ?coast-t2)``, moves the
    clock and logs itself: ``(coast-log-<action> args.. t1 t2)``, a sticky fact that, with its
    timesteps, says exactly which action the plan took at which step. A failure of ``a_k``
    after ``a_0 .. a_{k-1}`` gives the effect of ``a_{k-1}`` (matched on its arguments and its
    timestep) the conditional effect: if every earlier step's log holds, add ``(coast-fail-
    <a_k> args_k t_k t_k+1)``; ``a_k`` has the precondition ``(not (coast-fail-<a_k> ..))``.
    A failure at the first step puts the fail fact into the initial state. Optimistic
    arguments are wildcards: left out of the fail fact (its predicate then names the kept
    positions, ``coast-fail-place-101``) and existentially quantified in the logs."""
    clock = [timestep(i) for i in range(horizon + 1)]
    predicates = list(domain.predicates) + [
        Predicate(AT, (TypedName("?t"),)), Predicate(NEXT, (TypedName("?t"), TypedName("?u")))]
    logs: dict[str, str] = {}
    for action in domain.actions:
        logs[action.name] = f"{LOG}{action.name}"
        predicates.append(Predicate(logs[action.name], action.parameters
                                    + (TypedName(T1), TypedName(T2))))
    fail_preds: dict[tuple[str, tuple[bool, ...]], str] = {}
    extra_pre: dict[str, list[Condition]] = {a.name: [] for a in domain.actions}
    extra_eff: dict[str, list[Effect]] = {a.name: [] for a in domain.actions}
    init = list(problem.init) + [Atom(AT, (clock[0],))] + [
        Atom(NEXT, (clock[i], clock[i + 1])) for i in range(horizon)]
    named: set[str] = set()
    quantified = False

    def fail_predicate(action: Action, mask: tuple[bool, ...]) -> str:
        key = (action.name, mask)
        if key not in fail_preds:
            suffix = "" if all(mask) else "-" + "".join("1" if m else "0" for m in mask)
            name = f"{FAIL}{action.name}{suffix}"
            fail_preds[key] = name
            kept = tuple(p for p, m in zip(action.parameters, mask) if m)
            predicates.append(Predicate(name, kept + (TypedName(T1), TypedName(T2))))
            extra_pre[action.name].append(Not(Atom(name, tuple(p.name for p in kept)
                                                   + (T1, T2))))
        return fail_preds[key]

    def logged(i: int, step: Step) -> Condition:
        nonlocal quantified
        action = _schema(domain, step[0])
        terms, free = [], []
        for n, (p, a) in enumerate(zip(action.parameters, step[1])):
            if wildcard(a):
                free.append(TypedName(f"?coast-w{n}", p.types))
                terms.append(free[-1].name)
            else:
                named.add(a)
                terms.append(a)
        atom = Atom(logs[action.name], tuple(terms) + (clock[i], clock[i + 1]))
        if not free:
            return atom
        quantified = True
        return Exists(tuple(free), atom)

    for block in blocks:
        plan, k = block[0], block[1]
        name, args = plan[k]
        blocked = _schema(domain, name)
        mask = tuple(not wildcard(a) for a in args)
        kept = tuple(a for a, m in zip(args, mask) if m)
        named.update(kept)
        fail = Atom(fail_predicate(blocked, mask), kept + (clock[k], clock[k + 1]))
        if k == 0:
            init.append(fail)
            continue
        last_name, last_args = plan[k - 1]
        last = _schema(domain, last_name)
        named.update(a for a in last_args if not wildcard(a))
        condition = And(tuple(Equal(p.name, a) for p, a in zip(last.parameters, last_args)
                              if not wildcard(a))
                        + (Equal(T1, clock[k - 1]),)
                        + tuple(logged(i, plan[i]) for i in range(k - 1)))
        extra_eff[last_name].append(When(condition, Add(fail)))
    actions = []
    for action in domain.actions:
        precondition = And((*_conjuncts(action.precondition), Atom(AT, (T1,)),
                            Atom(NEXT, (T1, T2)), *extra_pre[action.name]))
        effect = AndEffect((*_effects(action.effect), Delete(Atom(AT, (T1,))),
                            Add(Atom(AT, (T2,))),
                            Add(Atom(logs[action.name],
                                     tuple(p.name for p in action.parameters) + (T1, T2))),
                            *extra_eff[action.name]))
        actions.append(replace(action, parameters=action.parameters
                               + (TypedName(T1), TypedName(T2)),
                               precondition=precondition, effect=effect))
    extra = [":negative-preconditions", ":conditional-effects", ":equality"]
    if quantified:
        extra.append(":existential-preconditions")
    requirements = tuple(dict.fromkeys(domain.requirements + tuple(extra)))
    constants = domain.constants + tuple(TypedName(t) for t in clock)
    new_domain = replace(domain, requirements=requirements, predicates=tuple(predicates),
                         actions=tuple(actions), constants=constants)
    return move_to_constants(new_domain, replace(problem, init=tuple(init)), named)


def _conjuncts(condition: Condition) -> tuple[Condition, ...]:
    return condition.operands if isinstance(condition, And) else (condition,)


def _effects(effect: Effect) -> tuple[Effect, ...]:
    return effect.effects if isinstance(effect, AndEffect) else (effect,)


def strip_timesteps(args: tuple[str, ...]) -> tuple[str, ...]:
    """An action's arguments in the ``timesteps`` rewrite, without the two timesteps."""
    return args[:-2]


def _rewrite_flags(domain: Domain, problem: Problem, blocks: list[Block],
                   wildcard) -> tuple[Domain, Problem]:
    """Our prefix-flag encoding (see the module docstring and docs/architecture.md). A block
    with a :class:`Relevance` counts only the steps that can touch its failure: the others
    neither advance its prefix nor clear it."""
    predicates = list(domain.predicates)
    extra_pre: dict[str, list[Condition]] = {a.name: [] for a in domain.actions}
    # per action schema: (condition, flag) pairs that advance a block's prefix
    advance: dict[str, list[tuple[Condition, Atom]]] = {a.name: [] for a in domain.actions}
    # per block: its flags, and per action schema the condition under which it clears them
    # (None: never; Truth-like True: always)
    cleared: list[tuple[list[Atom], dict[str, Condition | bool]]] = []
    init = list(problem.init)
    named: set[str] = set()

    def matches(step: Step) -> list[Condition]:
        name, args = step
        action = _schema(domain, name)
        named.update(a for a in args if not wildcard(a))
        return [Equal(p.name, a) for p, a in zip(action.parameters, args) if not wildcard(a)]

    for j, block in enumerate(blocks):
        plan, k = block[0], block[1]
        relevance = block[2] if len(block) > 2 else None
        # the steps before the failed one that the block's prefix is made of: all of them
        # (COAST's exact prefix) or those that can touch the failure
        steps = [i for i in range(k)
                 if relevance is None or _touches(domain, plan[i], relevance)]
        # prefix flags: coast-log-j-m holds while the (counted) plan so far is exactly the
        # first m prefix steps; the last one is the fail atom over a_k's matched arguments,
        # so that the blocked action's precondition is one negative literal: a (not (and
        # flag (= ..) ..)) there is a disjunction to Fast Downward, which splits the action
        # once per disjunct and per block (3^7 copies after 7 blocks: 200k unary operators,
        # 7 s per call)
        name, args = plan[k]
        blocked = _schema(domain, name)
        kept = [(p, a) for p, a in zip(blocked.parameters, args) if not wildcard(a)]
        named.update(a for _, a in kept)
        fail = Predicate(f"{FAIL}{j}", tuple(TypedName(f"?x{n}") for n in range(len(kept))))
        fail_atom = Atom(fail.name, tuple(a for _, a in kept))
        prefix = [Atom(f"{LOG}{j}-{m}", ()) for m in range(len(steps))] + [fail_atom]
        predicates += [Predicate(flag.predicate, ()) for flag in prefix[:-1]] + [fail]
        init.append(prefix[0])
        for m, i in enumerate(steps):
            condition = And((prefix[m], *matches(plan[i])))
            advance[plan[i][0]].append((condition, prefix[m + 1]))
        extra_pre[name].append(Not(Atom(fail.name, tuple(p.name for p, _ in kept))))
        if relevance is None:
            cleared.append((prefix, {a.name: True for a in domain.actions}))
        else:
            named.update(relevance.objects)
            cleared.append((prefix, {a.name: _touch_condition(a, relevance)
                                     for a in domain.actions}))
    actions = []
    for action in domain.actions:
        effects = [action.effect]
        advanced = {flag: condition for condition, flag in advance[action.name]}
        # an action clears the prefix flags of every block it counts for and sets the ones
        # it advances: an add wins over a delete of the same atom (PDDL; our grounder, the
        # SAT encodings and Fast Downward all agree). Writing the delete as (when (not cond)
        # ...) instead made Fast Downward's translator split the negated conjunctions: 7 s
        # per call on the toy.
        for flags, when in cleared:
            clears = when[action.name]
            if isinstance(clears, bool):
                if clears:
                    effects += [Delete(flag) for flag in flags]
            else:
                effects.append(When(clears, AndEffect(tuple(Delete(f) for f in flags))))
        effects += [When(condition, Add(flag)) for flag, condition in advanced.items()]
        precondition = action.precondition
        if extra_pre[action.name]:
            precondition = And((precondition, *extra_pre[action.name]))
        actions.append(replace(action, precondition=precondition,
                               effect=AndEffect(tuple(effects))))
    requirements = tuple(dict.fromkeys(domain.requirements + (
        ":negative-preconditions", ":conditional-effects", ":equality")))
    if any(isinstance(when, Or) for _, by_action in cleared for when in by_action.values()):
        requirements = tuple(dict.fromkeys(requirements + (":disjunctive-preconditions",)))
    new_domain = replace(domain, requirements=requirements, predicates=tuple(predicates),
                         actions=tuple(actions))
    return move_to_constants(new_domain, replace(problem, init=tuple(init)), named)


def _touch_condition(action: Action, relevance: Relevance) -> Condition | bool:
    """When an instance of ``action`` can touch a failure of that ``relevance``: it adds or
    deletes a fact over one of its predicates or mentioning one of its objects. ``True``
    (always), ``False`` (never) or a disjunction of parameter equalities."""
    equalities: dict[tuple[str, str], Equal] = {}
    for atom, bound in effect_atoms(action.effect):
        if atom.predicate in relevance.predicates:
            return True
        for arg in atom.args:
            if arg in bound:
                return True  # any object: it may be one of them
            if arg.startswith("?"):
                for obj in sorted(relevance.objects):
                    equalities.setdefault((arg, obj), Equal(arg, obj))
            elif arg in relevance.objects:
                return True
    if not equalities:
        return False
    values = tuple(equalities.values())
    return values[0] if len(values) == 1 else Or(values)


def _touches(domain: Domain, step: Step, relevance: Relevance) -> bool:
    """Whether the plan step ``step`` can touch a failure of that ``relevance``."""
    action = _schema(domain, step[0])
    binding = dict(zip((p.name for p in action.parameters), step[1]))
    for atom, bound in effect_atoms(action.effect):
        if atom.predicate in relevance.predicates:
            return True
        for arg in atom.args:
            if arg in bound or binding.get(arg, arg) in relevance.objects:
                return True
    return False

