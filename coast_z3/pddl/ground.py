"""Grounding by relaxed reachability.

Passes, each a function below:

1. :func:`to_nnf` pushes negations to atoms and removes ``imply`` (negation normal form), so
   that every atom occurrence has a polarity.
2. :class:`_Grounder.relax` computes the atoms reachable when delete effects are ignored and
   negative literals on fluents are assumed satisfiable (a sound over-approximation). Action and
   axiom schemas are instantiated by joining the positive atoms of their precondition's
   top-level conjunction against the atoms reached so far, so the cross product of all
   parameters is never built; only parameters that no positive atom constrains are enumerated
   over their type.
3. :class:`_Grounder.instantiate` builds the ground formulas, simplified with the static facts
   and the reachable set; quantifiers over the finite typed domains are expanded there.
4. :class:`_Compiler` turns every ground formula into a conjunction of literals; a disjunction
   becomes an auxiliary derived fact with one axiom per disjunct (no DNF blow-up).
5. :func:`_prune_constants` removes fluent atoms that are true initially and never deleted
   (they are as good as static), then :func:`_index` numbers the facts and builds the
   :class:`GroundTask`.

The passes hand each other named records (:class:`Reachability`, :class:`Instantiated`,
:class:`Pruned`, with :class:`RawAction` / :class:`RawEffect` / :class:`RawRule` over atom
keys); ground formulas are :mod:`coast_z3.pddl.formula`'s. The wall time of each pass is in
``GroundTask.stats.pass_times`` (``normalize``, ``relax``, ``instantiate``, ``prune``,
``index``), as Fast Downward's translator reports its passes.

Derived predicates are stratified on the lifted domain (negation only on lower strata).
"""

from __future__ import annotations

import itertools
import time
from collections import defaultdict
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

from ..errors import GroundingError, GroundingTimeout, PDDLSemanticError
from .formula import And as FAnd
from .formula import Formula, Lit, conjoin, disjoin
from .formula import Or as FOr
from .model import (
    OBJECT,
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
    Falsity,
    ForAll,
    ForAllEffect,
    FunctionTerm,
    Imply,
    IncreaseCost,
    Not,
    Or,
    Problem,
    Truth,
    TypedName,
    When,
    is_subtype,
)
from .task import (
    AUX_PREFIX,
    ConditionalEffect,
    GroundAction,
    GroundAxiom,
    GroundingStats,
    GroundTask,
)

Key = tuple[str, tuple[str, ...]]  # (predicate, args): the grounder's atom, cheaper than Atom
GroundFormula = Formula[Key]  # in negation normal form: literals under flattened and/or
_DEADLINE_BATCH = 256  # candidates between two looks at the clock

# --------------------------------------------------------------------------- normal form


def to_nnf(cond: Condition, positive: bool = True) -> Condition:
    """Negation normal form: ``Not`` only directly above an :class:`Atom` or :class:`Equal`."""
    if isinstance(cond, (Atom, Equal)):
        return cond if positive else Not(cond)
    if isinstance(cond, Truth):
        return cond if positive else Falsity()
    if isinstance(cond, Falsity):
        return cond if positive else Truth()
    if isinstance(cond, Not):
        return to_nnf(cond.operand, not positive)
    if isinstance(cond, And):
        parts = tuple(to_nnf(c, positive) for c in cond.operands)
        return And(parts) if positive else Or(parts)
    if isinstance(cond, Or):
        parts = tuple(to_nnf(c, positive) for c in cond.operands)
        return Or(parts) if positive else And(parts)
    if isinstance(cond, Imply):
        return to_nnf(Or((Not(cond.antecedent), cond.consequent)), positive)
    if isinstance(cond, Exists):
        body = to_nnf(cond.body, positive)
        return Exists(cond.variables, body) if positive else ForAll(cond.variables, body)
    if isinstance(cond, ForAll):
        body = to_nnf(cond.body, positive)
        return ForAll(cond.variables, body) if positive else Exists(cond.variables, body)
    raise TypeError(f"not a condition: {cond!r}")


def _conjuncts(cond: Condition) -> Iterator[Condition]:
    if isinstance(cond, And):
        for part in cond.operands:
            yield from _conjuncts(part)
    else:
        yield cond


def _disjuncts(cond: Condition) -> Iterator[Condition]:
    if isinstance(cond, Or):
        for part in cond.operands:
            yield from _disjuncts(part)
    else:
        yield cond


def _atoms_with_polarity(cond: Condition, positive: bool = True) -> Iterator[tuple[str, bool]]:
    """(predicate, polarity) of every atom occurrence, for stratification."""
    if isinstance(cond, Atom):
        yield cond.predicate, positive
    elif isinstance(cond, Not):
        yield from _atoms_with_polarity(cond.operand, not positive)
    elif isinstance(cond, (And, Or)):
        for part in cond.operands:
            yield from _atoms_with_polarity(part, positive)
    elif isinstance(cond, Imply):
        yield from _atoms_with_polarity(cond.antecedent, not positive)
        yield from _atoms_with_polarity(cond.consequent, positive)
    elif isinstance(cond, (Exists, ForAll)):
        yield from _atoms_with_polarity(cond.body, positive)


def _read_positively(cond: Condition) -> frozenset[str]:
    """Predicates of the positive atoms of an NNF condition: under the relaxation only new
    atoms of these can change its truth (negative fluent literals count as satisfiable)."""
    return frozenset(p for p, positive in _atoms_with_polarity(cond) if positive)


