"""PDDLStream's own continuous_tamp example, unchanged: on coast-z3 and on PDDLStream itself.

    python benchmarks/continuous_tamp.py --pddlstream DIR [--runs 5] [--python PYTHON]
           [--out FILE.jsonl] [-- EXTRA ARGS for run.py]

DIR is a checkout of PDDLStream (caelan/pddlstream, GPL-3.0; not a dependency, none of its
code is here). Each run is a child process in the example's folder, alternating between the
two: coast-z3 runs it as ``coast-z3 pddlstream`` does (the aliases installed, PDDLStream's
package not importable); PDDLStream runs it with DIR on ``sys.path``, which needs its Fast
Downward built (``DIR/downward/builds/release/bin``; skipped otherwise). The example picks
its own random seed each run, so the table gives medians and ranges over ``--runs`` runs of
the whole process (interpreter start, imports, solving; the example's closing viewer is
started under xvfb-run when it is installed, as tools/pddlstream_examples.py does, and ends
on closed standard input). "solved" is the example's own ``Solved: True``.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ALIAS = ("import coast_z3.compat.pddlstream as c; c.alias()\n"
         "import runpy, sys\n"
         "sys.argv = [sys.argv[1]] + sys.argv[2:]\n"
         "runpy.run_path(sys.argv[0], run_name='__main__')\n")
NATIVE = ("import runpy, sys\n"
          "sys.argv = [sys.argv[1]] + sys.argv[2:]\n"
          "runpy.run_path(sys.argv[0], run_name='__main__')\n")


def _run(python: str, runner: str, folder: Path, path: list[str], extra: list[str]) -> dict:
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=os.pathsep.join(path))
    cmd = [python, "-c", runner, "run.py", *extra]
    if shutil.which("xvfb-run"):
        cmd = ["xvfb-run", "-a", *cmd]
    began = time.perf_counter()
    try:
        done = subprocess.run(cmd, cwd=folder, env=env, capture_output=True, text=True,
                              timeout=300, stdin=subprocess.DEVNULL)
        out = done.stdout + done.stderr
    except subprocess.TimeoutExpired:
        out = ""
    wall = time.perf_counter() - began
    seed = re.search(r"^Random seed: (\d+)", out, re.M)
    length = re.search(r"^Length: (\d+)", out, re.M)
    return {"wall_s": wall, "solved": bool(re.search(r"^Solved: True", out, re.M)),
            "seed": int(seed.group(1)) if seed else None,
            "plan_length": int(length.group(1)) if length else None}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pddlstream", required=True)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--python", default=sys.executable)
    ap.add_argument("--out", default=None)
    ap.add_argument("extra", nargs="*")
    args = ap.parse_args()
    root = Path(args.pddlstream).resolve()
    native_ok = (root / "downward" / "builds" / "release" / "bin").is_dir()
    with tempfile.TemporaryDirectory(prefix="continuous-tamp-") as work:
        # only the examples on sys.path for coast-z3: PDDLStream's package must not import
        shutil.copytree(root / "examples", Path(work) / "examples")
        folder = Path(work) / "examples" / "continuous_tamp"
        rows = []
        for run in range(args.runs):
            planners = [("coast-z3", ALIAS, [work])]
            if native_ok:
                planners.append(("pddlstream", NATIVE, [str(root)]))
            for name, runner, path in planners:
                row = {"planner": name, "run": run, **_run(args.python, runner, folder, path,
                                                           args.extra)}
                rows.append(row)
                print(f"{name:10s} run {run}: solved={row['solved']} {row['wall_s']:.2f} s "
                      f"(seed {row['seed']}, {row['plan_length']} actions)", flush=True)
                if args.out:
                    with open(args.out, "a") as f:
                        f.write(json.dumps(row) + "\n")
    print("\n| planner | solved | median s | min s | max s |\n|---|---:|---:|---:|---:|")
    medians = {}
    for name in ("coast-z3", "pddlstream"):
        mine = [r for r in rows if r["planner"] == name]
        if not mine:
            print(f"| {name} | - | - | - | - |  (Fast Downward not built in DIR)")
            continue
        walls = [r["wall_s"] for r in mine]
        medians[name] = statistics.median(walls)
        print(f"| {name} | {sum(r['solved'] for r in mine)}/{len(mine)} | "
              f"{medians[name]:.2f} | {min(walls):.2f} | {max(walls):.2f} |")
    if len(medians) == 2:
        print(f"\ncoast-z3 / PDDLStream, median whole process: "
              f"{medians['coast-z3'] / medians['pddlstream']:.2f}")


if __name__ == "__main__":
    main()
