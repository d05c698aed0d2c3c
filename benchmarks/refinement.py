"""Refinement benchmark: the toy line world with 2..8 blocks, every method, one run.

    python benchmarks/refinement.py [--quick] [--planner z3|pysat] [--seeds N] [--out FILE.jsonl]

For each size, seed and method (``incremental``; ``viz-coast`` with the toy's reference
constraints file, standing in for a VLM-written one; COAST with the Z3 planner and with Fast
Downward, the paper's ``coast+z3`` and ``coast+fd``, each in COAST's own timestep encoding and,
as ``.../flags``, in our prefix-flag encoding) it records success, refinement failures,
task-planning time, sampling time and total time. Rows are appended to the JSONL file as they
finish and a rerun with the same ``--out`` skips them (resume). The table gives medians per
size; the comparison that matters is within a row: refinement failures and planning time of
``viz-coast`` against ``incremental`` in the same run.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
from pathlib import Path

from coast_z3.jsonl import open_for_append

METHODS = ("incremental", "viz-coast", "coast+z3", "coast+fd", "coast+z3/flags",
           "coast+fd/flags")
#: methods that fix their own planner (the paper's baseline names)
FIXED_PLANNER = {"coast+z3": "z3", "coast+fd": "fd", "coast+z3/flags": "z3",
                 "coast+fd/flags": "fd"}


def run_one(n: int, seed: int, method: str, planner: str, max_time: float,
            rules_path: str) -> dict:
    import coast_z3
    from coast_z3.domains import toy

    name, _, encoding = method.partition("/")
    solution = coast_z3.solve(toy.problem(n, seed), method=name, planner=planner,
                              max_time=max_time,
                              constraints=rules_path if method == "viz-coast" else None,
                              coast_encoding=encoding or "timesteps")
    s = solution.stats
    return {"blocks": n, "seed": seed, "method": method, "planner": planner,
            "solved": solution.plan is not None, "status": s["status"],
            "refinement_failures": s["refinement_failures"],
            "planning_time_s": s["planning_time_s"], "sampling_time_s": s["sampling_time_s"],
            "total_time_s": s["total_time_s"], "planner_calls": s["planner_calls"],
            "grounding_time_s": s.get("grounding_time_s"),
            "coast_encoding": s.get("coast_encoding"),
            "plan_length": len(solution.plan) if solution.plan else None}


def _load(path: Path) -> list[dict]:
    """The rows already written (a line cut by an interruption is measured again)."""
    from coast_z3.jsonl import read_jsonl

    return read_jsonl(path, missing_ok=True)


def table(rows: list[dict]) -> str:
    sizes = sorted({r["blocks"] for r in rows})
    lines = ["| blocks | " + " | ".join(f"{m}: solved, failures, plan s, total s"
                                         for m in METHODS) + " |",
             "|---:|" + "---|" * len(METHODS)]
    for n in sizes:
        cells = []
        for m in METHODS:
            rs = [r for r in rows if r["blocks"] == n and r["method"] == m]
            if not rs:
                cells.append("")
                continue
            solved = sum(r["solved"] for r in rs)
            med = lambda k, rs=rs: statistics.median(r[k] for r in rs)  # noqa: E731
            cells.append(f"{solved}/{len(rs)}, {med('refinement_failures'):g}, "
                         f"{med('planning_time_s'):.2f}, {med('total_time_s'):.2f}")
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="sizes 2-4, one seed")
    parser.add_argument("--planner", default="z3")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--max-time", type=float, default=120.0)
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    from coast_z3.domains import toy

    sizes = range(2, 5) if args.quick else range(2, 9)
    seeds = range(1 if args.quick else args.seeds)
    out = Path(args.out) if args.out else Path(tempfile.gettempdir()) / (
        f"coast-z3-refinement-{os.getpid()}.jsonl")
    rows = _load(out)
    done = {(r["blocks"], r["seed"], r["method"], r["planner"]) for r in rows}
    with tempfile.TemporaryDirectory() as tmp:
        rules = Path(tmp) / "toy_rules.py"
        rules.write_text(toy.REFERENCE_CONSTRAINTS, encoding="utf-8")
        with open_for_append(out) as sink:  # a torn last row (kill -9) is cut first
            for n in sizes:
                for seed in seeds:
                    for method in METHODS:
                        planner = FIXED_PLANNER.get(method, args.planner)
                        if (n, seed, method, planner) in done:
                            continue
                        row = run_one(n, seed, method, planner, args.max_time,
                                      str(rules))
                        rows.append(row)
                        sink.write(json.dumps(row) + "\n")
                        sink.flush()
                        print(f"{n} blocks seed {seed} {method:>11}: {row['status']}, "
                              f"{row['refinement_failures']} failures, "
                              f"{row['total_time_s']:.2f} s", file=sys.stderr)
    print(table([r for r in rows
                 if r["planner"] == FIXED_PLANNER.get(r["method"], args.planner)]))
    print(f"\nrows: {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