def stratify(domain: Domain) -> dict[str, int]:
    """Stratum of each derived predicate: a negated dependency must sit in a lower stratum."""
    derived = domain.derived_predicates
    deps: dict[str, set[tuple[str, bool]]] = defaultdict(set)
    for axiom in domain.axioms:
        for predicate, positive in _atoms_with_polarity(axiom.condition):
            if predicate in derived:
                deps[axiom.name].add((predicate, positive))
    strata = {name: 0 for name in derived}
    for _ in range(len(derived) + 1):
        changed = False
        for name in derived:
            for dep, positive in deps[name]:
                need = strata[dep] + (0 if positive else 1)
                if need > strata[name]:
                    strata[name] = need
                    changed = True
        if not changed:
            return strata
    raise PDDLSemanticError(f"derived predicates of domain {domain.name!r} are not "
                            "stratifiable: some depend negatively on themselves through a cycle")


# --------------------------------------------------------------------------- effects


@dataclass(frozen=True, slots=True)
class _EffectEntry:
    variables: tuple[TypedName, ...]
    condition: Condition  # NNF
    atom: Atom
    add: bool
    depends: frozenset[str] = frozenset()  # as _Schema.depends, for the condition


def _flatten_effect(effect: Effect, variables: tuple[TypedName, ...], conditions: tuple,
                    out: list[_EffectEntry], costs: list) -> None:
    if isinstance(effect, AndEffect):
        for part in effect.effects:
            _flatten_effect(part, variables, conditions, out, costs)
    elif isinstance(effect, (Add, Delete)):
        cond: Condition = to_nnf(And(conditions)) if conditions else Truth()
        out.append(_EffectEntry(variables, cond, effect.atom, isinstance(effect, Add),
                                _read_positively(cond)))
    elif isinstance(effect, When):
        _flatten_effect(effect.effect, variables, conditions + (effect.condition,), out, costs)
    elif isinstance(effect, ForAllEffect):
        _flatten_effect(effect.effect, variables + effect.variables, conditions, out, costs)
    elif isinstance(effect, IncreaseCost):
        if variables or conditions:
            raise GroundingError("conditional or quantified action costs are not supported")
        costs.append(effect.amount)
    else:
        raise TypeError(f"not an effect: {effect!r}")


@dataclass(slots=True)
class _Schema:
    """An action or axiom prepared for grounding."""

    name: str
    parameters: tuple[TypedName, ...]
    precondition: Condition  # NNF
    join: tuple[Atom, ...]  # positive atoms of the top-level conjunction, in join order
    free: tuple[TypedName, ...]  # parameters no join atom binds
    effects: tuple[_EffectEntry, ...] = ()
    costs: tuple = ()
    is_axiom: bool = False
    # predicates of the precondition's positive atoms: nothing else can change its relaxed
    # truth or its bindings, so a round that reached none of them needs no new look
    depends: frozenset[str] = frozenset()
    # the variables of a top-level existential whose atoms join too (dropped from bindings)
    lifted: tuple[TypedName, ...] = ()
    # predicates read positively outside the join atoms (in a disjunction, a quantifier's
    # body...): a new atom of one can satisfy the precondition without a new join atom
    loose: frozenset[str] = frozenset()
    # per join atom i: the join order that starts from it (semi-naive rounds, made on use)
    delta_orders: dict[int, tuple[int, ...]] = field(default_factory=dict, compare=False)


def _loose_reads(cond: Condition, join: frozenset[Atom]) -> frozenset[str]:
    """Predicates of the positive atom occurrences of ``cond`` that are not join atoms."""
    if isinstance(cond, Atom):
        return frozenset() if cond in join else frozenset((cond.predicate,))
    if isinstance(cond, And):
        return frozenset().union(*(_loose_reads(part, join) for part in cond.operands))
    if isinstance(cond, Exists):
        return _loose_reads(cond.body, join)
    return _read_positively(cond)


def _necessary_atoms(nnf: Condition) -> Iterator[Atom]:
    """Positive atoms every satisfying binding of ``nnf``'s free variables makes true: the
    top-level conjuncts, and the conjuncts of a top-level ``exists`` that mention none of its
    variables (``exists ?x (and (Pose ?b ?p) ...)`` needs ``(Pose ?b ?p)``). Joined on, they
    keep the grounder from enumerating the parameters over every object: the toy's
    ``UnsafePose ?b ?p`` axiom was tried for all object pairs (2025 at 8 blocks, 0.5 s)."""
    for part in _conjuncts(nnf):
        if isinstance(part, Atom):
            yield part
        elif isinstance(part, Exists):
            names = {v.name for v in part.variables}
            for inner in _necessary_atoms(part.body):
                if not names.intersection(inner.args):
                    yield inner


def _greedy(join: Sequence[Atom], remaining: Sequence[int], bound: set[str]) -> list[int]:
    """Join indices ``remaining`` in greedy order: next the atom sharing the most variables
    already bound (``bound`` grows as atoms are taken; ties go to the earlier index)."""
    left = list(remaining)
    order: list[int] = []
    while left:
        best = max(left, key=lambda j: (sum(t in bound for t in join[j].args) -
                                        0.5 * sum(t not in bound for t in join[j].args
                                                  if t.startswith("?"))))
        left.remove(best)
        order.append(best)
        bound.update(t for t in join[best].args if t.startswith("?"))
    return order


