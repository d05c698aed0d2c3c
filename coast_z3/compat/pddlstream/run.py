"""Run an unchanged PDDLStream script with coast-z3 behind its ``pddlstream`` imports.

``coast-z3 pddlstream SCRIPT [ARGS...]`` and ``python -m coast_z3.compat.pddlstream SCRIPT
[ARGS...]`` both come here: the aliases are installed, ``sys.argv`` and ``sys.path[0]`` are
what ``python SCRIPT ARGS...`` would give, and the script runs as ``__main__``."""

from __future__ import annotations

import os
import runpy
import sys
from collections.abc import Sequence

from coast_z3.errors import CoastZ3Error


class ScriptNotFound(CoastZ3Error):
    """The script to run does not exist."""


def run_script(script: str, args: Sequence[str] = ()) -> int:
    """Run ``script`` as ``__main__`` with ``args``; its exit status (0 when it returns)."""
    from . import alias

    if not os.path.isfile(script):
        raise ScriptNotFound(f"no such script: {script}")
    alias(force=True)
    saved_argv, saved_path = sys.argv, list(sys.path)
    sys.argv = [script, *args]
    sys.path.insert(0, os.path.dirname(os.path.abspath(script)))
    try:
        runpy.run_path(script, run_name="__main__")
    except SystemExit as done:  # the script's own exit (argparse, sys.exit)
        code = done.code
        if code is None:
            return 0
        if isinstance(code, int):
            return code
        sys.stderr.write(f"{code}\n")
        return 1
    finally:
        sys.argv, sys.path[:] = saved_argv, saved_path
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        sys.stderr.write("usage: python -m coast_z3.compat.pddlstream SCRIPT [ARGS...]\n")
        return 0 if argv else 2
    try:
        return run_script(argv[0], argv[1:])
    except ScriptNotFound as error:
        sys.stderr.write(f"coast-z3: error: {error}\n")
        return 2
