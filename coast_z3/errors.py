"""Typed errors of coast-z3.

Every error the library raises on purpose derives from :class:`CoastZ3Error`, so callers (and the
command line, which turns them into exit code 2 without a traceback) can tell bad input from a bug.
Errors about a file carry the file name, line and column, because the first thing a user does with
a parse error is open the file at that place.
"""

from __future__ import annotations


class CoastZ3Error(Exception):
    """Base class of every error coast-z3 raises deliberately."""


class SourceError(CoastZ3Error):
    """An error located in a source file (PDDL, plan file, constraints file).

    ``str(error)`` reads ``file:line:column: message`` like a compiler diagnostic, so editors and
    terminals can jump to the place.
    """

    def __init__(
        self,
        message: str,
        *,
        filename: str | None = None,
        line: int | None = None,
        column: int | None = None,
    ) -> None:
        self.message = message
        self.filename = filename
        self.line = line
        self.column = column
        super().__init__(self._render())

    def _render(self) -> str:
        where = self.filename or "<string>"
        if self.line is not None:
            where += f":{self.line}"
            if self.column is not None:
                where += f":{self.column}"
        return f"{where}: {self.message}"

    def __reduce__(self):  # keep pickling (worker processes) working with keyword-only fields
        return (
            _rebuild_source_error,
            (type(self), self.message, self.filename, self.line, self.column),
        )


def _rebuild_source_error(cls, message, filename, line, column):
    return cls(message, filename=filename, line=line, column=column)


class PDDLError(SourceError):
    """Anything wrong with a PDDL domain or problem file."""


class PDDLSyntaxError(PDDLError):
    """The text is not well-formed PDDL (parentheses, unexpected token, missing section)."""


class UnsupportedRequirement(PDDLError):
    """The file asks for a PDDL requirement (or uses a feature) that coast-z3 does not support."""


class PDDLSemanticError(PDDLError):
    """Well-formed PDDL that refers to something inconsistent with its declarations."""


class UndeclaredPredicate(PDDLSemanticError):
    """A predicate (or function) is used but not declared in the domain."""


class ArityMismatch(PDDLSemanticError):
    """A predicate, function or action is used with the wrong number of arguments."""


class UnknownType(PDDLSemanticError):
    """A type is used but not declared in ``:types``."""


class UnknownObject(PDDLSemanticError):
    """An object, constant or variable is used but never declared or bound."""


class DuplicateName(PDDLSemanticError):
    """Two declarations share a name where names must be unique."""


class TypeMismatch(PDDLSemanticError):
    """An argument's type is not compatible with the declared parameter type."""


class PlanFormatError(SourceError):
    """A plan file could not be read (one ``(action arg ...)`` per line, ``;`` comments)."""


class ConstraintError(SourceError):
    """A constraints file is wrong: unknown predicate or action, wrong arity, unknown parameter
    name, type mismatch, a variable used but never bound, or Python that does not run. The
    location is the line of the offending call in the constraints file."""


class SandboxError(ConstraintError):
    """An untrusted constraints file was stopped by the sandbox: it ran out of CPU time,
    memory or wall-clock time, or its process died. The parent process is unaffected."""


class StreamError(SourceError):
    """A stream.pddl file or a stream map is inconsistent: undeclared input, non-conjunctive
    domain, duplicate name, an output that is also an input, a missing stream_map entry."""


class StreamFunctionError(CoastZ3Error):
    """A stream function raised (reported with the stream's name and inputs); raised only
    with ``fail_fast``, otherwise the call counts as a failed sample."""


class GroundingError(CoastZ3Error):
    """The task cannot be grounded (for example a cost function without a value in ``:init``)."""


class GroundingTimeout(CoastZ3Error, TimeoutError):
    """Grounding ran past the deadline it was given (checked between batches of candidate
    bindings). Not a :class:`GroundingError`: the task may be fine, the time was short."""


class PlannerError(CoastZ3Error):
    """A task planner backend could not run (missing binary, unsupported feature, bad option)."""


class UnknownBackend(PlannerError):
    """No planner backend is registered under the requested name."""


class SimError(CoastZ3Error):
    """A simulation request that cannot be met: an unknown body or robot name, a body added
    twice, an attachment that does not exist."""


class OptionError(CoastZ3Error, ValueError):
    """Options that do not fit together (a baseline that fixes its planner given another), or
    a value an option does not take (an unknown method or COAST encoding). A ValueError too,
    as a bad argument value is in Python."""
