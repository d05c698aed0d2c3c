"""The ground task: integer-indexed facts, actions and axioms, ready for search or SAT encoding.

Semantics (the same as Fast Downward's after translation, minus the finite-domain variables):

* A *state* is the set of true basic facts; derived facts are computed from it by the axioms,
  stratum by stratum, each stratum to its least fixpoint (negation-as-failure on lower strata).
* An action is applicable when every ``pre_pos`` fact is true and every ``pre_neg`` fact is false
  (either kind may be derived). Applying it first evaluates every conditional effect's condition
  in the old state, then deletes, then adds (an atom both deleted and added stays true).
* The goal holds when every ``goal_pos`` fact is true and every ``goal_neg`` fact is false.

Static atoms (true in every reachable state) are not facts: they are in ``static_atoms``, so
constraints written over static predicates can still be evaluated. Auxiliary derived facts
(named ``@aux<N>``) stand for disjunctive sub-formulas of preconditions, goals and conditions.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

from .model import OBJECT, Atom, Domain, Problem, TypedName, is_subtype

AUX_PREFIX = "@aux"


@dataclass(frozen=True, slots=True)
class ConditionalEffect:
    cond_pos: tuple[int, ...]
    cond_neg: tuple[int, ...]
    add: tuple[int, ...]
    delete: tuple[int, ...]


@dataclass(frozen=True, slots=True)
class GroundAction:
    name: str
    args: tuple[str, ...]
    pre_pos: tuple[int, ...]
    pre_neg: tuple[int, ...]
    add: tuple[int, ...]
    delete: tuple[int, ...]
    conditional: tuple[ConditionalEffect, ...] = ()
    cost: float = 1.0

    def __str__(self) -> str:
        return "(" + " ".join((self.name,) + self.args) + ")"


@dataclass(frozen=True, slots=True)
class GroundAxiom:
    """``head`` becomes true when every ``body_pos`` fact is true and every ``body_neg`` false."""

    head: int
    body_pos: tuple[int, ...]
    body_neg: tuple[int, ...]


@dataclass(frozen=True, slots=True)
class GroundingStats:
    reachable_atoms: int
    candidate_actions: int
    relaxation_rounds: int
    static_atoms: int
    constant_atoms: int
    aux_facts: int
    time_s: float
    # wall time per grounding pass, in pass order (see coast_z3.pddl.ground)
    pass_times: Mapping[str, float] = field(default_factory=dict)
    # bindings the relaxation's joins produced (the pass's work; candidate_actions counts
    # the new ones only)
    bindings_enumerated: int = 0


@dataclass(frozen=True, eq=False)
class GroundTask:
    """A grounded planning task. Identity equality: tasks are large and compared by object."""

    domain_name: str
    problem_name: str
    facts: tuple[Atom, ...]
    derived: frozenset[int]
    init: frozenset[int]
    goal_pos: tuple[int, ...]
    goal_neg: tuple[int, ...]
    actions: tuple[GroundAction, ...]
    axioms: tuple[GroundAxiom, ...]
    axiom_layers: tuple[tuple[int, ...], ...]
    static_atoms: frozenset[Atom]
    objects: tuple[TypedName, ...]
    uses_costs: bool
    stats: GroundingStats | None = None
    fact_index: Mapping[Atom, int] = field(default_factory=dict, repr=False)
    type_parents: Mapping[str, str | None] = field(default_factory=dict, repr=False)
    # the lifted model it was ground from, for backends that plan on PDDL (Fast Downward)
    domain: Domain | None = field(default=None, repr=False, compare=False)
    problem: Problem | None = field(default=None, repr=False, compare=False)
    _objects_of: dict[tuple[str, ...], tuple[str, ...]] = field(default_factory=dict,
                                                                repr=False, compare=False)

    def is_subtype(self, sub: str, sup: str) -> bool:
        return sup == OBJECT or is_subtype(self.type_parents, sub, sup)

    def objects_of(self, types: tuple[str, ...]) -> tuple[str, ...]:
        """Objects (and constants) of any of ``types``, subtypes included, sorted by name."""
        result = self._objects_of.get(types)
        if result is None:
            result = tuple(sorted(
                o.name for o in self.objects
                if any(self.is_subtype(own, t) for own in o.types for t in types)))
            self._objects_of[types] = result
        return result

    @property
    def num_facts(self) -> int:
        return len(self.facts)

    def fact_id(self, atom: Atom) -> int | None:
        return self.fact_index.get(atom)

    def fact_name(self, fact: int) -> str:
        return str(self.facts[fact])

    def holds(self, atom: Atom, state: Iterable[int]) -> bool:
        """Truth of a ground atom in ``state`` (a set of fact ids with axioms already applied)."""
        index = self.fact_index.get(atom)
        if index is None:
            return atom in self.static_atoms
        return index in set(state)

    # Set-based successor semantics, used by search and by tests as the reference semantics.
    def close(self, basic: Iterable[int]) -> frozenset[int]:
        """The state with its derived facts: ``basic`` plus the axioms' consequences."""
        state = {f for f in basic if f not in self.derived}
        for layer in self.axiom_layers:
            changed = True
            while changed:
                changed = False
                for index in layer:
                    axiom = self.axioms[index]
                    if axiom.head in state:
                        continue
                    if all(f in state for f in axiom.body_pos) and not any(
                            f in state for f in axiom.body_neg):
                        state.add(axiom.head)
                        changed = True
        return frozenset(state)

    def applicable(self, action: GroundAction, state: frozenset[int]) -> bool:
        return all(f in state for f in action.pre_pos) and not any(
            f in state for f in action.pre_neg)

    def apply(self, action: GroundAction, state: frozenset[int]) -> frozenset[int]:
        """Successor of a closed state (derived facts recomputed)."""
        adds = set(action.add)
        deletes = set(action.delete)
        for effect in action.conditional:
            if all(f in state for f in effect.cond_pos) and not any(
                    f in state for f in effect.cond_neg):
                adds.update(effect.add)
                deletes.update(effect.delete)
        basic = (set(state) - self.derived - deletes) | adds
        return self.close(basic)

    def goal_reached(self, state: frozenset[int]) -> bool:
        return all(f in state for f in self.goal_pos) and not any(
            f in state for f in self.goal_neg)

    def initial_state(self) -> frozenset[int]:
        return self.close(self.init)
