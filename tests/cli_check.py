"""Run the ``coast-z3`` command in a child process the way a user would, and check that
hostile input ends the way the contract says: exit 1 or 2, one line on stderr naming the
file (and its line:column), no traceback, within a time and an address-space bound."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MEMORY_MB = 1024  # the CLI plans small tasks in under 500 MB of address space


def _limit_memory() -> None:
    import resource

    limit = MEMORY_MB * 1024 * 1024
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


def run_cli(*args: str, timeout: float = 60.0, cwd: str | os.PathLike | None = None
            ) -> subprocess.CompletedProcess:
    """``coast-z3 ARGS`` from this checkout; a hang fails the test by ``TimeoutExpired``."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "coast_z3", *args], capture_output=True,
                          text=True, timeout=timeout, env=env, cwd=cwd,
                          preexec_fn=_limit_memory)  # noqa: PLW1509 - no threads here


def assert_clean_failure(result: subprocess.CompletedProcess,
                         filename: str | os.PathLike | None, *,
                         codes: tuple[int, ...] = (2,), located: bool = True) -> str:
    """The one-line message of a failure that the contract allows; returns it. ``filename``
    None: the failure is not about a file (a backend that cannot take the task)."""
    assert "Traceback" not in result.stderr, result.stderr
    assert result.returncode in codes, (result.returncode, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    if filename is None:
        return lines[0]
    where = re.escape(str(filename)) + (r":\d+:\d+: " if located else r"(:\d+)*: ")
    assert re.search(where, lines[0]), lines[0]
    return lines[0]
