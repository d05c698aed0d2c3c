"""Where work units run: behind one small interface, so the same bench command runs in this
process, on local worker processes or on a Dask cluster, and its rows land in the same
resumable JSONL.

- :class:`InProcess` (``--workers 0``): here, one unit after another (a debugger works).
- :class:`LocalPool` (``--workers N``, default the cores): N long-lived child processes
  (``spawn``: nothing inherited but the unit), each sent one unit at a time over its own
  pipe, so the parent always knows which problem a worker runs. A worker that dies (a
  segfault, the OOM killer) becomes an ``error`` row for the problem it ran, and a new
  worker takes its place; a problem that overruns its time limit by the grace period is
  killed and becomes a ``timeout`` row. Rows stream back as each problem finishes.
- :class:`DaskExecutor` (``--scheduler tcp://HOST:PORT``): one Dask task per unit
  (``distributed``, the optional ``dask`` extra); a unit's rows come back when it ends.
  Dask cannot stop a running task, so the per-problem limit is the method's own there.
"""

from __future__ import annotations

import contextlib
import dataclasses
import multiprocessing
import signal
import time
import traceback
import uuid
from collections import deque
from collections.abc import Sequence
from multiprocessing.connection import Connection, wait
from typing import Any, Protocol

from ..errors import CoastZ3Error
from .plan import Problem, WorkUnit
from .worker import error_row, run_unit


class Sink(Protocol):
    """What an executor reports to: a problem started, a row finished."""

    def started(self, unit: WorkUnit, problem: Problem) -> None: ...

    def row(self, row: dict[str, Any]) -> None: ...


class Executor(Protocol):
    name: str

    def run(self, units: Sequence[WorkUnit], sink: Sink) -> None:
        """Run every unit; report each start and row to ``sink`` as it happens."""


class InProcess:
    name = "in-process"

    def run(self, units: Sequence[WorkUnit], sink: Sink) -> None:
        for unit in units:
            def started(problem: Problem, unit: WorkUnit = unit) -> None:
                sink.started(unit, problem)

            run_unit(unit, sink.row, started)


def grace_s(time_limit: float) -> float:
    """How long past its limit a problem may run before the watchdog kills it: the loop
    checks its deadline between steps, and one step (a motion plan, an FD call) may
    overrun it."""
    return 30.0 + 0.25 * time_limit


