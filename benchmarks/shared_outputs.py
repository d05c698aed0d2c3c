"""Shared optimistic outputs on our own domains: one object per stream instance against
PDDLStream's shared outputs, each plan replayed with physics.

    python benchmarks/shared_outputs.py --out DIR [--domains cooking,shelf,packing]
           [--methods viz-coast,incremental] [--problems 0:30] [--time-limit 120]
           [--no-execute] [--table-only]

This is ``coast-z3 bench`` run twice per method and domain, ``--no-shared-outputs`` into
``DIR/own`` and ``--shared-outputs`` into ``DIR/shared`` (viz-coast from the reference
constraints, ``--constraints-from reference``; ``--execute`` unless ``--no-execute``), one
bench at a time with one worker, own then shared for each (method, domain) so that a run
cut short leaves pairs. Both are bench runs, so a rerun of the same command resumes. The
table pairs the rows by problem: solved, executed ok, refinement failures, plan steps,
median task-planning and total seconds, the median ratio of total time (shared / own), and
the problems that executed one way but not the other.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path
from typing import Any

from coast_z3.cli import main as coast_z3
from coast_z3.jsonl import read_jsonl

MODES = (("own", "--no-shared-outputs"), ("shared", "--shared-outputs"))


def _rows(run: Path, method: str, domain: str) -> dict[int, dict[str, Any]]:
    path = run / "results.jsonl"
    rows = read_jsonl(path, missing_ok=True) if path.exists() else []
    return {r["problem"]: r for r in rows if r["method"] == method and r["domain"] == domain}


def _executed(row: dict[str, Any]) -> bool:
    return bool(row.get("execution", {}).get("ok"))


def _cells(rows: list[dict[str, Any]]) -> list[str]:
    solved = [r for r in rows if r["success"]]
    return [f"{len(solved)}/{len(rows)}",
            f"{sum(_executed(r) for r in rows)}/{len(solved)}"
            if any("execution" in r for r in rows) else "-",
            str(sum(r["refinement_failures"] for r in rows)),
            str(sum(r["plan_length"] for r in solved)),
            f"{statistics.median(r['task_planning_time_s'] for r in rows):.2f}",
            f"{statistics.median(r['total_time_s'] for r in rows):.2f}"]


def table(out: Path, methods: list[str], domains: list[str]) -> str:
    """The markdown table of the pairs in ``out/own`` and ``out/shared``."""
    lines = ["| method | domain | own: solved | executed ok | failures | steps | median plan s "
             "| median total s | shared: solved | executed ok | failures | steps "
             "| median plan s | median total s | median shared / own | executed own only "
             "| executed shared only |",
             "|---|---|" + "---:|" * 13 + "---|---|"]
    for method in methods:
        for domain in domains:
            own, shared = (_rows(out / mode, method, domain) for mode, _ in MODES)
            both = sorted(set(own) & set(shared))
            if not both:
                continue
            ratio = statistics.median(shared[i]["total_time_s"] / own[i]["total_time_s"]
                                      for i in both if own[i]["total_time_s"] > 0)
            lost = [i for i in both if _executed(own[i]) and not _executed(shared[i])]
            won = [i for i in both if _executed(shared[i]) and not _executed(own[i])]
            lines.append(f"| {method} | {domain} | "
                         + " | ".join(_cells([own[i] for i in both])
                                      + _cells([shared[i] for i in both]))
                         + f" | {ratio:.2f} | {', '.join(map(str, lost)) or '-'} | "
                         f"{', '.join(map(str, won)) or '-'} |")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, help="the folder of the two bench runs")
    ap.add_argument("--domains", default="cooking,shelf,packing")
    ap.add_argument("--methods", default="viz-coast,incremental")
    ap.add_argument("--problems", default="0:30")
    ap.add_argument("--time-limit", type=float, default=120.0)
    ap.add_argument("--no-execute", action="store_true", help="do not replay the plans")
    ap.add_argument("--table-only", action="store_true", help="print the table, run nothing")
    args = ap.parse_args()
    out = Path(args.out)
    methods = [m for m in args.methods.split(",") if m]
    domains = [d for d in args.domains.split(",") if d]
    if not args.table_only:
        for method in methods:
            for domain in domains:
                for mode, flag in MODES:
                    argv = ["bench", "--domains", domain, "--methods", method, "--problems",
                            args.problems, "--out", str(out / mode), "--workers", "1",
                            "--time-limit", str(args.time_limit), flag]
                    if method == "viz-coast":
                        argv += ["--constraints-from", "reference"]
                    if not args.no_execute:
                        argv.append("--execute")
                    code = coast_z3(argv)
                    if code != 0:
                        return code
    print(table(out, methods, domains))
    return 0


if __name__ == "__main__":
    sys.exit(main())
