"""The SAT planners' defaults against the options they replaced, in one process, alternating.

    python benchmarks/sat_defaults.py [--tasks FAMILIES] [--backends z3-seq,...] [--limit S]
           [--repeats N] [--out FILE.jsonl]

For each task of ``benchmarks/planners.py`` (the regular table and the long shelf tasks) and
each SAT backend, the planner runs alternately with today's defaults ("new") and with a
reference ("old"), best of ``--repeats`` each. ``--reference session9`` (the default): Z3's
SAT core at its own defaults, ``z3_params={}``, a greedy guide plan checked by the solver,
``take_guided = False``, and solver calls below the relaxed goal layer,
``use_lower_bound = False``: session 9's planner. ``--reference sat-core``: today's planner
on Z3's bare SAT solver instead of ``SolverFor("QF_FD")`` (``Z3Solver.DEFAULT_CORE = "sat"``;
z3 backends only; see ``Z3Solver``). In one process, so that the ratio
is not the noise between processes (±30 % here).
Prints the table and the ratio new / old per row; rows are appended to ``--out`` as they
finish and a rerun resumes. A row whose old or new run reaches ``--limit`` is reported as a
timeout, not as a ratio.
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

from coast_z3.constraints import violations  # noqa: E402
from coast_z3.domains import classical  # noqa: E402
from coast_z3.jsonl import open_for_append, read_jsonl  # noqa: E402
from coast_z3.pddl import validate_plan  # noqa: E402
from coast_z3.planners import create_planner  # noqa: E402
from coast_z3.planners.sat.solvers import Z3Solver  # noqa: E402

SAT_BACKENDS = ["z3-seq", "z3-exists", "pysat-seq", "pysat-exists"]
REFERENCES = ("session9", "sat-core")


def _run(spec: dict, backend: str, new: bool, limit: float,
         reference: str = "session9") -> dict:
    name, args, kwargs = spec["gen"]
    planner_name, options = table.BACKENDS[backend]
    old9 = not new and reference == "session9"
    if planner_name == "z3" and old9:
        options = {**options, "z3_params": {}}  # Z3's own defaults
    domain_text = classical.domain_text(spec["domain"])
    problem_text = getattr(classical, name)(*args, **kwargs)
    core = Z3Solver.DEFAULT_CORE
    if not new and reference == "sat-core":
        Z3Solver.DEFAULT_CORE = "sat"
    try:
        start = time.perf_counter()
        planner = create_planner(planner_name, **options)
        planner.take_guided = planner.use_lower_bound = not old9
        domain, problem, rules, task = table.build(domain_text, problem_text,
                                                   bool(spec.get("corridor")))
        result = planner.solve(task, rules, deadline=time.monotonic() + limit)
        elapsed = time.perf_counter() - start
    finally:
        Z3Solver.DEFAULT_CORE = core
    valid = None
    if result.plan is not None:
        valid = validate_plan(domain, problem, result.plan).valid and not (
            rules is not None and violations(rules, task, result.plan))
    return {"time_s": elapsed, "status": result.status.json_status, "valid": valid,
            "length": None if result.plan is None else len(result.plan),
            "conflicts": result.stats.get("conflicts")}


def measure(spec: dict, backend: str, limit: float, repeats: int,
            reference: str = "session9") -> dict:
    best: dict[bool, dict] = {}
    for _ in range(repeats):
        for new in (False, True):  # alternating: a load change hits both alike
            run = _run(spec, backend, new, limit, reference)
            if new not in best or run["time_s"] < best[new]["time_s"]:
                best[new] = run
        if max(best[False]["time_s"], best[True]["time_s"]) > 2.0:
            break  # long rows: one pair is enough, and repeats would cost minutes
    row = {"task": spec["task"], "backend": backend, "reference": reference}
    for new, key in ((False, "old"), (True, "new")):
        row.update({f"{key}_{k}": v for k, v in best[new].items()})
    solved = row["old_status"] == row["new_status"] == "solved"
    row["ratio"] = round(row["new_time_s"] / row["old_time_s"], 3) if solved else None
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tasks", default=None, help="families or task names, comma-separated")
    ap.add_argument("--backends", default=",".join(SAT_BACKENDS))
    ap.add_argument("--limit", type=float, default=30.0, help="seconds per run")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--reference", choices=REFERENCES, default="session9",
                    help="what 'old' is: session 9's options, or Z3's bare SAT solver")
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    backends = args.backends.split(",")
    unknown = [b for b in backends if b not in SAT_BACKENDS]
    if unknown:
        ap.error(f"not a SAT backend: {', '.join(unknown)} (use {', '.join(SAT_BACKENDS)})")
    if args.reference == "sat-core" and any(not b.startswith("z3") for b in backends):
        ap.error("--reference sat-core compares Z3's solvers: use --backends z3-seq,z3-exists")
    rows = [r for r in (read_jsonl(args.out, missing_ok=True) if args.out else [])
            if r.get("reference", "session9") == args.reference]
    done = {(r["task"], r["backend"]) for r in rows}
    for spec in table.tasks(False, args.tasks):
        if spec.get("overhead"):
            continue  # the overhead rows time one task two ways already
        for backend in backends:
            if (spec["task"], backend) in done:
                continue
            row = measure(spec, backend, args.limit, args.repeats, args.reference)
            rows.append(row)
            print(f"{row['task']:>24} {backend:>13} old {row['old_time_s']:.3f} s "
                  f"new {row['new_time_s']:.3f} s ratio {row['ratio']}", flush=True)
            if args.out:
                with open_for_append(args.out) as f:
                    f.write(json.dumps(row) + "\n")
    print("\n| task | backend | old s (length) | new s (length) | new / old |\n"
          "|---|---|---:|---:|---:|")
    for r in rows:
        if r["backend"] not in backends:
            continue
        cells = [f"{r[k + '_time_s']:.3f} ({r[k + '_length']})" if r[k + "_status"] == "solved"
                 else r[k + "_status"] for k in ("old", "new")]
        ratio = "-" if r["ratio"] is None else f"{r['ratio']:.2f}"
        print(f"| {r['task']} | {r['backend']} | {cells[0]} | {cells[1]} | {ratio} |")
    ratios = [r["ratio"] for r in rows if r["ratio"] is not None and r["backend"] in backends]
    if ratios:
        print(f"\nnew / old over {len(ratios)} rows: median {statistics.median(ratios):.2f}x, "
              f"min {min(ratios):.2f}x, max {max(ratios):.2f}x")
    invalid = [(r["task"], r["backend"]) for r in rows
               if r.get("old_valid") is False or r.get("new_valid") is False]
    print(f"invalid plans: {invalid or 'none'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
