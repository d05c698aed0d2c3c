"""Optimistic stream instantiation and the stream plan of an optimistic task plan.

Optimistic instantiation grows the set of facts level by level: every stream instance whose
``:domain`` holds for known facts gets fresh optimistic output objects and asserts its
``:certified`` facts (a test asserts them for its inputs). The task planner plans over these as
static facts. The *stream plan* of a task plan is the preimage: the stream results whose
certified facts the plan's preconditions use, closed under the results their domains need, in
dependency order. Sampling these, in order, is what refinement does.
"""

from __future__ import annotations

import itertools
import logging
from collections import defaultdict
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..pddl.model import (
    And,
    Atom,
    Condition,
    Domain,
    Exists,
    ForAll,
    Imply,
    Not,
    Or,
    bind_terms,
)
from .parser import StreamDecl, StreamPDDL
from .session import Session

LOG = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class StreamResult:
    """One optimistic stream instance: inputs, the outputs it promises, what it certifies."""

    stream: StreamDecl
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    certified: tuple[Atom, ...]
    domain: tuple[Atom, ...]
    level: int
    copy: int = 0  # several optimistic output sets of one instance (COAST's fresh samples)
    #: a fluent result sampled in one step's state (refine.fluent_uses: one per state it is
    #: relied on in); None: the state of the first step relying on it
    step: int | None = None
    #: its outputs are the stream's shared optimistic objects (PDDLStream's default
    #: ``PartialInputs(unique=False)``): a plan relying on it is renamed onto the
    #: instance's own outputs, or planned again, before it is sampled (:func:`refine_shared`)
    shared: bool = False

    @property
    def key(self) -> tuple[str, tuple[str, ...], int]:
        return (self.stream.name, self.inputs, self.copy)

    def __str__(self) -> str:
        return f"{self.stream.name}({', '.join(self.inputs)}) -> ({', '.join(self.outputs)})"


@dataclass(frozen=True)
class OptimisticFacts:
    results: tuple[StreamResult, ...]
    facts: frozenset[Atom]  # initial facts and every certified fact
    certified_by: dict[Atom, StreamResult]
    truncated: bool = False  # stopped at ``max_results``: a level is incomplete


def _substitute(atom: Atom, binding: dict[str, str]) -> Atom:
    return Atom(atom.predicate, tuple(binding.get(a, a) for a in atom.args))


def _bindings(atoms: Sequence[Atom], index: dict[str, list[tuple[str, ...]]],
              binding: dict[str, str]) -> Iterator[dict[str, str]]:
    """Join the atoms against the known facts (backtracking, most-bound atom first)."""
    if not atoms:
        yield binding
        return
    first, rest = atoms[0], atoms[1:]
    for args in index.get(first.predicate, ()):
        if len(args) != len(first.args):
            continue
        new = bind_terms(first.args, args, binding)
        if new is not None:
            yield from _bindings(rest, index, new)


def join_domain(atoms: Sequence[Atom], index: dict[str, list[tuple[str, ...]]]
                ) -> Iterator[dict[str, str]]:
    """Every binding of ``atoms``' variables under which all of them are among the indexed
    facts (``index``: predicate -> argument tuples): a stream's domain over what is known."""
    return _bindings(list(atoms), index, {})


def join_domain_from(atoms: Sequence[Atom], index: dict[str, list[tuple[str, ...]]],
                     binding: dict[str, str]) -> Iterator[dict[str, str]]:
    """:func:`join_domain` extending ``binding`` (variables already bound)."""
    return _bindings(list(atoms), index, binding)


#: the name prefix of a ``:rule`` treated as a stream: a test that always holds (no Python
#: function to call; a colon never appears in a PDDL name, so nothing collides with it)
RULE = ":rule-"


def is_rule(name: str) -> bool:
    return name.startswith(RULE)


def rule_streams(streams: StreamPDDL) -> tuple[StreamDecl, ...]:
    """PDDLStream's ``:rule``s as streams without outputs whose facts always hold: they take
    part in optimistic instantiation and in stream plans (so the results their premises need
    are sampled), and refinement never calls anything for them."""
    return tuple(StreamDecl(f"{RULE}{i}", rule.inputs, rule.domain, (), rule.certified, (),
                            rule.line) for i, rule in enumerate(streams.rules))


