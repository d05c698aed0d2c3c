"""Ground formulas: one small, frozen, hashable language for the grounder and the constraint
compiler.

A formula is ``True``, ``False`` (Python's booleans: constants are tested by identity, which is
the cheapest test in the grounder's inner loop), a literal :class:`Lit` (an atom with a
polarity), a :class:`Not` above a compound formula, or an :class:`And` / :class:`Or` of parts.
The atom of a literal is whatever the producer indexes by: the grounder's ``(predicate,
args)`` key, the constraint compiler's :class:`StepFact` (a fact id in the current or the
successor state).

Build formulas with the smart constructors :func:`conjoin`, :func:`disjoin` and
:func:`negate`: they fold the constants, flatten nested parts of the same kind, drop
duplicate parts and never wrap a single part, so equal formulas are built equal (the grounder
shares one auxiliary fact per distinct disjunction, the SAT encoder one Tseitin variable per
formula and step). The classes themselves do no simplification: :class:`And` ``(())`` is a
valid (true) formula, and the constraint encoder rebuilds simplified formulas part by part.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterable, Iterator
from dataclasses import dataclass
from typing import Generic, NamedTuple, TypeVar, final

A = TypeVar("A", bound=Hashable)


@final
@dataclass(frozen=True, slots=True)
class Lit(Generic[A]):
    """The atom ``atom`` (``positive``) or its negation."""

    atom: A
    positive: bool = True


@final
@dataclass(frozen=True, slots=True)
class Not(Generic[A]):
    """The negation of a compound formula (a literal is negated by its polarity)."""

    operand: Formula[A]


@final
@dataclass(frozen=True, slots=True)
class And(Generic[A]):
    parts: tuple[Formula[A], ...]


@final
@dataclass(frozen=True, slots=True)
class Or(Generic[A]):
    parts: tuple[Formula[A], ...]


Formula = bool | Lit[A] | Not[A] | And[A] | Or[A]


class StepFact(NamedTuple):
    """The constraint compiler's atom: fact ``fact`` in the state ``offset`` steps ahead
    (0: the current state, 1: the successor, for constraints over transitions)."""

    fact: int
    offset: int = 0


def _junction(parts: Iterable[Formula[A]], kind: type, absorbing: bool) -> Formula[A]:
    """``kind`` (And or Or) of ``parts``, simplified: nested ones of the same kind are
    flattened, the neutral constant dropped, duplicates removed; the absorbing constant
    (False for And, True for Or) ends it at once, without consuming the rest."""
    out: list[Formula[A]] = []
    for part in parts:
        if part is absorbing:
            return absorbing
        if part is (not absorbing):
            continue
        if type(part) is kind and isinstance(part, (And, Or)):
            out.extend(part.parts)
        else:
            out.append(part)
    if not out:
        return not absorbing
    if len(out) == 1:
        return out[0]
    unique = tuple(dict.fromkeys(out))
    return unique[0] if len(unique) == 1 else kind(unique)


def conjoin(parts: Iterable[Formula[A]]) -> Formula[A]:
    """The conjunction of ``parts``, simplified. Stops consuming ``parts`` at the first
    ``False`` (the grounder passes generators over quantifier bindings)."""
    return _junction(parts, And, False)


def disjoin(parts: Iterable[Formula[A]]) -> Formula[A]:
    """The disjunction of ``parts``, simplified; stops at the first ``True``."""
    return _junction(parts, Or, True)


def negate(x: Formula[A]) -> Formula[A]:
    """``not x``: constants flip, a literal flips its polarity, a double negation cancels."""
    if x is True or x is False:
        return not x
    if type(x) is Lit:
        return Lit(x.atom, not x.positive)
    if type(x) is Not:
        return x.operand
    return Not(x)


def literals(x: Formula[A]) -> Iterator[Lit[A]]:
    """Every literal occurrence of ``x``, left to right."""
    if x is True or x is False:
        return
    if type(x) is Lit:
        yield x
    elif type(x) is Not:
        yield from literals(x.operand)
    else:
        for part in x.parts:  # an And or an Or
            yield from literals(part)


def evaluate(x: Formula[A], value: Callable[[A], bool]) -> bool:
    """Truth of ``x`` when each atom ``a`` has truth ``value(a)``."""
    if x is True or x is False:
        return x
    if type(x) is Lit:
        return bool(value(x.atom)) is x.positive
    if type(x) is Not:
        return not evaluate(x.operand, value)
    if type(x) is And:
        return all(evaluate(y, value) for y in x.parts)
    return any(evaluate(y, value) for y in x.parts)


__all__ = ["And", "Formula", "Lit", "Not", "Or", "StepFact", "conjoin", "disjoin", "evaluate",
           "literals", "negate"]
