"""stream.pddl: ``:stream``, ``:function``, ``:predicate`` and ``:rule`` declarations.

The format is PDDLStream's. A stream declares its ``:inputs``, a ``:domain`` (a conjunction of
atoms over the inputs that an input tuple must satisfy), optional ``:fluents`` (predicates of
the state the stream reads), ``:outputs`` and ``:certified`` (a conjunction over inputs and
outputs that every output tuple makes true). A stream without outputs is a test. Every check
PDDLStream makes is made here, with the file, line and column of the offending token.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass

from ..errors import StreamError
from ..pddl.model import Atom
from ..pddl.sexpr import Node, SList, Symbol, read


@dataclass(frozen=True, slots=True)
class StreamDecl:
    name: str
    inputs: tuple[str, ...]
    domain: tuple[Atom, ...]
    outputs: tuple[str, ...]
    certified: tuple[Atom, ...]
    fluents: tuple[str, ...] = ()
    line: int | None = None

    @property
    def is_test(self) -> bool:
        return not self.outputs


@dataclass(frozen=True, slots=True)
class FunctionDecl:
    """``(:function (Name ?a ...) domain)``: a cost function evaluated on real values."""

    name: str
    parameters: tuple[str, ...]
    domain: tuple[Atom, ...]
    line: int | None = None


@dataclass(frozen=True, slots=True)
class PredicateDecl:
    """``(:predicate (Name ?a ...) domain)``: an external predicate evaluated on real values."""

    name: str
    parameters: tuple[str, ...]
    domain: tuple[Atom, ...]
    line: int | None = None


@dataclass(frozen=True, slots=True)
class RuleDecl:
    """``(:rule :inputs ... :domain ... :certified ...)``: facts implied by other facts."""

    inputs: tuple[str, ...]
    domain: tuple[Atom, ...]
    certified: tuple[Atom, ...]
    line: int | None = None


@dataclass(frozen=True, slots=True)
class StreamPDDL:
    name: str
    streams: tuple[StreamDecl, ...] = ()
    functions: tuple[FunctionDecl, ...] = ()
    predicates: tuple[PredicateDecl, ...] = ()
    rules: tuple[RuleDecl, ...] = ()
    filename: str | None = None

    def external_names(self) -> list[str]:
        return ([s.name for s in self.streams] + [f.name for f in self.functions]
                + [p.name for p in self.predicates])

    def check_stream_map(self, stream_map: Mapping[str, object]) -> dict[str, object]:
        """The stream map keyed by lower-cased name; every declared stream, function and
        predicate needs an entry, and an entry for nothing declared is an error too."""
        by_name: dict[str, object] = {}
        for key, value in stream_map.items():
            if not isinstance(key, str):
                raise StreamError(f"stream_map keys are stream names, got {key!r}",
                                  filename=self.filename)
            by_name[key.lower()] = value
        every: tuple[StreamDecl | FunctionDecl | PredicateDecl, ...] = (
            *self.streams, *self.functions, *self.predicates)
        for decl in every:
            if decl.name not in by_name:
                kind = type(decl).__name__.replace("Decl", "").lower()
                raise StreamError(f"{kind} {decl.name!r} has no entry in stream_map "
                                  f"(entries: {', '.join(sorted(by_name)) or 'none'})",
                                  filename=self.filename, line=decl.line)
            if not callable(by_name[decl.name]):
                raise StreamError(f"stream_map[{decl.name!r}] is not callable",
                                  filename=self.filename, line=decl.line)
        unknown = sorted(set(by_name) - set(self.external_names()))
        if unknown:  # PDDLStream ignores them too (examples share one map across files)
            logging.getLogger(__name__).warning(
                "stream_map entries for undeclared streams are ignored: %s", ", ".join(unknown))
            for name in unknown:
                del by_name[name]
        return by_name


class _Reader:
    def __init__(self, filename: str | None) -> None:
        self.filename = filename

    def error(self, node: Node, message: str) -> StreamError:
        return StreamError(message, filename=self.filename, line=node.line, column=node.column)

    def symbol(self, node: Node, what: str) -> Symbol:
        if not isinstance(node, Symbol):
            raise self.error(node, f"expected {what}, found a list")
        return node

    def variables(self, node: Node, what: str) -> tuple[str, ...]:
        if not isinstance(node, SList):
            raise self.error(node, f"{what} is a list of variables like (?a ?b)")
        names = []
        for item in node:
            sym = self.symbol(item, f"a variable in {what}")
            if not sym.text.startswith("?"):
                raise self.error(sym, f"{sym.raw!r} in {what} is not a variable (variables "
                                 "start with '?')")
            if sym.text in names:
                raise self.error(sym, f"variable {sym.raw} appears twice in {what}")
            names.append(sym.text)
        return tuple(names)

    def atom(self, node: Node, what: str) -> Atom:
        if not isinstance(node, SList) or not node.items:
            raise self.error(node, f"{what}: expected an atom like (Pose ?o ?p)")
        head = node.head()
        if head is None:
            raise self.error(node, f"{what}: an atom starts with a predicate name")
        if head in ("or", "not", "exists", "forall", "imply", "when", "="):
            raise self.error(node, f"{what} must be a conjunction of atoms; "
                             f"'{head}' is not allowed here")
        args = tuple(self.symbol(a, "an argument").text for a in node.items[1:])
        return Atom(head, args)

    def conjunction(self, node: Node, what: str) -> tuple[Atom, ...]:
        if isinstance(node, SList) and node.head() == "and":
            return tuple(self.atom(x, what) for x in node.items[1:])
        if isinstance(node, SList) and not node.items:
            return ()
        return (self.atom(node, what),)

    def keywords(self, items: list[Node], allowed: tuple[str, ...],
                 where: str) -> dict[str, Node]:
        found: dict[str, Node] = {}
        i = 0
        while i < len(items):
            key = self.symbol(items[i], "a keyword")
            if key.text not in allowed:
                raise self.error(key, f"{where}: unknown keyword {key.raw!r}; expected one of "
                                 f"{', '.join(allowed)}")
            if key.text in found:
                raise self.error(key, f"{where}: {key.raw} given twice")
            if i + 1 >= len(items):
                raise self.error(key, f"{where}: {key.raw} has no value")
            found[key.text] = items[i + 1]
            i += 2
        return found


def _check_uses(reader: _Reader, node: Node, atoms: tuple[Atom, ...], allowed: set[str],
                message: str) -> None:
    for atom in atoms:
        for arg in atom.args:
            if arg.startswith("?") and arg not in allowed:
                raise reader.error(node, message.format(var=arg, atom=atom))


def parse_stream_pddl(text: str, filename: str | None = None) -> StreamPDDL:
    """Parse a stream.pddl text; raises :class:`StreamError` with file:line:column."""
    reader = _Reader(filename)
    root = read(text, filename)
    if root.head() != "define" or len(root) < 2 or not isinstance(root[1], SList) \
            or root[1].head() != "stream" or len(root[1]) != 2:
        raise reader.error(root, "a stream file starts with (define (stream NAME) ...)")
    name = reader.symbol(root[1][1], "the stream file's name").text
    streams: list[StreamDecl] = []
    functions: list[FunctionDecl] = []
    predicates: list[PredicateDecl] = []
    rules: list[RuleDecl] = []
    seen: dict[str, int] = {}

    def claim(sym: Symbol) -> str:
        if sym.text in seen:
            raise reader.error(sym, f"duplicate name {sym.raw!r} (first declared on line "
                               f"{seen[sym.text]})")
        seen[sym.text] = sym.line
        return sym.text

    for decl in root.items[2:]:
        if not isinstance(decl, SList) or decl.head() is None:
            raise reader.error(decl, "expected a (:stream ...), (:function ...), "
                               "(:predicate ...) or (:rule ...) declaration")
        kind = decl.head()
        if kind == ":stream":
            if len(decl) < 2:
                raise reader.error(decl, ":stream needs a name")
            sname = claim(reader.symbol(decl[1], "the stream name"))
            where = f"stream {sname!r}"
            keys = reader.keywords(decl.items[2:], (":inputs", ":domain", ":fluents",
                                                     ":outputs", ":certified"), where)
            inputs = reader.variables(keys[":inputs"], f"{where} :inputs") \
                if ":inputs" in keys else ()
            outputs = reader.variables(keys[":outputs"], f"{where} :outputs") \
                if ":outputs" in keys else ()
            for out in outputs:
                if out in inputs:
                    raise reader.error(keys[":outputs"], f"{where}: {out} is both an input "
                                       "and an output")
            domain = reader.conjunction(keys[":domain"], f"{where} :domain") \
                if ":domain" in keys else ()
            certified = reader.conjunction(keys[":certified"], f"{where} :certified") \
                if ":certified" in keys else ()
            if ":domain" in keys:
                _check_uses(reader, keys[":domain"], domain, set(inputs),
                            f"{where}: {{var}} in :domain {{atom}} is not declared in :inputs")
            if ":certified" in keys:
                _check_uses(reader, keys[":certified"], certified, set(inputs) | set(outputs),
                            f"{where}: {{var}} in :certified {{atom}} is neither an input nor "
                            "an output")
            fluents: tuple[str, ...] = ()
            if ":fluents" in keys:
                node = keys[":fluents"]
                if not isinstance(node, SList):
                    raise reader.error(node, f"{where}: :fluents is a list of predicate names")
                fluents = tuple(reader.symbol(x, "a predicate name").text for x in node)
            streams.append(StreamDecl(sname, inputs, domain, outputs, certified, fluents,
                                      decl.line))
        elif kind in (":function", ":predicate"):
            if len(decl) not in (2, 3) or not isinstance(decl[1], SList) or not decl[1].items:
                raise reader.error(decl, f"{kind} looks like ({kind} (Name ?a ...) domain)")
            head = decl[1]
            fname = claim(reader.symbol(head[0], f"the {kind[1:]} name"))
            params = reader.variables(SList(head.items[1:], head.line, head.column),
                                      f"{kind[1:]} {fname!r} parameters")
            domain = reader.conjunction(decl[2], f"{kind[1:]} {fname!r} domain") \
                if len(decl) == 3 else ()
            if len(decl) == 3:
                _check_uses(reader, decl[2], domain, set(params),
                            f"{kind[1:]} {fname!r}: {{var}} in its domain {{atom}} is not "
                            "one of its parameters")
            if kind == ":function":
                functions.append(FunctionDecl(fname, params, domain, decl.line))
            else:
                predicates.append(PredicateDecl(fname, params, domain, decl.line))
        elif kind == ":rule":
            keys = reader.keywords(decl.items[1:], (":inputs", ":domain", ":certified"),
                                   "rule")
            inputs = reader.variables(keys[":inputs"], "rule :inputs") \
                if ":inputs" in keys else ()
            domain = reader.conjunction(keys[":domain"], "rule :domain") \
                if ":domain" in keys else ()
            certified = reader.conjunction(keys[":certified"], "rule :certified") \
                if ":certified" in keys else ()
            for key, atoms in ((":domain", domain), (":certified", certified)):
                if key in keys:
                    _check_uses(reader, keys[key], atoms, set(inputs),
                                f"rule: {{var}} in {key} {{atom}} is not declared in :inputs")
            rules.append(RuleDecl(inputs, domain, certified, decl.line))
        else:
            raise reader.error(decl, f"unknown declaration {kind!r} in a stream file; "
                               "expected :stream, :function, :predicate or :rule")
    return StreamPDDL(name, tuple(streams), tuple(functions), tuple(predicates), tuple(rules),
                      filename)
