"""The paper's figures of one domain: success rate, refinement failures and task-planning
time against problem size, one line per method, interquartile bars for the best methods.

Refinement failures and planning time are over the *solved* problems of each size (as in
the paper); the success rate is over all. The best methods (three; two for Cooking, whose
figure the paper keeps readable that way) are those with the highest success rate, then the
least planning time. Drawn with matplotlib's object interface (no pyplot, no global
backend), written as PNG and SVG without timestamps, so a report re-drawn from the same
rows is the same file.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import CoastZ3Error
from .summary import Summary, display_label

#: methods drawn with IQR bars, per domain (default three)
IQR_METHODS = {"cooking": 2}
DEFAULT_IQR_METHODS = 3


@dataclass(frozen=True, slots=True)
class Point:
    size: int
    runs: int
    solved: int
    failures: tuple[float, float, float] | None  # mean, 25th, 75th percentile (solved)
    planning: tuple[float, float, float] | None

    @property
    def success_rate(self) -> float:
        return self.solved / self.runs if self.runs else 0.0


def _spread(values: Sequence[float]) -> tuple[float, float, float] | None:
    if not values:
        return None
    array = np.asarray(values, dtype=float)
    return (float(array.mean()), float(np.percentile(array, 25)),
            float(np.percentile(array, 75)))


def series(rows: Sequence[dict[str, Any]]) -> dict[str, list[Point]]:
    """display label -> points by size, for the rows of one domain (a row without a size counts
    under its problem index)."""
    grouped: dict[str, dict[int, list[dict[str, Any]]]] = {}
    for row in rows:
        size = row["size"] if row.get("size") is not None else row["problem"]
        grouped.setdefault(display_label(row), {}).setdefault(int(size), []).append(row)
    out: dict[str, list[Point]] = {}
    for label, by_size in grouped.items():
        points = []
        for size in sorted(by_size):
            group = by_size[size]
            solved = [r for r in group if r["success"]]
            points.append(Point(size, len(group), len(solved),
                                _spread([r["refinement_failures"] for r in solved]),
                                _spread([r["task_planning_time_s"] for r in solved])))
        out[label] = points
    return out


def best_methods(domain: str, summaries: Sequence[Summary]) -> list[str]:
    """The labels drawn with IQR bars."""
    count = IQR_METHODS.get(domain, DEFAULT_IQR_METHODS)
    ranked = sorted((s for s in summaries if s.domain == domain),
                    key=lambda s: (-s.success_rate, s.mean_planning_s
                                   if s.mean_planning_s is not None else float("inf"),
                                   s.label))
    return [s.label for s in ranked[:count]]


def draw(domain: str, rows: Sequence[dict[str, Any]], summaries: Sequence[Summary],
         folder: Path) -> list[Path]:
    """``<domain>.png`` and ``<domain>.svg`` in ``folder``; returns both paths."""
    try:
        import matplotlib
        from matplotlib.figure import Figure
    except ImportError:
        raise CoastZ3Error("coast-z3 report draws with matplotlib: pip install "
                           "'coast-z3[report]'") from None
    lines = series(rows)
    best = set(best_methods(domain, summaries))
    figure = Figure(figsize=(13.5, 4.0), layout="constrained")
    axes = figure.subplots(1, 3)
    colours = matplotlib.colormaps["tab10"]
    for n, (label, points) in enumerate(sorted(lines.items())):
        colour = colours(n % 10)
        # a small sideways shift per method: equal success rates would hide each other
        shift = 0.05 * (n - (len(lines) - 1) / 2)
        axes[0].plot([p.size + shift for p in points], [100 * p.success_rate for p in points],
                     marker="o", color=colour, label=label)
        for axis, metric in ((axes[1], "failures"), (axes[2], "planning")):
            kept = [(p.size, getattr(p, metric)) for p in points
                    if getattr(p, metric) is not None]
            if not kept:
                continue
            x = np.array([k[0] for k in kept], dtype=float)
            mean = np.array([k[1][0] for k in kept])
            if label in best:
                low = mean - np.array([k[1][1] for k in kept])
                high = np.array([k[1][2] for k in kept]) - mean
                axis.errorbar(x, mean, yerr=np.vstack([low.clip(0), high.clip(0)]),
                              marker="o", color=colour, capsize=3, label=label)
            else:
                axis.plot(x, mean, marker="o", color=colour, label=label, alpha=0.8)
    axes[0].set(title="success rate", xlabel="problem size (objects)", ylabel="% solved",
                ylim=(-5, 105))
    axes[1].set(title="refinement failures (solved problems)",
                xlabel="problem size (objects)", ylabel="mean, IQR bars for the best")
    axes[2].set(title="task-planning time (solved problems)",
                xlabel="problem size (objects)", ylabel="seconds (log)")
    if any(p.planning is not None and p.planning[1] > 0 for ps in lines.values()
           for p in ps):
        axes[2].set_yscale("log")
    for axis in axes:
        axis.grid(True, alpha=0.3)
        axis.xaxis.get_major_locator().set_params(integer=True)
    axes[0].legend(fontsize="small", loc="lower left")
    figure.suptitle(f"{domain}: {len(rows)} problem runs")
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    with matplotlib.rc_context({"svg.hashsalt": "coast-z3", "svg.fonttype": "none"}):
        for suffix, metadata in (("png", {"Software": None}), ("svg", {"Date": None})):
            path = folder / f"{domain}.{suffix}"
            figure.savefig(path, format=suffix, dpi=110, metadata=metadata)
            written.append(path)
    return written
