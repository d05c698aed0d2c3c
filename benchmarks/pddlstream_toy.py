"""PDDLStream itself on coast-z3's toy line problems: the reference rows for loop_speed.py.

    python benchmarks/pddlstream_toy.py --pddlstream DIR --out FILE.jsonl
           [--blocks 2,4,6,8] [--seeds 0,1,2] [--algorithm adaptive] [--python PYTHON]

PDDLStream (caelan/pddlstream, GPL-3.0) is not a dependency and none of its code is here: DIR
is a checkout of it with its Fast Downward built (``downward/builds/release/bin``). Each
problem runs in a child process that puts DIR on ``sys.path``, builds the toy problem from
``coast_z3.domains.toy.parts`` (the same domain, streams, stream functions, init and goal that
``toy.problem`` gives coast-z3) wrapped with PDDLStream's own ``from_gen_fn`` / ``from_test``,
and calls PDDLStream's ``solve``. A row records ``solve_s`` (the ``solve()`` call) and
``process_s`` (the whole child process, interpreter start and imports included). The child
runs in a temporary folder: PDDLStream writes its ``temp/`` and ``statistics/`` there.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

CHILD = r"""
import json, sys, time
sys.path.insert(0, sys.argv[1])
blocks, seed, algorithm = int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
from pddlstream.algorithms.meta import solve
from pddlstream.language.constants import PDDLProblem
from pddlstream.language.generator import from_gen_fn, from_test
from coast_z3.domains import toy
made = toy.parts(blocks, seed)
stream_map = {"sample-pose": from_gen_fn(made.sample_pose), "test-cfree": from_test(made.cfree)}
# PDDLStream's constant_map may only name the domain's :constants (the toy has none): the
# values stand for themselves, as coast-z3's generated names do
problem = PDDLProblem(toy.DOMAIN, {}, toy.STREAMS, stream_map, list(made.init), made.goal)
start = time.perf_counter()
plan, cost, _ = solve(problem, algorithm=algorithm, max_time=120, verbose=False)
solve_s = time.perf_counter() - start
print("ROW " + json.dumps({"solved": plan is not None, "solve_s": solve_s,
                           "plan_length": None if plan is None else len(plan)}))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pddlstream", required=True, help="a PDDLStream checkout, FD built")
    ap.add_argument("--out", required=True)
    ap.add_argument("--blocks", default="2,4,6,8")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--algorithm", default="adaptive")
    ap.add_argument("--python", default=sys.executable)
    args = ap.parse_args()
    root = os.path.abspath(args.pddlstream)
    for blocks in map(int, args.blocks.split(",")):
        for seed in map(int, args.seeds.split(",")):
            with tempfile.TemporaryDirectory(prefix="pddlstream-toy-") as work:
                began = time.perf_counter()
                done = subprocess.run([args.python, "-c", CHILD, root, str(blocks), str(seed),
                                       args.algorithm], cwd=work, capture_output=True,
                                      text=True, timeout=300)
                process_s = time.perf_counter() - began
            lines = [x for x in done.stdout.splitlines() if x.startswith("ROW ")]
            if done.returncode != 0 or not lines:
                tail = (done.stderr or done.stdout).strip().splitlines()[-3:]
                print(f"blocks={blocks} seed={seed}: failed: {' | '.join(tail)}",
                      file=sys.stderr)
                continue
            row = {"planner": f"pddlstream-{args.algorithm}", "blocks": blocks, "seed": seed,
                   **json.loads(lines[-1][4:]), "process_s": process_s}
            with open(args.out, "a") as out:
                out.write(json.dumps(row) + "\n")
            print(f"blocks={blocks} seed={seed} solved={row['solved']} "
                  f"solve {row['solve_s']:.3f} s, process {process_s:.3f} s", flush=True)


if __name__ == "__main__":
    main()