#: optimistic results one instantiation makes at most. PDDLStream's kitchen example needs
#: 11775 at its third level (a fluent motion stream over every pair of gripper poses); at
#: 5000 the level was cut short and the task had no plan
MAX_RESULTS = 20000
#: the ``names`` key of a stream's shared optimistic outputs (no object is called ``*``)
SHARED_INPUTS = ("*",)
#: input combinations one shared result of a stream plan is refined over at most (each
#: shared input stands for the objects its producers were refined to); past it, a plan the
#: renaming misses is planned again over what was refined
MAX_REFINED_COMBINATIONS = 256


def instantiate(streams: StreamPDDL, init: Iterable[Atom], session: Session,
                max_level: int = 3, max_results: int = MAX_RESULTS,
                copies: dict[tuple[str, tuple[str, ...]], int] | None = None,
                names: dict[tuple[str, tuple[str, ...], int], tuple[str, ...]] | None = None,
                exclude: frozenset[Atom] = frozenset(),
                shared: Mapping[str, tuple[str, ...]] | None = None,
                refined: frozenset[tuple[str, tuple[str, ...]]] = frozenset()
                ) -> OptimisticFacts:
    """Optimistic stream results up to ``max_level`` rounds (and at most ``max_results``).
    ``copies`` asks for several optimistic output sets of an instance; ``names`` keeps the
    optimistic objects of each (instance, copy) stable across calls. ``exclude``: facts known
    false (a test evaluated on real values said no): no test result asserts them.

    ``shared``: streams whose instances all promise the same optimistic outputs, one object
    per output of the stream (and per value of the inputs it maps the stream to, PDDLStream's
    ``PartialInputs(inputs=...)``), but those in ``refined`` (stream, inputs), which get
    their own.
    Why: with an object per instance the instances multiply level by level (PDDLStream's
    kitchen: every motion between every pair of the poses the other streams promise, 11,775
    results at three levels); shared, the poses of a stream are one object and the levels
    stay small. A plan over shared objects is not sampled as it is: the instances it relies
    on are refined (:func:`refine_shared`) and the plan renamed onto their own outputs, or
    planned again (``coast_z3.refine.loop``)."""
    copies = copies or {}
    shared = shared or {}
    names = {} if names is None else names
    facts: set[Atom] = set(init)
    index: dict[str, list[tuple[str, ...]]] = defaultdict(list)
    # sorted: the order of the index is the order of the bindings and so of the optimistic
    # objects' names; a set's order would make them depend on PYTHONHASHSEED
    for atom in sorted(facts, key=str):
        index[atom.predicate].append(atom.args)
    results: list[StreamResult] = []
    certified_by: dict[Atom, StreamResult] = {}
    seen: set[tuple[str, tuple[str, ...]]] = set()
    depths: dict[str, int] = {}  # an optimistic object -> the streams it is made through
    refined_streams = {name for name, _ in refined}
    declared = streams.streams + rule_streams(streams)
    for level in range(max_level):
        new_results: list[StreamResult] = []
        # the level's first pass takes every instance; further passes (with refined shared
        # instances) take those refined and the tests, until they add nothing: a refined
        # chain costs no level, as the shared objects it replaces cost none (each of them
        # is made by the first instance of its stream to be reached), but for the depth of
        # its chain of streams, which the level bound still bounds (PDDLStream's counting:
        # else refined chains of increments grow without end, one per failed plan)
        closing = False
        added = 0  # new_results[:added] have their certified facts in ``facts``
        while True:
            made = len(new_results)
            for stream in declared:
                if closing and stream.outputs and stream.name not in refined_streams:
                    continue
                for binding in _bindings(list(stream.domain), index, {}):
                    if any(v not in binding for v in stream.inputs):
                        continue  # an input no domain atom binds: PDDLStream requires them
                    inputs = tuple(binding[v] for v in stream.inputs)
                    key = (stream.name, inputs)
                    if key in seen or (closing and stream.outputs and key not in refined):
                        continue
                    depth = 1 + max((depths.get(x, 0) for x in inputs), default=0)
                    if closing and stream.outputs and depth > max_level:
                        continue  # a later level's first pass takes it
                    seen.add(key)
                    domain = tuple(_substitute(a, binding) for a in stream.domain)
                    is_shared = bool(stream.outputs) and stream.name in shared \
                        and key not in refined
                    for copy in range(copies.get(key, 1) if stream.outputs and not is_shared
                                      else 1):
                        name_key = (stream.name, SHARED_INPUTS + tuple(
                            binding[v] for v in shared[stream.name]) if is_shared else inputs,
                            copy)
                        outputs = names.get(name_key)
                        if outputs is None:
                            outputs = tuple(session.optimistic(v.lstrip("?"))
                                            for v in stream.outputs)
                            names[name_key] = outputs
                        full = dict(binding)
                        full.update(zip(stream.outputs, outputs))
                        certified = tuple(_substitute(a, full) for a in stream.certified)
                        if exclude and not stream.outputs and exclude.issuperset(certified):
                            continue
                        new_results.append(StreamResult(stream, inputs, outputs, certified,
                                                        domain, level, copy,
                                                        shared=is_shared))
                        for o in outputs:
                            depths[o] = min(depths.get(o, depth), depth)
                    if len(results) + len(new_results) >= max_results:
                        break
            if not refined or len(new_results) == made:
                break
            _add_certified(new_results[added:], facts, index, certified_by)
            added = len(new_results)
            closing = True
        if not new_results:
            break
        _add_certified(new_results[added:], facts, index, certified_by)
        results.extend(new_results)
        if len(results) >= max_results:
            LOG.warning("the optimistic instantiation stopped at %d results in level %d of "
                        "%d: the rest of that level is missing, and a plan that needs it "
                        "cannot be found", len(results), level + 1, max_level)
            return OptimisticFacts(tuple(results), frozenset(facts), certified_by, True)
    return OptimisticFacts(tuple(results), frozenset(facts), certified_by)


