"""Task-planner benchmark: time to first plan for every backend, all in one run.

    python benchmarks/planners.py [--quick] [--limit S] [--out FILE.jsonl] [--json]

For blocksworld (8 to 30 blocks), gripper, logistics and the symbolic Shelf (4x3 tiles, 3 to 8
blocks; with and without the corridor constraint) it measures, per backend (z3-seq, z3-exists,
pysat-seq, pysat-exists, fd, fd-lama), the wall time of parse + ground + encode + solve (Fast
Downward: parse + ground + its own process, translator and search), the plan length and
whether the validator accepts the plan (and, with constraints, whether the plan keeps them).

Each measurement runs in a child process with a hard time limit, so a solver that cannot be
interrupted (CaDiCaL inside a horizon) or a stuck planner costs at most the limit. Rows are
appended to a JSONL file as they finish; running again with the same ``--out`` skips what is
already there, so an interrupted benchmark resumes. The summary compares, in this run:
z3 against pysat on the same encoding, z3 against fd on the Shelf tasks, the cost of the
corridor constraint for z3, and replanning after one more state-action block against a cold
plan with the same constraints.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from coast_z3.jsonl import open_for_append

BACKENDS = {
    "z3-seq": ("z3", {"encoding": "seq"}),
    "z3-exists": ("z3", {"encoding": "exists"}),
    "pysat-seq": ("pysat", {"encoding": "seq"}),
    "pysat-exists": ("pysat", {"encoding": "exists"}),
    "fd": ("fd", {}),
    "fd-lama": ("fd-lama", {}),
    # horizon schedules (the default above is "interleaved"), on the classical tasks only
    "z3-exists-linear": ("z3", {"encoding": "exists", "schedule": "linear"}),
    "z3-exists-geometric": ("z3", {"encoding": "exists", "schedule": "geometric"}),
    "pysat-exists-linear": ("pysat", {"encoding": "exists", "schedule": "linear"}),
    "pysat-exists-geometric": ("pysat", {"encoding": "exists", "schedule": "geometric"}),
}
SCHEDULE_BACKENDS = {b for b in BACKENDS if b.endswith(("-linear", "-geometric"))}
MAIN_BACKENDS = [b for b in BACKENDS if b not in SCHEDULE_BACKENDS]


def long_tasks() -> list[dict]:
    """The long-horizon Shelf tasks (issue 17): red at the back, the goal at the back of another
    column, every tile in front of both occupied, the corridor rule on; plans of 14-34 steps.
    Also timed as a whole ``coast-z3 plan`` process (``process_s``)."""
    from coast_z3.domains.classical import SHELF_LONG_TASKS

    return [{"task": f"shelf-long-{blocks}-{seed}", "family": "shelf-long", "domain": "shelf",
             "corridor": True, "process": True, "gen": ["shelf_long", [blocks], {"seed": seed}]}
            for blocks, seed in SHELF_LONG_TASKS]


def tasks(quick: bool, only: str | None = None) -> list[dict]:
    """Each task: name, family, generator call, and whether it carries the corridor rule.
    ``only``: the families to keep (comma-separated), e.g. ``shelf-long``."""
    out = _tasks(quick) + long_tasks()
    if only:
        keep = set(only.split(","))
        out = [t for t in out if t["family"] in keep or t["task"] in keep]
    return out


def _tasks(quick: bool) -> list[dict]:
    out: list[dict] = []
    for n in ((8, 12) if quick else (8, 12, 16, 20, 30)):
        out.append({"task": f"blocksworld-{n}", "family": "blocksworld", "domain": "blocksworld",
                    "gen": ["blocksworld", [n], {"seed": 0}]})
    for balls in ((10,) if quick else (10, 20)):
        out.append({"task": f"gripper-{balls}", "family": "gripper", "domain": "gripper",
                    "gen": ["gripper", [balls], {}]})
    for cities, packages in (((3, 6),) if quick else ((3, 6), (4, 10))):
        out.append({"task": f"logistics-{cities}-{packages}", "family": "logistics",
                    "domain": "logistics",
                    "gen": ["logistics", [cities, packages], {"seed": 0}]})
    for blocks in ((4, 6) if quick else (3, 4, 5, 6, 7, 8)):
        for corridor in (False, True):
            out.append({"task": f"shelf-{blocks}" + ("+corridor" if corridor else ""),
                        "family": "shelf", "domain": "shelf", "corridor": corridor,
                        "gen": ["shelf", [blocks], {"seed": 0}]})
    # the red block reachable: the corridor does not change the plan, only the encoding;
    # "overhead" rows time both in one process
    for blocks in ((6,) if quick else (4, 6, 8)):
        out.append({"task": f"shelf-open-{blocks}-overhead", "family": "overhead",
                    "domain": "shelf", "overhead": True,
                    "gen": ["shelf", [blocks], {"seed": 0, "boxed": False}]})
    for blocks in ((6,) if quick else (4, 6, 8)):
        for corridor in (False, True):
            out.append({"task": f"shelf-open-{blocks}" + ("+corridor" if corridor else ""),
                        "family": "shelf-open", "domain": "shelf", "corridor": corridor,
                        "gen": ["shelf", [blocks], {"seed": 0, "boxed": False}]})
    return out


# ------------------------------------------------------------------ one measurement (child)


def build(domain_text: str, problem_text: str, corridor: bool):
    """Parse, the corridor rule when asked, ground: what every measurement times with the
    planner (the texts are generated before the clock starts). (domain, problem, rules or
    None, task)."""
    from coast_z3.constraints import constraints_from_source
    from coast_z3.domains import classical
    from coast_z3.pddl import ground, parse_domain, parse_problem

    domain = parse_domain(domain_text)
    problem = parse_problem(problem_text, domain)
    rules = (constraints_from_source(classical.SHELF_CORRIDOR, domain, problem)
             if corridor else None)
    return domain, problem, rules, ground(domain, problem)


def learned_block(domain, problem, task, plan, constraints):
    """``constraints`` and one more state-action block, as COAST learns after a refinement
    failure: the plan's first pick, forbidden in the state it was taken in (every ``on``
    fact of that state)."""
    from coast_z3.constraints import ConstraintBuilder

    first = next(a for a in plan if a.name == "pick")
    state = task.initial_state()
    for action in plan:
        if action is first:
            break
        state = task.apply(action, state)
    c = ConstraintBuilder(domain, problem)
    on = [task.facts[f] for f in sorted(state) if task.facts[f].predicate == "on"]
    when = c.all_of(*(c.fact(a.predicate, *a.args) for a in on))
    c.forbid(c.action(first.name, *first.args), when=when, id="learned-block")
    return constraints.with_constraints(*c.build().constraints)


def measure(spec: dict, backend: str, limit: float) -> dict:
    from coast_z3.constraints import violations
    from coast_z3.domains import classical
    from coast_z3.pddl import validate_plan
    from coast_z3.planners import create_planner

    name, args, kwargs = spec["gen"]
    problem_text = getattr(classical, name)(*args, **kwargs)
    domain_text = classical.domain_text(spec["domain"])
    planner_name, options = BACKENDS[backend]
    best = None
    for _ in range(5):  # best of 5 when a run is short; one run otherwise
        planner = create_planner(planner_name, **options)
        start = time.perf_counter()
        domain, problem, constraints, task = build(domain_text, problem_text,
                                                   bool(spec.get("corridor")))
        front = time.perf_counter() - start
        result = planner.solve(task, constraints, deadline=time.monotonic() + limit)
        total = time.perf_counter() - start
        if best is None or total < best[0]:
            best = (total, front, result, planner, task, domain, problem, constraints)
        if total > 0.5:
            break
    # the planner's live session belongs to the task object it planned for
    total, front, result, planner, task, domain, problem, constraints = best
    row = {"task": spec["task"], "family": spec["family"], "backend": backend,
           "status": result.status.json_status, "time_s": total, "parse_ground_s": front,
           "plan_length": len(result.plan) if result.plan is not None else None,
           "horizon": result.stats.get("horizon"), "valid": None}
    if result.plan is not None:
        ok = validate_plan(domain, problem, result.plan).valid
        if ok and constraints is not None:
            ok = not violations(constraints, task, result.plan)
        row["valid"] = ok
    if spec.get("process"):
        row["process_s"], row["process_status"] = measure_process(spec, backend, limit)
    if (result.plan and constraints is not None and planner_name in ("z3", "pysat")
            and not spec.get("process")):  # long tasks: a cold replan would double the run
        # replanning: one more state-action block, warm on the live planner vs cold on a
        # fresh one
        more = learned_block(domain, problem, task, result.plan, constraints)
        t0 = time.perf_counter()
        warm = planner.solve(task, more, deadline=time.monotonic() + limit)
        row["replan_warm_s"] = time.perf_counter() - t0
        cold_planner = create_planner(planner_name, **options)
        t0 = time.perf_counter()
        cold = cold_planner.solve(task, more, deadline=time.monotonic() + limit)
        row["replan_cold_s"] = time.perf_counter() - t0
        row["replan_status"] = [warm.status.json_status, cold.status.json_status]
    return row


def measure_process(spec: dict, backend: str, limit: float) -> tuple[float, str]:
    """Wall time of a whole ``coast-z3 plan --constraints FILE`` process, as a new user runs
    it: interpreter start, imports, parse, ground, plan, validate and print."""
    from coast_z3.domains import classical

    name, args, kwargs = spec["gen"]
    planner_name, options = BACKENDS[backend]
    with tempfile.TemporaryDirectory() as tmp:
        problem = Path(tmp) / "problem.pddl"
        problem.write_text(getattr(classical, name)(*args, **kwargs), encoding="utf-8")
        command = [sys.executable, "-m", "coast_z3", "plan", classical.domain_path(spec["domain"]),
                   str(problem), "--planner", planner_name, "--time-limit", str(limit), "--json"]
        if "encoding" in options:
            command += ["--encoding", options["encoding"]]
        if spec.get("corridor"):
            rules = Path(tmp) / "corridor.py"
            rules.write_text(classical.SHELF_CORRIDOR, encoding="utf-8")
            command += ["--constraints", str(rules)]
        start = time.perf_counter()
        proc = subprocess.run(command, capture_output=True, text=True, timeout=limit * 2 + 30,
                              cwd=tmp)
        elapsed = time.perf_counter() - start
    try:
        status = json.loads(proc.stdout)["status"]
    except (ValueError, KeyError):
        status = f"error (exit {proc.returncode})"
    return elapsed, status


def measure_overhead(spec: dict, backend: str, limit: float, repeats: int = 9) -> dict:
    """The corridor constraint's cost when it does not change the plan, measured in one
    process (alternating with and without, best of ``repeats`` each): across processes the
    same run varies by 30 % here, more than the effect being measured."""
    from coast_z3.domains import classical
    from coast_z3.planners import create_planner

    name, args, kwargs = spec["gen"]
    problem_text = getattr(classical, name)(*args, **kwargs)
    domain_text = classical.domain_text(spec["domain"])
    planner_name, options = BACKENDS[backend]
    best = {False: float("inf"), True: float("inf")}
    lengths = {}
    for _ in range(repeats):
        for corridor in (False, True):
            planner = create_planner(planner_name, **options)
            start = time.perf_counter()
            _, _, rules, task = build(domain_text, problem_text, corridor)
            result = planner.solve(task, rules, deadline=time.monotonic() + limit)
            best[corridor] = min(best[corridor], time.perf_counter() - start)
            lengths[corridor] = len(result.plan or ())
    return {"task": spec["task"], "family": "overhead", "backend": backend,
            "status": "solved", "time_s": best[True], "without_s": best[False],
            "plan_length": lengths[True], "plan_length_without": lengths[False],
            "valid": None}


# ------------------------------------------------------------------ driver (parent)


def _run_child(spec: dict, backend: str, limit: float) -> dict:
    mode = "--child-overhead" if spec.get("overhead") else "--child"
    command = [sys.executable, __file__, mode, json.dumps(spec), backend, str(limit)]
    try:
        proc = subprocess.run(command, capture_output=True, text=True, timeout=limit * 3 + 30)
    except subprocess.TimeoutExpired:
        return {"task": spec["task"], "family": spec["family"], "backend": backend,
                "status": "timeout", "time_s": None, "note": "killed at the hard limit"}
    lines = [x for x in proc.stdout.splitlines() if x.startswith("{")]
    if proc.returncode != 0 or not lines:
        tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        return {"task": spec["task"], "family": spec["family"], "backend": backend,
                "status": "error", "time_s": None, "note": tail}
    return json.loads(lines[-1])


def _load(path: Path) -> list[dict]:
    """The rows already written (a line cut by an interruption is measured again)."""
    from coast_z3.jsonl import read_jsonl

    return read_jsonl(path, missing_ok=True)


def _ratio(a: float | None, b: float | None) -> float | None:
    return None if not a or not b else a / b


def summarise(rows: list[dict]) -> dict:
    by = {(r["task"], r["backend"]): r for r in rows}

    def t(task: str, backend: str) -> float | None:
        r = by.get((task, backend))
        return r["time_s"] if r and r.get("status") == "solved" else None

    names = sorted({r["task"] for r in rows}, key=lambda n: [r["task"] for r in rows].index(n))
    z3_vs_pysat = {}
    for enc in ("seq", "exists"):
        ratios = [_ratio(t(n, f"z3-{enc}"), t(n, f"pysat-{enc}")) for n in names]
        z3_vs_pysat[enc] = [x for x in ratios if x is not None]
    shelf = [n for n in names if n.startswith("shelf") and not n.endswith("-overhead")
             and not n.startswith("shelf-long")]
    z3_vs_fd = {n: _ratio(t(n, "z3-exists"), t(n, "fd")) for n in shelf}
    front = [r["parse_ground_s"] for r in rows
             if r["task"].startswith("shelf") and r.get("parse_ground_s") is not None]
    corridor_cost = {}
    for n in shelf:
        if n.endswith("+corridor") and not n.startswith("shelf-open"):
            base = n.split("+")[0]
            for b in ("z3-seq", "z3-exists"):
                corridor_cost[f"{base} {b}"] = _ratio(t(n, b), t(base, b))
    corridor_overhead = {f"{r['task']} {r['backend']}": _ratio(r["time_s"], r["without_s"])
                         for r in rows if r.get("family") == "overhead"
                         and r.get("without_s") and r["backend"].startswith("z3")}
    # only replans that found a plan both ways: when the new block leaves no plan, warm and
    # cold both prove every horizon unsatisfiable and the ratio says nothing about reuse
    replan = {f"{r['task']} {r['backend']}": _ratio(r.get("replan_warm_s"),
                                                     r.get("replan_cold_s"))
              for r in rows if r.get("replan_status") == ["solved", "solved"]}
    replan_unsolvable = sorted(f"{r['task']} {r['backend']}" for r in rows
                               if "replan_status" in r
                               and r["replan_status"] != ["solved", "solved"])

    def median(xs):
        xs = [x for x in xs if x is not None]
        return statistics.median(xs) if xs else None

    def process(task: str, backend: str) -> float | None:
        r = by.get((task, backend))
        return (r.get("process_s") if r and r.get("process_status") == "solved" else None)

    long_names = [n for n in names if by.get((n, "fd-lama"), {}).get("family") == "shelf-long"
                  or n.startswith("shelf-long")]
    long_vs_lama: dict[str, dict] = {}
    for b in ("z3-exists", "pysat-exists", "z3-seq", "pysat-seq", "fd"):
        for kind, get in (("process", process), ("in_process", t)):
            ratios = [_ratio(get(n, b), get(n, "fd-lama")) for n in long_names]
            if any(x is not None for x in ratios):
                unsolved = sum(x is None for x in ratios)
                long_vs_lama[f"{b} {kind}"] = {
                    "median": median(ratios),
                    "max": None if unsolved else max(ratios),
                    "unsolved_or_missing": unsolved}

    return {
        "z3_over_pysat_median": {k: median(v) for k, v in z3_vs_pysat.items()},
        "long_over_fd_lama": long_vs_lama,
        "z3_over_pysat_max": {k: (max(v) if v else None) for k, v in z3_vs_pysat.items()},
        "shelf_z3_exists_over_fd": z3_vs_fd,
        "shelf_z3_exists_over_fd_median": median(z3_vs_fd.values()),
        "corridor_cost_ratio": corridor_cost,
        "corridor_cost_median": median(corridor_cost.values()),
        "corridor_overhead_ratio": corridor_overhead,
        "corridor_overhead_median": median(corridor_overhead.values()),
        "replan_warm_over_cold": replan,
        "replan_warm_over_cold_median": median(replan.values()),
        "replan_without_plan": replan_unsolvable,
        "shelf_parse_ground_ms_max": max(front) * 1e3 if front else None,
        "invalid_plans": [f"{r['task']} {r['backend']}" for r in rows if r.get("valid") is False],
    }


def _fmt(x, spec="{:.3f}") -> str:
    return "-" if x is None else spec.format(x)


def table(rows: list[dict], backends: list[str] | None = None) -> str:
    backends = backends or MAIN_BACKENDS
    names = []
    for r in rows:
        if r["task"] not in names and r.get("family") != "overhead":
            names.append(r["task"])
    by = {(r["task"], r["backend"]): r for r in rows}
    lines = ["| task | " + " | ".join(backends) + " |",
             "|---|" + "---:|" * len(backends)]
    for n in names:
        cells = []
        for b in backends:
            r = by.get((n, b))
            if r is None:
                cells.append("")
            elif r.get("status") == "solved":
                mark = "" if r.get("valid") else " INVALID"
                cell = f"{r['time_s']:.3f} ({r['plan_length']}){mark}"
                if r.get("process_s") is not None:
                    cell += (f" / {r['process_s']:.2f}" if r.get("process_status") == "solved"
                             else f" / {r.get('process_status')}")
                cells.append(cell)
            else:
                cells.append(r.get("status", "?"))
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in ("--child", "--child-overhead"):
        spec, backend, limit = json.loads(argv[1]), argv[2], float(argv[3])
        run = measure_overhead if argv[0] == "--child-overhead" else measure
        print(json.dumps(run(spec, backend, limit)))
        return 0
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a subset that runs in ~1 minute")
    parser.add_argument("--limit", type=float, default=None,
                        help="seconds per (task, backend); default 60, 10 with --quick")
    parser.add_argument("--out", default=None, help="JSONL results file (resumed if present)")
    parser.add_argument("--backends", default=None,
                        help="comma-separated (default: all; --quick: without the schedule "
                             "comparison)")
    parser.add_argument("--tasks", default=None,
                        help="comma-separated families or task names to run (e.g. shelf-long)")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    args = parser.parse_args(argv)
    limit = args.limit or (10.0 if args.quick else 60.0)
    chosen = ([b for b in args.backends.split(",") if b] if args.backends
              else MAIN_BACKENDS if args.quick else list(BACKENDS))
    unknown = set(chosen) - set(BACKENDS)
    if unknown:
        parser.error(f"unknown backend(s) {', '.join(sorted(unknown))}")
    out = Path(args.out) if args.out else Path(tempfile.gettempdir()) / (
        f"coast-z3-planners-{'quick' if args.quick else 'full'}-{os.getpid()}.jsonl")
    rows = _load(out)
    done = {(r["task"], r["backend"]) for r in rows}
    with open_for_append(out) as sink:  # a torn last row (kill -9) is cut first
        for spec in tasks(args.quick, args.tasks):
            for backend in chosen:
                if (spec["task"], backend) in done:
                    continue
                if backend in SCHEDULE_BACKENDS and spec["family"].startswith("shelf"):
                    continue
                if spec.get("overhead") and not backend.startswith(("z3", "pysat")):
                    continue
                if spec.get("overhead") and backend in SCHEDULE_BACKENDS:
                    continue
                row = _run_child(spec, backend, limit)
                rows.append(row)
                sink.write(json.dumps(row) + "\n")
                sink.flush()
                print(f"{row['task']:>22} {backend:>13} {row['status']:>10} "
                      f"{_fmt(row.get('time_s'))} s", file=sys.stderr)
    summary = summarise(rows)
    print(table(rows))
    print()
    if any(r["backend"] in SCHEDULE_BACKENDS for r in rows):
        print(table([r for r in rows if not r["family"].startswith("shelf")],
                    ["z3-exists-linear", "z3-exists-geometric", "z3-exists",
                     "pysat-exists-linear", "pysat-exists-geometric", "pysat-exists"]))
        print()
    print(json.dumps(summary, indent=2) if args.json else _summary_text(summary))
    print(f"\nrows: {out}", file=sys.stderr)
    return 0


def _summary_text(s: dict) -> str:
    long_lines = [f"long shelf, {k} / fd-lama: median {_fmt(v['median'], '{:.2f}')}x, "
                  f"max {_fmt(v['max'], '{:.2f}')}x"
                  + (f" ({v['unsolved_or_missing']} unsolved or missing)"
                     if v["unsolved_or_missing"] else "")
                  for k, v in s.get("long_over_fd_lama", {}).items()]
    return "\n".join(long_lines + [
        f"z3 / pysat, median (max): seq {_fmt(s['z3_over_pysat_median']['seq'], '{:.2f}')}x "
        f"({_fmt(s['z3_over_pysat_max']['seq'], '{:.2f}')}x), exists "
        f"{_fmt(s['z3_over_pysat_median']['exists'], '{:.2f}')}x "
        f"({_fmt(s['z3_over_pysat_max']['exists'], '{:.2f}')}x)",
        f"shelf z3-exists / fd, median: {_fmt(s['shelf_z3_exists_over_fd_median'], '{:.2f}')}x",
        f"corridor constraint, same plan (shelf-open, z3 with / without), median: "
        f"{_fmt(s['corridor_overhead_median'], '{:.2f}')}x",
        f"corridor constraint, longer plan (boxed shelf, z3 with / without), median: "
        f"{_fmt(s['corridor_cost_median'], '{:.2f}')}x",
        f"shelf parse + ground (+ constraints), max: "
        f"{_fmt(s['shelf_parse_ground_ms_max'], '{:.1f}')} ms",
        f"replan after one more block, warm / cold, median: "
        f"{_fmt(s['replan_warm_over_cold_median'], '{:.2f}')}x",
        f"invalid plans: {', '.join(s['invalid_plans']) or 'none'}",
    ])


if __name__ == "__main__":
    sys.exit(main())
