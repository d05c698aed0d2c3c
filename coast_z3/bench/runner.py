"""``coast-z3 bench``: plan the units, skip what ``RUN/results.jsonl`` already holds, run the
rest on an executor and append each row the moment it arrives.

Resuming is the same command again: a row is done when its key (label, domain, problem,
seed, model) is in the file, whatever its status (``--retry-errors`` runs the ``error`` rows
again, after taking them out of the file). The file is appended with one ``write`` and a
flush per row, and :func:`coast_z3.jsonl.open_for_append` cuts a row torn by a kill before
the first append, so a run killed at any point leaves whole rows only, and no key twice. A
lock file keeps two bench commands from writing one run at once.
"""

from __future__ import annotations

import dataclasses
import fcntl
import json
import os
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

from ..errors import CoastZ3Error
from ..jsonl import open_for_append, read_jsonl
from .executors import Executor
from .plan import BenchConfig, Problem, WorkUnit, plan_units, units_total
from .rows import row_key, utc_now

RESULTS = "results.jsonl"
RUNS = "runs.jsonl"  # one record per bench command on this run: what it asked for
LOCK = ".bench.lock"


@dataclasses.dataclass
class BenchOutcome:
    rows: list[dict[str, Any]]  # every row of the run, the earlier ones included
    new_rows: int
    skipped: list[str]  # methods that could not run, and why
    already_done: int


@contextmanager
def _locked(folder: Path) -> Iterator[None]:
    handle = open(folder / LOCK, "a+")  # noqa: SIM115 - held for the whole run
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.close()
        raise CoastZ3Error(f"another coast-z3 bench is writing {folder} (its lock "
                           f"{folder / LOCK} is held)") from None
    try:
        yield
    finally:
        fcntl.flock(handle, fcntl.LOCK_UN)
        handle.close()


def _drop_errors(path: Path, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """``--retry-errors``: the file without its error rows, replaced atomically."""
    kept = [r for r in rows if r.get("status") != "error"]
    if len(kept) == len(rows):
        return rows
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_text("".join(json.dumps(r) + "\n" for r in kept), encoding="utf-8")
    os.replace(temporary, path)
    return kept


def _carried(rows: list[dict[str, Any]]) -> dict[tuple[Any, ...], str]:
    """For each VLM chain, the constraints file its last finished problem left."""
    out: dict[tuple[Any, ...], str] = {}
    for row in sorted(rows, key=lambda r: r.get("finished_at", "")):
        path = row.get("carried_constraints")
        if path and os.path.isfile(path):
            key = (row["label"], row["domain"], row["seed"], row.get("model"))
            out[key] = Path(path).read_text(encoding="utf-8")
    return out


class _Sink:
    """Appends rows as they come and feeds the display."""

    def __init__(self, handle: IO[str], rows: list[dict[str, Any]],
                 display: Callable[[str, Any], None]) -> None:
        self.handle = handle
        self.rows = rows
        self.display = display
        self.new = 0

    def started(self, unit: WorkUnit, problem: Problem) -> None:
        self.display("start", (unit, problem))

    def row(self, row: dict[str, Any]) -> None:
        self.handle.write(json.dumps(row) + "\n")  # one write per row: whole or torn, cut
        self.handle.flush()
        os.fsync(self.handle.fileno())
        self.rows.append(row)
        self.new += 1
        self.display("row", row)


def run_bench(config: BenchConfig, executor: Executor,
              display: Callable[[str, Any], None] | None = None) -> BenchOutcome:
    """Run what ``config`` asks for that ``config.out`` does not hold yet. ``display``
    receives ``("plan", (total, already_done, skipped))``, ``("start", (unit, problem))``
    and ``("row", row)``."""
    display = display or (lambda kind, data: None)
    folder = Path(config.out)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise CoastZ3Error(f"cannot make {folder}: {error.strerror}") from None
    with _locked(folder):
        path = folder / RESULTS
        rows = [r for r in read_jsonl(path, missing_ok=True) if "label" in r]
        if config.retry_errors:
            rows = _drop_errors(path, rows)
        done = {row_key(r) for r in rows}
        units, skipped = plan_units(config, done, _carried(rows))
        total = units_total(units)
        with open_for_append(folder / RUNS) as runs:
            runs.write(json.dumps({"started_at": utc_now(), "argv": sys.argv[1:],
                                   "executor": executor.name, "to_run": total,
                                   "already_done": len(rows), "skipped": skipped,
                                   "config": _jsonable(config)}) + "\n")
        display("plan", (total, len(rows), skipped))
        with open_for_append(path) as handle:
            sink = _Sink(handle, rows, display)
            if units:
                executor.run(units, sink)
    return BenchOutcome(rows, sink.new, skipped, len(done))


def _jsonable(config: BenchConfig) -> dict[str, Any]:
    data = dataclasses.asdict(config)
    return {k: v for k, v in data.items() if k != "vlm"} | {
        "vlm": None if config.vlm is None else {
            k: v for k, v in dataclasses.asdict(config.vlm).items() if v is not None}}