def _order_join(atoms: list[Atom], parameters: Sequence[TypedName]) -> tuple[Atom, ...]:
    """Greedy join order of the atoms over the parameters only."""
    params = {p.name for p in parameters}
    keep = [i for i, a in enumerate(atoms)
            if all(t in params or not t.startswith("?") for t in a.args)]
    return tuple(atoms[i] for i in _greedy(atoms, keep, set()))


def _order_from(first: int, join: Sequence[Atom]) -> tuple[int, ...]:
    """Join indices starting with ``first`` (a round's new atom: few candidates), then in
    :func:`_greedy` order."""
    bound = {t for t in join[first].args if t.startswith("?")}
    return (first, *_greedy(join, [j for j in range(len(join)) if j != first], bound))


def _make_schema(name: str, parameters: tuple[TypedName, ...], precondition: Condition,
                 effect: Effect | None, is_axiom: bool) -> _Schema:
    nnf = to_nnf(precondition)
    join_atoms = list(dict.fromkeys(_necessary_atoms(nnf)))
    # ``(:derived (In ?b ?s) (exists (?p) (and (Contain ?b ?p ?s) ...)))``: the existential's
    # atoms bind ?b ?s, which would otherwise be enumerated over all objects, squared
    lifted: tuple[TypedName, ...] = ()
    names = {p.name for p in parameters}
    exists = [c for c in _conjuncts(nnf) if isinstance(c, Exists)]
    if exists and not {v.name for v in exists[0].variables} & names:
        lifted = exists[0].variables
        join_atoms += [c for c in _conjuncts(exists[0].body) if isinstance(c, Atom)]
        join_atoms = list(dict.fromkeys(join_atoms))
    join = _order_join(join_atoms, parameters + lifted)
    covered = {t for atom in join for t in atom.args}
    free = tuple(p for p in parameters if p.name not in covered)
    entries: list[_EffectEntry] = []
    costs: list = []
    if effect is not None:
        _flatten_effect(effect, (), (), entries, costs)
    return _Schema(name, parameters, nnf, join, free, tuple(entries), tuple(costs), is_axiom,
                   _read_positively(nnf), lifted, _loose_reads(nnf, frozenset(join)))


# --------------------------------------------------------------------------- the grounder


