"""Shelf benchmark: the 30 problems of the paper's Shelf domain, by number of blocks
(``--domain packing``: Packing's 30, by number of items; ``--domain cooking``: Cooking's 30, by
number of ingredients; any domain with a benchmark set and a reference file).

    python benchmarks/shelf.py [--domain shelf|packing|cooking] [--methods M,M] [--seeds 0,1,...]
                               [--sizes N,N] [--max-time S] [--execute] [--out FILE.jsonl]

For each problem and method (``viz-coast`` with the domain's hand-written reference
constraints; ``coast+fd``, ``coast+z3``, ``incremental`` without constraints) it records
success, refinement failures, planning, sampling and total time, and with ``--execute``
whether the plan passes the physics replay. Rows are appended to the JSONL file as they finish
and a rerun with the same ``--out`` skips them (resume). The table gives per size: solved,
median refinement failures, median planning / sampling / total time, and the ratio of
coast+fd's median planning time to viz-coast's on the problems both solved (or, when coast+fd
timed out, to its planning time until then: a lower bound).

Running every method on every problem also checks the set: each problem must be solved by
viz-coast with the reference file, with zero refinement failures and a plan that executes.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
from pathlib import Path

METHODS = ("viz-coast", "coast+fd", "coast+z3", "incremental")


def _module(domain: str):
    import importlib

    return importlib.import_module(f"coast_z3.domains.{domain}")


def run_one(index: int, method: str, max_time: float, rules_path: str, execute: bool,
            domain: str = "shelf") -> dict:
    import coast_z3
    from coast_z3.domains.registry import get_domain

    module = _module(domain)
    size, seed = get_domain(domain).problem_sizes(index), module.BENCHMARK[index][1]
    solution = coast_z3.solve(module.benchmark_problem(index), method=method,
                              max_time=max_time,
                              constraints=rules_path if method == "viz-coast" else None)
    s = solution.stats
    row = {"problem": index, "blocks": size, "seed": seed, "method": method,
           "planner": s.get("planner"), "solved": solution.plan is not None,
           "status": s["status"], "refinement_failures": s["refinement_failures"],
           "planning_time_s": round(s["planning_time_s"], 4),
           "sampling_time_s": round(s["sampling_time_s"], 4),
           "total_time_s": round(s["total_time_s"], 4), "planner_calls": s["planner_calls"],
           "plan_length": len(solution.plan) if solution.plan else None,
           "constraints": "reference (hand-written)" if method == "viz-coast" else "none"}
    if domain != "shelf":  # "blocks" is the size column (Packing: items)
        row = {"domain": domain, **row}
    if execute and solution.plan is not None:
        run = get_domain(domain).execute(index, solution.plan, None)
        row["execution"] = {"ok": bool(run.ok), "reason": run.reason}
    return row


def _load(path: Path) -> list[dict]:
    from coast_z3.jsonl import read_jsonl

    return read_jsonl(path, missing_ok=True)


def _median(rows: list[dict], key: str) -> float | None:
    return statistics.median(r[key] for r in rows) if rows else None


def table(rows: list[dict], size_name: str = "blocks") -> str:
    """Per size and method: solved/n, median failures, median planning, sampling, total s;
    then the planning-time ratio coast+fd / viz-coast per size."""
    methods = [m for m in METHODS if any(r["method"] == m for r in rows)]
    sizes = sorted({r["blocks"] for r in rows})
    head = (f"| {size_name} | " + " | ".join(methods)
            + " | plan time coast+fd / viz-coast |")
    lines = ["Cells: solved/run, median refinement failures, median planning / sampling / "
             "total s (executed plans ok, where replayed).", "", head,
             "|---:|" + "---|" * len(methods) + "---:|"]
    for n in sizes:
        cells = []
        for m in methods:
            rs = [r for r in rows if r["blocks"] == n and r["method"] == m]
            if not rs:
                cells.append("")
                continue
            solved = sum(r["solved"] for r in rs)
            executed = [r for r in rs if "execution" in r]
            cell = (f"{solved}/{len(rs)}, {_median(rs, 'refinement_failures'):g}, "
                    f"{_median(rs, 'planning_time_s'):.2f} / {_median(rs, 'sampling_time_s'):.2f}"
                    f" / {_median(rs, 'total_time_s'):.2f}")
            if executed:
                cell += f", exec {sum(r['execution']['ok'] for r in executed)}/{len(executed)}"
            cells.append(cell)
        ratio = _ratio([r for r in rows if r["blocks"] == n])
        lines.append(f"| {n} | " + " | ".join(cells) + f" | {ratio} |")
    return "\n".join(lines)


def _ratio(rows: list[dict]) -> str:
    """coast+fd's median planning time over viz-coast's on the same problems (a timed-out
    coast+fd run counts with the planning time it had spent: the ratio is then a lower
    bound, marked >=)."""
    by = {(r["problem"], r["method"]): r for r in rows}
    pairs = [(by[(p, "coast+fd")], by[(p, "viz-coast")]) for p, m in by
             if m == "viz-coast" and (p, "coast+fd") in by and by[(p, "viz-coast")]["solved"]]
    if not pairs:
        return ""
    fd = statistics.median(a["planning_time_s"] for a, _ in pairs)
    viz = statistics.median(b["planning_time_s"] for _, b in pairs)
    bound = ">=" if any(not a["solved"] for a, _ in pairs) else ""
    return f"{bound}{fd / viz:.1f}x" if viz > 0 else ""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domain", default="shelf", help="shelf (default), packing or cooking")
    parser.add_argument("--methods", default=",".join(METHODS))
    parser.add_argument("--seeds", default="0,1,2,3,4",
                        help="which problems of each size (benchmark seeds; Shelf has 5 a "
                        "size, Packing and Cooking 7-8)")
    parser.add_argument("--sizes", default=None, help="default: every size of the domain")
    parser.add_argument("--max-time", type=float, default=60.0)
    parser.add_argument("--execute", action="store_true",
                        help="replay every solved plan with physics")
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    from coast_z3.domains.registry import domain_names, get_domain

    if args.domain not in domain_names() or args.domain == "toy":
        parser.error(f"unknown domain {args.domain!r}")
    module = _module(args.domain)
    sizes_of = get_domain(args.domain).problem_sizes
    size_name = {"shelf": "blocks", "cooking": "ingredients"}.get(args.domain, "items")

    methods = [m for m in args.methods.split(",") if m]
    unknown = sorted(set(methods) - set(METHODS))
    if unknown:
        parser.error(f"unknown method(s) {', '.join(unknown)}; choose from {', '.join(METHODS)}")
    seeds = {int(s) for s in args.seeds.split(",")}
    every = range(len(module.BENCHMARK))
    sizes = ({int(s) for s in args.sizes.split(",")} if args.sizes
             else {sizes_of(i) for i in every})
    problems = [i for i in every
                if module.BENCHMARK[i][1] in seeds and sizes_of(i) in sizes]
    out = Path(args.out) if args.out else Path(tempfile.gettempdir()) / (
        f"coast-z3-{args.domain}-{os.getpid()}.jsonl")
    rows = _load(out)
    done = {(r["problem"], r["method"]) for r in rows}
    with tempfile.TemporaryDirectory() as tmp:
        rules = Path(tmp) / f"{args.domain}_reference_constraints.py"
        rules.write_text(module.REFERENCE_CONSTRAINTS, encoding="utf-8")
        with out.open("a", encoding="utf-8") as sink:
            for index in problems:
                for method in methods:
                    if (index, method) in done:
                        continue
                    row = run_one(index, method, args.max_time, str(rules), args.execute,
                                  args.domain)
                    rows.append(row)
                    sink.write(json.dumps(row) + "\n")
                    sink.flush()
                    print(f"problem {index:2d} ({row['blocks']} {size_name}) {method:>11}: "
                          f"{row['status']}, {row['refinement_failures']} failures, "
                          f"{row['total_time_s']:.2f} s"
                          + (f", execution {'ok' if row['execution']['ok'] else 'FAILED'}"
                             if "execution" in row else ""), file=sys.stderr, flush=True)
    print(table(rows, size_name))
    print(f"\nrows: {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
