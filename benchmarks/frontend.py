"""PDDL front-end benchmark: parse and ground time, against the `pddl` package in the same run.

    python benchmarks/frontend.py [--quick] [--json] [--out FILE]

For blocksworld with 8..30 blocks (and the other bundled domains) it measures, best of N runs:
our parse of domain + problem, our grounding, and the `pddl` package's parse of the same files
(the reference: an independent, Lark-based parser). The table shows the ratio; `--json` prints
one JSON object, `--out` writes it to a file as well.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from coast_z3.domains import classical
from coast_z3.pddl import ground, parse_domain, parse_problem


def _best(fn, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def _cases(quick: bool):
    sizes = (8, 16, 30) if quick else (8, 12, 16, 20, 25, 30)
    for n in sizes:
        yield f"blocksworld-{n}", "blocksworld", classical.blocksworld(n, seed=n)
    yield "gripper-20", "gripper", classical.gripper(20)
    yield "logistics-4-10", "logistics", classical.logistics(4, 10, seed=1)
    yield "briefcase-8-6", "briefcase", classical.briefcase(8, 6, seed=1)
    yield "warehouse-6-10", "warehouse", classical.warehouse(6, 10, seed=1)


def run(quick: bool) -> dict:
    try:
        import pddl as reference
    except ImportError:
        reference = None
    repeats = 3 if quick else 7
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, domain_name, problem_text in _cases(quick):
            domain_text = classical.domain_text(domain_name)
            domain = parse_domain(domain_text)
            problem = parse_problem(problem_text, domain)
            parse_s = _best(lambda d=domain_text, p=problem_text: parse_problem(p, parse_domain(d)),
                            repeats)
            task = ground(domain, problem)
            ground_s = _best(lambda d=domain, p=problem: ground(d, p), repeats)
            row = {"task": name, "parse_ms": parse_s * 1e3, "ground_ms": ground_s * 1e3,
                   "facts": task.num_facts, "actions": len(task.actions),
                   "axioms": len(task.axioms), "reference_parse_ms": None, "speedup": None,
                   # the grounder's own time per pass (of the first, untimed run)
                   "pass_ms": {k: v * 1e3 for k, v in task.stats.pass_times.items()}}
            if reference is not None:
                dpath, ppath = Path(tmp) / f"{name}-d.pddl", Path(tmp) / f"{name}-p.pddl"
                dpath.write_text(domain_text)
                ppath.write_text(problem_text)
                try:
                    ref_s = _best(lambda d=str(dpath), p=str(ppath): (
                        reference.parse_domain(d), reference.parse_problem(p)), repeats)
                    row["reference_parse_ms"] = ref_s * 1e3
                    row["speedup"] = ref_s / parse_s
                except Exception as error:  # the reference rejects some valid IPC features
                    row["reference_error"] = f"{type(error).__name__}: {error}"[:120]
            rows.append(row)
    return {"benchmark": "frontend", "reference": "pddl package parse (same run)",
            "repeats": repeats, "rows": rows}


def _table(result: dict) -> str:
    header = (f"{'task':<16} {'parse ms':>9} {'ground ms':>10} {'facts':>6} {'actions':>8} "
              f"{'pddl pkg ms':>12} {'ratio':>7}")
    lines = [header, "-" * len(header)]
    for r in result["rows"]:
        ref = f"{r['reference_parse_ms']:.1f}" if r["reference_parse_ms"] else "n/a"
        ratio = f"{r['speedup']:.0f}x" if r["speedup"] else "n/a"
        lines.append(f"{r['task']:<16} {r['parse_ms']:>9.2f} {r['ground_ms']:>10.1f} "
                     f"{r['facts']:>6} {r['actions']:>8} {ref:>12} {ratio:>7}")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a small subset (seconds)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--out", help="also write the JSON to this file")
    args = parser.parse_args(argv)
    result = run(args.quick)
    if args.out:
        Path(args.out).write_text(json.dumps(result, indent=2))
    if args.json:
        print(json.dumps(result))
    else:
        print(_table(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