class _Grounder:
    #: semi-naive relaxation rounds (tests switch it off to compare)
    semi_naive = True

    def __init__(self, domain: Domain, problem: Problem,
                 deadline: float | None = None) -> None:
        self.domain = domain
        self.problem = problem
        self.deadline = deadline
        self.parents = domain.supertypes()
        self.objects: dict[str, tuple[str, ...]] = {}
        for obj in domain.constants + problem.objects:
            self.objects.setdefault(obj.name, obj.types)
        self._by_type: dict[tuple[str, ...], tuple[str, ...]] = {}
        self._by_type_set: dict[tuple[str, ...], frozenset[str]] = {}
        self.derived = domain.derived_predicates
        changed: set[str] = set()
        for action in domain.actions:
            entries: list[_EffectEntry] = []
            _flatten_effect(action.effect, (), (), entries, [])
            changed.update(e.atom.predicate for e in entries)
        self.fluent = changed
        self.static_true: set[Key] = set()
        self.init_fluent: set[Key] = set()
        for atom in problem.init:
            key = (atom.predicate, atom.args)
            if atom.predicate in changed:
                self.init_fluent.add(key)
            else:
                self.static_true.add(key)
        self.reached: set[Key] = set(self.static_true) | self.init_fluent
        self.by_predicate: dict[str, list[tuple[str, ...]]] = defaultdict(list)
        self.position: dict[Key, int] = {}  # an atom's index in its by_predicate list
        for key in self.reached:
            self._append(key)
        self.schemas = [
            _make_schema(a.name, a.parameters, a.precondition, a.effect, False)
            for a in domain.actions
        ] + [
            _make_schema(x.name, x.parameters, x.condition, None, True) for x in domain.axioms
        ]
        self.numeric = dict(problem.init_numeric)

    # types --------------------------------------------------------------------------------
    def _is_subtype(self, sub: str, sup: str) -> bool:
        return is_subtype(self.parents, sub, sup)

    def objects_of(self, types: tuple[str, ...]) -> tuple[str, ...]:
        result = self._by_type.get(types)
        if result is None:
            result = tuple(sorted(
                name for name, own in self.objects.items()
                if any(self._is_subtype(o, t) for o in own for t in types)))
            self._by_type[types] = result
            self._by_type_set[types] = frozenset(result)
        return result

    def has_type(self, obj: str, types: tuple[str, ...]) -> bool:
        if types == (OBJECT,):
            return obj in self.objects
        if types not in self._by_type_set:
            self.objects_of(types)
        return obj in self._by_type_set[types]

    def _append(self, key: Key) -> None:
        atoms = self.by_predicate[key[0]]
        self.position[key] = len(atoms)
        atoms.append(key[1])

    # bindings -----------------------------------------------------------------------------
    def bindings(self, schema: _Schema, delta: dict[str, int] | None = None
                 ) -> Iterator[dict[str, str]]:
        """The bindings of ``schema``'s join; with ``delta`` (predicate -> index of its first
        atom reached last round) only those using at least one such new atom (semi-naive:
        each of them once, from the join order that starts with that atom)."""
        found = self._bindings(schema) if delta is None else self._delta_bindings(schema, delta)
        if not schema.lifted:
            yield from found
            return
        drop, seen = {v.name for v in schema.lifted}, set()
        for binding in found:
            projected = {k: v for k, v in binding.items() if k not in drop}
            key = tuple(sorted(projected.items()))
            if key not in seen:
                seen.add(key)
                yield projected

    def _delta_bindings(self, schema: _Schema, delta: dict[str, int]
                        ) -> Iterator[dict[str, str]]:
        join = schema.join
        for i, atom in enumerate(join):
            start = delta.get(atom.predicate)
            if start is None:
                continue
            order = schema.delta_orders.get(i)
            if order is None:
                order = _order_from(i, join)
                schema.delta_orders[i] = order
            # atom i among the new atoms; an earlier join atom over a fresh predicate among
            # the old ones (a binding with two new atoms comes from the first of them only)
            windows: dict[int, tuple[int, int | None]] = {i: (start, None)}
            for j in range(i):
                earlier = delta.get(join[j].predicate)
                if earlier is not None:
                    windows[j] = (0, earlier)
            yield from self._bindings(schema, order, windows)

    def _bindings(self, schema: _Schema, order: Sequence[int] | None = None,
                  windows: dict[int, tuple[int, int | None]] | None = None
                  ) -> Iterator[dict[str, str]]:
        """The join's bindings, the atoms taken in ``order`` (default the schema's); atom j
        in ``windows`` only from the slice (lo, hi) of its predicate's reached atoms."""
        types = {p.name: p.types for p in schema.parameters + schema.lifted}
        join = schema.join if order is None else tuple(schema.join[j] for j in order)
        limits = [None] * len(join) if not windows else [
            windows.get(j) for j in (order or range(len(join)))]
        reached = self.reached
        by_predicate = self.by_predicate
        position = self.position

        def extend(index: int, binding: dict[str, str]) -> Iterator[dict[str, str]]:
            if index == len(join):
                yield binding
                return
            atom = join[index]
            args = atom.args
            window = limits[index]
            if all(not t.startswith("?") or t in binding for t in args):
                key = (atom.predicate, tuple(binding.get(t, t) for t in args))
                if key in reached:
                    if window is not None:
                        at, (lo, hi) = position[key], window
                        if at < lo or (hi is not None and at >= hi):
                            return
                    yield from extend(index + 1, binding)
                return
            candidates: Sequence[tuple[str, ...]] = by_predicate.get(atom.predicate, ())
            if window is not None:
                candidates = candidates[window[0]:window[1]]
            for candidate in candidates:
                new = binding
                ok = True
                for term, value in zip(args, candidate):
                    if term.startswith("?"):
                        bound = new.get(term)
                        if bound is None:
                            if not self.has_type(value, types[term]):
                                ok = False
                                break
                            if new is binding:
                                new = dict(binding)
                            new[term] = value
                        elif bound != value:
                            ok = False
                            break
                    elif term != value:
                        ok = False
                        break
                if ok:
                    yield from extend(index + 1, new)

        free = schema.free
        for binding in extend(0, {}):
            if not free:
                yield binding
                continue
            domains = [self.objects_of(p.types) for p in free]
            for values in itertools.product(*domains):
                full = dict(binding)
                full.update(zip((p.name for p in free), values))
                yield full

    def _existential(self, cond: Exists, binding: dict[str, str]) -> Iterator[dict[str, str]]:
        """Bindings of an existential's variables that can make its body true: the body's
        positive top-level atoms are joined against the reached atoms (a false one makes the
        body false, relaxed or ground), and only variables no such atom mentions are
        enumerated over their type. ``exists ?b2 ?p2 (AtPose ?b2 ?p2) ...`` then costs the
        AtPose atoms, not objects squared."""
        body = cond.body
        conjuncts = body.operands if type(body) is And else (body,)
        names = {v.name for v in cond.variables}
        join = [c for c in conjuncts if type(c) is Atom
                and any(t in names for t in c.args)]
        if not join:
            yield from self._quantified(cond.variables, binding)
            return
        types = {v.name: v.types for v in cond.variables}
        reached, by_predicate = self.reached, self.by_predicate

        def extend(index: int, current: dict[str, str]) -> Iterator[dict[str, str]]:
            if index == len(join):
                yield current
                return
            atom = join[index]
            if all(not t.startswith("?") or t in current for t in atom.args):
                if (atom.predicate, tuple(current.get(t, t) for t in atom.args)) in reached:
                    yield from extend(index + 1, current)
                return
            for candidate in list(by_predicate.get(atom.predicate, ())):
                new = dict(current)
                for term, value in zip(atom.args, candidate):
                    if term.startswith("?"):
                        bound = new.get(term)
                        if bound is None:
                            if term not in types or not self.has_type(value, types[term]):
                                break
                            new[term] = value
                        elif bound != value:
                            break
                    elif term != value:
                        break
                else:
                    yield from extend(index + 1, new)

        rest = tuple(v for v in cond.variables
                     if not any(v.name in c.args for c in join))
        for found in extend(0, dict(binding)):
            if rest:
                yield from self._quantified(rest, found)
            else:
                yield found

    def _universal(self, cond: ForAll, binding: dict[str, str]) -> Iterator[dict[str, str]]:
        """Bindings of a universal's variables that can make its body false. A disjunct
        ``(not (P ...))`` over a static predicate P makes the body true wherever P is false,
        so only the bindings joining those P atoms matter: ``forall ?b2 ?p2 (imply (Pose ?b2
        ?p2) ...)`` costs the Pose atoms, not objects squared."""
        disjuncts = list(_disjuncts(cond.body))  # (imply (and A B) C) is (or (or -A -B) C)
        names = {v.name for v in cond.variables}
        guards = tuple(d.operand for d in disjuncts if type(d) is Not
                       and type(d.operand) is Atom
                       and d.operand.predicate not in self.fluent
                       and d.operand.predicate not in self.derived
                       and any(t in names for t in d.operand.args))
        if not guards:
            return self._quantified(cond.variables, binding)
        return self._existential(Exists(cond.variables, And(guards)), binding)

    def _quantified(self, variables: tuple[TypedName, ...],
                    binding: dict[str, str]) -> Iterator[dict[str, str]]:
        domains = [self.objects_of(v.types) for v in variables]
        for values in itertools.product(*domains):
            inner = dict(binding)
            inner.update(zip((v.name for v in variables), values))
            yield inner

    # relaxed truth ------------------------------------------------------------------------
    # (``type(x) is C`` dispatch, not isinstance: these two are the grounder's inner loop, and
    # the model's classes are never subclassed)
    def holds(self, cond: Condition, binding: dict[str, str]) -> bool:
        """Truth under the relaxation (negative fluent literals assumed satisfiable)."""
        if type(cond) is Atom:
            return (cond.predicate, tuple(binding.get(t, t) for t in cond.args)) in self.reached
        if type(cond) is Not:
            inner = cond.operand
            if type(inner) is Atom:
                if inner.predicate in self.fluent or inner.predicate in self.derived:
                    return True
                return (inner.predicate,
                        tuple(binding.get(t, t) for t in inner.args)) not in self.static_true
            if type(inner) is Equal:
                return binding.get(inner.left, inner.left) != binding.get(inner.right,
                                                                          inner.right)
        elif type(cond) is And:
            return all(self.holds(c, binding) for c in cond.operands)
        elif type(cond) is Or:
            return any(self.holds(c, binding) for c in cond.operands)
        elif type(cond) is Equal:
            return binding.get(cond.left, cond.left) == binding.get(cond.right, cond.right)
        elif type(cond) is Truth:
            return True
        elif type(cond) is Falsity:
            return False
        elif type(cond) is Exists:
            return any(self.holds(cond.body, b) for b in self._existential(cond, binding))
        elif type(cond) is ForAll:
            return all(self.holds(cond.body, b) for b in self._universal(cond, binding))
        raise TypeError(f"not an NNF condition: {cond!r}")

    # ground formulas ----------------------------------------------------------------------
    def instantiate(self, cond: Condition, binding: dict[str, str]) -> GroundFormula:
        """The ground formula, simplified with static facts and reachability."""
        if type(cond) is Atom:
            atom, positive = cond, True
        elif type(cond) is Not and type(cond.operand) is Atom:
            atom, positive = cond.operand, False
        elif type(cond) is And:
            return conjoin(self.instantiate(c, binding) for c in cond.operands)
        elif type(cond) is Or:
            return disjoin(self.instantiate(c, binding) for c in cond.operands)
        elif type(cond) is Not and type(cond.operand) is Equal:
            inner = cond.operand
            return binding.get(inner.left, inner.left) != binding.get(inner.right, inner.right)
        elif type(cond) is Equal:
            return binding.get(cond.left, cond.left) == binding.get(cond.right, cond.right)
        elif type(cond) is Truth:
            return True
        elif type(cond) is Falsity:
            return False
        elif type(cond) is ForAll:
            return conjoin(self.instantiate(cond.body, b)
                           for b in self._universal(cond, binding))
        elif type(cond) is Exists:
            return disjoin(self.instantiate(cond.body, b)
                           for b in self._existential(cond, binding))
        else:
            raise TypeError(f"not an NNF condition: {cond!r}")
        # a literal: decided by the static facts for a static predicate, false when its atom
        # is unreachable (true when negated)
        key = (atom.predicate, tuple(binding.get(t, t) for t in atom.args))
        if atom.predicate not in self.fluent and atom.predicate not in self.derived:
            return (key in self.static_true) == positive
        if key not in self.reached:
            return not positive
        return Lit(key, positive)

    # pass 2: relaxed reachability -----------------------------------------------------------
    def relax(self) -> Reachability:
        """Pass 2: the relaxed fixpoint, and the accepted bindings of every schema."""
        accepted: dict[int, dict[tuple[str, ...], dict[str, str]]] = defaultdict(dict)
        pending: list[tuple[_EffectEntry, dict[str, str]]] = []  # from earlier rounds
        added: list[tuple[_EffectEntry, dict[str, str]]] = []  # this round's
        rounds = 0
        candidates = 0
        tried = 0  # bindings enumerated, accepted before or not: the work between two looks
        changed = True
        # semi-naive in the coarse: a schema is looked at again only when a predicate its
        # precondition reads got new atoms in the last round (a timestep rewrite needs one
        # round per timestep; re-testing every rejected binding each round was 7x slower there)
        fresh: set[str] | None = None
        starts: dict[str, int] = {}  # fresh predicate -> its first atom reached last round
        while changed:
            changed = False
            rounds += 1
            new_atoms: list[Key] = []
            for index, schema in enumerate(self.schemas):
                if fresh is not None and schema.depends.isdisjoint(fresh):
                    continue
                done = accepted[index]
                # semi-naive: only bindings that use a new atom can be new, unless a new atom
                # can satisfy the precondition outside the join; worth it when the new atoms
                # are the smaller part (one clock atom a round), not in the first rounds
                delta = (starts if fresh is not None and self.semi_naive
                         and schema.loose.isdisjoint(fresh) and all(
                             2 * starts[p] >= len(self.by_predicate[p])
                             for p in schema.depends & fresh) else None)
                for binding in self.bindings(schema, delta):
                    tried += 1
                    if not tried % _DEADLINE_BATCH:
                        self.check_deadline()
                    args = tuple(binding[p.name] for p in schema.parameters)
                    if args in done:
                        continue
                    candidates += 1
                    if not self.holds(schema.precondition, binding):
                        continue
                    done[args] = binding
                    if schema.is_axiom:
                        new_atoms.append((schema.name, args))
                        continue
                    for entry in schema.effects:
                        if entry.add:
                            added.append((entry, binding))
            still_pending: list[tuple[_EffectEntry, dict[str, str]]] = []
            recheck = added  # this round's entries, and the older ones whose inputs grew
            for entry, binding in pending:
                if fresh is not None and entry.depends.isdisjoint(fresh):
                    still_pending.append((entry, binding))  # nothing it reads is new
                else:
                    recheck.append((entry, binding))
            self.check_deadline()
            for entry, binding in recheck:
                fired_all = True
                for inner in self._quantified(entry.variables, binding):
                    if self.holds(entry.condition, inner):
                        new_atoms.append((entry.atom.predicate,
                                          tuple(inner.get(t, t) for t in entry.atom.args)))
                    else:
                        fired_all = False
                if not fired_all:
                    still_pending.append((entry, binding))
            pending, added = still_pending, []
            fresh = set()
            starts = {}
            for key in new_atoms:
                if key not in self.reached:
                    if key[0] not in starts:
                        starts[key[0]] = len(self.by_predicate[key[0]])
                    self.reached.add(key)
                    self._append(key)
                    fresh.add(key[0])
                    changed = True
        return Reachability(accepted, rounds, candidates, tried)

    def check_deadline(self) -> None:
        if self.deadline is not None and time.monotonic() > self.deadline:
            raise GroundingTimeout(f"grounding {self.problem.name!r} of domain "
                                   f"{self.domain.name!r} ran past its deadline")

    def cost(self, schema: _Schema, binding: dict[str, str]) -> float:
        if not self.problem.uses_action_costs:
            return 1.0
        total = 0.0
        for amount in schema.costs:
            if isinstance(amount, FunctionTerm):
                term = FunctionTerm(amount.name, tuple(binding.get(t, t) for t in amount.args))
                if term not in self.numeric:
                    raise GroundingError(
                        f"action {schema.name} {' '.join(binding.values())}: cost "
                        f"({term.name} {' '.join(term.args)}) has no value in :init")
                total += self.numeric[term]
            else:
                total += float(amount)
        return total