def _add_certified(new: Sequence[StreamResult], facts: set[Atom],
                   index: dict[str, list[tuple[str, ...]]],
                   certified_by: dict[Atom, StreamResult]) -> None:
    """Each result's certified facts into the known facts, the join index and, for a fact
    new here, ``certified_by`` (the first result to certify a fact stands for it)."""
    for result in new:
        for atom in result.certified:
            if atom not in facts:
                facts.add(atom)
                index[atom.predicate].append(atom.args)
                certified_by[atom] = result


def refine_shared(ordered: Sequence[StreamResult], optimistic: OptimisticFacts,
                  session: Session,
                  names: dict[tuple[str, tuple[str, ...], int], tuple[str, ...]]
                  ) -> tuple[list[tuple[str, tuple[str, ...]]], dict[str, list[str]]]:
    """The stream instances to give outputs of their own before a stream plan that relies
    on shared results can be sampled (empty when it relies on none), and what each output
    of the stream plan stands for after that (the objects a plan over it may be renamed to).

    The stream plan is walked in the order its results were made (producers first):
    each shared result becomes the instance over the objects its inputs were refined to (every
    combination whose domain holds: a shared pose made by two instances stands for both of
    theirs), with outputs of its own, named now in ``names`` so that the results after it
    are refined over them. So one replan refines the whole chain the plan relied on, not
    one layer of it, as PDDLStream refines a stream plan's instances along its bindings."""
    if not any(r.shared for r in ordered):
        return [], {}
    bindings: dict[str, list[str]] = {}  # a shared object -> the objects it was refined to
    facts = set(optimistic.facts)
    refined: list[tuple[str, tuple[str, ...]]] = []
    made = {r.key: i for i, r in enumerate(optimistic.results)}  # creation: producers first
    for result in sorted(ordered, key=lambda r: made.get(r.key, len(made))):
        stream = result.stream
        combos = itertools.product(*(bindings.get(x, [x]) for x in result.inputs))
        for combo in itertools.islice(combos, MAX_REFINED_COMBINATIONS):
            binding = dict(zip(stream.inputs, combo))
            if any(_substitute(a, binding) not in facts for a in stream.domain):
                continue
            if result.shared:
                refined.append((stream.name, combo))
            outputs: tuple[str, ...] = result.outputs
            if result.shared or combo != result.inputs:
                outputs = names.get((stream.name, combo, result.copy), ())
                if not outputs and stream.outputs:
                    outputs = tuple(session.optimistic(v.lstrip("?")) for v in stream.outputs)
                    names[(stream.name, combo, result.copy)] = outputs
            for old, new in zip(result.outputs, outputs):
                if new not in bindings.setdefault(old, []):
                    bindings[old].append(new)
            binding.update(zip(stream.outputs, outputs))
            facts.update(_substitute(a, binding) for a in stream.certified)
    return sorted(set(refined)), bindings


