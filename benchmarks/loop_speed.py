"""The refinement loop's own speed on the toy line, next to PDDLStream's ``adaptive``.

    python benchmarks/loop_speed.py [--blocks 2,4,6,8] [--seeds 0,1,2]
           [--pddlstream-jsonl FILE] [--out FILE.jsonl] [--summary FILE.json]

For each size and seed, ``viz-coast`` with the toy's hand-written reference constraints (no
refinement failure: the loop's overhead alone) and ``incremental`` (learning from failures)
are timed two ways: ``solve()`` in this process (imports done once before) and the whole
process (``python -c`` that imports coast_z3, builds the problem and solves it). Medians over
seeds are compared with PDDLStream's in the same table:

- with ``--pddlstream-jsonl`` (rows written by ``benchmarks/pddlstream_toy.py`` with a
  checkout of PDDLStream on this machine, ideally just before), both of its columns;
- otherwise the ``solve()`` medians measured with PDDLStream ``adaptive`` on the same
  problems on this machine kind and quoted in issue #20 (``ISSUE_REFERENCE``); there is then
  no whole-process reference, and the table says so.

The phase medians of ``viz-coast`` (coast_z3.refine.phases) say where its time goes. Rows are
appended to ``--out`` as they finish; a rerun with the same file skips them (resume).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: PDDLStream adaptive, solve() wall seconds, medians over seeds 0-2 (issue #20's table)
ISSUE_REFERENCE = {2: 0.15, 4: 0.16, 6: 0.18, 8: 0.28}
METHODS = ("viz-coast", "incremental")
PHASES_SHOWN = ("load", "instantiation", "grounding", "planning", "sampling", "refinement",
                "learning")

CHILD = r"""
import sys, time
blocks, seed, method, rules = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3], sys.argv[4]
import coast_z3
from coast_z3.domains import toy
s = coast_z3.solve(toy.problem(blocks, seed), method=method, seed=seed, max_time=120,
                   constraints=rules if method == "viz-coast" else None)