# --------------------------------------------------------------------------- compilation


Literals = tuple[tuple[Key, ...], tuple[Key, ...]]  # (positive, negative)


class RawRule(NamedTuple):
    """An axiom rule over atom keys: ``head`` holds when ``pos`` hold and ``neg`` do not."""

    head: Key
    pos: tuple[Key, ...]
    neg: tuple[Key, ...]


class _Compiler:
    """Turns ground formulas into literal conjunctions, adding auxiliary axioms for ``or``."""

    def __init__(self) -> None:
        self.aux: dict[GroundFormula, Key] = {}
        self.rules: list[RawRule] = []

    def literals(self, formula: GroundFormula) -> Literals:
        """``formula`` must not be the constant False (the caller drops such parts)."""
        if formula is True:
            return (), ()
        pos: list[Key] = []
        neg: list[Key] = []
        for part in (formula.parts if type(formula) is FAnd else (formula,)):
            if type(part) is Lit:
                (pos if part.positive else neg).append(part.atom)
            elif type(part) is FOr:
                pos.append(self.disjunction(part))
            else:  # the grounder's formulas are in negation normal form, flattened
                raise TypeError(f"not a literal or a disjunction: {part!r}")
        return tuple(dict.fromkeys(pos)), tuple(dict.fromkeys(neg))

    def disjunction(self, formula: FOr[Key]) -> Key:
        key = self.aux.get(formula)
        if key is None:
            key = (f"{AUX_PREFIX}{len(self.aux)}", ())
            self.aux[formula] = key
            for part in formula.parts:
                pos, neg = self.literals(part)
                self.rules.append(RawRule(key, pos, neg))
        return key

    def rule(self, head: Key, formula: GroundFormula) -> None:
        """Axiom rules for ``head :- formula`` (a top-level disjunction gives one rule each)."""
        if formula is False:
            return
        for part in (formula.parts if type(formula) is FOr else (formula,)):
            pos, neg = self.literals(part)
            self.rules.append(RawRule(head, pos, neg))