def _condition_atoms(cond: Condition, binding: dict[str, str], out: list[Atom],
                     positive: bool = True) -> None:
    """Ground atoms a condition reads positively (quantified variables are skipped)."""
    if isinstance(cond, Atom):
        if positive and not any(a.startswith("?") and a not in binding for a in cond.args):
            out.append(_substitute(cond, binding))
    elif isinstance(cond, Not):
        _condition_atoms(cond.operand, binding, out, not positive)
    elif isinstance(cond, (And, Or)):
        for x in cond.operands:
            _condition_atoms(x, binding, out, positive)
    elif isinstance(cond, Imply):
        _condition_atoms(cond.antecedent, binding, out, not positive)
        _condition_atoms(cond.consequent, binding, out, positive)
    elif isinstance(cond, (Exists, ForAll)):
        _condition_atoms(cond.body, binding, out, positive)


class _DerivedSupport:
    """Which certified facts a precondition relies on through derived predicates, in the
    state where the action runs. ``(not (UnsafePose ?b ?p))`` with ``UnsafePose`` defined by
    ``exists ?b2 ?p2: ... (AtPose ?b2 ?p2) (not (CFree ?b ?p ?b2 ?p2))`` relies on ``CFree``
    holding for every block ``?b2`` at its pose ``?p2`` in that state: those test results
    join the stream plan and are checked on real values."""

    def __init__(self, domain: Domain, state: set[Atom]) -> None:
        self.axioms = defaultdict(list)
        for axiom in domain.axioms:
            self.axioms[axiom.name].append(axiom)
        self.state = state
        self.index: dict[str, list[tuple[str, ...]]] = defaultdict(list)
        for atom in state:
            self.index[atom.predicate].append(atom.args)

    def walk(self, cond: Condition, binding: dict[str, str], positive: bool,
             out: list[Atom], depth: int = 0) -> None:
        if depth > 8:
            return
        if isinstance(cond, Atom):
            if any(a.startswith("?") and a not in binding for a in cond.args):
                return
            atom = _substitute(cond, binding)
            if cond.predicate in self.axioms:
                for axiom in self.axioms[cond.predicate]:
                    inner = {p.name: a for p, a in zip(axiom.parameters, atom.args)}
                    self.walk(axiom.condition, inner, positive, out, depth + 1)
            elif positive:
                out.append(atom)
        elif isinstance(cond, Not):
            self.walk(cond.operand, binding, not positive, out, depth)
        elif isinstance(cond, (And, Or)):
            for x in cond.operands:
                self.walk(x, binding, positive, out, depth)
        elif isinstance(cond, Imply):
            self.walk(cond.antecedent, binding, not positive, out, depth)
            self.walk(cond.consequent, binding, positive, out, depth)
        elif isinstance(cond, (Exists, ForAll)):
            body = cond.body
            guard = body.antecedent if isinstance(body, Imply) else body  # forall-imply
            conjuncts = list(guard.operands) if isinstance(guard, And) else [guard]
            joinable = [c for c in conjuncts if isinstance(c, Atom)
                        and c.predicate not in self.axioms]
            names = {v.name for v in cond.variables}
            # bindings of the quantified variables that the state's facts support
            for full in _bindings([_substitute(c, binding) for c in joinable], self.index,
                                  dict(binding)):
                if names <= set(full):
                    self.walk(body, full, positive, out, depth + 1)


