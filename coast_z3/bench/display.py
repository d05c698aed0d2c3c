"""What ``coast-z3 bench`` shows while it runs: on a terminal a live progress bar (done /
total, the problems running now, elapsed time, ETA, via rich); into a pipe or a file one
line per finished row. Both end with the summary table."""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

from .plan import Problem, WorkUnit
from .summary import HEADER, Summary, table_rows


def _row_line(row: dict[str, Any]) -> str:
    return (f"{row['label']} {row['domain']}/{row['problem']} seed {row['seed']}: "
            f"{row['status']}, {row['refinement_failures']} refinement failure(s), "
            f"planning {row['task_planning_time_s']:.2f} s, total {row['wall_time_s']:.1f} s"
            + (f" ({row['reason']})" if row["status"] == "error" else "")
            + (f"; executed {'ok' if row['execution']['ok'] else 'FAILED'}"
               if "execution" in row else ""))


class LineDisplay:
    """One line per finished row on ``stream`` (stderr)."""

    def __init__(self, stream: TextIO | None = None) -> None:
        self.stream = sys.stderr if stream is None else stream
        self.total = self.done = 0

    def __call__(self, kind: str, data: Any) -> None:
        if kind == "plan":
            total, already, skipped = data
            self.total = total
            for message in skipped:
                self.stream.write(f"coast-z3 bench: {message}\n")
            self.stream.write(f"coast-z3 bench: {total} problem run(s) to do, {already} "
                              "already in the results\n")
        elif kind == "row":
            self.done += 1
            self.stream.write(f"[{self.done}/{self.total}] {_row_line(data)}\n")
        self.stream.flush()

    def close(self) -> None:
        pass


class RichDisplay:
    """A live bar on a terminal: done/total, running problems, elapsed, ETA."""

    def __init__(self, stream: TextIO | None = None) -> None:
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self.console = Console(file=sys.stderr if stream is None else stream)
        self.progress = Progress(TextColumn("bench"), BarColumn(), MofNCompleteColumn(),
                                 TimeElapsedColumn(), TextColumn("ETA"),
                                 TimeRemainingColumn(), TextColumn("{task.fields[running]}"),
                                 console=self.console)
        self.task: Any = None
        self.running: dict[tuple[str, str, int, int], float] = {}

    def _running_text(self) -> str:
        if not self.running:
            return ""
        now = time.monotonic()
        parts = [f"{label} {domain}/{index}:{seed} {now - since:.0f}s"
                 for (label, domain, index, seed), since in list(self.running.items())[:3]]
        more = len(self.running) - 3
        return "running " + ", ".join(parts) + (f" +{more}" if more > 0 else "")

    def __call__(self, kind: str, data: Any) -> None:
        if kind == "plan":
            total, already, skipped = data
            for message in skipped:
                self.console.print(f"coast-z3 bench: {message}", highlight=False)
            self.console.print(f"coast-z3 bench: {total} problem run(s) to do, {already} "
                               "already in the results", highlight=False)
            self.progress.start()
            self.task = self.progress.add_task("bench", total=total, running="")
        elif kind == "start":
            unit, problem = data
            assert isinstance(unit, WorkUnit) and isinstance(problem, Problem)
            self.running[(unit.label, unit.domain, problem.index, unit.seed)] = \
                time.monotonic()
            self.progress.update(self.task, running=self._running_text())
        elif kind == "row":
            self.running.pop((data["label"], data["domain"], data["problem"], data["seed"]),
                             None)
            if data["status"] == "error":
                self.progress.console.print(_row_line(data), highlight=False)
            self.progress.update(self.task, advance=1, running=self._running_text())

    def close(self) -> None:
        self.progress.stop()


def summary_text(summaries: list[Summary]) -> str:
    """The summary as a plain fixed-width table (stdout; columns line up in a file too)."""
    cells = [HEADER, *table_rows(summaries)]
    widths = [max(len(row[i]) for row in cells) for i in range(len(HEADER))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip()
             for row in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines) + "\n* averaged over solved problems, as the paper does"