# --------------------------------------------------------------------------- pass records


class Reachability(NamedTuple):
    """Pass 2's result: per schema index the accepted bindings (by argument tuple)."""

    accepted: dict[int, dict[tuple[str, ...], dict[str, str]]]
    rounds: int
    candidates: int
    enumerated: int = 0  # bindings the joins produced, accepted before or not



class RawEffect(NamedTuple):
    """A conditional effect over atom keys (its condition compiled to literals)."""

    condition: Literals
    add: tuple[Key, ...]
    delete: tuple[Key, ...]


class RawAction(NamedTuple):
    """A ground action over atom keys, before constant pruning and fact indexing."""

    name: str
    args: tuple[str, ...]
    pre: Literals
    add: tuple[Key, ...]
    delete: tuple[Key, ...]
    conditional: tuple[RawEffect, ...]
    cost: float


class Instantiated(NamedTuple):
    """Passes 3 and 4's result: actions, axiom rules and goal as literals over atom keys."""

    actions: tuple[RawAction, ...]
    rules: tuple[RawRule, ...]
    goal: Literals
    aux: tuple[Key, ...]  # auxiliary facts, in creation order
    false_aux: Key | None  # the auxiliary fact of the empty disjunction, if made


class Pruned(NamedTuple):
    """Pass 5's first half: :class:`Instantiated` without the constant atoms."""

    actions: tuple[RawAction, ...]
    rules: tuple[RawRule, ...]
    goal: Literals
    constant: frozenset[Key]  # fluent atoms true initially and never deleted
    aux: tuple[Key, ...]  # auxiliary facts, in creation order


