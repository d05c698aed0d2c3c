"""PDDLStream's own example scripts, unchanged, on coast-z3 and on PDDLStream itself.

    python benchmarks/pddlstream_examples.py --pddlstream DIR [--examples EXAMPLES]
           [--only NAME ...] [--runs 3] [--python PYTHON] [--reference-python PYTHON]
           [--timeout 120] [--out FILE.jsonl] [-- EXTRA ARGS for every script]

DIR is a checkout of PDDLStream (caelan/pddlstream, GPL-3.0; not a dependency, none of its
code is here) with its Fast Downward built (``DIR/downward/builds/release/bin``). EXAMPLES is
its examples tree (default ``DIR/examples``); the ``pybullet/*`` ones need
``EXAMPLES/pybullet/utils`` filled with caelan/pybullet-planning and its ``motion`` with
caelan/motion-planners, as ``../shared/tools/pddlstream_examples.py --keep`` leaves it.

The tree is copied once into a temporary folder. Each run is a child process in the
example's folder, alternating between the two planners run by run, so that a change of load
falls on both: coast-z3 runs the script as ``coast-z3 pddlstream`` does (the aliases
installed, PDDLStream's package not importable), PDDLStream with DIR on ``sys.path`` after
the copy. Both run headless (no ``DISPLAY``; not under xvfb-run, where PyBullet renders in
software and one inverse kinematics call takes seconds), with standard input closed. The
scripts draw their own random seeds, so the table gives medians over ``--runs`` runs of the
whole process (interpreter start, imports, solving, the script's own replay). "solved" is the
script's own ``Solved: True``; a script killed at ``--timeout`` counts as unsolved at that
time. With ``--out``, rows are appended as they come and an interrupted run resumes: runs
already in the file are not repeated.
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

from coast_z3.jsonl import open_for_append, read_jsonl

#: the examples issue 12 asks to run (script, arguments)
TARGETS = ("advanced/adl/run.py", "advanced/counting/run.py", "advanced/defer/run.py",
           "advanced/exogenous/run.py", "advanced/fluent/run.py", "advanced/wild/run.py",
           "blocksworld/run.py", "continuous_tamp/run.py", "continuous_tamp/idtmp/run.py",
           "continuous_tamp/rmmp/run.py", "discrete_tamp/run.py", "discrete_tamp/push/run.py",
           "kitchen/run.py", "motion/run.py", "table_belief/run.py", "pybullet/kuka/run.py",
           "pybullet/tamp/run.py", "pybullet/pr2/run.py -u")
RUNNER = ("import runpy, sys\n"
          "sys.argv = [sys.argv[1]] + sys.argv[2:]\n"
          "runpy.run_path(sys.argv[0], run_name='__main__')\n")
ALIAS = "import coast_z3.compat.pddlstream as c; c.alias()\n" + RUNNER
PLANNERS = ("coast-z3", "pddlstream")


def _run(python: str, runner: str, folder: Path, path: list[str], script: str,
         args: list[str], timeout: float) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    env.update(MPLBACKEND="Agg", PYTHONPATH=os.pathsep.join(path))
    began = time.perf_counter()
    try:
        done = subprocess.run([python, "-c", runner, script, *args], cwd=folder, env=env,
                              capture_output=True, text=True, timeout=timeout,
                              stdin=subprocess.DEVNULL)
        out, rc = done.stdout + done.stderr, done.returncode
    except subprocess.TimeoutExpired as expired:
        out = (expired.stdout or b"").decode(errors="replace") if isinstance(
            expired.stdout, bytes) else (expired.stdout or "")
        rc = None
    wall = time.perf_counter() - began
    length = re.search(r"^Length: (\d+)", out, re.M)
    return {"wall_s": round(wall, 3), "rc": rc,
            "solved": bool(re.search(r"^Solved: True", out, re.M)),
            "plan_length": int(length.group(1)) if length else None}


def _commit() -> str | None:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True,
                              cwd=Path(__file__).resolve().parent).stdout.strip() or None
    except (OSError, subprocess.CalledProcessError):
        return None


def _table(rows: list[dict], targets: list[str]) -> None:
    print("\n| example | coast-z3 solved | median s | PDDLStream solved | median s | "
          "coast-z3 / PDDLStream |\n|---|---:|---:|---:|---:|---:|")
    for target in targets:
        cells, medians = [], {}
        for planner in PLANNERS:
            mine = [r for r in rows if r["example"] == target and r["planner"] == planner]
            if not mine:
                cells += ["-", "-"]
                continue
            medians[planner] = statistics.median(r["wall_s"] for r in mine)
            cells += [f"{sum(r['solved'] for r in mine)}/{len(mine)}",
                      f"{medians[planner]:.2f}"]
        ratio = (f"{medians['coast-z3'] / medians['pddlstream']:.2f}"
                 if len(medians) == 2 else "-")
        print(f"| {target} | {' | '.join(cells)} | {ratio} |")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pddlstream", required=True, help="a PDDLStream checkout, FD built")
    ap.add_argument("--examples", help="its examples tree (default DIR/examples)")
    ap.add_argument("--only", nargs="*", default=[],
                    help="run the targets containing one of these strings")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--python", default=sys.executable, help="runs coast-z3")
    ap.add_argument("--reference-python", help="runs PDDLStream (default --python)")
    ap.add_argument("--timeout", type=float, default=120.0)
    ap.add_argument("--out", help="JSONL rows, appended; a rerun resumes")
    ap.add_argument("extra", nargs="*", help="arguments passed to every script")
    args = ap.parse_args()
    root = Path(args.pddlstream).resolve()
    examples = Path(args.examples).resolve() if args.examples else root / "examples"
    if not (root / "pddlstream").is_dir() or not (
            root / "downward" / "builds" / "release" / "bin").is_dir():
        print(f"error: {root} is not a PDDLStream checkout with its Fast Downward built "
              "(pddlstream/ and downward/builds/release/bin/)", file=sys.stderr)
        return 2
    if not examples.is_dir():
        print(f"error: no examples tree at {examples}", file=sys.stderr)
        return 2
    targets = [t for t in TARGETS if not args.only or any(s in t for s in args.only)]
    done: list[dict] = []
    if args.out:
        done = read_jsonl(args.out, missing_ok=True)
    have = {(r["example"], r["planner"], r["run"]) for r in done}
    commit = _commit()
    reference = args.reference_python or args.python
    with tempfile.TemporaryDirectory(prefix="pddlstream-examples-") as work:
        shutil.copytree(examples, Path(work) / "examples", symlinks=True)
        utils = str(Path(work) / "examples" / "pybullet" / "utils")
        path = {"coast-z3": [work, utils], "pddlstream": [work, str(root), utils]}
        runner = {"coast-z3": (args.python, ALIAS), "pddlstream": (reference, RUNNER)}
        for target in targets:
            script_path, *script_args = target.split()
            folder = Path(work) / "examples" / Path(script_path).parent
            for run in range(args.runs):
                for planner in PLANNERS:
                    if (target, planner, run) in have:
                        continue
                    python, code = runner[planner]
                    row = {"example": target, "planner": planner, "run": run,
                           "commit": commit if planner == "coast-z3" else None,
                           **_run(python, code, folder, path[planner],
                                  Path(script_path).name, script_args + args.extra,
                                  args.timeout)}
                    done.append(row)
                    print(f"{target:34s} {planner:10s} run {run}: solved={row['solved']} "
                          f"{row['wall_s']:.2f} s", flush=True)
                    if args.out:
                        with open_for_append(args.out) as f:  # a torn last row cut first
                            f.write(json.dumps(row) + "\n")
    _table(done, targets)
    return 0


if __name__ == "__main__":
    sys.exit(main())
