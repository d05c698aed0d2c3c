"""One result row of ``coast-z3 bench``: what a problem's run measured, the same way for
every method, and where it ran.

**Task-planning time** (``task_planning_time_s``) is all the task-planning work of a solve:
the ``instantiation``, ``grounding`` and ``planning`` phases of
:class:`coast_z3.refine.phases.PhaseClock`, so COAST's re-grounding of each rewritten
constraint set counts as planning, as does the optimistic instantiation every method needs
before it can plan. For ``vlm-only`` the VLM is the task planner: its task-planning time is
the time spent waiting for the plans it wrote (its prompting time). Prompting time is kept
apart for every other method (``prompting_time_s``: this problem's share;
``prompting_time_total_s``: the chain's so far). Each row says how its planning time was
counted in ``task_planning_by``.

A row is keyed by ``(label, domain, problem, seed, model)``: ``label`` is the method with its
constraints source when that is not the method's own (``viz-coast[reference]`` ran on the
hand-written reference file, never to be read as a VLM's result).
"""

from __future__ import annotations

import functools
import os
import platform
import socket
import subprocess
import time
from importlib import metadata
from pathlib import Path
from typing import Any

SCHEMA = 1
STATUSES = ("solved", "unsolvable", "timeout", "error")
#: the phases whose sum is the task-planning time (see the module docstring)
TASK_PLANNING_PHASES = ("instantiation", "grounding", "planning")

#: field -> the types a row may hold there (None: the field may be null)
FIELDS: dict[str, tuple[type | None, ...]] = {
    "schema": (int,), "label": (str,), "method": (str,), "constraints_source": (str,),
    "domain": (str,), "problem": (int,), "size": (int, None), "seed": (int,),
    "model": (str, None), "provider": (str, None), "status": (str,), "success": (bool,),
    "reason": (str,), "traceback": (str, None),
    "refinement_failures": (int,), "planner_calls": (int,),
    "task_planning_time_s": (float,), "task_planning_by": (str,),
    "sampling_time_s": (float,), "total_time_s": (float,), "wall_time_s": (float,),
    "prompting_time_s": (float,), "prompting_time_total_s": (float,), "prompts": (int,),
    "constraint_updates": (int,), "prompting_time_per_update_s": (float, None),
    "constraint_version": (int, None), "plan_length": (int, None), "planner": (str, None),
    "time_limit_s": (float,), "max_failures": (int,), "feedback_size": (int,),
    "phases": (dict,), "versions": (dict,), "machine": (dict,), "worker": (str,),
    "started_at": (str,), "finished_at": (str,),
}


def check_row(row: dict[str, Any]) -> list[str]:
    """What is wrong with ``row`` against the schema (an empty list: nothing)."""
    problems = []
    for name, types in FIELDS.items():
        if name not in row:
            problems.append(f"missing {name}")
            continue
        value = row[name]
        allowed = tuple(t for t in types if t is not None)
        if value is None:
            if None not in types:
                problems.append(f"{name} is null")
        elif isinstance(value, bool) and bool not in allowed:
            problems.append(f"{name} is a bool")
        elif not isinstance(value, allowed) and not (float in allowed
                                                     and isinstance(value, int)):
            problems.append(f"{name} is {type(value).__name__}")
    if row.get("status") not in STATUSES:
        problems.append(f"status {row.get('status')!r} is not one of {', '.join(STATUSES)}")
    if row.get("status") == "error" and not row.get("traceback") and not row.get("reason"):
        problems.append("an error row says neither why nor where")
    return problems


def row_key(row: dict[str, Any]) -> tuple[Any, ...]:
    return (row["label"], row["domain"], row["problem"], row["seed"], row.get("model"))


def utc_now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


@functools.cache
def versions() -> dict[str, str | None]:
    """The package, Python, solver and simulator versions of this process (cached: a
    worker asks once)."""
    import coast_z3

    found: dict[str, str | None] = {"coast_z3": coast_z3.__version__,
                                    "coast_z3_commit": _commit(Path(coast_z3.__file__).parent),
                                    "python": platform.python_version()}
    for dist in ("z3-solver", "python-sat", "up-fast-downward", "pybullet", "numpy"):
        try:
            found[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            found[dist] = None
    return found


def _commit(source: Path) -> str | None:
    """The git commit of the source tree the package runs from (None outside a checkout)."""
    try:
        done = subprocess.run(["git", "-C", str(source), "rev-parse", "--short=12", "HEAD"],
                              capture_output=True, text=True, timeout=5, check=False)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout.strip() or None if done.returncode == 0 else None


@functools.cache
def machine() -> dict[str, Any]:
    """Where the row ran: host, platform, processor and core count."""
    cpu = platform.processor() or None
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as handle:
            for line in handle:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {"host": socket.gethostname(), "platform": platform.platform(), "cpu": cpu,
            "cores": os.cpu_count()}


def _number(stats: dict[str, Any], key: str) -> float:
    value = stats.get(key)
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) \
        else 0.0


def measured(stats: dict[str, Any], method: str) -> dict[str, Any]:
    """The metrics of a solve's ``stats``, the same way for every method."""
    phases = {k[:-len("_time_s")]: round(float(v), 6) for k, v in stats.items()
              if k.endswith("_time_s") and isinstance(v, (int, float))
              and not isinstance(v, bool)}
    if method == "vlm-only" or stats.get("planner") == "vlm":
        planning, by = _number(stats, "prompting_time_s"), "vlm prompting"
    else:
        planning = sum(_number(stats, f"{p}_time_s") for p in TASK_PLANNING_PHASES)
        by = "+".join(TASK_PLANNING_PHASES)
    return {"refinement_failures": int(stats.get("refinement_failures", 0) or 0),
            "planner_calls": int(stats.get("planner_calls", 0) or 0),
            "task_planning_time_s": round(planning, 6), "task_planning_by": by,
            "sampling_time_s": round(_number(stats, "sampling_time_s"), 6),
            "total_time_s": round(_number(stats, "total_time_s"), 6), "phases": phases,
            "planner": stats.get("planner")}


def status_of(stats: dict[str, Any], solved: bool) -> str:
    if solved:
        return "solved"
    status = stats.get("status")
    return status if status in ("timeout", "error") else "unsolvable"