class _PassClock:
    """Wall time per grounding pass, in order (Fast Downward's translator reports its own
    passes the same way), and the deadline shared by all of them."""

    def __init__(self) -> None:
        self.times: dict[str, float] = {}
        self._start = time.perf_counter()

    def lap(self, name: str) -> None:
        now = time.perf_counter()
        self.times[name] = now - self._start
        self._start = now


# --------------------------------------------------------------------------- the passes


def ground(domain: Domain, problem: Problem, *, deadline: float | None = None) -> GroundTask:
    """Ground ``problem`` of ``domain`` into a :class:`GroundTask`.

    ``deadline`` is a :func:`time.monotonic` instant: past it the grounder stops between two
    batches of candidates and raises :class:`~coast_z3.errors.GroundingTimeout` (COAST's
    timestep rewrite can take longer to ground than the whole time limit)."""
    start = time.perf_counter()
    clock = _PassClock()
    strata = stratify(domain)
    grounder = _Grounder(domain, problem, deadline)
    clock.lap("normalize")
    reach = grounder.relax()
    clock.lap("relax")
    inst = _instantiate(grounder, reach, problem)
    clock.lap("instantiate")
    pruned = _prune_constants(grounder, inst)
    clock.lap("prune")
    task = _index(domain, problem, grounder, pruned, strata)
    clock.lap("index")
    stats = GroundingStats(
        reachable_atoms=len(grounder.reached),
        candidate_actions=reach.candidates,
        relaxation_rounds=reach.rounds,
        static_atoms=len(grounder.static_true),
        constant_atoms=len(task.static_atoms) - len(grounder.static_true),
        aux_facts=len(pruned.aux),
        time_s=time.perf_counter() - start,
        pass_times=clock.times,
        bindings_enumerated=reach.enumerated,
    )
    object.__setattr__(task, "stats", stats)
    return task


def _instantiate(grounder: _Grounder, reach: Reachability, problem: Problem) -> Instantiated:
    """Passes 3 and 4: ground formulas of every accepted binding, compiled to literals."""
    compiler = _Compiler()
    actions: list[RawAction] = []
    checked = 0
    for index, schema in enumerate(grounder.schemas):
        for args, binding in sorted(reach.accepted[index].items()):
            checked += 1
            if not checked % _DEADLINE_BATCH:
                grounder.check_deadline()
            formula = grounder.instantiate(schema.precondition, binding)
            if formula is False:
                continue
            if schema.is_axiom:
                compiler.rule((schema.name, args), formula)
                continue
            pre = compiler.literals(formula)
            unconditional_add: list[Key] = []
            unconditional_del: list[Key] = []
            conditional: dict[Literals, tuple[list[Key], list[Key]]] = {}
            for entry in schema.effects:
                for inner in grounder._quantified(entry.variables, binding):
                    key = (entry.atom.predicate, tuple(inner.get(t, t) for t in entry.atom.args))
                    if not entry.add and key not in grounder.reached:
                        continue  # deleting an atom that is never true changes nothing
                    condition = grounder.instantiate(entry.condition, inner)
                    if condition is False:
                        continue
                    if condition is True:
                        (unconditional_add if entry.add else unconditional_del).append(key)
                    else:
                        lits = compiler.literals(condition)
                        adds, dels = conditional.setdefault(lits, ([], []))
                        (adds if entry.add else dels).append(key)
            effects = tuple(RawEffect(lits, tuple(adds), tuple(dels))
                            for lits, (adds, dels) in conditional.items()) if conditional else ()
            actions.append(RawAction(schema.name, args, pre, tuple(unconditional_add),
                                     tuple(unconditional_del), effects,
                                     grounder.cost(schema, binding)))

    goal = grounder.instantiate(to_nnf(problem.goal), {})
    if goal is False:
        goal_literals: Literals = ((compiler.disjunction(FOr(())),), ())
    else:
        goal_literals = compiler.literals(goal)
    return Instantiated(tuple(actions), tuple(compiler.rules), goal_literals,
                        tuple(compiler.aux.values()), compiler.aux.get(FOr(())))


