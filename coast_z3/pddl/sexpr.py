"""S-expression reader for PDDL that keeps the line and column of every token.

PDDL is case-insensitive, so symbols are lower-cased here, once; the original spelling is kept
for messages. Comments start with ``;`` and run to the end of the line.

The reader is a single regular-expression scan (C speed) plus an explicit stack, so deep nesting
never hits Python's recursion limit and a 30-block problem reads in about a millisecond.
"""

from __future__ import annotations

import re
from collections.abc import Iterator

from ..errors import PDDLSyntaxError

_TOKEN = re.compile(r"\s*(?:(;[^\n]*)|(\()|(\))|([^\s();]+))")


class Symbol:
    """An atom of the s-expression: a name, a variable (``?x``), a keyword or a number."""

    __slots__ = ("text", "raw", "line", "column")

    def __init__(self, raw: str, line: int, column: int) -> None:
        self.raw = raw
        self.text = raw.lower()
        self.line = line
        self.column = column

    def __repr__(self) -> str:
        return f"Symbol({self.raw!r} @{self.line}:{self.column})"


class SList:
    """A parenthesised list; ``line`` and ``column`` are those of its opening parenthesis."""

    __slots__ = ("items", "line", "column")

    def __init__(self, items: list[Node], line: int, column: int) -> None:
        self.items = items
        self.line = line
        self.column = column

    def __len__(self) -> int:
        return len(self.items)

    def __iter__(self) -> Iterator[Node]:
        return iter(self.items)

    def __getitem__(self, index):
        return self.items[index]

    def head(self) -> str | None:
        """The lower-cased first symbol, or None when the list is empty or starts with a list."""
        if self.items and isinstance(self.items[0], Symbol):
            return self.items[0].text
        return None

    def __repr__(self) -> str:
        return f"SList({len(self.items)} items @{self.line}:{self.column})"


Node = Symbol | SList


def read(text: str, filename: str | None = None) -> SList:
    """Read exactly one top-level s-expression list from ``text``.

    Raises :class:`PDDLSyntaxError` with the position of the first problem: an unbalanced
    parenthesis, a stray token outside the list, or an empty file.
    """
    nodes = read_all(text, filename)
    if not nodes:
        raise PDDLSyntaxError("empty file: expected '(define ...)'", filename=filename, line=1,
                              column=1)
    first = nodes[0]
    if isinstance(first, Symbol):
        raise PDDLSyntaxError(f"expected '(' but found {first.raw!r}", filename=filename,
                              line=first.line, column=first.column)
    if len(nodes) > 1:
        extra = nodes[1]
        raise PDDLSyntaxError("unexpected text after the closing parenthesis of the definition",
                              filename=filename, line=extra.line, column=extra.column)
    return first


def read_all(text: str, filename: str | None = None) -> list[Node]:
    """Read every top-level s-expression in ``text`` (used for plan files)."""
    stack: list[SList] = []
    top: list[Node] = []
    line = 1
    line_start = 0
    pos = 0
    end = len(text)
    match = _TOKEN.match
    while pos < end:
        m = match(text, pos)
        if m is None:  # only whitespace can fail to match
            break
        start = m.start(m.lastindex) if m.lastindex else m.end()
        newlines = text.count("\n", pos, start)
        if newlines:
            line += newlines
            line_start = text.rindex("\n", pos, start) + 1
        column = start - line_start + 1
        pos = m.end()
        kind = m.lastindex
        if kind is None:
            break
        if kind == 1:  # comment
            continue
        if kind == 2:
            stack.append(SList([], line, column))
        elif kind == 3:
            if not stack:
                raise PDDLSyntaxError("unbalanced ')': no list is open here", filename=filename,
                                      line=line, column=column)
            done = stack.pop()
            (stack[-1].items if stack else top).append(done)
        else:
            sym = Symbol(m.group(4), line, column)
            (stack[-1].items if stack else top).append(sym)
    if stack:
        opened = stack[-1]
        raise PDDLSyntaxError(
            f"unbalanced '(': the list opened at line {opened.line}, column {opened.column} is "
            "never closed (end of file reached)",
            filename=filename, line=opened.line, column=opened.column)
    return top
