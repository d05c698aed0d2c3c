"""Shared optimistic outputs on our own domains: viz-coast with the reference constraints,
one object per stream instance (the default) against PDDLStream's shared outputs.

    python benchmarks/shared_outputs.py [--domains cooking shelf packing] [--indices 0-29]
           [--max-time 300] [--out FILE.jsonl]

Each problem runs both ways in one process, one after the other, same seed. The table gives
success, refinement failures, plan length and planning / total time, and the median ratio
of total time (shared / own) per domain. Plans are not executed in physics here
(``coast-z3 bench --execute`` does that). With ``--out``, rows are appended as they come
and a rerun resumes.
"""

from __future__ import annotations

import argparse
import importlib
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

from coast_z3.jsonl import open_for_append, read_jsonl
from coast_z3.refine.solve import solve


def _indices(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        low, _, high = part.partition("-")
        out.extend(range(int(low), int(high or low) + 1))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--domains", nargs="*", default=["cooking", "shelf", "packing"])
    ap.add_argument("--indices", default="0-29")
    ap.add_argument("--max-time", type=float, default=300.0)
    ap.add_argument("--out")
    args = ap.parse_args()
    rows: list[dict] = []
    if args.out:
        rows = read_jsonl(args.out, missing_ok=True)
    done = {(r["domain"], r["index"], r["shared"]) for r in rows}
    with tempfile.TemporaryDirectory(prefix="shared-outputs-") as work:
        for name in args.domains:
            domain = importlib.import_module(f"coast_z3.domains.{name}")
            reference = Path(work) / f"{name}_reference.py"
            reference.write_text(domain.REFERENCE_CONSTRAINTS)
            for index in _indices(args.indices):
                for shared in (False, True):
                    if (name, index, shared) in done:
                        continue
                    began = time.perf_counter()
                    s = solve(domain.benchmark_problem(index), method="viz-coast",
                              constraints=str(reference), max_time=args.max_time, seed=0,
                              shared_outputs=shared)
                    row = {"domain": name, "index": index, "shared": shared,
                           "solved": s.plan is not None,
                           "failures": s.stats.get("refinement_failures"),
                           "length": None if s.plan is None else len(s.plan),
                           "planning_s": round(s.stats.get("planning_time_s", 0.0), 3),
                           "total_s": round(time.perf_counter() - began, 3),
                           "optimistic_results": s.stats.get("optimistic_results"),
                           "unshared": bool(s.stats.get("unshared_after_no_plan"))}
                    rows.append(row)
                    print(json.dumps(row), flush=True)
                    if args.out:
                        with open_for_append(args.out) as f:  # a torn last row cut first
                            f.write(json.dumps(row) + "\n")
    print("\n| domain | own: solved | failures | median total s | shared: solved | failures "
          "| median total s | median shared / own |\n|---|---:|---:|---:|---:|---:|---:|---:|")
    for name in args.domains:
        pairs = {}
        for r in rows:
            if r["domain"] == name:
                pairs.setdefault(r["index"], {})[r["shared"]] = r
        both = [p for p in pairs.values() if len(p) == 2]
        if not both:
            continue
        cells = []
        for shared in (False, True):
            mine = [p[shared] for p in both]
            cells += [f"{sum(r['solved'] for r in mine)}/{len(mine)}",
                      str(sum(r["failures"] or 0 for r in mine)),
                      f"{statistics.median(r['total_s'] for r in mine):.2f}"]
        ratio = statistics.median(p[True]["total_s"] / p[False]["total_s"] for p in both)
        print(f"| {name} | {' | '.join(cells)} | {ratio:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
