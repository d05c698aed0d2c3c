"""Runs one :class:`~coast_z3.bench.plan.WorkUnit` where a worker lives (a child process, a
Dask worker, or this process) and hands each problem's row to ``emit`` as it finishes.

A method that raises is an ``error`` row with its traceback, and the unit goes on with its
next problem: one broken problem never takes a run down. A VLM chain keeps its transcript
and each constraints version under ``RUN/vlm/<label>/<domain>-seed<S>/``, and the file it
used after each problem (``after-<index>.py``), which a resumed run starts from.
"""

from __future__ import annotations

import os
import re
import socket
import tempfile
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

from .methods import RunRequest, VLMSession, get_method, load_plugins
from .plan import Problem, WorkUnit
from .rows import SCHEMA, machine, measured, status_of, utc_now, versions

Emit = Callable[[dict[str, Any]], None]
_VERSION = re.compile(r"^VERSION\s*=\s*(\d+)\s*$", re.MULTILINE)


def chain_dir(unit: WorkUnit) -> Path | None:
    if unit.run_dir is None:
        return None
    safe = "".join(c if c.isalnum() or c in "+-_." else "_" for c in unit.label)
    return Path(unit.run_dir) / safe / f"{unit.domain}-seed{unit.seed}"


def run_unit(unit: WorkUnit, emit: Emit,
             started: Callable[[Problem], None] | None = None) -> None:
    """Every problem of ``unit`` in order; one row each through ``emit`` (and ``started``
    before each, for a progress display)."""
    load_plugins(unit.plugins)
    from ..domains.registry import get_domain

    spec = get_method(unit.method)
    bundled = get_domain(unit.domain)
    folder = chain_dir(unit)
    session = None
    with tempfile.TemporaryDirectory(prefix="coast-z3-bench-") as tmp:
        text = unit.carried_text or unit.constraints_text
        path = None
        if text is not None:
            path = Path(tmp) / f"{unit.domain}-constraints.py"
            path.write_text(text, encoding="utf-8")
        if unit.vlm is not None:
            try:
                provider, config = unit.vlm.make()
            except Exception:  # no provider: every problem says why, none runs without it
                why = traceback.format_exc()
                for problem in unit.problems:
                    emit(error_row(unit, problem, why))
                return
            session = VLMSession(provider, config,
                                 transcript=None if folder is None
                                 else folder / "transcript.jsonl",
                                 versions_dir=None if folder is None else folder / "versions")
        try:
            for problem in unit.problems:
                request = RunRequest(bundled, problem.index, planner=unit.planner,
                                     constraints=None if path is None else str(path),
                                     seed=unit.seed, max_time=unit.time_limit,
                                     max_failures=unit.max_failures,
                                     feedback_size=unit.feedback_size,
                                     shared_outputs=unit.shared_outputs, vlm=session)
                if started is not None:
                    started(problem)
                emit(_run_problem(unit, spec, request, problem, text, session, folder))
        finally:
            if session is not None:
                session.close()


def _vlm_counts(session: VLMSession | None) -> tuple[float, int, int]:
    reasoner = None if session is None else session.reasoner
    if reasoner is None:
        return 0.0, 0, 0
    return (reasoner.talk.prompting_time_s, reasoner.talk.prompts,
            sum(v.accepted for v in reasoner.versions))


