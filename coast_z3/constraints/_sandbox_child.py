"""The sandboxed side of :mod:`coast_z3.constraints.sandbox` (run as ``python -I -B -m``).

Reads one JSON request on stdin, checks the policy again (the parent may be a different
version of the code), runs the file with the safe builtins only and writes one JSON reply on
stdout. Nothing else is ever written: the file has no ``print`` and no ``sys``.
"""

from __future__ import annotations

import builtins
import json
import sys


def _reply(payload: dict) -> None:
    from .reply import MAX_REPLY_BYTES

    text = json.dumps(payload)
    if len(text) > MAX_REPLY_BYTES:  # say so here, where the line is still known to no one
        text = json.dumps({"ok": False, "error": {
            "kind": "constraint", "filename": None, "line": None, "column": None,
            "message": f"the constraint set is {len(text) / 1e6:.0f} MB as JSON, more than "
                       f"the sandbox's limit of {MAX_REPLY_BYTES // 1_000_000} MB"}})
    sys.stdout.write(text)
    sys.stdout.flush()


def _error(exc: BaseException, kind: str) -> dict:
    return {"ok": False, "error": {"kind": kind, "message": getattr(exc, "message", str(exc)),
                                   "filename": getattr(exc, "filename", None),
                                   "line": getattr(exc, "line", None),
                                   "column": getattr(exc, "column", None)}}


def main() -> None:
    request = json.loads(sys.stdin.read())
    from ..errors import ConstraintError
    from ..pddl.model import Problem, TypedName
    from ..pddl.parser import parse_domain
    from .loader import constraints_from_source
    from .policy import SAFE_BUILTINS, check_untrusted_source

    filename = request["filename"]
    try:
        domain = parse_domain(request["domain_pddl"], "domain.pddl")
        problem = None
        if request["objects"]:
            problem = Problem("sandbox", domain.name, tuple(
                TypedName(name, tuple(types)) for name, types in request["objects"]))
        check_untrusted_source(request["source"], filename)
        safe = {name: getattr(builtins, name) for name in SAFE_BUILTINS}
        result = constraints_from_source(request["source"], domain, problem, filename=filename,
                                         trusted=False, builtins=safe)
    except ConstraintError as exc:
        cause = exc.__cause__
        _reply(_error(exc, "memory" if isinstance(cause, MemoryError) else "constraint"))
        return
    except MemoryError as exc:
        _reply(_error(exc, "memory"))
        return
    except RecursionError:
        _reply({"ok": False, "error": {"kind": "constraint", "filename": filename, "line": None,
                                       "column": None, "message": "the file's constraints nest "
                                       "too deeply to process; write them flatter"}})
        return
    _reply({"ok": True, "constraints": result.to_dict()})


if __name__ == "__main__":
    main()
