"""The lifted PDDL model: frozen, slotted dataclasses.

Names are lower-case (PDDL is case-insensitive; the reader normalises). A *term* is a plain
string: a variable when it starts with ``?``, otherwise an object or constant name. Conditions
form a tree of :class:`Atom`, :class:`Equal`, :class:`Not`, :class:`And`, :class:`Or`,
:class:`Imply`, :class:`Exists`, :class:`ForAll`, :class:`Truth` and :class:`Falsity`; effects
a tree of :class:`Add`, :class:`Delete`, :class:`When`, :class:`ForAllEffect`,
:class:`AndEffect` and :class:`IncreaseCost`.

Atoms are the hot type (hashed millions of times while grounding), so they cache their hash;
the cache is excluded from equality and rebuilt when unpickled.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

OBJECT = "object"


def is_variable(term: str) -> bool:
    """True for a PDDL variable (``?x``), false for an object or constant name."""
    return term.startswith("?")


def is_subtype(parents: Mapping[str, str | None], sub: str, sup: str) -> bool:
    """Whether type ``sub`` is ``sup`` or below it in the ``parents`` map (child -> parent).
    The walk is bounded, so a cyclic map (reported by the parser) cannot hang it."""
    current: str | None = sub
    for _ in range(len(parents) + 1):
        if current is None:
            return False
        if current == sup:
            return True
        current = parents.get(current)
    return False


def bind_terms(terms: Sequence[str | None], values: Sequence[str],
               binding: Mapping[str, str]) -> dict[str, str] | None:
    """``binding`` extended so that ``terms`` match ``values`` position by position, or None.
    A variable binds (or must equal its binding), a name must be equal, None matches anything.
    """
    result = dict(binding)
    for term, value in zip(terms, values):
        if term is None:
            continue
        if term.startswith("?"):
            if result.setdefault(term, value) != value:
                return None
        elif term != value:
            return None
    return result


# --------------------------------------------------------------------------- declarations


@dataclass(frozen=True, slots=True)
class TypedName:
    """A typed parameter, variable, object or constant: ``?x - block`` or ``b1 - block``.

    ``types`` has one entry for a plain type and several for ``(either t1 t2 ...)``.
    """

    name: str
    types: tuple[str, ...] = (OBJECT,)


@dataclass(frozen=True, slots=True)
class Type:
    """A declared type and its direct supertype (``object`` is the root and has none)."""

    name: str
    parent: str | None = OBJECT


@dataclass(frozen=True, slots=True)
class Predicate:
    """A predicate declaration; derived predicates are declared here too and defined by axioms."""

    name: str
    parameters: tuple[TypedName, ...] = ()

    @property
    def arity(self) -> int:
        return len(self.parameters)


@dataclass(frozen=True, slots=True)
class Function:
    """A numeric function (only for action costs: ``(total-cost)`` and per-object costs)."""

    name: str
    parameters: tuple[TypedName, ...] = ()

    @property
    def arity(self) -> int:
        return len(self.parameters)


# --------------------------------------------------------------------------- conditions


@dataclass(frozen=True, slots=True, eq=False)
class Atom:
    """``(predicate arg ...)``: a literal's atom; ground when no argument is a variable."""

    predicate: str
    args: tuple[str, ...] = ()
    _hash: int = field(init=False, repr=False, compare=False, default=0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_hash", hash(("Atom", self.predicate, self.args)))

    def __hash__(self) -> int:
        return self._hash

    def __eq__(self, other: object) -> bool:
        return (
            type(other) is Atom
            and self._hash == other._hash
            and self.predicate == other.predicate
            and self.args == other.args
        )

    def __str__(self) -> str:
        return "(" + " ".join((self.predicate,) + self.args) + ")"

    def __getstate__(self):
        return (self.predicate, self.args)

    def __setstate__(self, state):
        object.__setattr__(self, "predicate", state[0])
        object.__setattr__(self, "args", state[1])
        object.__setattr__(self, "_hash", hash(("Atom", state[0], state[1])))


@dataclass(frozen=True, slots=True)
class Truth:
    """The empty conjunction ``(and)``: always true."""


@dataclass(frozen=True, slots=True)
class Falsity:
    """The empty disjunction ``(or)``: never true."""


@dataclass(frozen=True, slots=True)
class Equal:
    """``(= t1 t2)``: the two terms denote the same object."""

    left: str
    right: str


@dataclass(frozen=True, slots=True)
class Not:
    operand: Condition


@dataclass(frozen=True, slots=True)
class And:
    operands: tuple[Condition, ...]


@dataclass(frozen=True, slots=True)
class Or:
    operands: tuple[Condition, ...]


@dataclass(frozen=True, slots=True)
class Imply:
    antecedent: Condition
    consequent: Condition


@dataclass(frozen=True, slots=True)
class Exists:
    variables: tuple[TypedName, ...]
    body: Condition


@dataclass(frozen=True, slots=True)
class ForAll:
    variables: tuple[TypedName, ...]
    body: Condition


Condition = Atom | Truth | Falsity | Equal | Not | And | Or | Imply | Exists | ForAll

# --------------------------------------------------------------------------- effects


@dataclass(frozen=True, slots=True)
class FunctionTerm:
    """``(name arg ...)`` used as a number: a cost function applied to terms."""

    name: str
    args: tuple[str, ...] = ()


@dataclass(frozen=True, slots=True)
class Add:
    atom: Atom


@dataclass(frozen=True, slots=True)
class Delete:
    atom: Atom


@dataclass(frozen=True, slots=True)
class When:
    """Conditional effect: ``effect`` happens when ``condition`` holds in the state before."""

    condition: Condition
    effect: Effect


@dataclass(frozen=True, slots=True)
class ForAllEffect:
    variables: tuple[TypedName, ...]
    effect: Effect


@dataclass(frozen=True, slots=True)
class AndEffect:
    effects: tuple[Effect, ...]


@dataclass(frozen=True, slots=True)
class IncreaseCost:
    """``(increase (total-cost) amount)``: the action-costs requirement's only numeric effect."""

    amount: float | FunctionTerm
    target: FunctionTerm = FunctionTerm("total-cost")


Effect = Add | Delete | When | ForAllEffect | AndEffect | IncreaseCost


def effect_atoms(effect: Effect, bound: frozenset[str] = frozenset()
                 ) -> list[tuple[Atom, frozenset[str]]]:
    """The atoms ``effect`` adds or deletes (inside conditional and universal effects), each
    with the variables a ``forall`` binds around it: those can be any object."""
    if isinstance(effect, (Add, Delete)):
        return [(effect.atom, bound)]
    if isinstance(effect, When):
        return effect_atoms(effect.effect, bound)
    if isinstance(effect, ForAllEffect):
        return effect_atoms(effect.effect, bound | {v.name for v in effect.variables})
    if isinstance(effect, AndEffect):
        return [pair for e in effect.effects for pair in effect_atoms(e, bound)]
    return []  # a cost increase changes no fact

# --------------------------------------------------------------------------- domain and problem


@dataclass(frozen=True, slots=True)
class Action:
    name: str
    parameters: tuple[TypedName, ...]
    precondition: Condition
    effect: Effect


@dataclass(frozen=True, slots=True)
class Axiom:
    """A derived predicate's rule: ``(:derived (name ?p ...) condition)``."""

    name: str
    parameters: tuple[TypedName, ...]
    condition: Condition


@dataclass(frozen=True, slots=True)
class Domain:
    name: str
    requirements: tuple[str, ...] = ()
    types: tuple[Type, ...] = ()
    constants: tuple[TypedName, ...] = ()
    predicates: tuple[Predicate, ...] = ()
    functions: tuple[Function, ...] = ()
    actions: tuple[Action, ...] = ()
    axioms: tuple[Axiom, ...] = ()

    def predicate(self, name: str) -> Predicate | None:
        for predicate in self.predicates:
            if predicate.name == name:
                return predicate
        return None

    def action(self, name: str) -> Action | None:
        for action in self.actions:
            if action.name == name:
                return action
        return None

    def require_action(self, name: str) -> Action:
        """The action ``name``; a KeyError naming it when the domain has none."""
        action = self.action(name)
        if action is None:
            raise KeyError(f"domain {self.name!r} has no action {name!r}")
        return action

    @property
    def derived_predicates(self) -> frozenset[str]:
        return frozenset(axiom.name for axiom in self.axioms)

    def supertypes(self) -> dict[str, str | None]:
        """Map each type to its parent (``object`` maps to None)."""
        parents: dict[str, str | None] = {OBJECT: None}
        for declared in self.types:
            if declared.name != OBJECT:
                parents[declared.name] = declared.parent
        return parents


@dataclass(frozen=True, slots=True)
class Metric:
    """``(:metric minimize|maximize expression)``; only ``(total-cost)`` is meaningful here."""

    direction: str
    expression: FunctionTerm


@dataclass(frozen=True, slots=True)
class Problem:
    name: str
    domain_name: str
    objects: tuple[TypedName, ...] = ()
    init: tuple[Atom, ...] = ()
    init_numeric: tuple[tuple[FunctionTerm, float], ...] = ()
    goal: Condition = Truth()
    metric: Metric | None = None
    requirements: tuple[str, ...] = ()

    @property
    def uses_action_costs(self) -> bool:
        return (
            self.metric is not None
            and self.metric.direction == "minimize"
            and self.metric.expression.name == "total-cost"
        )