def _run_problem(unit: WorkUnit, spec: Any, request: RunRequest, problem: Problem,
                 text: str | None, session: VLMSession | None, folder: Path | None
                 ) -> dict[str, Any]:
    started = utc_now()
    before = _vlm_counts(session)
    began = time.perf_counter()
    try:
        solution = spec.run(request)
    except Exception:
        return error_row(unit, problem, traceback.format_exc(), started=started,
                         wall=time.perf_counter() - began)
    wall = time.perf_counter() - began
    stats = dict(solution.stats)
    after = _vlm_counts(session)
    row = base_row(unit, problem, started)
    solved = solution.plan is not None
    row.update(measured(stats, unit.method))
    row.update(status=status_of(stats, solved), success=solved,
               reason=str(stats.get("reason", "")), wall_time_s=round(wall, 6),
               plan_length=len(solution.plan) if solved else None)
    if unit.method == "vlm-only":
        vlm = stats.get("vlm", {})
        row.update(prompting_time_s=round(float(stats.get("prompting_time_s", 0.0)), 6),
                   prompting_time_total_s=round(float(stats.get("prompting_time_s", 0.0)), 6),
                   prompts=int(vlm.get("prompts", 0)))
    else:
        updates = after[2] - before[2]
        prompting = after[0] - before[0]
        row.update(prompting_time_s=round(prompting, 6),
                   prompting_time_total_s=round(after[0], 6), prompts=after[1] - before[1],
                   constraint_updates=updates,
                   prompting_time_per_update_s=round(prompting / updates, 6) if updates
                   else None)
    reasoner = None if session is None else session.reasoner
    if reasoner is not None:
        accepted = [v.version for v in reasoner.versions if v.accepted]
        row["constraint_version"] = accepted[-1] if accepted else None
        row["vlm"] = stats.get("vlm")
        if folder is not None and reasoner.current_source is not None:
            folder.mkdir(parents=True, exist_ok=True)
            carried = folder / f"after-{problem.index}.py"
            carried.write_text(reasoner.current_source, encoding="utf-8")
            row["carried_constraints"] = str(carried)
    elif text is not None:
        found = _VERSION.search(text)
        row["constraint_version"] = int(found.group(1)) if found else None
    for key in ("revisions", "relaxations", "repairs", "constraints_learned",
                "coast_encoding", "shared_outputs"):
        if key in stats:
            row[key] = stats[key]
    if unit.execute and solved and request.domain.execute is not None:
        row["execution"] = _execute(request, solution.plan)
    return row


def _execute(request: RunRequest, plan: Any) -> dict[str, Any]:
    """Replay ``plan`` with physics: ``{ok, reason, time_s}``, outside every measured time
    (a replay that raises is a failed execution with its traceback, not an error row: the
    plan was found, and what went wrong is the replay's)."""
    began = time.perf_counter()
    try:
        run = request.domain.execute(request.index, plan, None)  # type: ignore[misc]
        result: dict[str, Any] = {"ok": bool(run.ok), "reason": run.reason}
    except Exception:
        result = {"ok": False, "reason": "the replay raised",
                  "traceback": traceback.format_exc()}
    result["time_s"] = round(time.perf_counter() - began, 3)
    return result


def base_row(unit: WorkUnit, problem: Problem, started: str | None = None
             ) -> dict[str, Any]:
    """The fields every row has, before anything is measured."""
    return {"schema": SCHEMA, "label": unit.label, "method": unit.method,
            "constraints_source": unit.constraints_source, "domain": unit.domain,
            "problem": problem.index, "size": problem.size, "seed": unit.seed,
            "model": unit.model, "provider": None if unit.vlm is None else unit.vlm.provider,
            "status": "error", "success": False, "reason": "", "traceback": None,
            "refinement_failures": 0, "planner_calls": 0, "task_planning_time_s": 0.0,
            "task_planning_by": "", "sampling_time_s": 0.0, "total_time_s": 0.0,
            "wall_time_s": 0.0, "prompting_time_s": 0.0, "prompting_time_total_s": 0.0,
            "prompts": 0, "constraint_updates": 0, "prompting_time_per_update_s": None,
            "constraint_version": None, "plan_length": None, "planner": unit.planner,
            "time_limit_s": float(unit.time_limit), "max_failures": unit.max_failures,
            "feedback_size": unit.feedback_size, "phases": {}, "versions": versions(),
            "machine": machine(), "worker": f"{socket.gethostname()}:{os.getpid()}",
            "started_at": started or utc_now(),
            "finished_at": utc_now()}


def error_row(unit: WorkUnit, problem: Problem, why: str, *, started: str | None = None,
              wall: float = 0.0, status: str = "error") -> dict[str, Any]:
    """A problem that did not finish normally: the traceback (or the harness's reason)."""
    row = base_row(unit, problem, started)
    last = why.strip().splitlines()[-1] if why.strip() else "unknown error"
    row.update(status=status, reason=last, traceback=why, wall_time_s=round(wall, 6))
    return row
