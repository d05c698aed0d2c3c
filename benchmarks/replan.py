"""Warm replanning on the z3 backend: a learned constraint's few clauses through Z3's C API
against Z3's DIMACS reader, in one process, alternating.

    python benchmarks/replan.py [--tasks FAMILIES] [--backends z3-seq,z3-exists]
           [--repeats N] [--limit S] [--out FILE.jsonl]

COAST's loop plans, finds a refinement failure, learns one constraint and plans again on the
live session. For each corridor task of ``benchmarks/planners.py`` (the boxed shelf, the open
shelf and the long shelf) the z3 planner solves the task, then solves it again with one more
state-action block (``planners.learned_block``), and that second, warm solve is timed. Both
ways of handing the new clauses to Z3 run alternately, best of ``--repeats``:
``Z3Solver.ASSERT_US_PER_CLAUSE`` at its default (a small chunk goes through the C API, see
``Z3Solver._flush``) and at 1e9 (every chunk through the DIMACS reader, session 10's way).
Both must give the same plan, conflicts and status; the table says so per row. Rows are appended to
``--out`` as they finish and a rerun resumes.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import planners as table  # noqa: E402  (the task list of benchmarks/planners.py)

from coast_z3.domains import classical  # noqa: E402
from coast_z3.jsonl import open_for_append, read_jsonl  # noqa: E402
from coast_z3.planners import create_planner  # noqa: E402
from coast_z3.planners.sat.solvers import Z3Solver  # noqa: E402

Z3_BACKENDS = ["z3-seq", "z3-exists"]
DIMACS_ONLY = 1e9  # ASSERT_US_PER_CLAUSE that sends every chunk through the DIMACS reader


def _warm(spec: dict, backend: str, cost: float, limit: float) -> tuple:
    name, args, kwargs = spec["gen"]
    domain_text = classical.domain_text(spec["domain"])
    problem_text = getattr(classical, name)(*args, **kwargs)
    planner_name, options = table.BACKENDS[backend]
    default = Z3Solver.ASSERT_US_PER_CLAUSE
    Z3Solver.ASSERT_US_PER_CLAUSE = cost
    try:
        planner = create_planner(planner_name, **options)
        domain, problem, rules, task = table.build(domain_text, problem_text, True)
        first = planner.solve(task, rules, deadline=time.monotonic() + limit)
        if first.plan is None:
            return float("nan"), [], None, first.status.json_status
        more = table.learned_block(domain, problem, task, first.plan, rules)
        start = time.perf_counter()
        warm = planner.solve(task, more, deadline=time.monotonic() + limit)
        elapsed = time.perf_counter() - start
    finally:
        Z3Solver.ASSERT_US_PER_CLAUSE = default
    plan = [str(a) for a in warm.plan] if warm.plan is not None else []
    return elapsed, plan, warm.stats.get("conflicts"), warm.status.json_status


def measure(spec: dict, backend: str, repeats: int, limit: float) -> dict:
    best: dict[float, tuple] = {}
    for _ in range(repeats):
        for cost in (DIMACS_ONLY, Z3Solver.ASSERT_US_PER_CLAUSE):  # alternating
            run = _warm(spec, backend, cost, limit)
            if cost not in best or run[0] < best[cost][0]:
                best[cost] = run
    old, new = best[DIMACS_ONLY], best[Z3Solver.ASSERT_US_PER_CLAUSE]
    return {"task": spec["task"], "backend": backend, "dimacs_s": old[0], "c_api_s": new[0],
            "ratio": round(new[0] / old[0], 3) if old[0] > 0 else None,
            "same_search": old[1:] == new[1:], "status": new[3], "plan_length": len(new[1]),
            "conflicts": new[2]}


def _z3_backends(text: str) -> list[str]:
    names = text.split(",")
    wrong = [b for b in names if b not in Z3_BACKENDS]
    if wrong:
        raise argparse.ArgumentTypeError(f"not a z3 backend: {', '.join(wrong)}")
    return names


def _report(row: dict, out: str | None) -> dict:
    """Print one measured row and append it to ``out`` (a torn last line is cut first)."""
    print(f"{row['task']:>24} {row['backend']:>10} DIMACS {row['dimacs_s'] * 1000:7.1f} ms "
          f"C API {row['c_api_s'] * 1000:7.1f} ms ratio {row['ratio']} "
          f"same search {row['same_search']}", flush=True)
    if out:
        with open_for_append(out) as f:
            f.write(json.dumps(row) + "\n")
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tasks", default="shelf,shelf-open,shelf-long",
                    help="families or task names, comma-separated (corridor tasks only)")
    ap.add_argument("--backends", default=Z3_BACKENDS, type=_z3_backends,
                    help=f"comma-separated, of {', '.join(Z3_BACKENDS)}")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--limit", type=float, default=30.0, help="seconds per solve")
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    backends = args.backends
    rows = read_jsonl(args.out, missing_ok=True) if args.out else []
    done = {(r["task"], r["backend"]) for r in rows}
    todo = [(spec, backend) for spec in table.tasks(False, args.tasks)
            if spec.get("corridor")  # the learned block joins the corridor rule
            for backend in backends if (spec["task"], backend) not in done]
    for spec, backend in todo:
        rows.append(_report(measure(spec, backend, args.repeats, args.limit), args.out))
    print("\n| task | backend | DIMACS ms | C API ms | C API / DIMACS | same plan and conflicts |"
          "\n|---|---|---:|---:|---:|---|")
    for r in rows:
        if r["backend"] in backends:
            print(f"| {r['task']} | {r['backend']} | {r['dimacs_s'] * 1000:.1f} | "
                  f"{r['c_api_s'] * 1000:.1f} | {r['ratio']} | {r['same_search']} |")
    ratios = [r["ratio"] for r in rows if r["ratio"] is not None and r["backend"] in backends]
    if ratios:
        print(f"\nC API / DIMACS over {len(ratios)} rows: median "
              f"{statistics.median(ratios):.2f}x, {min(ratios):.2f}-{max(ratios):.2f}x")
    differ = [(r["task"], r["backend"]) for r in rows if not r["same_search"]]
    print(f"rows whose plan or conflicts differ: {differ or 'none'}")
    return 0 if not differ else 1


if __name__ == "__main__":
    sys.exit(main())