def _prune_constants(grounder: _Grounder, inst: Instantiated) -> Pruned:
    """Pass 5, first half: fluent atoms that are true initially and never deleted are
    constant; they leave every literal (a condition needing one false is dropped)."""
    deleted: set[Key] = set()
    for action in inst.actions:
        deleted.update(action.delete)
        for effect in action.conditional:
            deleted.update(effect.delete)
    constant = frozenset(k for k in grounder.init_fluent if k not in deleted)
    if not constant:  # nothing to prune (every effect adds or deletes something already)
        return Pruned(inst.actions, inst.rules, inst.goal, constant, inst.aux)

    def keep(literals: Literals) -> Literals | None:
        pos, neg = literals
        if any(k in constant for k in neg):
            return None
        return tuple(k for k in pos if k not in constant), neg

    actions: list[RawAction] = []
    for action in inst.actions:
        kept = keep(action.pre)
        if kept is None:
            continue
        effects: list[RawEffect] = []
        for effect in action.conditional:
            klits = keep(effect.condition)
            if klits is None:
                continue
            cadds = tuple(k for k in effect.add if k not in constant)
            if not cadds and not effect.delete:
                continue
            effects.append(RawEffect(klits, cadds, effect.delete))
        actions.append(RawAction(action.name, action.args, kept,
                                 tuple(k for k in action.add if k not in constant),
                                 action.delete, tuple(effects), action.cost))
    rules: list[RawRule] = []
    for rule in inst.rules:
        kept = keep((rule.pos, rule.neg))
        if kept is not None:
            rules.append(RawRule(rule.head, kept[0], kept[1]))
    aux = inst.aux
    goal = keep(inst.goal)
    if goal is None:  # the goal needs a constant atom false: the empty disjunction
        false_aux = inst.false_aux
        if false_aux is None:
            false_aux = (f"{AUX_PREFIX}{len(aux)}", ())
            aux += (false_aux,)
        goal = ((false_aux,), ())
    return Pruned(tuple(actions), tuple(rules), goal, constant, aux)


def _index(domain: Domain, problem: Problem, grounder: _Grounder, pruned: Pruned,
           strata: dict[str, int]) -> GroundTask:
    """Pass 5, second half: facts indexed (basic facts first, sorted, then derived, then
    auxiliary), axioms layered by stratum, the :class:`GroundTask` built."""
    actions_raw, rules, goal_kept, constant = (pruned.actions, pruned.rules, pruned.goal,
                                               pruned.constant)
    aux_keys = set(pruned.aux)
    derived_keys = {rule.head for rule in rules} | aux_keys
    derived_keys |= {k for rule in rules for k in rule.pos + rule.neg
                     if k[0] in grounder.derived or k[0].startswith(AUX_PREFIX)}
    referenced: set[Key] = set()
    for action in actions_raw:
        referenced.update(action.pre[0], action.pre[1], action.add, action.delete)
        for effect in action.conditional:
            referenced.update(effect.condition[0], effect.condition[1], effect.add,
                              effect.delete)
    for rule in rules:
        referenced.update(rule.pos, rule.neg)
    referenced.update(goal_kept[0], goal_kept[1])
    derived_keys |= {k for k in referenced if k[0] in grounder.derived or
                     k[0].startswith(AUX_PREFIX)}
    basic = sorted(k for k in referenced | (grounder.init_fluent - constant)
                   if k not in derived_keys)
    aux_order = {key: i for i, key in enumerate(pruned.aux)}
    derived_sorted = sorted(k for k in derived_keys if not k[0].startswith(AUX_PREFIX)) + \
        sorted((k for k in derived_keys if k[0].startswith(AUX_PREFIX)),
               key=aux_order.__getitem__)
    keys = basic + derived_sorted
    index = {key: i for i, key in enumerate(keys)}

    def ids(items: Iterable[Key]) -> tuple[int, ...]:
        return tuple(sorted({index[k] for k in items}))

    actions = tuple(
        GroundAction(
            name=a.name, args=a.args, pre_pos=ids(a.pre[0]), pre_neg=ids(a.pre[1]),
            add=ids(a.add), delete=ids(a.delete),
            conditional=tuple(ConditionalEffect(ids(e.condition[0]), ids(e.condition[1]),
                                                ids(e.add), ids(e.delete))
                              for e in a.conditional),
            cost=a.cost)
        for a in actions_raw)
    axioms = tuple(GroundAxiom(index[r.head], ids(r.pos), ids(r.neg)) for r in rules)

    # strata of ground derived facts: domain predicates from the lifted stratification,
    # auxiliary facts from their bodies (after every fact they depend on)
    fact_stratum: dict[int, int] = {index[k]: strata.get(k[0], 0) for k in derived_sorted}
    changed = True
    rounds = 0
    while changed and rounds <= len(derived_sorted) + 1:
        changed = False
        rounds += 1
        for axiom in axioms:
            head = axiom.head
            if not keys[head][0].startswith(AUX_PREFIX):
                continue
            need = max([fact_stratum[f] for f in axiom.body_pos if f in fact_stratum] +
                       [fact_stratum[f] + 1 for f in axiom.body_neg if f in fact_stratum] + [0])
            if need > fact_stratum[head]:
                fact_stratum[head] = need
                changed = True
    layers: dict[int, list[int]] = defaultdict(list)
    for i, axiom in enumerate(axioms):
        layers[fact_stratum[axiom.head]].append(i)
    axiom_layers = tuple(tuple(layers[s]) for s in sorted(layers))

    facts = tuple(Atom(p, a) for p, a in keys)
    static = frozenset(Atom(p, a) for p, a in grounder.static_true | constant)
    return GroundTask(
        domain_name=domain.name,
        problem_name=problem.name,
        facts=facts,
        derived=frozenset(index[k] for k in derived_sorted),
        init=frozenset(index[k] for k in grounder.init_fluent - constant),
        goal_pos=ids(goal_kept[0]),
        goal_neg=ids(goal_kept[1]),
        actions=actions,
        axioms=axioms,
        axiom_layers=axiom_layers,
        static_atoms=static,
        objects=domain.constants + tuple(o for o in problem.objects
                                         if o.name not in {c.name for c in domain.constants}),
        uses_costs=problem.uses_action_costs,
        fact_index={atom: i for i, atom in enumerate(facts)},
        type_parents=grounder.parents,
        domain=domain,
        problem=problem,
    )
