"""``coast-z3 report RUN``: the figures and tables of a bench run, in ``RUN/report/``.

Per domain: the figure (:mod:`coast_z3.bench.figures`, PNG and SVG), a table per method
(success, refinement failures and planning time over solved problems) and one per size.
When VLM methods ran, the paper's VLM comparison: per model, the share of trials (a seed's
chain of problems) in which every problem was solved, the prompting time per constraint
update and the refinement failures of a whole trial, both averaged over the trials that
succeeded, as the paper does. ``report.md`` and ``report.html`` (which embeds the PNGs and
links the SVGs) hold the same content.
"""

from __future__ import annotations

import html
import statistics
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import CoastZ3Error
from ..jsonl import read_jsonl
from .figures import best_methods, draw, series
from .rows import check_row
from .runner import RESULTS
from .summary import HEADER, latest, summarise, table_rows

VLM_HEADER = ["domain", "method", "model", "trials", "success", "prompting s / update*",
              "ref. failures / trial*"]  # * mean ± sd over the successful trials


@dataclass(frozen=True, slots=True)
class WrittenReport:
    folder: Path
    markdown: Path
    html: Path
    figures: tuple[Path, ...]


def load_rows(run: str | Path) -> list[dict[str, Any]]:
    """The run's rows, one per key; a row that breaks the schema is bad input."""
    path = Path(run) / RESULTS
    if not path.is_file():
        raise CoastZ3Error(f"{run} holds no {RESULTS} (is it a coast-z3 bench --out folder?)")
    rows = read_jsonl(path)
    for number, row in enumerate(rows, start=1):
        problems = check_row(row)
        if problems:
            raise CoastZ3Error(f"{path}: row {number} does not fit the schema: "
                               f"{'; '.join(problems[:3])}")
    if not rows:
        raise CoastZ3Error(f"{path} has no rows yet")
    return latest(rows)


def size_table(rows: Sequence[dict[str, Any]]) -> tuple[list[str], list[list[str]]]:
    """Rows: sizes; columns: methods; cells: solved/runs, mean failures, mean planning s."""
    lines = series(rows)
    labels = sorted(lines)
    sizes = sorted({p.size for points in lines.values() for p in points})
    body = []
    for size in sizes:
        cells = [str(size)]
        for label in labels:
            point = next((p for p in lines[label] if p.size == size), None)
            if point is None:
                cells.append("")
                continue
            failures = "-" if point.failures is None else f"{point.failures[0]:.1f}"
            planning = "-" if point.planning is None else f"{point.planning[0]:.2f}"
            cells.append(f"{point.solved}/{point.runs}, {failures}, {planning}")
        body.append(cells)
    return ["size", *labels], body


def ratio_table(rows: Sequence[dict[str, Any]]) -> tuple[list[str], list[list[str]]] | None:
    """Per size, each method's mean planning time over a viz-coast label's (the first in
    order), both over their solved problems: how much slower the baselines plan. A method
    that did not solve every problem of the size says how many it solved: its mean is over
    those (often the easier ones), so read that ratio with care. None: no viz-coast."""
    lines = series(rows)
    ours = sorted(label for label in lines if label.startswith("viz-coast"))
    if not ours:
        return None
    base = {p.size: p for p in lines[ours[0]]}
    others = sorted(label for label in lines if label != ours[0])
    body = []
    for size in sorted(base):
        reference = base[size].planning
        if reference is None:
            continue
        cells = [str(size)]
        for label in others:
            point = next((p for p in lines[label] if p.size == size), None)
            if point is None or point.planning is None:
                cells.append("-" if point is None else "none solved")
                continue
            solved = f" ({point.solved}/{point.runs})" if point.solved < point.runs else ""
            cells.append(f"{point.planning[0] / reference[0]:.1f}x{solved}")
        body.append(cells)
    return [f"size (vs {ours[0]})", *others], body


def vlm_table(rows: Sequence[dict[str, Any]]) -> list[list[str]]:
    """The paper's VLM comparison, one line per (domain, method, model)."""
    chains: dict[tuple[str, str, str], dict[int, list[dict[str, Any]]]] = {}
    for row in rows:
        if row.get("model"):
            key = (row["domain"], row["label"], row["model"])
            chains.setdefault(key, {}).setdefault(row["seed"], []).append(row)
    out = []
    for (domain, label, model), trials in sorted(chains.items()):
        good = [t for t in trials.values() if all(r["success"] for r in t)]
        per_update = [r["prompting_time_per_update_s"] for t in good for r in t
                      if r.get("prompting_time_per_update_s") is not None]
        failures = [sum(r["refinement_failures"] for r in t) for t in good]
        out.append([domain, label, model, str(len(trials)),
                    f"{100 * len(good) / len(trials):.0f}%", _mean_sd(per_update),
                    _mean_sd(failures)])
    return out


