"""Rows summarised per domain and method label, as the paper reports them: the success rate
over every problem run, refinement failures and planning time averaged over the *solved*
problems only (an unsolved problem's count is the limit it hit, not a measurement).
"""

from __future__ import annotations

import statistics
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from .rows import row_key


@dataclass(frozen=True, slots=True)
class Summary:
    domain: str
    label: str  # display_label: the method's label, with its model if a VLM ran
    runs: int
    solved: int
    errors: int
    timeouts: int
    mean_failures: float | None  # over solved problems
    mean_planning_s: float | None  # task planning, over solved problems
    mean_total_s: float | None
    mean_prompting_s: float | None  # over every problem (a VLM's time is spent either way)
    #: solved plans replayed with physics (``bench --execute``) and how many did as planned
    executed: int = 0
    executed_ok: int = 0

    @property
    def success_rate(self) -> float:
        return self.solved / self.runs if self.runs else 0.0


def latest(rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per key, the last written (a file merged by hand may repeat one)."""
    by_key: dict[tuple[Any, ...], dict[str, Any]] = {}
    for row in rows:
        by_key[row_key(row)] = row
    return list(by_key.values())


def display_label(row: dict[str, Any]) -> str:
    """The name a method's line and table row carry: its label, and the model when a VLM
    ran (two models of one method are two lines)."""
    return row["label"] if not row.get("model") else f"{row['label']} ({row['model']})"


def _mean(values: Sequence[float]) -> float | None:
    return statistics.fmean(values) if values else None


def summarise(rows: Iterable[dict[str, Any]]) -> list[Summary]:
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for row in latest(rows):
        groups.setdefault((row["domain"], display_label(row)), []).append(row)
    out = []
    for (domain, label), group in groups.items():
        solved = [r for r in group if r["success"]]
        out.append(Summary(
            domain, label, len(group), len(solved),
            sum(r["status"] == "error" for r in group),
            sum(r["status"] == "timeout" for r in group),
            _mean([r["refinement_failures"] for r in solved]),
            _mean([r["task_planning_time_s"] for r in solved]),
            _mean([r["total_time_s"] for r in solved]),
            _mean([r.get("prompting_time_s", 0.0) for r in group]),
            sum("execution" in r for r in solved),
            sum(bool(r.get("execution", {}).get("ok")) for r in solved)))
    return sorted(out, key=lambda s: (s.domain, s.label))


def _cell(value: float | None, digits: int = 2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def table_rows(summaries: Sequence[Summary]) -> list[list[str]]:
    """The summary as strings, one list per method: the columns of :data:`HEADER`."""
    return [[s.domain, s.label, f"{s.solved}/{s.runs}", f"{100 * s.success_rate:.0f}%",
             _cell(s.mean_failures, 1), _cell(s.mean_planning_s), _cell(s.mean_total_s),
             str(s.errors), str(s.timeouts),
             f"{s.executed_ok}/{s.executed}" if s.executed else "-"] for s in summaries]


HEADER = ["domain", "method", "solved", "success", "ref. failures*", "planning s*",
          "total s*", "errors", "timeouts", "executed ok"]


def markdown_table(summaries: Sequence[Summary]) -> str:
    lines = ["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
    lines += ["| " + " | ".join(cells) + " |" for cells in table_rows(summaries)]
    return "\n".join(lines)
