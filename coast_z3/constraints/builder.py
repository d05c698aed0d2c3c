"""The ``c`` object a constraints file receives: builds a checked, declarative constraint set.

Every call is checked against the lifted domain as it is made, so an error points at the line
of the call that is wrong (not at some later compilation step) and says what the domain offers
instead: the VLM's "debug" prompt quotes exactly this message.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Iterable
from types import FrameType
from typing import Any

from ..errors import ConstraintError
from ..pddl.model import OBJECT, Domain, Problem, TypedName, is_subtype
from .model import (
    ActionPattern,
    Always,
    AndCond,
    AtLeast,
    AtMost,
    Before,
    Cond,
    ConstCond,
    Constraint,
    ConstraintSet,
    EqualCond,
    ExistsCond,
    FactCond,
    ForAllCond,
    Forbid,
    Never,
    NextCond,
    NotCond,
    OrCond,
    Z3Callback,
    free_variables,
    uses_next,
)

_HERE = os.path.dirname(os.path.abspath(__file__))
#: The deepest condition a constraint may hold. Grounding, JSON and the checker walk
#: conditions recursively; a file that nests ``~`` 985 times wrote a reply its parent could
#: not decode. Conditions people and VLMs write nest a handful of levels (``&``/``|`` chains
#: flatten), so 64 only stops generated nonsense.
MAX_CONDITION_DEPTH = 64
#: A reason is one sentence shown in feedback prompts, not a payload.
MAX_REASON_CHARS = 2000


def _is_variable(term: str) -> bool:
    return term.startswith("?")


class ConstraintBuilder:
    """Collects constraints over ``domain`` (and, when given, checks object names against
    ``problem``). ``filename`` is the constraints file, used to locate errors."""

    def __init__(self, domain: Domain, problem: Problem | None = None, *,
                 filename: str | None = None, trusted: bool = True) -> None:
        self.domain = domain
        self.problem = problem
        self.filename = filename
        self.trusted = trusted
        self._constraints: list[Constraint] = []
        self._callbacks: list[Z3Callback] = []
        self._ids: set[str] = set()
        self._parents = domain.supertypes()
        self._objects: dict[str, tuple[str, ...]] = {c.name: c.types for c in domain.constants}
        if problem is not None:
            self._objects.update({o.name: o.types for o in problem.objects})
        self._predicates = {p.name: p for p in domain.predicates}

    # ------------------------------------------------------------------ errors and places
    def _line(self) -> int | None:
        frame: FrameType | None = sys._getframe(1)
        while frame is not None:
            name = os.path.abspath(frame.f_code.co_filename)
            if self.filename is not None and frame.f_code.co_filename == self.filename:
                return frame.f_lineno
            if self.filename is None and os.path.dirname(name) != _HERE:
                return frame.f_lineno
            frame = frame.f_back
        return None

    def error(self, message: str) -> ConstraintError:
        return ConstraintError(message, filename=self.filename, line=self._line())

    # ------------------------------------------------------------------ types
    def _is_subtype(self, sub: str, sup: str) -> bool:
        return sup == OBJECT or is_subtype(self._parents, sub, sup)

    def _compatible(self, a: tuple[str, ...], b: tuple[str, ...]) -> bool:
        return any(self._is_subtype(x, y) or self._is_subtype(y, x) for x in a for y in b)

    def _check_type_name(self, name: str) -> None:
        if name not in self._parents:
            raise self.error(f"unknown type {name!r}; the domain declares: "
                             f"{', '.join(sorted(self._parents))}")

    def _check_term(self, term: Any, where: str) -> str:
        if not isinstance(term, str) or not term:
            raise self.error(f"{where}: arguments are strings (a '?variable' or an object "
                             f"name), got {term!r}")
        term = term.lower()
        if not _is_variable(term) and self.problem is not None and term not in self._objects:
            known = ", ".join(sorted(self._objects)) or "none"
            raise self.error(f"{where}: unknown object {term!r}; objects: {known}")
        return term

    # ------------------------------------------------------------------ what there is
    def objects(self, type: str | None = None) -> list[str]:  # noqa: A002 - PDDL's word
        """The objects known to the file (the domain's constants and, with a problem, its
        objects), sorted; with ``type``, only those of that type or a subtype. This is what
        ``for`` loops and comprehensions in a constraints file range over."""
        if type is not None:
            type = type.lower()
            if type != OBJECT:
                self._check_type_name(type)
        return sorted(name for name, types in self._objects.items()
                      if type is None or any(self._is_subtype(t, type) for t in types))

    def types(self) -> list[str]:
        """The domain's type names, sorted."""
        return sorted(self._parents)

    # ------------------------------------------------------------------ conditions
    def fact(self, predicate: str, *args: str) -> FactCond:
        """``(predicate args...)``, over static, fluent or derived predicates."""
        name = predicate.lower() if isinstance(predicate, str) else predicate
        declared = self._predicates.get(name)
        if declared is None:
            raise self.error(f"unknown predicate {predicate!r}; the domain has: "
                             + ", ".join(f"{p.name}/{p.arity}" for p in self.domain.predicates))
        if len(args) != declared.arity:
            signature = " ".join(f"{p.name} - {'|'.join(p.types)}" for p in declared.parameters)
            raise self.error(f"predicate {name!r} takes {declared.arity} argument(s) "
                             f"({signature or 'none'}), got {len(args)}")
        terms = tuple(self._check_term(a, f"fact {name!r}") for a in args)
        for term, param in zip(terms, declared.parameters):
            self._check_object_type(term, param.types, f"fact {name!r}")
        return FactCond(name, terms)

    def _check_object_type(self, term: str, types: tuple[str, ...], where: str) -> None:
        if _is_variable(term) or term not in self._objects:
            return
        if not any(self._is_subtype(own, t) for own in self._objects[term] for t in types):
            raise self.error(f"{where}: object {term!r} is a {'|'.join(self._objects[term])}, "
                             f"not a {'|'.join(types)}")

    def equal(self, left: str, right: str) -> EqualCond:
        return EqualCond(self._check_term(left, "equal"), self._check_term(right, "equal"))

    def implies(self, premise: Cond, conclusion: Cond) -> Cond:
        self._need_cond(premise, "implies")
        self._need_cond(conclusion, "implies")
        return OrCond((NotCond(premise), conclusion))

    def not_(self, cond: Cond) -> Cond:
        self._need_cond(cond, "not_")
        return NotCond(cond)

    def all_of(self, *conds: Cond) -> Cond:
        for cond in conds:
            self._need_cond(cond, "all_of")
        return AndCond(tuple(conds)) if conds else ConstCond(True)

    def any_of(self, *conds: Cond) -> Cond:
        for cond in conds:
            self._need_cond(cond, "any_of")
        return OrCond(tuple(conds)) if conds else ConstCond(False)

    def next(self, cond: Cond) -> NextCond:
        """``cond`` in the successor state (after the action, or after the step)."""
        self._need_cond(cond, "next")
        if uses_next(cond):
            raise self.error("next(...) inside next(...) would look two states ahead; "
                             "only one is supported")
        return NextCond(cond)

    def exists(self, variables: str | Iterable[str], body: Cond) -> ExistsCond:
        self._need_cond(body, "exists")
        return ExistsCond(self._declare(variables, body, "exists"), body)

    def forall(self, variables: str | Iterable[str], body: Cond) -> ForAllCond:
        self._need_cond(body, "forall")
        return ForAllCond(self._declare(variables, body, "forall"), body)

    def _need_cond(self, value: Any, where: str) -> None:
        if not isinstance(value, Cond):
            raise self.error(f"{where}: expected a condition (c.fact, c.exists, ...), "
                             f"got {type(value).__name__}")

    def _need_constraint_cond(self, value: Any, where: str) -> None:
        """A constraint's condition: a condition, and no deeper than the cap (measured without
        recursion, since the point is to refuse what recursion cannot walk)."""
        self._need_cond(value, where)
        stack = [(value, 1)]
        while stack:
            node, depth = stack.pop()
            if depth > MAX_CONDITION_DEPTH:
                raise self.error(f"{where}: the condition nests more than "
                                 f"{MAX_CONDITION_DEPTH} levels deep; write it flatter")
            if isinstance(node, (AndCond, OrCond)):
                stack.extend((item, depth + 1) for item in node.items)
            elif isinstance(node, (NotCond, NextCond, ExistsCond, ForAllCond)):
                stack.append((node.body, depth + 1))

    def _check_reason(self, reason: Any, where: str) -> None:
        if not isinstance(reason, str):
            raise self.error(f"{where}: reason is a string, got {type(reason).__name__}")
        if len(reason) > MAX_REASON_CHARS:
            raise self.error(f"{where}: reason is {len(reason)} characters long; keep it to "
                             f"one sentence (at most {MAX_REASON_CHARS})")

    def _parse_variables(self, spec: str | Iterable[str], where: str) -> list[TypedName]:
        """``"?o ?f"``, ``"?o - block ?f - tile"`` or a list of such strings."""
        text = spec if isinstance(spec, str) else " ".join(spec)
        tokens = text.lower().split()
        names: list[str] = []
        result: list[TypedName] = []
        i = 0
        while i < len(tokens):
            token = tokens[i]
            if token == "-":
                if not names or i + 1 >= len(tokens):
                    raise self.error(f"{where}: a '- type' needs variables before it and a type "
                                     f"after it in {text!r}")
                self._check_type_name(tokens[i + 1])
                result.extend(TypedName(n, (tokens[i + 1],)) for n in names)
                names = []
                i += 2
                continue
            if not _is_variable(token):
                raise self.error(f"{where}: {token!r} is not a variable (variables start "
                                 f"with '?') in {text!r}")
            names.append(token)
            i += 1
        result.extend(TypedName(n, ()) for n in names)  # type to be inferred
        if not result:
            raise self.error(f"{where}: no variables given")
        seen: set[str] = set()
        for v in result:
            if v.name in seen:
                raise self.error(f"{where}: variable {v.name} is declared twice")
            seen.add(v.name)
        return result

    def _declare(self, variables: str | Iterable[str], body: Cond,
                 where: str) -> tuple[TypedName, ...]:
        declared = self._parse_variables(variables, where)
        uses = _variable_uses(body, self)
        return tuple(self._resolve(v, uses.get(v.name, []), where) for v in declared)

    def _resolve(self, variable: TypedName, uses: list[tuple[tuple[str, ...], str]],
                 where: str) -> TypedName:
        """Check every use of a variable against its type; infer the type when not declared:
        the most specific of the types of the positions it fills."""
        types = variable.types
        for used, place in uses:
            if types and not self._compatible(types, used):
                raise self.error(f"{where}: type mismatch: {variable.name} is a "
                                 f"{'|'.join(types)} but {place} needs a {'|'.join(used)}")
            if not types or (len(used) == 1 and len(types) == 1
                             and self._is_subtype(used[0], types[0])):
                types = used
        return TypedName(variable.name, types or (OBJECT,))

    # ------------------------------------------------------------------ action patterns
    def action(self, name: str, *args: str | None, **by_parameter: str) -> ActionPattern:
        """An action pattern: positional and/or named arguments; missing ones match anything."""
        key = name.lower() if isinstance(name, str) else name
        declared = self.domain.action(key)
        if declared is None:
            raise self.error(f"unknown action {name!r}; the domain has: "
                             + ", ".join(f"{a.name}({' '.join(p.name for p in a.parameters)})"
                                         for a in self.domain.actions))
        params = declared.parameters
        if len(args) > len(params):
            raise self.error(f"action {key!r} has {len(params)} parameter(s) "
                             f"({' '.join(p.name for p in params)}), got {len(args)} positional")
        slots: list[str | None] = [None] * len(params)
        for i, arg in enumerate(args):
            slots[i] = None if arg is None else self._check_term(arg, f"action {key!r}")
        names = [p.name.lstrip("?") for p in params]
        for raw, arg in by_parameter.items():
            pname = raw.lower().lstrip("?")
            if pname not in names:
                raise self.error(f"action {key!r} has no parameter {raw!r}; its parameters: "
                                 + ", ".join(p.name for p in params))
            index = names.index(pname)
            if slots[index] is not None:
                raise self.error(f"action {key!r}: parameter {params[index].name} given twice")
            slots[index] = self._check_term(arg, f"action {key!r}")
        for term, param in zip(slots, params):
            if term is not None:
                self._check_object_type(term, param.types, f"action {key!r}")
        return ActionPattern(key, tuple(slots))

    def _pattern_uses(self, pattern: ActionPattern) -> dict[str, list]:
        declared = self.domain.action(pattern.name)
        uses: dict[str, list] = {}
        assert declared is not None
        for term, param in zip(pattern.args, declared.parameters):
            if term is not None and _is_variable(term):
                uses.setdefault(term, []).append(
                    (param.types, f"parameter {param.name} of {pattern.name}"))
        return uses

    # ------------------------------------------------------------------ constraints
    def _add(self, constraint: Constraint) -> Constraint:
        self._constraints.append(constraint)
        return constraint

    def _new_id(self, given: str | None) -> str:
        if given is not None:
            if not isinstance(given, str) or not given:
                raise self.error(f"a constraint id is a non-empty string, got {given!r}")
            if given in self._ids:
                raise self.error(f"constraint id {given!r} is used twice")
            self._ids.add(given)
            return given
        n = len(self._constraints) + len(self._callbacks) + 1
        while f"c{n}" in self._ids:
            n += 1
        self._ids.add(f"c{n}")
        return f"c{n}"

    def _universal(self, conds: list[Cond | None], extra_uses: dict[str, list] | None = None,
                   bound: Iterable[str] = (), where: str = "") -> tuple[TypedName, ...]:
        uses: dict[str, list] = {k: list(v) for k, v in (extra_uses or {}).items()}
        for cond in conds:
            for k, v in _variable_uses(cond, self).items():
                uses.setdefault(k, []).extend(v)
        names = sorted((set().union(*(free_variables(c) for c in conds)) | set(uses))
                       - set(bound))
        return tuple(self._resolve(TypedName(n, ()), uses.get(n, []), where) for n in names)

    def forbid(self, action: ActionPattern, when: Cond | None = None, *, reason: str = "",
               id: str | None = None) -> Forbid:
        """The action is never taken in a state where ``when`` holds (never at all if omitted).
        Variables of ``when`` must be bound by the action pattern or a quantifier."""
        if not isinstance(action, ActionPattern):
            raise self.error("forbid: the first argument is an action pattern, c.action(...)")
        self._check_reason(reason, "forbid")
        if when is not None:
            self._need_constraint_cond(when, "forbid")
        bound = {a for a in action.args if a is not None and _is_variable(a)}
        unbound = sorted(free_variables(when) - bound)
        if unbound:
            raise self.error(f"forbid: variable(s) {', '.join(unbound)} used in 'when' but never "
                             f"bound; bind them in the action pattern {action} or with c.exists")
        variables = self._universal([when], self._pattern_uses(action), where="forbid")
        return self._add(Forbid(self._new_id(id), reason, self._line(), variables,
                                action, when))  # type: ignore[return-value]

    def never(self, condition: Cond, *, reason: str = "", id: str | None = None) -> Never:
        """``condition`` holds in no state; its free variables range over all their objects."""
        self._check_reason(reason, "never")
        self._need_constraint_cond(condition, "never")
        variables = self._universal([condition], where="never")
        return self._add(Never(self._new_id(id), reason, self._line(), variables,
                               condition))  # type: ignore[return-value]

    def always(self, condition: Cond, *, reason: str = "", id: str | None = None) -> Always:
        self._check_reason(reason, "always")
        self._need_constraint_cond(condition, "always")
        variables = self._universal([condition], where="always")
        return self._add(Always(self._new_id(id), reason, self._line(), variables,
                                condition))  # type: ignore[return-value]

    def _counting(self, cls, n: int, counted: str | Iterable[str], condition: Cond,
                  reason: str, id: str | None, where: str):
        if not isinstance(n, int) or isinstance(n, bool) or n < 0:
            raise self.error(f"{where}: the count is a non-negative integer, got {n!r}")
        self._check_reason(reason, where)
        self._need_constraint_cond(condition, where)
        declared = self._parse_variables(counted, where)
        uses = _variable_uses(condition, self)
        counted_vars = tuple(self._resolve(v, uses.get(v.name, []), where) for v in declared)
        variables = self._universal([condition], bound=[v.name for v in counted_vars],
                                    where=where)
        return self._add(cls(self._new_id(id), reason, self._line(), variables, n,
                             counted_vars, condition))

    def at_most(self, n: int, variables: str | Iterable[str], condition: Cond, *,
                reason: str = "", id: str | None = None) -> AtMost:
        """In every state at most ``n`` bindings of ``variables`` satisfy ``condition`` (other
        free variables of ``condition`` are universally quantified: one count per binding)."""
        return self._counting(AtMost, n, variables, condition, reason, id, "at_most")

    def at_least(self, n: int, variables: str | Iterable[str], condition: Cond, *,
                 reason: str = "", id: str | None = None) -> AtLeast:
        return self._counting(AtLeast, n, variables, condition, reason, id, "at_least")

    def before(self, first: ActionPattern, second: ActionPattern, *, reason: str = "",
               id: str | None = None) -> Before:
        """``second`` only after ``first`` has been taken at an earlier step; shared variables
        must agree (``before(open(?d), go(?d))``: go through a door only after opening it)."""
        for p in (first, second):
            if not isinstance(p, ActionPattern):
                raise self.error("before: both arguments are action patterns, c.action(...)")
        self._check_reason(reason, "before")
        uses = self._pattern_uses(second)
        for k, v in self._pattern_uses(first).items():
            if k in uses:
                uses[k].extend(v)
        variables = tuple(self._resolve(TypedName(n, ()), uses[n], "before")
                          for n in sorted(uses))
        return self._add(Before(self._new_id(id), reason, self._line(), variables, first,
                                second))  # type: ignore[return-value]

    def z3(self, function: Callable | None = None, *, reason: str = "",
           id: str | None = None):
        """Register ``function(step, v) -> z3.BoolRef`` (trusted files only); usable as
        ``@c.z3`` or ``@c.z3(reason=...)``."""

        def register(fn: Callable) -> Callable:
            if not self.trusted:
                raise self.error("raw Z3 callbacks are only allowed in trusted constraint files")
            if not callable(fn):
                raise self.error("c.z3 registers a function def f(step, v)")
            self._callbacks.append(Z3Callback(self._new_id(id), fn, reason or (fn.__doc__ or "")
                                              .strip(), self._line()))
            return fn

        if function is not None:
            return register(function)
        return register

    # ------------------------------------------------------------------ result
    def build(self, docstring: str = "", version: int = 1) -> ConstraintSet:
        return ConstraintSet(tuple(self._constraints), tuple(self._callbacks), self.filename,
                             docstring, version)


def _variable_uses(cond: Cond | None, builder: ConstraintBuilder) -> dict[str, list]:
    """Free variable -> [(types of a position it fills, description)] in ``cond``."""
    uses: dict[str, list] = {}
    if cond is None:
        return uses

    def walk(node: Cond, shadowed: frozenset[str]) -> None:
        if isinstance(node, FactCond):
            declared = builder._predicates[node.predicate]
            for term, param in zip(node.args, declared.parameters):
                if _is_variable(term) and term not in shadowed:
                    uses.setdefault(term, []).append(
                        (param.types, f"argument {param.name} of {node.predicate}"))
        elif isinstance(node, (NotCond, NextCond)):
            walk(node.body, shadowed)
        elif isinstance(node, (AndCond, OrCond)):
            for item in node.items:
                walk(item, shadowed)
        elif isinstance(node, (ExistsCond, ForAllCond)):
            walk(node.body, shadowed | {v.name for v in node.variables})

    walk(cond, frozenset())
    return uses