def _mean_sd(values: Sequence[float]) -> str:
    """``mean ± sd`` as the paper's table gives it (``-`` for no value)."""
    if not values:
        return "-"
    spread = statistics.stdev(values) if len(values) > 1 else 0.0
    return f"{statistics.fmean(values):.2f} ± {spread:.2f}"


def _markdown(header: Sequence[str], body: Sequence[Sequence[str]]) -> str:
    return "\n".join(["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
                     + ["| " + " | ".join(cells) + " |" for cells in body])


def _html_table(header: Sequence[str], body: Sequence[Sequence[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    rows = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in cells) + "</tr>"
                   for cells in body)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>"


_STYLE = ("body{font-family:sans-serif;max-width:1400px;margin:2em auto;padding:0 1em}"
          "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;"
          "padding:3px 8px;text-align:right}th{background:#eee}img{max-width:100%}")


def write_report(run: str | Path, out: str | Path | None = None) -> WrittenReport:
    rows = load_rows(run)
    folder = Path(out) if out is not None else Path(run) / "report"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise CoastZ3Error(f"cannot make {folder}: {error.strerror}") from None
    summaries = summarise(rows)
    domains = sorted({r["domain"] for r in rows})
    figures: list[Path] = []
    md = [f"# Bench report: {Path(run).resolve().name}", "",
          f"{len(rows)} problem runs. Refinement failures and planning time (`*`) are "
          "averaged over solved problems, as in the paper; planning time is all task "
          "planning (instantiation, grounding, planning phases). A label in brackets names "
          "the constraints source: `viz-coast[reference]` ran on the hand-written reference "
          "file, not on a VLM's.", ""]
    page = [f"<h1>Bench report: {html.escape(Path(run).resolve().name)}</h1>",
            f"<p>{html.escape(md[2])}</p>"]
    for domain in domains:
        mine = [r for r in rows if r["domain"] == domain]
        drawn = draw(domain, mine, summaries, folder)
        figures.extend(drawn)
        png, svg = drawn[0].name, drawn[1].name
        ours = [s for s in summaries if s.domain == domain]
        best = ", ".join(best_methods(domain, summaries))
        header, body = size_table(mine)
        md += [f"## {domain}", "", f"![{domain}]({png}) ([SVG]({svg}))", "",
               f"IQR bars: {best}.", "", _markdown(HEADER, table_rows(ours)), "",
               "Per size (solved/runs, mean refinement failures*, mean planning s*):", "",
               _markdown(header, body), ""]
        ratios = ratio_table(mine)
        if ratios is not None:
            md += ["Planning time over viz-coast's, per size (means over solved problems; "
                   "(k/n): the method solved only k of the size's n runs):", "",
                   _markdown(*ratios), ""]
        page += [f"<h2>{html.escape(domain)}</h2>",
                 f'<p><img src="{html.escape(png)}" alt="{html.escape(domain)} figure"> '
                 f'<a href="{html.escape(svg)}">SVG</a></p>',
                 f"<p>IQR bars: {html.escape(best)}.</p>", _html_table(HEADER, table_rows(ours)),
                 "<p>Per size (solved/runs, mean refinement failures*, mean planning s*):</p>",
                 _html_table(header, body)]
        if ratios is not None:
            page += ["<p>Planning time over viz-coast's, per size:</p>", _html_table(*ratios)]
    comparison = vlm_table(rows)
    if comparison:
        note = ("Success: trials (one seed's problems in order) with every problem solved; "
                "prompting time per constraint update and refinement failures per trial "
                "over the successful trials.")
        md += ["## VLM comparison", "", note, "", _markdown(VLM_HEADER, comparison), ""]
        page += ["<h2>VLM comparison</h2>", f"<p>{html.escape(note)}</p>",
                 _html_table(VLM_HEADER, comparison)]
    markdown = folder / "report.md"
    markdown.write_text("\n".join(md), encoding="utf-8")
    page_path = folder / "report.html"
    page_path.write_text("<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>"
                         f"coast-z3 bench report</title><style>{_STYLE}</style></head>"
                         "<body>\n" + "\n".join(page) + "\n</body></html>\n",
                         encoding="utf-8")
    return WrittenReport(folder, markdown, page_path, tuple(figures))
