"""Refinement benchmark: the toy line world, every method, through ``coast-z3 bench``.

    python benchmarks/refinement.py [--quick] [--planner z3|pysat] [--seeds N] [--max-time S]
                                    [--workers N] [--out RUN]

A thin caller of the harness (``coast_z3.bench``): ``incremental``; ``viz-coast`` with the
toy's reference constraints file (``viz-coast[reference]``, standing in for a VLM-written
one); COAST with the Z3 planner and with Fast Downward (``coast+z3``, ``coast+fd``) in COAST's
own timestep encoding and, as ``.../flags``, in our prefix-flag encoding. The two ``/flags``
methods are registered by this file (``--plugin`` loads it in every worker too): the way a
user adds a method. Rows go to ``RUN/results.jsonl`` (resumable: run the same command again);
the summary table prints at the end and ``coast-z3 report RUN`` draws the figures.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from coast_z3.bench.methods import MethodSpec, RunRequest, register_method

FLAG_METHODS = {"coast+z3/flags": "z3", "coast+fd/flags": "fd"}
METHODS = ("incremental", "viz-coast", "coast+z3", "coast+fd", *FLAG_METHODS)


def _flags(planner: str):
    def run(request: RunRequest):
        import coast_z3

        return coast_z3.solve(request.problem(), method="coast", planner=planner,
                              max_time=request.max_time, seed=request.seed,
                              max_refinement_failures=request.max_failures,
                              coast_encoding="flags")

    return run


for _name, _planner in FLAG_METHODS.items():
    # replace: the file is loaded twice in the parent (as the script and as the plugin)
    register_method(MethodSpec(_name, f"COAST with {_planner}, our prefix-flag encoding",
                               _flags(_planner), planner=_planner), replace=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="2-4 blocks, one seed")
    parser.add_argument("--planner", default="z3",
                        help="the planner of incremental and viz-coast (default z3)")
    parser.add_argument("--seeds", type=int, default=1, help="solver seeds (default 1)")
    parser.add_argument("--max-time", type=float, default=120.0)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", default=None, metavar="RUN",
                        help="the run folder (default a new temporary one)")
    args = parser.parse_args(argv)
    from coast_z3.cli import main as cli

    out = args.out or tempfile.mkdtemp(prefix="coast-z3-refinement-")
    code = cli(["--plugin", str(Path(__file__).resolve()), "bench", "--domains", "toy",
                "--methods", ",".join(METHODS), "--constraints-from", "reference",
                "--problems", "0:15" if args.quick else "0:30",
                "--seeds", ",".join(str(s) for s in range(1 if args.quick else args.seeds)),
                "--planner", args.planner, "--time-limit", str(args.max_time),
                "--workers", str(args.workers), "--out", out])
    print(f"\nrun: {out} (coast-z3 report {out})", file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
