"""COAST's loop on the kinematic toy (move actions between pick and place; issue #19).

    python benchmarks/coast_kinematic.py [--blocks 2,3,4,5] [--seeds 0,1,2]
           [--variants coast/relevant/pysat,...] [--max-time 60] [--out FILE.jsonl]

Each variant is ``method/encoding/planner``. The default set puts ``coast`` with its default
``relevant`` blocks next to COAST's exact prefixes (``timesteps``, ``flags``) and
``incremental`` (the state-action blocks), all in the same run on the same problems, so the
table's ratios hold on a noisy machine. Rows are appended to ``--out`` as they finish; a rerun
with the same file skips them (resume).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

DEFAULT_VARIANTS = ("coast/relevant/pysat", "coast/relevant/z3", "coast/timesteps/pysat",
                    "coast/flags/pysat", "coast/relevant/fd", "coast/timesteps/fd",
                    "incremental/-/pysat")


def run_one(variant: str, blocks: int, seed: int, max_time: float) -> dict:
    import coast_z3
    from coast_z3.domains import toy

    method, encoding, planner = variant.split("/")
    options = {} if encoding == "-" else {"coast_encoding": encoding}
    began = time.perf_counter()
    solution = coast_z3.solve(toy.kinematic_problem(blocks, seed), method=method,
                              planner=planner, seed=seed, max_time=max_time, **options)
    s = solution.stats
    return {"variant": variant, "blocks": blocks, "seed": seed,
            "solved": solution.plan is not None, "status": s.get("status"),
            "time_s": time.perf_counter() - began,
            "refinement_failures": s.get("refinement_failures"),
            "planner_calls": s.get("planner_calls"), "stream_calls": s.get("stream_calls"),
            "plan_length": None if solution.plan is None else len(solution.plan)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--blocks", default="2,3,4,5")
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--variants", default=",".join(DEFAULT_VARIANTS))
    parser.add_argument("--max-time", type=float, default=60.0)
    parser.add_argument("--out", default=None, help="JSONL rows (appended; resumes)")
    args = parser.parse_args(argv)
    blocks = [int(b) for b in args.blocks.split(",")]
    seeds = [int(s) for s in args.seeds.split(",")]
    variants = args.variants.split(",")
    rows: list[dict] = []
    if args.out and Path(args.out).exists():
        rows = [json.loads(line) for line in Path(args.out).read_text().splitlines() if line]
    done = {(r["variant"], r["blocks"], r["seed"]) for r in rows}
    for n in blocks:
        for seed in seeds:
            for variant in variants:
                if (variant, n, seed) in done:
                    continue
                row = run_one(variant, n, seed, args.max_time)
                rows.append(row)
                if args.out:
                    with open(args.out, "a", encoding="utf-8") as out:
                        out.write(json.dumps(row) + "\n")
                print(f"{variant:24s} n={n} seed={seed} {row['status']:13s} "
                      f"{row['time_s']:6.2f} s failures={row['refinement_failures']}",
                      flush=True)
    print(f"\n{'variant':24s} {'blocks':>6s} {'solved':>7s} {'median s':>9s} "
          f"{'failures':>9s} {'stream calls':>13s}")
    for variant in variants:
        for n in blocks:
            mine = [r for r in rows if r["variant"] == variant and r["blocks"] == n
                    and r["seed"] in seeds]
            if not mine:
                continue
            solved = sum(r["solved"] for r in mine)
            print(f"{variant:24s} {n:6d} {solved:3d}/{len(mine):<3d} "
                  f"{statistics.median(r['time_s'] for r in mine):9.2f} "
                  f"{statistics.median(r['refinement_failures'] or 0 for r in mine):9.0f} "
                  f"{statistics.median(r['stream_calls'] or 0 for r in mine):13.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