sys.exit(0 if s.plan is not None else 1)
"""


def _in_process(blocks: int, seed: int, method: str, rules: str) -> dict:
    import coast_z3
    from coast_z3.domains import toy

    problem = toy.problem(blocks, seed)
    began = time.perf_counter()
    solution = coast_z3.solve(problem, method=method, seed=seed, max_time=120,
                              constraints=rules if method == "viz-coast" else None)
    wall = time.perf_counter() - began
    s = solution.stats
    return {"solved": solution.plan is not None, "solve_s": wall,
            "refinement_failures": s["refinement_failures"],
            "planner_calls": s["planner_calls"], "planner": s["planner"],
            "phases": {k: s[f"{k}_time_s"] for k in PHASES_SHOWN},
            "total_time_s": s["total_time_s"]}


def _whole_process(blocks: int, seed: int, method: str, rules: str) -> float:
    with tempfile.TemporaryDirectory(prefix="loop-speed-") as work:
        began = time.perf_counter()
        done = subprocess.run([sys.executable, "-c", CHILD, str(blocks), str(seed), method,
                               rules], cwd=work, capture_output=True, text=True, timeout=300)
        wall = time.perf_counter() - began
    if done.returncode != 0:
        raise RuntimeError(f"{method} blocks={blocks} seed={seed}: {done.stderr[-400:]}")
    return wall


def _median(rows: list[dict], key: str) -> float | None:
    values = [r[key] for r in rows if r.get(key) is not None]
    return statistics.median(values) if values else None


def _reference(path: str | None) -> tuple[dict[int, float], dict[int, float], str]:
    if path is None:
        return dict(ISSUE_REFERENCE), {}, "PDDLStream adaptive, solve() medians quoted in issue #20"
    from coast_z3.jsonl import read_jsonl

    rows = [r for r in read_jsonl(Path(path)) if r.get("solved")]
    sizes = sorted({r["blocks"] for r in rows})
    solve = {b: _median([r for r in rows if r["blocks"] == b], "solve_s") for b in sizes}
    process = {b: _median([r for r in rows if r["blocks"] == b], "process_s") for b in sizes}
    return solve, process, f"PDDLStream rows of {path}"


def _ratio(ours: float | None, theirs: float | None) -> str:
    return "-" if ours is None or not theirs else f"{ours / theirs:.2f}"


def table(rows: list[dict], ref_solve: dict, ref_process: dict, source: str) -> str:
    sizes = sorted({r["blocks"] for r in rows})
    lines = [f"reference: {source}", "",
             "| blocks | PDDLStream solve | viz-coast solve | ratio | incremental solve | "
             "ratio | PDDLStream process | viz-coast process | ratio | incremental process "
             "| ratio |", "|---:" * 11 + "|"]
    for b in sizes:
        cell = {}
        for method in METHODS:
            mine = [r for r in rows if r["blocks"] == b and r["method"] == method]
            cell[method] = (_median(mine, "solve_s"), _median(mine, "process_s"))
        rs, rp = ref_solve.get(b), ref_process.get(b)

        def fmt(x):
            return "-" if x is None else f"{x:.3f}"

        lines.append(f"| {b} | {fmt(rs)} | {fmt(cell['viz-coast'][0])} | "
                     f"{_ratio(cell['viz-coast'][0], rs)} | {fmt(cell['incremental'][0])} | "
                     f"{_ratio(cell['incremental'][0], rs)} | {fmt(rp)} | "
                     f"{fmt(cell['viz-coast'][1])} | {_ratio(cell['viz-coast'][1], rp)} | "
                     f"{fmt(cell['incremental'][1])} | {_ratio(cell['incremental'][1], rp)} |")
    lines += ["", "viz-coast phase medians (s): "
              "| blocks | " + " | ".join(PHASES_SHOWN) + " |",
              "|---:" * (len(PHASES_SHOWN) + 1) + "|"]
    for b in sizes:
        mine = [r for r in rows if r["blocks"] == b and r["method"] == "viz-coast"]
        lines.append(f"| {b} | " + " | ".join(
            f"{statistics.median(r['phases'][p] for r in mine):.4f}" for p in PHASES_SHOWN)
            + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--blocks", default="2,4,6,8")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--pddlstream-jsonl")
    ap.add_argument("--out", default=None, help="JSONL of rows (resumable)")
    ap.add_argument("--summary", default=None, help="JSON with the medians and the ratios")
    args = ap.parse_args()
    from coast_z3.domains import toy
    from coast_z3.jsonl import read_jsonl

    out = Path(args.out) if args.out else Path(tempfile.mkdtemp()) / "loop_speed.jsonl"
    rows = read_jsonl(out, missing_ok=True)
    done = {(r["method"], r["blocks"], r["seed"]) for r in rows}
    with tempfile.TemporaryDirectory(prefix="loop-speed-rules-") as folder:
        rules = str(Path(folder) / "toy_reference.py")
        Path(rules).write_text(toy.REFERENCE_CONSTRAINTS)
        _in_process(2, 0, "viz-coast", rules)  # imports and first-use costs, not measured
        _in_process(2, 0, "incremental", rules)
        for blocks in map(int, args.blocks.split(",")):
            for seed in map(int, args.seeds.split(",")):
                for method in METHODS:
                    if (method, blocks, seed) in done:
                        continue
                    row = {"method": method, "blocks": blocks, "seed": seed,
                           **_in_process(blocks, seed, method, rules),
                           "process_s": _whole_process(blocks, seed, method, rules)}
                    rows.append(row)
                    with out.open("a") as f:
                        f.write(json.dumps(row) + "\n")
                    print(f"{method:12s} blocks={blocks} seed={seed} solve "
                          f"{row['solve_s']:.3f} s, process {row['process_s']:.3f} s, "
                          f"{row['refinement_failures']} failure(s)", flush=True)
    ref_solve, ref_process, source = _reference(args.pddlstream_jsonl)
    print()
    print(table(rows, ref_solve, ref_process, source))
    if args.summary:
        sizes = sorted({r["blocks"] for r in rows})
        summary = {"reference": source, "sizes": {}}
        for b in sizes:
            entry = {"pddlstream_solve_s": ref_solve.get(b),
                     "pddlstream_process_s": ref_process.get(b)}
            for method in METHODS:
                mine = [r for r in rows if r["blocks"] == b and r["method"] == method]
                entry[f"{method}_solve_s"] = _median(mine, "solve_s")
                entry[f"{method}_process_s"] = _median(mine, "process_s")
            summary["sizes"][b] = entry
        Path(args.summary).write_text(json.dumps(summary, indent=2) + "\n")
    print(f"\nrows: {out}")


if __name__ == "__main__":
    main()
