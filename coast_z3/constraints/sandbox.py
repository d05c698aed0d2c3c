"""Run an untrusted constraints file in a child process and get back data, never objects.

The parent first applies the syntax policy (:mod:`.policy`), so that a rejected file costs
no process and its error names the exact line. It then starts ``python -I -B`` on
:mod:`coast_z3.constraints._sandbox_child` in its own session with resource limits (CPU seconds,
address space, file size 0, few file descriptors) and a wall-clock timeout, sends the
source and the domain as JSON on stdin, and reads one JSON reply: the constraint set, or the
error with its line. Whatever the file does (loop, allocate, crash) happens in the child;
the parent only ever sees a :class:`ConstraintSet` or a :class:`ConstraintError`.

Restricted builtins alone are not a security boundary (NOTES.md): the process boundary
and its limits are what contain the file; the policy and the builtins table keep the file
from reaching the filesystem, the network or the interpreter in the first place.
"""

from __future__ import annotations

import contextlib
import json
import os
import selectors
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass

from ..errors import ConstraintError, SandboxError
from ..pddl.model import Domain, Problem
from ..pddl.writer import domain_to_pddl
from .model import ConstraintSet
from .policy import check_untrusted_source
from .reply import MAX_REPLY_BYTES, check_reply, decode_reply

_STDERR_BYTES = 64_000  # enough for a traceback's last lines, which is all a message quotes


@dataclass(frozen=True, slots=True)
class SandboxLimits:
    """Resource limits of the child. Defaults suit files of a few hundred constraints."""

    cpu_s: int = 10
    wall_s: float = 20.0
    memory_mb: int = 768
    open_files: int = 64

    def __post_init__(self) -> None:
        if self.cpu_s < 1 or self.wall_s <= 0 or self.memory_mb < 64 or self.open_files < 8:
            raise ValueError(f"sandbox limits too small to start Python: {self}")


def _limit_child(limits: SandboxLimits):
    def apply() -> None:  # runs in the child between fork and exec
        import resource

        resource.setrlimit(resource.RLIMIT_CPU, (limits.cpu_s, limits.cpu_s + 1))
        memory = limits.memory_mb * 1024 * 1024
        resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
        resource.setrlimit(resource.RLIMIT_FSIZE, (0, 0))
        resource.setrlimit(resource.RLIMIT_NOFILE, (limits.open_files, limits.open_files))
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))

    return apply


def run_sandboxed(source: str, domain: Domain, problem: Problem | None = None, *,
                  filename: str = "<constraints>", limits: SandboxLimits | None = None,
                  ) -> ConstraintSet:
    """The constraint set ``source`` defines, computed in a limited child process."""
    limits = limits or SandboxLimits()
    check_untrusted_source(source, filename)
    objects = [] if problem is None else [[o.name, list(o.types)] for o in problem.objects]
    request = json.dumps({"source": source, "filename": filename,
                          "domain_pddl": domain_to_pddl(domain), "objects": objects})
    # the child runs this very copy of the package, installed or not
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    command = [sys.executable, "-I", "-B", "-c",
               f"import sys; sys.path.insert(0, {root!r}); "
               "from coast_z3.constraints._sandbox_child import main; main()"]
    env = {"PATH": os.environ.get("PATH", ""), "LANG": "C.UTF-8"}
    child = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, start_new_session=True, env=env,
                             cwd=os.path.abspath(os.sep),
                             preexec_fn=_limit_child(limits))  # noqa: PLW1509
    try:
        out, err = _exchange(child, request.encode("utf-8"), limits.wall_s)
    except subprocess.TimeoutExpired:
        _kill(child)
        raise SandboxError(f"stopped: the file ran longer than {limits.wall_s:g} s of "
                           "wall-clock time (an endless loop, or waiting on something?)",
                           filename=filename) from None
    finally:
        _kill(child)
    return _reply(out, err, child.returncode, filename, limits)


def _exchange(child: subprocess.Popen, request: bytes, wall_s: float) -> tuple[bytes, bytes]:
    """``communicate`` with bounded memory: stdout is read up to one byte past
    :data:`MAX_REPLY_BYTES` (then the child is killed) and stderr up to 64 kB, since both are
    written by a process running untrusted code. Raises ``TimeoutExpired`` at ``wall_s``."""
    deadline = time.monotonic() + wall_s
    if child.stdout is None or child.stderr is None:
        raise ValueError("the child needs stdout and stderr pipes")
    out, err = child.stdout.fileno(), child.stderr.fileno()
    writer = threading.Thread(target=_feed, args=(child.stdin, request), daemon=True)
    writer.start()
    caps = {out: MAX_REPLY_BYTES + 1, err: _STDERR_BYTES}  # by file descriptor
    kept = {out: bytearray(), err: bytearray()}
    with selectors.DefaultSelector() as selector:
        for fd in caps:
            selector.register(fd, selectors.EVENT_READ)
        while selector.get_map():
            left = deadline - time.monotonic()
            if left <= 0:
                raise subprocess.TimeoutExpired(child.args, wall_s)
            for key, _ in selector.select(timeout=left):
                chunk = os.read(key.fd, 1 << 16)
                if not chunk:
                    selector.unregister(key.fd)
                    continue
                buffer = kept[key.fd]
                buffer += chunk[:max(caps[key.fd] - len(buffer), 0)]
                if key.fd == out and len(buffer) > MAX_REPLY_BYTES:
                    return bytes(buffer), bytes(kept[err])
    child.wait(timeout=max(deadline - time.monotonic(), 0.1))
    return bytes(kept[out]), bytes(kept[err])


def _feed(stream, data: bytes) -> None:
    with contextlib.suppress(OSError):  # a child that died early closed its end
        stream.write(data)
    with contextlib.suppress(OSError):
        stream.close()


def _kill(child: subprocess.Popen) -> None:
    if child.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(child.pid, signal.SIGKILL)
        child.wait()


def _reply(out: bytes, err: bytes, code: int, filename: str,
           limits: SandboxLimits) -> ConstraintSet:
    if code in (-signal.SIGXCPU, -signal.SIGKILL) and not out:
        raise SandboxError(f"stopped: the file used more than {limits.cpu_s} s of CPU time "
                           "(an endless loop or a huge computation?)", filename=filename)
    reply = decode_reply(out, filename)
    if reply is None:
        tail = err.decode("utf-8", "replace").strip().splitlines()[-3:]
        raise SandboxError(f"the sandboxed process ended with code {code} and no reply"
                           + (f": {' | '.join(tail)}" if tail else ""), filename=filename)
    check_reply(reply, filename)
    if not reply["ok"]:
        error = reply["error"]
        message = error["message"]
        kind = SandboxError if error["kind"] == "memory" else ConstraintError
        if error["kind"] == "memory":
            message = f"stopped: the file needed more than {limits.memory_mb} MB of memory"
        raise kind(message, filename=error.get("filename") or filename,
                   line=error.get("line"), column=error.get("column"))
    return ConstraintSet.from_dict(reply["constraints"])
