"""The declarative constraint set: frozen, JSON-serialisable data, no solver objects.

Why a data layer between the ``def constraints(c)`` file and the clauses: a file written by a
VLM runs in a sandboxed child process that can only send data back, the same set must compile
to SAT clauses *and* to PDDL for Fast Downward, and the refinement loop adds and removes single
constraints by id. So the file only *describes* constraints; ``coast_z3.constraints.grounding``
and the planners turn them into something a solver understands.

Conditions are trees over the lifted domain. Terms are strings: ``?x`` is a variable, anything
else an object or constant name. Every variable is bound: by the action pattern of a
``Forbid``, by a quantifier, or as one of a constraint's universally quantified ``variables``
(the builder infers their types from where they are used).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar

from ..pddl.model import TypedName

# --------------------------------------------------------------------------- conditions


class Cond:
    """Base of condition nodes; ``&``, ``|`` and ``~`` build conjunctions, disjunctions and
    negations, so constraint files read like the logic they state."""

    __slots__ = ()
    tag: ClassVar[str] = ""

    def __and__(self, other: Cond) -> Cond:
        return AndCond(_flatten(AndCond, (self, _check_cond(other, "&"))))

    def __or__(self, other: Cond) -> Cond:
        return OrCond(_flatten(OrCond, (self, _check_cond(other, "|"))))

    def __invert__(self) -> Cond:
        return NotCond(self)

    def __bool__(self) -> bool:
        raise TypeError("a constraint condition has no truth value here: combine conditions "
                        "with &, |, ~ (not with 'and', 'or', 'not')")


def _check_cond(value: object, op: str) -> Cond:
    if not isinstance(value, Cond):
        raise TypeError(f"cannot combine a condition with {type(value).__name__} using {op}; "
                        "use c.fact(...), c.exists(...) and the like")
    return value


def _flatten(kind: type, items: tuple[Cond, ...]) -> tuple[Cond, ...]:
    out: list[Cond] = []
    for item in items:
        out.extend(item.items if type(item) is kind else (item,))  # type: ignore[attr-defined]
    return tuple(out)


@dataclass(frozen=True, slots=True)
class FactCond(Cond):
    predicate: str
    args: tuple[str, ...]
    tag: ClassVar[str] = "fact"


@dataclass(frozen=True, slots=True)
class EqualCond(Cond):
    left: str
    right: str
    tag: ClassVar[str] = "equal"


@dataclass(frozen=True, slots=True)
class NotCond(Cond):
    body: Cond
    tag: ClassVar[str] = "not"


@dataclass(frozen=True, slots=True)
class AndCond(Cond):
    items: tuple[Cond, ...]
    tag: ClassVar[str] = "and"


@dataclass(frozen=True, slots=True)
class OrCond(Cond):
    items: tuple[Cond, ...]
    tag: ClassVar[str] = "or"


@dataclass(frozen=True, slots=True)
class ExistsCond(Cond):
    variables: tuple[TypedName, ...]
    body: Cond
    tag: ClassVar[str] = "exists"


@dataclass(frozen=True, slots=True)
class ForAllCond(Cond):
    variables: tuple[TypedName, ...]
    body: Cond
    tag: ClassVar[str] = "forall"


@dataclass(frozen=True, slots=True)
class NextCond(Cond):
    """The body evaluated in the successor state (of the action, or of the step)."""

    body: Cond
    tag: ClassVar[str] = "next"


@dataclass(frozen=True, slots=True)
class ConstCond(Cond):
    value: bool
    tag: ClassVar[str] = "const"


def free_variables(cond: Cond | None) -> set[str]:
    if cond is None:
        return set()
    if isinstance(cond, FactCond):
        return {a for a in cond.args if a.startswith("?")}
    if isinstance(cond, EqualCond):
        return {a for a in (cond.left, cond.right) if a.startswith("?")}
    if isinstance(cond, (NotCond, NextCond)):
        return free_variables(cond.body)
    if isinstance(cond, (AndCond, OrCond)):
        return set().union(*(free_variables(x) for x in cond.items)) if cond.items else set()
    if isinstance(cond, (ExistsCond, ForAllCond)):
        return free_variables(cond.body) - {v.name for v in cond.variables}
    return set()


def uses_next(cond: Cond | None) -> bool:
    if cond is None or isinstance(cond, (FactCond, EqualCond, ConstCond)):
        return False
    if isinstance(cond, NextCond):
        return True
    if isinstance(cond, (AndCond, OrCond)):
        return any(uses_next(x) for x in cond.items)
    return uses_next(cond.body)  # type: ignore[attr-defined]


# --------------------------------------------------------------------------- constraints


@dataclass(frozen=True, slots=True)
class ActionPattern:
    """An action name and one entry per parameter: a term, or None for "any value"."""

    name: str
    args: tuple[str | None, ...]

    def __str__(self) -> str:
        return "(" + " ".join([self.name, *(a or "*" for a in self.args)]) + ")"


@dataclass(frozen=True, slots=True)
class Constraint:
    """Fields every constraint has. ``variables`` are universally quantified over every step."""

    id: str
    reason: str = ""
    line: int | None = field(default=None, compare=False)
    variables: tuple[TypedName, ...] = ()
    kind: ClassVar[str] = ""


@dataclass(frozen=True, slots=True)
class Forbid(Constraint):
    """The action is not taken in a state where ``when`` holds (never, if ``when`` is None)."""

    action: ActionPattern = ActionPattern("", ())
    when: Cond | None = None
    kind: ClassVar[str] = "forbid"


@dataclass(frozen=True, slots=True)
class Never(Constraint):
    """``condition`` is false in every state of the plan (a state invariant)."""

    condition: Cond = ConstCond(False)
    kind: ClassVar[str] = "never"


@dataclass(frozen=True, slots=True)
class Always(Constraint):
    """``condition`` is true in every state of the plan."""

    condition: Cond = ConstCond(True)
    kind: ClassVar[str] = "always"


@dataclass(frozen=True, slots=True)
class AtMost(Constraint):
    """In every state, at most ``count`` bindings of ``counted`` satisfy ``condition``."""

    count: int = 0
    counted: tuple[TypedName, ...] = ()
    condition: Cond = ConstCond(True)
    kind: ClassVar[str] = "at_most"


@dataclass(frozen=True, slots=True)
class AtLeast(Constraint):
    """In every state, at least ``count`` bindings of ``counted`` satisfy ``condition``."""

    count: int = 0
    counted: tuple[TypedName, ...] = ()
    condition: Cond = ConstCond(True)
    kind: ClassVar[str] = "at_least"


@dataclass(frozen=True, slots=True)
class Before(Constraint):
    """``second`` is only taken after ``first`` was taken at an earlier step. Variables the
    two patterns share must agree; ``variables`` lists them."""

    first: ActionPattern = ActionPattern("", ())
    second: ActionPattern = ActionPattern("", ())
    kind: ClassVar[str] = "before"


@dataclass(frozen=True, slots=True)
class Z3Callback:
    """A trusted raw-Z3 constraint: ``function(step, view) -> z3.BoolRef``. Not serialisable:
    it exists only in the process that loaded the (trusted) file."""

    id: str
    function: Any = field(compare=False)
    reason: str = ""
    line: int | None = field(default=None, compare=False)
    kind: ClassVar[str] = "z3"


CONSTRAINT_KINDS: dict[str, type[Constraint]] = {
    k.kind: k for k in (Forbid, Never, Always, AtMost, AtLeast, Before)}
CONDITION_TAGS: dict[str, type[Cond]] = {
    k.tag: k for k in (FactCond, EqualCond, NotCond, AndCond, OrCond, ExistsCond, ForAllCond,
                       NextCond, ConstCond)}


@dataclass(frozen=True, slots=True)
class ConstraintSet:
    """What a constraints file means: the constraints in order, plus trusted callbacks."""

    constraints: tuple[Constraint, ...] = ()
    callbacks: tuple[Z3Callback, ...] = ()
    source: str | None = field(default=None, compare=False)
    docstring: str = field(default="", compare=False)
    version: int = 1

    def __len__(self) -> int:
        return len(self.constraints) + len(self.callbacks)

    def ids(self) -> list[str]:
        return [c.id for c in self.constraints] + [c.id for c in self.callbacks]

    def get(self, constraint_id: str) -> Constraint | Z3Callback:
        every: tuple[Constraint | Z3Callback, ...] = (*self.constraints, *self.callbacks)
        for c in every:
            if c.id == constraint_id:
                return c
        raise KeyError(constraint_id)

    def with_constraints(self, *extra: Constraint) -> ConstraintSet:
        taken = set(self.ids())
        for c in extra:
            if c.id in taken:
                raise ValueError(f"constraint id {c.id!r} is already in the set")
            taken.add(c.id)
        return ConstraintSet(self.constraints + tuple(extra), self.callbacks, self.source,
                             self.docstring, self.version)

    def without(self, *ids: str) -> ConstraintSet:
        drop = set(ids)
        return ConstraintSet(tuple(c for c in self.constraints if c.id not in drop),
                             tuple(c for c in self.callbacks if c.id not in drop),
                             self.source, self.docstring, self.version)

    # JSON ------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Plain data. Raw Z3 callbacks are code, not data: they are listed by id only."""
        return {"version": self.version, "source": self.source, "docstring": self.docstring,
                "constraints": [_encode(c) for c in self.constraints],
                "callbacks": [{"id": c.id, "reason": c.reason, "line": c.line}
                              for c in self.callbacks]}

    def to_json(self, indent: int | None = None) -> str:
        return json.dumps(self.to_dict(), indent=indent)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ConstraintSet:
        if data.get("callbacks"):
            raise ValueError("raw Z3 callbacks cannot be rebuilt from JSON; load the trusted "
                             "constraints file instead")
        return cls(tuple(_decode(c) for c in data.get("constraints", ())), (),
                   data.get("source"), data.get("docstring", ""), data.get("version", 1))

    @classmethod
    def from_json(cls, text: str) -> ConstraintSet:
        return cls.from_dict(json.loads(text))


