"""Load a trusted constraints file: ``def constraints(c):`` plus optional docstring and VERSION.

This runs the file's Python in this process, so it is for files a person wrote. Files written
by a VLM go through the sandbox (a child process that returns the constraint set as JSON).
Whatever goes wrong is a :class:`ConstraintError` that names the file and the line: a syntax
error, a missing ``constraints`` function, a bad call on ``c``, or any exception the file raises
(reported at the innermost line of the file in the traceback).
"""

from __future__ import annotations

import ast
import os
import traceback

from ..errors import ConstraintError
from ..pddl.model import Domain, Problem
from ..textfile import read_text_file
from .builder import ConstraintBuilder
from .model import ConstraintSet
from .policy import MAX_SOURCE_BYTES, parse_source

SUPPORTED_VERSIONS = (1,)
#: Hand-written files may be larger than the untrusted limit (generated tables of
#: constraints), but not unbounded.
MAX_TRUSTED_BYTES = 16_000_000


def load_constraints(path: str | os.PathLike, domain: Domain, problem: Problem | None = None,
                     *, trusted: bool = True, limits=None) -> ConstraintSet:
    """The constraint set a file defines. ``trusted=True`` (hand-written files) runs it here,
    raw Z3 callbacks allowed; ``trusted=False`` runs it in the sandbox
    (:mod:`coast_z3.constraints.sandbox`, with ``limits``), as every VLM-written file is."""
    filename = os.fspath(path)
    # an untrusted file over the policy's limit is refused before a byte is read (a 300 MB
    # file was read whole first); /dev/zero, FIFOs and directories are refused by kind
    source = read_text_file(filename, max_bytes=MAX_SOURCE_BYTES if not trusted
                            else MAX_TRUSTED_BYTES, error=ConstraintError,
                            what="constraints file")
    if not trusted:
        from .sandbox import run_sandboxed

        return run_sandboxed(source, domain, problem, filename=filename, limits=limits)
    return constraints_from_source(source, domain, problem, filename=filename, trusted=trusted)


def constraints_from_source(source: str, domain: Domain, problem: Problem | None = None, *,
                            filename: str = "<constraints>", trusted: bool = True,
                            builtins: dict | None = None) -> ConstraintSet:
    """Run ``source`` in this process. ``builtins`` replaces Python's builtins for the
    file's code (the sandboxed child passes its small safe table)."""
    tree = parse_source(source, filename)
    try:
        code = compile(tree, filename, "exec")
    except SyntaxError as exc:
        raise ConstraintError(f"syntax error: {exc.msg}", filename=filename, line=exc.lineno,
                              column=exc.offset) from None
    except (RecursionError, MemoryError):
        raise ConstraintError("the code nests too deeply for Python's compiler; write it "
                              "with loops", filename=filename) from None
    namespace: dict = {"__name__": "coast_z3_constraints", "__file__": filename}
    if builtins is not None:
        namespace["__builtins__"] = builtins
    builder = ConstraintBuilder(domain, problem, filename=filename, trusted=trusted)
    try:
        exec(code, namespace)  # noqa: S102 - trusted files only, see the module docstring
        entry = namespace.get("constraints")
        if not callable(entry):
            raise ConstraintError("the file defines no function 'constraints(c)'",
                                  filename=filename, line=1)
        entry(builder)
    except ConstraintError:
        raise
    except Exception as exc:  # anything the user's code raises, located in their file
        raise ConstraintError(f"{type(exc).__name__}: {exc}", filename=filename,
                              line=_innermost_line(exc, filename)) from exc
    version = namespace.get("VERSION", 1)
    if version not in SUPPORTED_VERSIONS:
        raise ConstraintError(f"VERSION = {version!r} is not supported (known: "
                              f"{', '.join(map(str, SUPPORTED_VERSIONS))})", filename=filename,
                              line=_assignment_line(tree, "VERSION"))
    return builder.build(ast.get_docstring(tree) or "", version)


def _innermost_line(exc: BaseException, filename: str) -> int | None:
    line = None
    for frame in traceback.extract_tb(exc.__traceback__):
        if frame.filename == filename:
            line = frame.lineno
    return line


def _assignment_line(tree: ast.Module, name: str) -> int | None:
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == name for t in node.targets):
            return node.lineno
    return None
