"""Parse PDDL domain and problem files into the frozen model of :mod:`coast_z3.pddl.model`.

Checks happen while parsing, where every token still knows its line and column: undeclared
predicates, wrong arity, unknown types, objects and variables, duplicate names, effects on
derived predicates and unsupported requirements each raise their own typed error
(:mod:`coast_z3.errors`) naming file, line and column.

Supported: ``:strips :typing :negative-preconditions :equality :disjunctive-preconditions
:existential-preconditions :universal-preconditions :quantified-preconditions
:conditional-effects :derived-predicates :action-costs :adl``. Untyped domains (PDDLStream's
style) parse too; everything is then of type ``object``.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Iterable, Sequence
from pathlib import Path

from ..errors import (
    ArityMismatch,
    DuplicateName,
    PDDLSemanticError,
    PDDLSyntaxError,
    TypeMismatch,
    UndeclaredPredicate,
    UnknownObject,
    UnknownType,
    UnsupportedRequirement,
)
from ..textfile import read_text_file
from .model import (
    OBJECT,
    Action,
    Add,
    And,
    AndEffect,
    Atom,
    Axiom,
    Condition,
    Delete,
    Domain,
    Effect,
    Equal,
    Exists,
    Falsity,
    ForAll,
    ForAllEffect,
    Function,
    FunctionTerm,
    Imply,
    IncreaseCost,
    Metric,
    Not,
    Or,
    Predicate,
    Problem,
    Truth,
    Type,
    TypedName,
    When,
    is_subtype,
    is_variable,
)
from .sexpr import Node, SList, Symbol, read
from .task import AUX_PREFIX

SUPPORTED_REQUIREMENTS = frozenset({
    ":strips", ":typing", ":negative-preconditions", ":equality", ":disjunctive-preconditions",
    ":existential-preconditions", ":universal-preconditions", ":quantified-preconditions",
    ":conditional-effects", ":derived-predicates", ":action-costs", ":adl",
})
KNOWN_UNSUPPORTED = frozenset({
    ":numeric-fluents", ":fluents", ":object-fluents", ":durative-actions",
    ":duration-inequalities", ":continuous-effects", ":timed-initial-literals", ":preferences",
    ":constraints",
})
_NUMERIC_COMPARISONS = frozenset({"<", "<=", ">", ">="})
_NUMERIC_EFFECTS = frozenset({"decrease", "assign", "scale-up", "scale-down"})
TOTAL_COST = "total-cost"
#: The largest PDDL file read. Parsed, a file takes about 50 bytes of memory per byte of
#: text (a token object per name; measured 400 MB for 8 MB of objects and facts), so 32 MB
#: is some 1.6 GB: beyond any planning benchmark (the largest IPC problems are a few MB),
#: still short of exhausting a laptop, and refused before a byte is read.
MAX_PDDL_BYTES = 32_000_000
#: PDDL's names: an ASCII letter, then letters, digits, '-' and '_'; a leading '@' too, as
#: PDDLStream's domains write constants ('@sink', '@world'). Backends disagreed on anything
#: else (a non-ASCII object name planned with pysat and broke Fast Downward), and our own
#: generated names ('#o1'; '@aux3', refused below) stay out of the users' name space.
_NAME = re.compile(r"@?[a-z][a-z0-9_-]*", re.ASCII)
#: PDDL's numbers, non-negative since numbers here are action costs: digits, optionally a
#: point and more digits. Python's float() also took '.5', '1_000', '1e-400' and 'inf'.
_NUMBER = re.compile(r"[0-9]+(?:\.[0-9]+)?", re.ASCII)
#: The largest number accepted. Fast Downward's heuristics treat 10^8 as infinite, and a
#: 32-digit cost made it fail; a million per action leaves room for long plans.
MAX_NUMBER = 1_000_000
_NAME_RULE = ("a name is an ASCII letter (or '@' and a letter) followed by letters, digits, "
              "'-' or '_'")
_RESERVED = frozenset({"and", "or", "not", "imply", "exists", "forall", "when", "=", "either"})


# --------------------------------------------------------------------------- entry points


def parse_domain(text: str, filename: str | None = None) -> Domain:
    """Parse the text of a PDDL domain file."""
    return _DomainParser(filename).parse(read(text, filename))


def parse_problem(text: str, domain: Domain, filename: str | None = None) -> Problem:
    """Parse the text of a PDDL problem file, checking it against ``domain``."""
    return _ProblemParser(domain, filename).parse(read(text, filename))


def load_domain(path: str | Path) -> Domain:
    """Read and parse a domain file."""
    path = Path(path)
    return parse_domain(_read_text(path), str(path))


def load_problem(path: str | Path, domain: Domain) -> Problem:
    """Read and parse a problem file for ``domain``."""
    path = Path(path)
    return parse_problem(_read_text(path), domain, str(path))


def _read_text(path: Path) -> str:
    return read_text_file(path, max_bytes=MAX_PDDL_BYTES, error=PDDLSyntaxError,
                          what="PDDL file")


# --------------------------------------------------------------------------- shared machinery


class _Parser:
    """State shared by the domain and problem parsers: the file name and the declarations."""

    def __init__(self, filename: str | None) -> None:
        self.filename = filename
        self.parents: dict[str, str | None] = {OBJECT: None}
        self.predicates: dict[str, Predicate] = {}
        self.functions: dict[str, Function] = {}
        self.derived: set[str] = set()
        self.fluent_predicates: set[str] = set()
        # constants (domain) and objects (problem) with their types
        self.objects: dict[str, tuple[str, ...]] = {}

    # errors -------------------------------------------------------------------------------
    def error(self, cls, node: Node | None, message: str):
        if node is None:
            return cls(message, filename=self.filename)
        return cls(message, filename=self.filename, line=node.line, column=node.column)

    def expect_list(self, node: Node, what: str) -> SList:
        if not isinstance(node, SList):
            raise self.error(PDDLSyntaxError, node, f"expected {what} in parentheses, "
                             f"found {node.raw!r}")
        return node

    def expect_symbol(self, node: Node, what: str) -> Symbol:
        if not isinstance(node, Symbol):
            raise self.error(PDDLSyntaxError, node, f"expected {what}, found a list")
        return node

    def expect_name(self, node: Node, what: str) -> str:
        symbol = self.expect_symbol(node, what)
        text = symbol.text
        if text.startswith((":", "?")) or text in _RESERVED or text == "-":
            raise self.error(PDDLSyntaxError, node, f"expected {what}, found {symbol.raw!r}")
        if not _NAME.fullmatch(text):
            raise self.error(PDDLSyntaxError, node, f"{symbol.raw!r} is not a valid PDDL name "
                             f"for {what}: {_NAME_RULE}")
        if text.startswith(AUX_PREFIX):
            raise self.error(PDDLSyntaxError, node, f"{symbol.raw!r}: names starting with "
                             f"{AUX_PREFIX!r} are reserved for coast-z3's auxiliary facts")
        return text

    def expect_length(self, node: SList, size: int, what: str) -> None:
        if len(node) != size:
            raise self.error(PDDLSyntaxError, node,
                             f"{what} takes {size - 1} argument(s), found {len(node) - 1}")

    # types ----------------------------------------------------------------------------------
    def is_subtype(self, sub: str, sup: str) -> bool:
        return is_subtype(self.parents, sub, sup)

    def compatible(self, actual: Sequence[str], declared: Sequence[str]) -> bool:
        """False only when no type of ``actual`` can hold an object of a ``declared`` type."""
        return any(self.is_subtype(a, d) or self.is_subtype(d, a)
                   for a in actual for d in declared)

    def parse_type_ref(self, node: Node) -> tuple[str, ...]:
        if isinstance(node, Symbol):
            name = node.text
            if name not in self.parents:
                raise self.error(UnknownType, node, f"unknown type {node.raw!r}; declared "
                                 f"types: {_listing(self.parents)}")
            return (name,)
        if node.head() != "either" or len(node) < 2:
            raise self.error(PDDLSyntaxError, node, "expected a type name or (either t1 t2 ...)")
        result: list[str] = []
        for item in node.items[1:]:
            result.extend(self.parse_type_ref(self.expect_symbol(item, "a type name")))
        return tuple(dict.fromkeys(result))

    def parse_typed_list(self, items: Sequence[Node], *, variables: bool, what: str,
                         check_types: bool = True) -> list[tuple[TypedName, Symbol]]:
        """Parse ``a b - t c - (either u v) d`` into typed names (untyped ones are objects)."""
        result: list[tuple[TypedName, Symbol]] = []
        pending: list[Symbol] = []
        index = 0
        while index < len(items):
            item = items[index]
            symbol = self.expect_symbol(item, what)
            if symbol.text == "-":
                if not pending:
                    raise self.error(PDDLSyntaxError, symbol,
                                     f"'-' must follow at least one {what}")
                if index + 1 >= len(items):
                    raise self.error(PDDLSyntaxError, symbol, "expected a type after '-'")
                type_node = items[index + 1]
                if not check_types and isinstance(type_node, Symbol):
                    self.expect_name(type_node, "a supertype")  # may be declared implicitly
                types = self.parse_type_ref(type_node) if check_types else (
                    (type_node.text,) if isinstance(type_node, Symbol) else (OBJECT,))
                result.extend((TypedName(s.text, types), s) for s in pending)
                pending = []
                index += 2
                continue
            if variables and not symbol.text.startswith("?"):
                raise self.error(PDDLSyntaxError, symbol,
                                 f"expected a variable (?name), found {symbol.raw!r}")
            if not variables:
                self.expect_name(symbol, what)
            elif len(symbol.text) < 2:
                raise self.error(PDDLSyntaxError, symbol, "a variable needs a name after '?'")
            elif not _NAME.fullmatch(symbol.text, 1):
                raise self.error(PDDLSyntaxError, symbol, f"{symbol.raw!r} is not a valid "
                                 f"variable: '?' and a name ({_NAME_RULE})")
            pending.append(symbol)
            index += 1
        result.extend((TypedName(s.text, (OBJECT,)), s) for s in pending)
        return result

    def parameters(self, node: Node, what: str) -> tuple[TypedName, ...]:
        plist = self.expect_list(node, what)
        typed = self.parse_typed_list(plist.items, variables=True, what="variable")
        seen: set[str] = set()
        for param, symbol in typed:
            if param.name in seen:
                raise self.error(DuplicateName, symbol, f"variable {symbol.raw!r} is declared "
                                 f"twice in {what}")
            seen.add(param.name)
        return tuple(param for param, _ in typed)

    # terms, atoms, conditions -------------------------------------------------------------
    def term(self, node: Node, scope: dict[str, tuple[str, ...]]) -> tuple[str, tuple[str, ...]]:
        symbol = self.expect_symbol(node, "a variable or object name")
        text = symbol.text
        if is_variable(text):
            if text not in scope:
                raise self.error(UnknownObject, symbol, f"variable {symbol.raw!r} is not bound "
                                 "here (not a parameter or quantified variable)")
            return text, scope[text]
        if text not in self.objects:
            raise self.error(UnknownObject, symbol, f"unknown object or constant {symbol.raw!r}")
        return text, self.objects[text]

    def atom(self, node: SList, scope: dict[str, tuple[str, ...]]) -> Atom:
        head = self.expect_symbol(node.items[0], "a predicate name")
        name = head.text
        predicate = self.predicates.get(name)
        if predicate is None:
            if name in self.functions:
                raise self.error(UnsupportedRequirement, node, f"numeric function {name!r} used "
                                 "as a condition: numeric fluents are not supported")
            raise self.error(UndeclaredPredicate, head, f"undeclared predicate {head.raw!r}; "
                             f"declared: {_listing(self.predicates)}")
        args = node.items[1:]
        if len(args) != predicate.arity:
            raise self.error(ArityMismatch, node, f"predicate {name!r} takes {predicate.arity} "
                             f"argument(s), found {len(args)}")
        terms: list[str] = []
        for arg, param in zip(args, predicate.parameters):
            term, types = self.term(arg, scope)
            if not self.compatible(types, param.types):
                raise self.error(TypeMismatch, arg, f"{term!r} has type {_either(types)}, but "
                                 f"argument {param.name} of {name!r} is {_either(param.types)}")
            terms.append(term)
        return Atom(name, tuple(terms))

    def condition(self, node: Node, scope: dict[str, tuple[str, ...]]) -> Condition:
        if isinstance(node, Symbol):
            raise self.error(PDDLSyntaxError, node, f"expected a condition in parentheses, found "
                             f"{node.raw!r}")
        if not node.items:
            return Truth()
        head = node.head()
        if head is None:
            raise self.error(PDDLSyntaxError, node, "a condition must start with a name such "
                             "as 'and' or a predicate")
        if head == "and":
            parts = tuple(self.condition(item, scope) for item in node.items[1:])
            return And(parts) if parts else Truth()
        if head == "or":
            parts = tuple(self.condition(item, scope) for item in node.items[1:])
            return Or(parts) if parts else Falsity()
        if head == "not":
            self.expect_length(node, 2, "'not'")
            return Not(self.condition(node.items[1], scope))
        if head == "imply":
            self.expect_length(node, 3, "'imply'")
            return Imply(self.condition(node.items[1], scope),
                         self.condition(node.items[2], scope))
        if head in ("exists", "forall"):
            self.expect_length(node, 3, f"'{head}'")
            variables = self.parameters(node.items[1], f"the variables of '{head}'")
            inner = dict(scope)
            inner.update((v.name, v.types) for v in variables)
            body = self.condition(node.items[2], inner)
            if not variables:
                return body
            return Exists(variables, body) if head == "exists" else ForAll(variables, body)
        if head == "=":
            self.expect_length(node, 3, "'='")
            for item in node.items[1:]:
                if isinstance(item, SList):
                    raise self.error(UnsupportedRequirement, item, "numeric comparison: numeric "
                                     "fluents are not supported")
            left, _ = self.term(node.items[1], scope)
            right, _ = self.term(node.items[2], scope)
            return Equal(left, right)
        if head in _NUMERIC_COMPARISONS:
            raise self.error(UnsupportedRequirement, node, f"numeric comparison {head!r}: numeric "
                             "fluents are not supported")
        if head in ("when", "increase") or head.startswith(":"):
            raise self.error(PDDLSyntaxError, node, f"{head!r} is not allowed in a condition")
        return self.atom(node, scope)

    def declare_object(self, name: TypedName, symbol: Symbol, what: str) -> None:
        previous = self.objects.get(name.name)
        if previous is not None:
            if previous == name.types:
                return  # re-declaring a constant as an object of the same type is harmless
            raise self.error(DuplicateName, symbol, f"{what} {symbol.raw!r} is declared twice "
                             f"with different types ({_either(previous)} and "
                             f"{_either(name.types)})")
        self.objects[name.name] = name.types

    def check_requirements(self, node: SList) -> tuple[str, ...]:
        result: list[str] = []
        for item in node.items[1:]:
            symbol = self.expect_symbol(item, "a requirement")
            text = symbol.text
            if text in KNOWN_UNSUPPORTED:
                raise self.error(UnsupportedRequirement, symbol, f"requirement {symbol.raw} is "
                                 "not supported; supported: "
                                 f"{' '.join(sorted(SUPPORTED_REQUIREMENTS))}")
            if text not in SUPPORTED_REQUIREMENTS:
                raise self.error(UnsupportedRequirement, symbol, f"unknown requirement "
                                 f"{symbol.raw!r}; supported: "
                                 f"{' '.join(sorted(SUPPORTED_REQUIREMENTS))}")
            result.append(text)
        return tuple(result)

    def definition_header(self, root: SList, kind: str) -> tuple[str, list[Node]]:
        if root.head() != "define":
            raise self.error(PDDLSyntaxError, root, "expected '(define ...)'")
        if len(root) < 2:
            raise self.error(PDDLSyntaxError, root, f"expected '({kind} NAME)' after 'define'")
        header = self.expect_list(root.items[1], f"'({kind} NAME)'")
        if header.head() != kind:
            other = "problem" if kind == "domain" else "domain"
            hint = f" (is this a {other} file?)" if header.head() == other else ""
            raise self.error(PDDLSyntaxError, header, f"expected '({kind} NAME)'{hint}")
        self.expect_length(header, 2, f"'{kind}'")
        return self.expect_name(header.items[1], f"a {kind} name"), root.items[2:]

    def section(self, node: Node, allowed: Iterable[str]) -> tuple[SList, str]:
        slist = self.expect_list(node, "a section such as (:predicates ...)")
        head = slist.head()
        if head is None or head not in allowed:
            found = head if head is not None else "a list"
            raise self.error(PDDLSyntaxError, slist, f"unexpected section {found!r}; expected "
                             f"one of {', '.join(allowed)}")
        return slist, head


def _listing(names: Iterable[str], limit: int = 12) -> str:
    names = sorted(names)
    if not names:
        return "(none)"
    shown = ", ".join(names[:limit])
    return shown + (f", ... ({len(names)} in all)" if len(names) > limit else "")


def _either(types: Sequence[str]) -> str:
    return types[0] if len(types) == 1 else "(either " + " ".join(types) + ")"


# --------------------------------------------------------------------------- domain


_DOMAIN_SECTIONS = (":requirements", ":types", ":constants", ":predicates", ":functions",
                    ":action", ":derived")


class _DomainParser(_Parser):
    def parse(self, root: SList) -> Domain:
        name, sections = self.definition_header(root, "domain")
        requirements: tuple[str, ...] = ()
        types: list[Type] = []
        constants: list[TypedName] = []
        actions_nodes: list[SList] = []
        derived_nodes: list[SList] = []
        seen_sections: set[str] = set()
        # declarations first (PDDL fixes their order, but real files vary): then bodies
        for node in sections:
            slist, head = self.section(node, _DOMAIN_SECTIONS)
            if head not in (":action", ":derived"):
                if head in seen_sections:
                    raise self.error(DuplicateName, slist, f"section {head} appears twice")
                seen_sections.add(head)
            if head == ":requirements":
                requirements = self.check_requirements(slist)
            elif head == ":types":
                types = self.declare_types(slist)
            elif head == ":action":
                actions_nodes.append(slist)
            elif head == ":derived":
                derived_nodes.append(slist)
        for node in sections:
            slist, head = self.section(node, _DOMAIN_SECTIONS)
            if head == ":constants":
                typed = self.parse_typed_list(slist.items[1:], variables=False, what="constant")
                for constant, symbol in typed:
                    if constant.name in self.objects:
                        raise self.error(DuplicateName, symbol, f"constant {symbol.raw!r} is "
                                         "declared twice")
                    self.declare_object(constant, symbol, "constant")
                    constants.append(constant)
            elif head == ":predicates":
                self.declare_predicates(slist)
            elif head == ":functions":
                self.declare_functions(slist)
        for node in derived_nodes:
            head_node = self.expect_list(node.items[1], "(name ?param ...)") if len(node) > 1 \
                else None
            if head_node is not None and head_node.head():
                self.derived.add(head_node.head())  # type: ignore[arg-type]
        axioms = [self.derived_rule(node) for node in derived_nodes]
        actions: list[Action] = []
        action_names: set[str] = set()
        for node in actions_nodes:
            action = self.action(node)
            if action.name in action_names:
                raise self.error(DuplicateName, node, f"action {action.name!r} is defined twice")
            action_names.add(action.name)
            actions.append(action)
        return Domain(
            name=name,
            requirements=requirements,
            types=tuple(types),
            constants=tuple(constants),
            predicates=tuple(self.predicates.values()),
            functions=tuple(self.functions.values()),
            actions=tuple(actions),
            axioms=tuple(axioms),
        )

    def declare_types(self, node: SList) -> list[Type]:
        typed = self.parse_typed_list(node.items[1:], variables=False, what="type",
                                      check_types=False)
        declared: list[tuple[Type, Symbol]] = []
        for entry, symbol in typed:
            if entry.name == OBJECT:
                continue
            if entry.name in self.parents:
                raise self.error(DuplicateName, symbol, f"type {symbol.raw!r} is declared twice")
            if len(entry.types) != 1:
                raise self.error(UnsupportedRequirement, symbol, "a type cannot have an "
                                 "'either' supertype")
            self.parents[entry.name] = entry.types[0]
            declared.append((Type(entry.name, entry.types[0]), symbol))
        implicit: list[Type] = []
        for declared_type, _ in declared:
            parent = declared_type.parent
            if parent is not None and parent not in self.parents:
                # implicitly declared supertypes are common ("block - physobj" alone)
                self.parents[parent] = OBJECT
                implicit.append(Type(parent, OBJECT))
        for declared_type, symbol in declared:
            # a cycle would make is_subtype loop: reject it at the type that closes it
            current: str | None = declared_type.name
            for _ in range(len(self.parents) + 1):
                current = self.parents.get(current) if current is not None else None
                if current == declared_type.name:
                    raise self.error(PDDLSemanticError, symbol, f"type {symbol.raw!r} is its "
                                     "own supertype (cycle in :types)")
        return [t for t, _ in declared] + implicit

    def declare_predicates(self, node: SList) -> None:
        for item in node.items[1:]:
            decl = self.expect_list(item, "a predicate declaration (name ?x ...)")
            if not decl.items:
                raise self.error(PDDLSyntaxError, decl, "empty predicate declaration")
            name = self.expect_name(decl.items[0], "a predicate name")
            typed = self.parse_typed_list(decl.items[1:], variables=True, what="variable")
            predicate = Predicate(name, tuple(p for p, _ in typed))
            if name in self.predicates:
                if self.predicates[name] == predicate:
                    continue  # the same declaration repeated: harmless (PDDLStream keeps one)
                raise self.error(DuplicateName, decl, f"predicate {name!r} is declared twice")
            self.predicates[name] = predicate

    def declare_functions(self, node: SList) -> None:
        items = node.items[1:]
        index = 0
        while index < len(items):
            decl = self.expect_list(items[index], "a function declaration (name ?x ...)")
            index += 1
            if index < len(items) and isinstance(items[index], Symbol) and \
                    items[index].text == "-":  # type: ignore[union-attr]
                if index + 1 >= len(items):
                    raise self.error(PDDLSyntaxError, items[index], "expected a type after '-'")
                result = self.expect_symbol(items[index + 1], "a function type")
                if result.text != "number":
                    raise self.error(UnsupportedRequirement, result, "only numeric functions "
                                     "(- number) are supported, for action costs")
                index += 2
            if not decl.items:
                raise self.error(PDDLSyntaxError, decl, "empty function declaration")
            name = self.expect_name(decl.items[0], "a function name")
            if name in self.functions or name in self.predicates:
                raise self.error(DuplicateName, decl, f"function {name!r} is declared twice")
            typed = self.parse_typed_list(decl.items[1:], variables=True, what="variable")
            self.functions[name] = Function(name, tuple(p for p, _ in typed))

    def derived_rule(self, node: SList) -> Axiom:
        if len(node) != 3:
            raise self.error(PDDLSyntaxError, node, "expected (:derived (name ?x ...) condition)")
        head = self.expect_list(node.items[1], "(name ?x ...)")
        if not head.items:
            raise self.error(PDDLSyntaxError, head, "expected (name ?x ...)")
        name = self.expect_name(head.items[0], "a derived predicate name")
        predicate = self.predicates.get(name)
        if predicate is None:
            raise self.error(UndeclaredPredicate, head, f"derived predicate {name!r} must be "
                             "declared in :predicates")
        parameters = self.parameters(SList(head.items[1:], head.line, head.column),
                                     f"derived predicate {name!r}")
        if len(parameters) != predicate.arity:
            raise self.error(ArityMismatch, head, f"derived predicate {name!r} is declared with "
                             f"{predicate.arity} parameter(s), defined with {len(parameters)}")
        # an untyped rule head inherits the declaration's types
        parameters = tuple(p if p.types != (OBJECT,) else TypedName(p.name, d.types)
                           for p, d in zip(parameters, predicate.parameters))
        scope = {p.name: p.types for p in parameters}
        condition = self.condition(node.items[2], scope)
        return Axiom(name, parameters, condition)

    def action(self, node: SList) -> Action:
        if len(node) < 2:
            raise self.error(PDDLSyntaxError, node, "expected an action name after :action")
        name = self.expect_name(node.items[1], "an action name")
        parameters: tuple[TypedName, ...] = ()
        precondition: Condition = Truth()
        effect: Effect = AndEffect(())
        items = node.items[2:]
        if len(items) % 2:
            raise self.error(PDDLSyntaxError, items[-1], f"action {name!r}: expected "
                             ":parameters, :precondition and :effect, each followed by a value")
        seen: set[str] = set()
        pairs = [(items[i], items[i + 1]) for i in range(0, len(items), 2)]
        keyed: list[tuple[str, Node]] = []  # (keyword, value), the keywords checked
        for key_node, value in pairs:
            key = self.expect_symbol(key_node, ":parameters, :precondition or :effect")
            keyed.append((key.text, value))
            if key.text in seen:
                raise self.error(DuplicateName, key, f"action {name!r}: {key.text} given twice")
            seen.add(key.text)
            if key.text == ":parameters":
                parameters = self.parameters(value, f"the parameters of {name!r}")
            elif key.text not in (":precondition", ":effect"):
                raise self.error(PDDLSyntaxError, key, f"action {name!r}: unexpected {key.raw!r}; "
                                 "expected :parameters, :precondition or :effect")
        scope = {p.name: p.types for p in parameters}
        for word, value in keyed:
            if word == ":precondition":
                precondition = self.condition(value, scope)
            elif word == ":effect":
                effect = self.effect(value, scope)
        return Action(name, parameters, precondition, effect)

    def effect(self, node: Node, scope: dict[str, tuple[str, ...]]) -> Effect:
        if isinstance(node, Symbol):
            raise self.error(PDDLSyntaxError, node, f"expected an effect in parentheses, found "
                             f"{node.raw!r}")
        if not node.items:
            return AndEffect(())
        head = node.head()
        if head is None:
            raise self.error(PDDLSyntaxError, node, "an effect must start with a name")
        if head == "and":
            return AndEffect(tuple(self.effect(item, scope) for item in node.items[1:]))
        if head == "not":
            self.expect_length(node, 2, "'not'")
            inner = self.expect_list(node.items[1], "an atom")
            return Delete(self.effect_atom(inner, scope))
        if head == "when":
            self.expect_length(node, 3, "'when'")
            return When(self.condition(node.items[1], scope), self.effect(node.items[2], scope))
        if head == "forall":
            self.expect_length(node, 3, "'forall'")
            variables = self.parameters(node.items[1], "the variables of 'forall'")
            inner_scope = dict(scope)
            inner_scope.update((v.name, v.types) for v in variables)
            return ForAllEffect(variables, self.effect(node.items[2], inner_scope))
        if head == "increase":
            return self.increase(node, scope)
        if head in _NUMERIC_EFFECTS:
            raise self.error(UnsupportedRequirement, node, f"numeric effect {head!r}: only "
                             "(increase (total-cost) ...) is supported")
        if head in ("or", "exists", "imply", "=") or head.startswith(":"):
            raise self.error(PDDLSyntaxError, node, f"{head!r} is not allowed in an effect")
        return Add(self.effect_atom(node, scope))

    def effect_atom(self, node: SList, scope: dict[str, tuple[str, ...]]) -> Atom:
        if not node.items or node.head() is None or node.head() in _RESERVED:
            raise self.error(PDDLSyntaxError, node, "expected an atom (predicate arg ...)")
        atom = self.atom(node, scope)
        if atom.predicate in self.derived:
            raise self.error(PDDLSemanticError, node, f"derived predicate {atom.predicate!r} "
                             "cannot be changed by an effect")
        return atom

    def increase(self, node: SList, scope: dict[str, tuple[str, ...]]) -> IncreaseCost:
        self.expect_length(node, 3, "'increase'")
        target = self.function_term(node.items[1], scope)
        if target.name != "total-cost" or target.args:
            raise self.error(UnsupportedRequirement, node.items[1], "only (increase (total-cost) "
                             "...) is supported (action costs)")
        amount_node = node.items[2]
        amount: float | FunctionTerm
        if isinstance(amount_node, Symbol):
            amount = _number(self, amount_node)
        else:
            amount = self.function_term(amount_node, scope)
        return IncreaseCost(amount, target)

    def function_term(self, node: Node, scope: dict[str, tuple[str, ...]]) -> FunctionTerm:
        flist = self.expect_list(node, "a function term such as (total-cost)")
        if not flist.items:
            raise self.error(PDDLSyntaxError, flist, "empty function term")
        name = self.expect_symbol(flist.items[0], "a function name").text
        function = self.functions.get(name)
        if function is None and name == TOTAL_COST and len(flist) == 1:
            # PDDLStream declares (total-cost) for every domain that uses action costs
            function = self.functions[name] = Function(name, ())
        elif function is None and name not in self.predicates:
            # a cost function used but not declared: Fast Downward (so PDDLStream) takes it
            # with the arity it is used with; so do we, saying so
            logging.getLogger(__name__).warning(
                "%s:%s:%s: function %r is not declared in :functions; declared from its use",
                self.filename, flist.line, flist.column, name)
            function = self.functions[name] = Function(name, tuple(
                TypedName(f"?a{i}") for i in range(len(flist) - 1)))
        if function is None:
            raise self.error(UndeclaredPredicate, flist, f"undeclared function {name!r}; "
                             f"declared: {_listing(self.functions)}")
        if len(flist) - 1 != function.arity:
            raise self.error(ArityMismatch, flist, f"function {name!r} takes {function.arity} "
                             f"argument(s), found {len(flist) - 1}")
        return FunctionTerm(name, tuple(self.term(arg, scope)[0] for arg in flist.items[1:]))


def _number(parser: _Parser, symbol: Symbol) -> float:
    """A cost or function value: PDDL's number syntax, non-negative, at most MAX_NUMBER, so
    that every backend reads the same value (this is the one check of numbers)."""
    text = symbol.text
    if text.startswith("-") and _NUMBER.fullmatch(text, 1):
        raise parser.error(PDDLSemanticError, symbol, f"action costs must not be negative, "
                           f"found {symbol.raw}")
    if not _NUMBER.fullmatch(text):
        raise parser.error(PDDLSyntaxError, symbol, f"expected a number (digits, optionally "
                           f"'.' and digits, such as 3 or 2.5), found {symbol.raw!r}")
    value = float(text)
    if value > MAX_NUMBER:
        raise parser.error(PDDLSemanticError, symbol, f"the number {symbol.raw} is larger "
                           f"than {MAX_NUMBER:,}, the largest cost every planner can use")
    return value


# --------------------------------------------------------------------------- problem


_PROBLEM_SECTIONS = (":domain", ":requirements", ":objects", ":init", ":goal", ":metric")


class _ProblemParser(_Parser):
    def __init__(self, domain: Domain, filename: str | None) -> None:
        super().__init__(filename)
        self.domain = domain
        self.parents = domain.supertypes()
        self.predicates = {p.name: p for p in domain.predicates}
        self.functions = {f.name: f for f in domain.functions}
        self.derived = set(domain.derived_predicates)
        self.objects = {c.name: c.types for c in domain.constants}

    def parse(self, root: SList) -> Problem:
        name, sections = self.definition_header(root, "problem")
        by_head: dict[str, SList] = {}
        for node in sections:
            slist, head = self.section(node, _PROBLEM_SECTIONS)
            if head in by_head:
                raise self.error(DuplicateName, slist, f"section {head} appears twice")
            by_head[head] = slist
        if ":domain" not in by_head:
            raise self.error(PDDLSyntaxError, root, "missing (:domain NAME)")
        domain_node = by_head[":domain"]
        self.expect_length(domain_node, 2, ":domain")
        domain_name = self.expect_name(domain_node.items[1], "a domain name")
        if domain_name != self.domain.name:
            raise self.error(PDDLSemanticError, domain_node.items[1], f"problem is for domain "
                             f"{domain_name!r}, but the domain file defines "
                             f"{self.domain.name!r}")
        requirements: tuple[str, ...] = ()
        if ":requirements" in by_head:
            requirements = self.check_requirements(by_head[":requirements"])
        objects: list[TypedName] = []
        listed: set[str] = set()  # a set: the list scan was quadratic (100k objects > 120 s)
        if ":objects" in by_head:
            for obj, symbol in self.parse_typed_list(by_head[":objects"].items[1:],
                                                     variables=False, what="object"):
                if obj.name in listed:
                    raise self.error(DuplicateName, symbol, f"object {symbol.raw!r} is declared "
                                     "twice")
                self.declare_object(obj, symbol, "object")
                listed.add(obj.name)
                objects.append(obj)
        init: list[Atom] = []
        numeric: dict[FunctionTerm, float] = {}
        if ":init" in by_head:
            init = self.init(by_head[":init"], numeric)
        if ":goal" not in by_head:
            raise self.error(PDDLSyntaxError, root, "missing (:goal ...)")
        goal_node = by_head[":goal"]
        self.expect_length(goal_node, 2, ":goal")
        goal = self.condition(goal_node.items[1], {})
        metric = self.metric(by_head[":metric"]) if ":metric" in by_head else None
        return Problem(
            name=name,
            domain_name=domain_name,
            objects=tuple(objects),
            init=tuple(init),
            init_numeric=tuple(numeric.items()),
            goal=goal,
            metric=metric,
            requirements=requirements,
        )

    def init(self, node: SList, numeric: dict[FunctionTerm, float]) -> list[Atom]:
        atoms: dict[Atom, None] = {}
        for item in node.items[1:]:
            fact = self.expect_list(item, "a fact (predicate obj ...)")
            head = fact.head()
            if head == "=":
                self.expect_length(fact, 3, "'='")
                term = self.ground_function_term(fact.items[1])
                value_node = self.expect_symbol(fact.items[2], "a number")
                numeric[term] = _number(self, value_node)
                continue
            if head == "not":
                # closed world: negative initial facts say nothing new
                self.expect_length(fact, 2, "'not'")
                self.atom(self.expect_list(fact.items[1], "an atom"), {})
                continue
            if head is None or head in _RESERVED:
                raise self.error(PDDLSyntaxError, fact, "expected a ground atom in :init")
            atom = self.atom(fact, {})
            if atom.predicate in self.derived:
                raise self.error(PDDLSemanticError, fact, f"derived predicate {atom.predicate!r} "
                                 "cannot be given in :init (it is computed by its rules)")
            atoms[atom] = None
        return list(atoms)

    def ground_function_term(self, node: Node) -> FunctionTerm:
        flist = self.expect_list(node, "a function term such as (road-length a b)")
        if not flist.items:
            raise self.error(PDDLSyntaxError, flist, "empty function term")
        name = self.expect_symbol(flist.items[0], "a function name").text
        function = self.functions.get(name)
        if function is None:
            raise self.error(UndeclaredPredicate, flist, f"undeclared function {name!r}")
        if len(flist) - 1 != function.arity:
            raise self.error(ArityMismatch, flist, f"function {name!r} takes {function.arity} "
                             f"argument(s), found {len(flist) - 1}")
        return FunctionTerm(name, tuple(self.term(a, {})[0] for a in flist.items[1:]))

    def metric(self, node: SList) -> Metric:
        self.expect_length(node, 3, ":metric")
        direction = self.expect_symbol(node.items[1], "minimize or maximize").text
        if direction not in ("minimize", "maximize"):
            raise self.error(PDDLSyntaxError, node.items[1], "expected minimize or maximize")
        expression = self.ground_function_term(node.items[2])
        return Metric(direction, expression)