def relied_atoms(domain: Domain, name: str, args: Sequence[str],
                 state: set[Atom] | None = None) -> list[Atom]:
    """The ground atoms an action's precondition relies on being true: its positive atoms
    and, given the state, what its derived preconditions need there."""
    action = domain.action(name)
    if action is None:
        raise KeyError(f"the plan uses an unknown action {name!r}")
    binding = {p.name: a for p, a in zip(action.parameters, args)}
    atoms: list[Atom] = []
    if state is not None and domain.axioms:
        # the walk yields the positive atoms too, and expands derived ones in the state
        _DerivedSupport(domain, state).walk(action.precondition, binding, True, atoms)
    else:
        _condition_atoms(action.precondition, binding, atoms)
    return atoms


def stream_plan(domain: Domain, plan: Sequence[tuple[str, Sequence[str]]],
                optimistic: OptimisticFacts,
                states: Sequence[set[Atom]] | None = None,
                priority: Callable[[StreamResult], Any] | None = None,
                goal: Condition | None = None) -> list[StreamResult]:
    """The stream results a task plan relies on, each after the results it depends on.
    With ``states`` (the facts true before each step, static and certified ones included),
    preconditions over derived predicates contribute the certified facts they rely on.
    ``priority`` orders the results where dependencies leave a choice (smallest first, its
    producers just before it), as COAST orders by expected cost so that failures come early.
    ``goal``: what the goal relies on after the last step joins the stream plan too (a goal
    ``(In b r)`` derived from ``(Contain b p r)`` needs the result that certifies it)."""
    needed: dict[tuple[str, tuple[str, ...], int], StreamResult] = {}
    first_step: dict[tuple[str, tuple[str, ...], int], int] = {}  # the step relying on it first
    stack: list[tuple[Atom, int]] = []
    for step, (name, args) in enumerate(plan):
        stack.extend((atom, step) for atom in relied_atoms(
            domain, name, args, None if states is None else states[step]))
    if goal is not None:
        at_goal: list[Atom] = []
        if states is not None and len(states) > len(plan):
            _DerivedSupport(domain, states[len(plan)]).walk(goal, {}, True, at_goal)
        else:
            _condition_atoms(goal, {}, at_goal)
        stack.extend((atom, len(plan)) for atom in at_goal)
    # earliest steps first, so that a result is first met at the first step relying on it
    stack.sort(key=lambda entry: -entry[1])
    while stack:
        atom, step = stack.pop()
        result = optimistic.certified_by.get(atom)
        if result is None:
            continue
        if result.key in needed:
            first_step[result.key] = min(first_step[result.key], step)
            continue
        needed[result.key] = result
        first_step[result.key] = step
        stack.extend(sorted(((a, step) for a in result.domain), key=lambda e: str(e[0])))
    # producers first: a result comes after every result that made one of its inputs
    producer = {o: r for r in optimistic.results for o in r.outputs}
    ordered: list[StreamResult] = []
    placed: set[tuple[str, tuple[str, ...], int]] = set()

    def read(result: StreamResult) -> list[str]:
        """The objects a result depends on: its inputs and, for a fluent stream, the
        arguments of its fluent facts in the state where it is first used (a placement
        reading where another body was put must come after the result that put it there)."""
        values = list(result.inputs)
        step = first_step.get(result.key)
        if result.stream.fluents and states is not None and step is not None \
                and step < len(states):
            fluent = set(result.stream.fluents)
            values += [x for a in sorted(states[step], key=str) if a.predicate in fluent
                       for x in a.args]
        return values

    started: set[tuple[str, tuple[str, ...], int]] = set()

    def place(result: StreamResult) -> None:
        if result.key in placed or result.key in started:
            return
        started.add(result.key)
        for value in read(result):
            made_by = producer.get(value)
            if made_by is not None and made_by.key in needed:
                place(made_by)
        placed.add(result.key)
        ordered.append(result)

    def rank(r: StreamResult):
        # fluent streams last, and among them by the step that relies on them first: they
        # read the poses other results bind (through the state's facts, not through their
        # inputs, so the input order cannot see that dependency), and the state of a step
        # holds only what earlier steps made (Packing: a floor pose is sampled with the
        # poses of the items placed before it bound)
        base = (r.level, r.stream.name, r.inputs)
        first = (bool(r.stream.fluents),
                 first_step[r.key] if r.stream.fluents else 0)
        return first + base if priority is None else first + (priority(r), *base)

    for result in sorted(needed.values(), key=rank):
        place(result)
    return ordered
