"""What an untrusted constraints file may contain: an allow-list over Python's syntax tree.

A VLM-written file is data that happens to be Python. It may call the constraint API, bind
names, loop (``for``, comprehensions) and branch (``if``) over the API's object lists, and
build strings; it may not import, define classes or lambdas, loop with ``while``, touch any
attribute but the API's, or name anything private or dunder. The check runs before any code
does (in the parent, to give the debug prompt a precise line, and again in the sandboxed
child), and the child executes with a small table of harmless builtins only. This is one
layer of two: the child process's resource limits contain what the syntax cannot rule out
(``"x" * 10 ** 9`` is syntactically fine).
"""

from __future__ import annotations

import ast
from collections.abc import Iterator

from ..errors import ConstraintError

#: The constraint API (``c.<name>``) plus harmless methods of the str and list values a
#: file builds. ``format``/``format_map`` are absent on purpose: "{0.__class__}".format(x)
#: walks attributes at run time.
API_ATTRIBUTES = frozenset({
    "fact", "equal", "implies", "not_", "all_of", "any_of", "next", "exists", "forall",
    "action", "forbid", "never", "always", "at_most", "at_least", "before", "objects",
    "types"})
VALUE_ATTRIBUTES = frozenset({
    "append", "extend", "lower", "upper", "startswith", "endswith", "join", "split", "strip",
    "replace", "items", "keys", "values", "count", "index"})
ALLOWED_ATTRIBUTES = API_ATTRIBUTES | VALUE_ATTRIBUTES

#: Builtins the child offers; every other name resolves only if the file binds it.
SAFE_BUILTINS = ("abs", "all", "any", "bool", "dict", "enumerate", "float", "int", "len",
                 "list", "max", "min", "range", "reversed", "set", "sorted", "str", "sum",
                 "tuple", "zip", "True", "False", "None")
FORBIDDEN_NAMES = frozenset({
    "open", "exec", "eval", "compile", "getattr", "setattr", "delattr", "hasattr", "globals",
    "locals", "vars", "dir", "input", "breakpoint", "help", "memoryview", "type", "object",
    "super", "classmethod", "staticmethod", "property", "print", "exit", "quit", "id",
    "bytearray", "bytes", "iter", "callable", "format", "license", "credits",
    "copyright", "isinstance", "issubclass", "chr", "ord", "map", "filter"})

_ALLOWED_NODES: tuple[type, ...] = (
    ast.Module, ast.Expr, ast.Constant, ast.Name, ast.Load, ast.Store, ast.Assign,
    ast.AugAssign, ast.FunctionDef, ast.arguments, ast.arg, ast.Return, ast.For, ast.If,
    ast.Break, ast.Continue, ast.Pass, ast.ListComp, ast.SetComp, ast.GeneratorExp,
    ast.DictComp, ast.comprehension, ast.Call, ast.keyword, ast.Attribute, ast.Subscript,
    ast.Slice, ast.BinOp, ast.UnaryOp, ast.BoolOp, ast.Compare, ast.IfExp, ast.List, ast.Tuple,
    ast.Set, ast.Dict, ast.Starred, ast.JoinedStr, ast.FormattedValue,
    ast.Add, ast.Sub, ast.Mult, ast.Div, ast.FloorDiv, ast.Mod, ast.BitAnd, ast.BitOr,
    ast.Invert, ast.Not, ast.USub, ast.UAdd, ast.And, ast.Or, ast.Eq, ast.NotEq, ast.Lt,
    ast.LtE, ast.Gt, ast.GtE, ast.In, ast.NotIn, ast.Is, ast.IsNot)

_WHY = {ast.Import: "imports are not allowed", ast.ImportFrom: "imports are not allowed",
        ast.While: "'while' loops are not allowed (loop with 'for' over c.objects(...))",
        ast.Lambda: "lambdas are not allowed (write a def)",
        ast.ClassDef: "classes are not allowed", ast.With: "'with' is not allowed",
        ast.Try: "'try' is not allowed", ast.Raise: "'raise' is not allowed",
        ast.Global: "'global' is not allowed", ast.Nonlocal: "'nonlocal' is not allowed",
        ast.Delete: "'del' is not allowed", ast.Yield: "generators are not allowed",
        ast.YieldFrom: "generators are not allowed", ast.Await: "async code is not allowed",
        ast.AsyncFunctionDef: "async code is not allowed", ast.Pow: "'**' is not allowed",
        ast.NamedExpr: "':=' is not allowed", ast.LShift: "shifts are not allowed",
        ast.RShift: "shifts are not allowed"}

MAX_SOURCE_BYTES = 256_000
#: The deepest syntax tree accepted. The child compiles and the builder walks what the tree
#: builds, both recursively; a 100k-term sum or 150k unary minus broke Python's own parser
#: in the parent. A real file nests some 15 levels (def, for, if, call, a chain of ``&``).
MAX_SYNTAX_DEPTH = 200