def _worker_main(conn: Connection) -> None:
    """A pool worker: run the units the parent sends until it sends None."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    while True:
        unit = conn.recv()
        if unit is None:
            return
        run_unit(unit, lambda row: conn.send(("row", row)),
                 lambda problem: conn.send(("start", problem.index)))
        conn.send(("done", None))


@dataclasses.dataclass
class _Worker:
    process: Any
    conn: Connection
    unit: WorkUnit | None = None
    problem: Problem | None = None
    since: float = 0.0
    reported: set[int] = dataclasses.field(default_factory=set)


class LocalPool:
    name = "local"

    def __init__(self, workers: int, *, poll_s: float = 0.5) -> None:
        if workers < 1:
            raise CoastZ3Error("--workers is at least 1 for the process pool (0: in process)")
        self.workers = workers
        self.poll_s = poll_s
        self._context = multiprocessing.get_context("spawn")

    def _spawn(self) -> _Worker:
        parent, child = self._context.Pipe()
        process = self._context.Process(target=_worker_main, args=(child,), daemon=True,
                                        name="coast-z3-bench-worker")
        process.start()
        child.close()
        return _Worker(process, parent)

    def run(self, units: Sequence[WorkUnit], sink: Sink) -> None:
        queue = deque(units)
        pool: list[_Worker] = []
        try:
            while queue or any(w.unit is not None for w in pool):
                while queue and len(pool) < self.workers:
                    pool.append(self._spawn())
                for worker in pool:
                    if worker.unit is None and queue:
                        worker.unit, worker.reported = queue.popleft(), set()
                        worker.problem, worker.since = None, time.monotonic()
                        worker.conn.send(worker.unit)
                busy = [w for w in pool if w.unit is not None]
                ready = wait([w.conn for w in busy] + [w.process.sentinel for w in busy],
                             timeout=self.poll_s)
                for worker in busy:
                    if worker.conn in ready or worker.process.sentinel in ready:
                        self._drain(worker, sink)
                    if worker.unit is not None and not worker.process.is_alive():
                        self._lost(worker, sink, f"the worker process died (exit code "
                                                 f"{worker.process.exitcode})", "error")
                    elif worker.unit is not None and worker.problem is not None:
                        limit = worker.unit.time_limit
                        if time.monotonic() - worker.since > limit + grace_s(limit):
                            worker.process.kill()
                            worker.process.join()
                            self._lost(worker, sink, f"killed by the bench watchdog after "
                                       f"{limit + grace_s(limit):.0f} s (time limit "
                                       f"{limit:g} s)", "timeout")
                pool = [w for w in pool if w.process.is_alive() or w.unit is not None]
        finally:
            for worker in pool:
                if worker.process.is_alive() and worker.unit is None:
                    with contextlib.suppress(OSError):  # it may be gone meanwhile
                        worker.conn.send(None)
            for worker in pool:
                worker.process.join(timeout=2.0)
                if worker.process.is_alive():
                    worker.process.kill()
                    worker.process.join()

    def _drain(self, worker: _Worker, sink: Sink) -> None:
        """Every message the worker has sent so far."""
        while worker.unit is not None:
            try:
                if not worker.conn.poll():
                    return
                kind, data = worker.conn.recv()
            except (EOFError, OSError):
                return  # it died: the caller sees the process gone
            if kind == "start":
                worker.problem = next(p for p in worker.unit.problems if p.index == data)
                worker.since = time.monotonic()
                sink.started(worker.unit, worker.problem)
            elif kind == "row":
                worker.reported.add(data["problem"])
                sink.row(data)
            else:
                worker.unit = worker.problem = None

    def _lost(self, worker: _Worker, sink: Sink, why: str, status: str) -> None:
        """The worker is gone mid-unit: its problem gets a row saying so; the rest of a
        chain cannot go on from where it was (its conversation died with it)."""
        unit = worker.unit
        assert unit is not None
        wall = time.monotonic() - worker.since
        for problem in unit.problems:
            if problem.index in worker.reported:
                continue
            if worker.problem is not None and problem.index == worker.problem.index:
                sink.row(error_row(unit, problem, why, wall=wall, status=status))
            else:
                sink.row(error_row(unit, problem, f"not run: {why} on problem "
                                   f"{None if worker.problem is None else worker.problem.index}"
                                   " of the same chain"))
        worker.unit = worker.problem = None
        worker.conn.close()
        worker.process.join(timeout=5.0)  # reap it: a dead child is not left a zombie


def _dask_task(unit: WorkUnit) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    run_unit(unit, rows.append)
    return rows


class DaskExecutor:
    """Units as Dask tasks on the scheduler at ``address`` (or on ``client``)."""

    name = "dask"

    def __init__(self, address: str | None = None, *, client: Any = None) -> None:
        self.address = address
        self.client = client

    def run(self, units: Sequence[WorkUnit], sink: Sink) -> None:
        try:
            from distributed import Client, as_completed
        except ImportError:
            raise CoastZ3Error("--scheduler needs Dask's distributed package: pip install "
                               "'coast-z3[dask]'") from None
        client = self.client
        own = client is None
        if own:
            try:
                client = Client(self.address, timeout="30s")
            except (OSError, TimeoutError) as error:
                raise CoastZ3Error(f"cannot reach the Dask scheduler {self.address}: "
                                   f"{error}") from None
        try:
            run = uuid.uuid4().hex[:8]
            futures = {client.submit(_dask_task, unit, pure=False,
                                     key=f"coast-z3-{run}-{n}"): unit
                       for n, unit in enumerate(units)}
            for future in as_completed(futures):
                unit = futures[future]
                try:
                    rows = future.result()
                except Exception:
                    why = traceback.format_exc()
                    rows = [error_row(unit, p, why) for p in unit.problems]
                for row in rows:
                    sink.row(row)
        finally:
            if own:
                client.close()