def _encode(value: Any) -> Any:
    if isinstance(value, Cond):
        out: dict[str, Any] = {"type": value.tag}
        for f in fields(value):  # type: ignore[arg-type]
            out[f.name] = _encode(getattr(value, f.name))
        return out
    if isinstance(value, Constraint):
        out = {"kind": value.kind}
        for f in fields(value):
            out[f.name] = _encode(getattr(value, f.name))
        return out
    if isinstance(value, ActionPattern):
        return {"name": value.name, "args": list(value.args)}
    if isinstance(value, TypedName):
        return {"name": value.name, "types": list(value.types)}
    if isinstance(value, tuple):
        return [_encode(v) for v in value]
    return value


def _typed(items: list[dict[str, Any]]) -> tuple[TypedName, ...]:
    return tuple(TypedName(x["name"], tuple(x["types"])) for x in items)


def _decode_cond(data: dict[str, Any] | None) -> Cond | None:
    if data is None:
        return None
    tag = data["type"]
    if tag not in CONDITION_TAGS:
        raise ValueError(f"unknown condition type {tag!r}")
    if tag == "fact":
        return FactCond(data["predicate"], tuple(data["args"]))
    if tag == "equal":
        return EqualCond(data["left"], data["right"])
    if tag in ("not", "next"):
        return CONDITION_TAGS[tag](_decode_cond(data["body"]))  # type: ignore[call-arg]
    if tag in ("and", "or"):
        return CONDITION_TAGS[tag](tuple(_decode_cond(x) for x in data["items"]))  # type: ignore
    if tag in ("exists", "forall"):
        return CONDITION_TAGS[tag](_typed(data["variables"]),  # type: ignore[call-arg]
                                   _decode_cond(data["body"]))
    return ConstCond(bool(data["value"]))


def _pattern(data: dict[str, Any]) -> ActionPattern:
    return ActionPattern(data["name"], tuple(data["args"]))


def _decode(data: dict[str, Any]) -> Constraint:
    kind = data.get("kind")
    if kind not in CONSTRAINT_KINDS:
        raise ValueError(f"unknown constraint kind {kind!r}; known: {sorted(CONSTRAINT_KINDS)}")
    common = {"id": data["id"], "reason": data.get("reason", ""), "line": data.get("line"),
              "variables": _typed(data.get("variables", []))}
    if kind == "forbid":
        return Forbid(**common, action=_pattern(data["action"]),
                      when=_decode_cond(data.get("when")))
    if kind in ("never", "always"):
        return CONSTRAINT_KINDS[kind](**common,  # type: ignore[call-arg]
                                      condition=_decode_cond(data["condition"]))
    if kind in ("at_most", "at_least"):
        return CONSTRAINT_KINDS[kind](**common, count=int(data["count"]),  # type: ignore
                                      counted=_typed(data["counted"]),
                                      condition=_decode_cond(data["condition"]))
    return Before(**common, first=_pattern(data["first"]), second=_pattern(data["second"]))