def policy_violations(tree: ast.AST) -> Iterator[tuple[ast.AST, str]]:
    """Every node the untrusted-file policy rejects (or, for a node without a position, its
    parent), with the reason."""
    for node, where in _walk_located(tree):
        if not isinstance(node, _ALLOWED_NODES):
            why = _WHY.get(type(node), f"{type(node).__name__} is not allowed in an untrusted "
                                       "constraints file")
            yield where, why
            continue
        if isinstance(node, ast.Name) and _bad_name(node.id):
            yield node, f"the name {node.id!r} is not allowed in an untrusted constraints file"
        elif isinstance(node, ast.Attribute) and node.attr == "z3":
            yield node, ("raw Z3 callbacks (c.z3) are only allowed in trusted, hand-written "
                         "files (--trust); write the constraint with c.forbid, c.never, ...")
        elif isinstance(node, ast.Attribute) and node.attr not in ALLOWED_ATTRIBUTES:
            yield node, (f"the attribute {node.attr!r} is not allowed; an untrusted file may "
                         f"use c.{', c.'.join(sorted(API_ATTRIBUTES))}")
        elif isinstance(node, ast.FunctionDef):
            if node.decorator_list:
                yield node, ("decorators are not allowed in an untrusted file (raw Z3 "
                             "callbacks need a trusted, hand-written file: --trust)")
            if _bad_name(node.name):
                yield node, f"the name {node.name!r} is not allowed"
        elif isinstance(node, ast.arg) and _bad_name(node.arg):
            yield node, f"the name {node.arg!r} is not allowed"
        elif isinstance(node, ast.keyword) and node.arg is not None and node.arg.startswith("_"):
            yield node, f"the keyword {node.arg!r} is not allowed"
        elif (isinstance(node, ast.Constant) and isinstance(node.value, str)
              and "__" in node.value and _looks_like_dunder(node.value)):
            yield node, "strings naming dunder attributes are not allowed"


def _walk_located(tree: ast.AST) -> Iterator[tuple[ast.AST, ast.AST]]:
    """``ast.walk`` as (node, where) pairs: operator and context nodes have no position (and
    are shared singletons, so they must not be annotated), so they are located at their
    parent, and every rejection names a line."""
    yield tree, tree
    stack = [(tree, tree)]
    while stack:
        parent, at = stack.pop()
        for child in ast.iter_child_nodes(parent):
            where = child if hasattr(child, "lineno") else at
            yield child, where
            stack.append((child, where))


def too_deep(tree: ast.AST, limit: int = MAX_SYNTAX_DEPTH) -> ast.AST | None:
    """The first node (with a position) nested more than ``limit`` deep, or None; walked
    with an explicit stack, since the point is to refuse what recursion cannot walk."""
    stack = [(tree, 1, tree)]
    while stack:
        node, depth, where = stack.pop()
        if depth > limit:
            return where
        for child in ast.iter_child_nodes(node):
            stack.append((child, depth + 1, child if hasattr(child, "lineno") else where))
    return None


def parse_source(source: str, filename: str) -> ast.Module:
    """``ast.parse`` with every failure a :class:`ConstraintError`: a syntax error at its
    place, and Python's own parser giving up on nesting (``RecursionError``, or the
    ``MemoryError`` its stack overflow raises) as a message instead of a crash."""
    try:
        return ast.parse(source, filename=filename)
    except SyntaxError as exc:
        raise ConstraintError(f"syntax error: {exc.msg}", filename=filename, line=exc.lineno,
                              column=exc.offset) from None
    except (RecursionError, MemoryError):
        raise ConstraintError("the code nests too deeply for Python's parser (a very long "
                              "chain of operators or brackets?); write it with loops",
                              filename=filename) from None


def _bad_name(name: str) -> bool:
    return name.startswith("_") or name in FORBIDDEN_NAMES


def _looks_like_dunder(text: str) -> bool:
    start = text.find("__")
    return start >= 0 and text.find("__", start + 2) > start + 2


def check_untrusted_source(source: str, filename: str) -> ast.Module:
    """Parse ``source`` and apply the policy; the first violation is a
    :class:`ConstraintError` at its line and column."""
    if len(source.encode("utf-8", "replace")) > MAX_SOURCE_BYTES:
        raise ConstraintError(f"the file is larger than {MAX_SOURCE_BYTES // 1000} kB",
                              filename=filename, line=1)
    tree = parse_source(source, filename)
    deep = too_deep(tree)
    if deep is not None:
        column = getattr(deep, "col_offset", None)
        raise ConstraintError(f"rejected: the code nests more than {MAX_SYNTAX_DEPTH} levels "
                              "deep (a very long chain of operators?); write it with loops",
                              filename=filename, line=getattr(deep, "lineno", None),
                              column=None if column is None else column + 1)
    violations = sorted(policy_violations(tree),
                        key=lambda v: (getattr(v[0], "lineno", 0),
                                       getattr(v[0], "col_offset", 0),
                                       getattr(v[0], "end_lineno", 0) or 0,
                                       getattr(v[0], "end_col_offset", 0) or 0))
    if violations:
        node, why = violations[0]
        line = getattr(node, "lineno", None)
        column = getattr(node, "col_offset", None)
        raise ConstraintError(f"rejected: {why}", filename=filename, line=line,
                              column=None if column is None else column + 1)
    return tree
