"""The ``coast-z3`` command line.

Contract (see docs/cli.md): exit code 0 solved / ok, 1 not solved, 2 bad input or rejected,
3 internal error. ``--json`` prints exactly one JSON object on stdout; logs go to stderr. Bad
input never prints a traceback: our typed errors already say file, line, column and what to do.

Only what a command needs is imported inside it, so ``coast-z3 plan`` costs little more than
Python's start-up.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import logging
import signal
import sys
import time
import traceback
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from . import __version__
from .errors import CoastZ3Error

EXIT_OK, EXIT_NOT_SOLVED, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3
DEFAULT_PLANNER = "auto"  # pysat, or z3 for raw Z3 callbacks: measured (docs/benchmarks.md)
log = logging.getLogger("coast_z3")


def _emit(args: argparse.Namespace, payload: dict[str, Any], text: str) -> None:
    if getattr(args, "json", False):
        sys.stdout.write(json.dumps(payload, sort_keys=False) + "\n")
    else:
        sys.stdout.write(text + ("\n" if text and not text.endswith("\n") else ""))


def _result_payload(status: str, reason: str, plan: list[list[str]] | None = None,
                    cost: float | None = None, time_s: float = 0.0,
                    stats: dict[str, Any] | None = None) -> dict[str, Any]:
    return {"status": status, "reason": reason, "plan": plan or [], "cost": cost,
            "time_s": round(time_s, 6), "stats": stats or {}}


# --------------------------------------------------------------------------- plan


def _load(domain_path: str, problem_path: str):
    from .pddl import load_domain, load_problem

    domain = load_domain(domain_path)
    problem = load_problem(problem_path, domain)
    return domain, problem


def _run_plan(args: argparse.Namespace, domain_path: str, problem_path: str) -> int:
    from .pddl import ground, validate_plan
    from .planners import solve_task

    start = time.perf_counter()
    domain, problem = _load(domain_path, problem_path)
    parsed = time.perf_counter()
    task = ground(domain, problem)
    grounded = time.perf_counter()
    constraints = None
    if getattr(args, "constraints", None):
        from .constraints import load_constraints

        constraints = load_constraints(args.constraints, domain, problem)
    options = {"encoding": args.encoding} if args.encoding else {}
    result = solve_task(args.planner, task, constraints, time_limit=args.time_limit,
                        seed=args.seed, **options)
    total = time.perf_counter() - start
    stats: dict[str, Any] = {
        "planner": args.planner,
        **options,
        "parse_time_s": round(parsed - start, 6),
        "ground_time_s": round(grounded - parsed, 6),
        "facts": task.num_facts,
        "actions": len(task.actions),
        "axioms": len(task.axioms),
        "constraints": 0 if constraints is None else len(constraints),
    }
    stats.update({k: (round(v, 6) if isinstance(v, float) else v)
                  for k, v in result.stats.items()})
    if "backend" in stats:  # auto: say which backend planned, and what was asked for
        stats["planner_requested"] = args.planner
        stats["planner"] = stats.pop("backend")
    if result.diagnostics:
        stats["diagnostics"] = dict(result.diagnostics)
    if not result.status.solved:
        payload = _result_payload(result.status.json_status, result.reason, time_s=total,
                                  stats=stats)
        _emit(args, payload, f"no plan ({result.status.json_status}): {result.reason}")
        return EXIT_INTERNAL if result.status.json_status == "error" else EXIT_NOT_SOLVED
    plan = list(result.plan or ())
    check = validate_plan(domain, problem, plan)
    if check.valid and constraints is not None:
        from .constraints import violations

        broken = violations(constraints, task, plan)
        if broken:
            check = type(check)(False, f"it breaks constraint {broken[0]}")
    stats["validated"] = check.valid
    if not check.valid:  # a backend bug: never hand out a wrong plan as a solution
        payload = _result_payload("error", f"the planner returned an invalid plan: "
                                  f"{check.message}", time_s=total, stats=stats)
        _emit(args, payload, f"error: the planner returned an invalid plan: {check.message}")
        return EXIT_INTERNAL
    steps = [[a.name, *a.args] for a in plan]
    lines = [f"({' '.join(step)})" for step in steps]
    lines.append(f"; {len(plan)} step(s), cost {result.cost:g}, {total:.3f} s "
                 f"({stats['planner']}); validated")
    _emit(args, _result_payload("solved", result.reason, steps, result.cost, total, stats),
          "\n".join(lines))
    return EXIT_OK


def cmd_plan(args: argparse.Namespace) -> int:
    return _run_plan(args, args.domain, args.problem)


#: Shelf problem 18, 6 blocks: the red block at the back behind the goal tile, which another
#: block holds, with a third in front of it; coast+fd meets refinement failures there
DEMO_DOMAIN, DEMO_PROBLEM = "shelf", 18
DEMO_METHODS = ("viz-coast", "coast+fd")


def cmd_demo(args: argparse.Namespace) -> int:
    """The main job on Shelf: viz-coast with the hand-written reference constraints next to
    the coast+fd baseline on one 6-block problem; the scene picture and the executed plan's
    GIF go into a folder, named on stderr and in the JSON."""
    import tempfile
    from pathlib import Path

    from .domains.registry import get_domain
    from .refine.solve import solve

    bundled = get_domain(DEMO_DOMAIN)
    index = bundled.check_index(DEMO_PROBLEM if args.problem is None else _index(args))
    if args.out:
        out = Path(args.out)
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise CoastZ3Error(f"cannot make {out}: {error.strerror}") from None
    else:
        out = Path(tempfile.mkdtemp(prefix="coast-z3-demo-"))
    began = time.perf_counter()

    def progress(step: int, text: str) -> None:
        sys.stderr.write(f"coast-z3 demo [{step}/4 {time.perf_counter() - began:5.1f} s] "
                         f"{text}\n")
        sys.stderr.flush()

    sys.stderr.write(f"coast-z3 demo: {bundled.name} problem {index} "
                     f"({bundled.problem_sizes(index) if bundled.problem_sizes else '?'} "
                     f"blocks), writing to {out}\n")
    progress(1, "rendering the scene the VLM would see")
    scene = out / "scene.png"
    scene.write_bytes(bundled.render_png(index))
    rows: dict[str, dict[str, Any]] = {}
    plans: dict[str, Any] = {}
    limit = args.time_limit or 60.0  # per method: the demo stays under two minutes
    with tempfile.TemporaryDirectory(prefix="coast-z3-demo-") as tmp:
        reference = Path(tmp) / f"{bundled.name}-reference_constraints.py"
        reference.write_text(bundled.reference_constraints, encoding="utf-8")
        for step, method in enumerate(DEMO_METHODS, start=2):
            progress(step, f"{method}" + (" with the hand-written reference constraints"
                                          if method == "viz-coast" else
                                          " (COAST's loop with Fast Downward, no constraints)"))
            with _ticking(f"{method} still working", began):
                solution = solve(bundled.problem(index), method=method,
                                 constraints=str(reference) if method == "viz-coast" else None,
                                 max_time=limit, seed=args.seed)
            s = solution.stats
            rows[method] = {
                "status": s.get("status"), "reason": s.get("reason", ""),
                "refinement_failures": s.get("refinement_failures", 0),
                "planning_time_s": round(s.get("planning_time_s", 0.0), 3),
                "sampling_time_s": round(s.get("sampling_time_s", 0.0), 3),
                "total_time_s": round(s.get("total_time_s", 0.0), 3),
                "plan_length": len(solution.plan) if solution.plan is not None else None,
                "constraints_source": (f"reference (hand-written, {bundled.name})"
                                       if method == "viz-coast" else "none")}
            plans[method] = solution.plan
    progress(4, "executing the viz-coast plan with physics and writing the GIF")
    gif = out / "plan.gif"
    execution = None
    if plans["viz-coast"] is not None and bundled.execute is not None:
        run = bundled.execute(index, plans["viz-coast"], str(gif))
        execution = {"ok": bool(run.ok), "reason": run.reason}
        rows["viz-coast"]["execution"] = execution
    ok = execution is not None and execution["ok"]
    total = time.perf_counter() - began
    files = {"scene": str(scene), "gif": str(gif) if execution is not None else None}
    payload = {"status": "solved" if ok else "unsolvable",
               "reason": "viz-coast solved and its plan executed" if ok else
               (rows["viz-coast"]["reason"] if execution is None else execution["reason"]),
               "domain": bundled.name, "problem": index, "out": str(out), "files": files,
               "methods": rows, "time_s": round(total, 3)}
    _emit(args, payload, _demo_table(rows) + f"\nfiles: {scene}"
          + (f", {gif}" if execution is not None else "") + f"\n({total:.1f} s in all)")
    return EXIT_OK if ok else EXIT_NOT_SOLVED


@contextlib.contextmanager
def _ticking(text: str, began: float, every: float = 10.0):
    """A progress line on stderr every ``every`` seconds while the block runs (a baseline
    may take its whole time limit, and a silent minute looks like a hang)."""
    import threading

    done = threading.Event()

    def tick() -> None:
        while not done.wait(every):
            sys.stderr.write(f"coast-z3 demo [{time.perf_counter() - began:5.1f} s] "
                             f"  ... {text}\n")
            sys.stderr.flush()

    thread = threading.Thread(target=tick, daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()


def _demo_table(rows: dict[str, dict[str, Any]]) -> str:
    """The methods side by side, one row per statistic."""
    def cell(row: dict[str, Any], key: str) -> str:
        value = row.get(key)
        if key == "execution":
            return "-" if value is None else ("ok" if value["ok"] else "FAILED")
        if isinstance(value, float):
            return f"{value:.2f} s"
        return "-" if value is None else str(value)

    keys = (("status", "status"), ("refinement_failures", "refinement failures"),
            ("planning_time_s", "planning time"), ("sampling_time_s", "sampling time"),
            ("total_time_s", "total time"), ("plan_length", "plan length"),
            ("constraints_source", "constraints"), ("execution", "execution"))
    names = list(rows)
    width = max(len(label) for _, label in keys) + 2
    lines = ["".ljust(width) + "".join(n.ljust(34) for n in names)]
    for key, label in keys:
        lines.append(label.ljust(width) + "".join(cell(rows[n], key).ljust(34) for n in names))
    return "\n".join(line.rstrip() for line in lines)


# --------------------------------------------------------------------------- validate

MAX_PLAN_BYTES = 16_000_000  # a million steps of a long action name; a binary blob is refused


def cmd_validate(args: argparse.Namespace) -> int:
    from .errors import PlanFormatError
    from .pddl import read_plan, validate_plan
    from .textfile import read_text_file

    domain, problem = _load(args.domain, args.problem)
    text = read_text_file(args.plan, max_bytes=MAX_PLAN_BYTES, error=PlanFormatError,
                          what="plan file")
    steps = read_plan(text, args.plan)
    result = validate_plan(domain, problem, steps)
    payload = {"status": "ok" if result.valid else "invalid", "reason": result.message,
               "valid": result.valid, "failed_step": result.failed_step,
               "steps": len(steps), "cost": result.cost}
    _emit(args, payload, result.message)
    return EXIT_OK if result.valid else EXIT_NOT_SOLVED


# --------------------------------------------------------------------------- list-backends


# --------------------------------------------------------------------------- solve

def _readable(value: Any) -> Any:
    """A plan argument as JSON: numbers and strings as they are, sequences as lists."""
    if isinstance(value, (bool, int, float, str)) or value is None:
        return value
    if isinstance(value, (tuple, list)):
        return [_readable(v) for v in value]
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        # a sampled value (grasp, configuration, trajectory): its fields, so JSON readers
        # get numbers, not a repr
        return {"type": type(value).__name__,
                **{f.name: _readable(getattr(value, f.name))
                   for f in dataclasses.fields(value)}}
    tolist = getattr(value, "tolist", None)
    return tolist() if callable(tolist) else str(value)


def _hashable(value: Any) -> Any:
    try:
        hash(value)
    except TypeError:
        return None
    return value


def _value_names(constant_map: dict) -> dict:
    """Value -> the name the problem gives it, for printing a plan: a region reads ``goal``,
    not ``(12.0, 14.0)``."""
    names: dict[Any, str] = {}
    for name, value in constant_map.items():
        key = _hashable(value)
        if key is not None and str(value) != name:
            names.setdefault(key, name)
    return names


def _provider(args: argparse.Namespace):
    """The VLM provider the options ask for, or None without --provider."""
    if not getattr(args, "provider", None):
        return None, None
    from .vlm.run import make_provider

    return make_provider(args.provider, model=args.model, base_url=args.base_url,
                         script=args.script, replay=args.replay, max_tokens=args.max_tokens,
                         effort=args.effort, thinking_budget=args.thinking_budget,
                         timeout_s=args.timeout)


REFERENCE = "reference"  # --constraints reference: the domain's hand-written file


def _constraints_source(args: argparse.Namespace, bundled, tmp: str) -> str:
    """Resolve ``--constraints``: ``reference`` becomes the domain's hand-written file
    (written to ``tmp``, the loader reads files); returns what ``stats.constraints_source``
    says was used."""
    from pathlib import Path

    if args.constraints is None:
        return "none"
    if args.constraints == REFERENCE:
        path = Path(tmp) / f"{bundled.name}-reference_constraints.py"
        path.write_text(bundled.reference_constraints, encoding="utf-8")
        args.constraints = str(path)
        return f"reference (hand-written, {bundled.name})"
    return f"file {args.constraints}"


def cmd_solve(args: argparse.Namespace) -> int:
    """One TAMP problem of a bundled domain with a registered method (list-methods)."""
    import tempfile

    from .bench.methods import VLMUse, get_method
    from .domains.registry import get_domain

    spec = get_method(args.method)
    bundled = get_domain(args.domain)
    index = bundled.check_index(_index(args))
    if args.gif:
        args.execute = True
    if args.execute and bundled.execute is None:
        raise CoastZ3Error(f"the {bundled.name} domain has no physics to execute a plan in "
                           "(--execute and --gif are for the simulated domains)")
    if args.constraints is not None and not spec.takes_constraints:
        raise CoastZ3Error(f"--method {args.method} learns its own blocks and takes no "
                           "--constraints (use viz-coast or incremental)")
    if args.coast_encoding is not None and "coast_encoding" not in spec.accepts:
        raise CoastZ3Error(f"--coast-encoding is for the coast methods, not {args.method}")
    if args.shared_outputs is not None and "shared_outputs" not in spec.accepts:
        raise CoastZ3Error(f"--[no-]shared-outputs is for the methods of the incremental and "
                           f"viz-coast loops, not {args.method}")
    if getattr(args, "provider", None) and spec.vlm is VLMUse.NONE:
        raise CoastZ3Error(f"--provider is for the VLM methods (viz-coast, no-feedback, "
                           f"vlm-only), not {args.method}")
    with tempfile.TemporaryDirectory(prefix="coast-z3-solve-") as tmp:
        source = _constraints_source(args, bundled, tmp)
        return _solve(args, spec, bundled, index, source)


def _solve(args: argparse.Namespace, spec, bundled, index: int, source: str) -> int:
    from .bench.methods import RunRequest, VLMSession
    from .bench.rows import measured
    from .vlm.base import ProviderError

    provider, config = _provider(args)
    if spec.needs_vlm and provider is None:
        raise CoastZ3Error(f"--method {args.method} needs a VLM: --provider anthropic|openai|"
                           "scripted|replay")
    from .refine.defaults import DEFAULT_FEEDBACK_SIZE, DEFAULT_MAX_TIME_S

    if spec.planner is not None and args.planner not in (DEFAULT_PLANNER, spec.planner):
        raise CoastZ3Error(f"method {args.method!r} fixes its planner ({spec.planner}); for "
                           f"COAST's loop with {args.planner!r} use --method coast")
    start = time.perf_counter()
    problem = bundled.problem(index)  # once: a Shelf problem builds a PyBullet world
    names = _value_names(problem.constant_map)
    session = (VLMSession(provider, config, transcript=args.transcript, command="solve")
               if provider is not None else None)
    request = RunRequest(bundled, index, planner=spec.planner or args.planner,
                         constraints=args.constraints, seed=args.seed,
                         max_time=args.time_limit or DEFAULT_MAX_TIME_S,
                         feedback_size=(DEFAULT_FEEDBACK_SIZE if args.feedback_size is None
                                        else args.feedback_size),
                         coast_encoding=args.coast_encoding,
                         shared_outputs=args.shared_outputs, vlm=session,
                         built=problem)
    try:
        solution = spec.run(request)
    except ProviderError as error:
        total = time.perf_counter() - start
        _emit(args, _result_payload("error", f"VLM call failed: {error}", time_s=total,
                                    stats={"method": args.method, "planner": args.planner}),
              f"no plan: VLM call failed: {error}")
        return EXIT_NOT_SOLVED
    finally:
        if session is not None:
            session.close()
    total = time.perf_counter() - start
    s = solution.stats
    stats = {"refinement_failures": s.get("refinement_failures", 0),
             "planning_time_s": round(s.get("planning_time_s", 0.0), 6),
             "sampling_time_s": round(s.get("sampling_time_s", 0.0), 6),
             "prompting_time_s": round(s.get("prompting_time_s", 0.0), 6),
             "total_time_s": round(s.get("total_time_s", total), 6),
             "planner_calls": s.get("planner_calls", 0),
             "constraints_learned": s.get("constraints_learned", 0),
             "method": args.method, "planner": s.get("planner", args.planner),
             "domain": args.domain, "problem": index, "constraints_source": source,
             # all task planning, as bench measures it (coast_z3/bench/rows.py)
             "task_planning_time_s": measured(s, args.method)["task_planning_time_s"]}
    for key in ("revisions", "relaxations", "repairs", "vlm", "coast_encoding",
                "shared_outputs"):
        if key in s:
            stats[key] = s[key]
    # every phase's time (coast_z3.refine.phases): they sum to total_time_s
    stats.update({k: round(v, 6) for k, v in s.items()
                  if k.endswith("_time_s") and isinstance(v, float) and k not in stats})
    if solution.plan is None:
        status = s.get("status")
        status = status if status in ("timeout", "error") else "unsolvable"
        _emit(args, _result_payload(status, s.get("reason", ""), time_s=total, stats=stats),
              f"no plan ({status}): {s.get('reason', '')}")
        return EXIT_NOT_SOLVED
    steps = [[a.name, *(_readable(v) for v in a.args)] for a in solution.plan]
    lines = [_step_text(a, names) for a in solution.plan]
    lines.append(f"; {len(steps)} step(s), {stats['refinement_failures']} refinement "
                 f"failure(s), {total:.2f} s ({args.method}, {stats['planner']}); "
                 f"constraints: {source}")
    code = EXIT_OK
    if args.execute:
        if not args.json:
            sys.stderr.write("coast-z3: executing the plan with physics...\n")
        run = bundled.execute(index, solution.plan, args.gif)
        stats["execution"] = {"ok": bool(run.ok), "reason": run.reason}
        lines.append(f"; execution: {'ok' if run.ok else 'FAILED'}: {run.reason}"
                     + (f" (GIF: {args.gif})" if args.gif else ""))
        if args.gif:
            stats["gif"] = args.gif
        code = EXIT_OK if run.ok else EXIT_NOT_SOLVED
    _emit(args, _result_payload("solved", s.get("reason", ""), steps, solution.cost, total,
                                stats), "\n".join(lines))
    return code


def _step_text(action, names: dict | None = None) -> str:
    """One plan step for people: the action and its named objects (a value the problem names
    by its name: ``goal``, not ``(12.0, 14.0)``); other sampled values (poses,
    configurations, trajectories) are summarised by type, not printed in full."""
    names = names or {}
    words = []
    for value in action.args:
        key = _hashable(value)
        if key is not None and key in names:
            words.append(names[key])
        elif isinstance(value, (str, int, float)):
            words.append(str(value))
        else:
            words.append(type(value).__name__)
    return " ".join([action.name, *words])


def cmd_infer(args: argparse.Namespace) -> int:
    """The VLM writes a constraints file for a bundled domain (two steps plus debug turns)."""
    from .domains.registry import get_domain
    from .vlm.base import ProviderError
    from .vlm.run import infer_constraints

    example = get_domain(args.domain).context(_index(args))
    provider, config = _provider(args)
    start = time.perf_counter()
    try:
        result = infer_constraints(example, provider, config, out=args.out,
                                   transcript=args.transcript)
    except ProviderError as error:
        _emit(args, {"status": "error", "reason": f"VLM call failed: {error}",
                     "time_s": round(time.perf_counter() - start, 6)},
              f"VLM call failed: {error}")
        return EXIT_NOT_SOLVED
    stats = result.reasoner.stats
    payload = {"status": "ok" if result.constraints is not None else "rejected",
               "reason": "" if result.constraints is not None else
               (stats["budget_exhausted"] or "no version of the file was accepted"),
               "out": result.out, "transcript": result.transcript,
               "constraints": result.constraints.ids() if result.constraints else [],
               "time_s": round(time.perf_counter() - start, 6), "stats": stats}
    if result.constraints is None:
        _emit(args, payload, f"no usable constraints file: {payload['reason']} (transcript: "
                             f"{result.transcript})")
        return EXIT_NOT_SOLVED
    _emit(args, payload, f"wrote {result.out}: {len(result.constraints.constraints)} "
                         f"constraint(s) after {stats['prompts']} prompt(s), "
                         f"{stats['prompting_time_s']:.1f} s (transcript: {result.transcript})")
    return EXIT_OK


def cmd_transcript_show(args: argparse.Namespace) -> int:
    from .vlm.transcript import show

    try:
        text = show(args.file)
    except OSError as error:
        raise CoastZ3Error(f"cannot read {args.file}: {error.strerror}") from None
    sys.stdout.write(text + "\n")
    return EXIT_OK


def cmd_list_methods(args: argparse.Namespace) -> int:
    """The registered methods (coast_z3.bench.methods), built-ins and plugins alike."""
    from .bench.methods import get_method, method_names

    rows = []
    for name in method_names():
        spec = get_method(name)
        rows.append({"name": name, "description": spec.description,
                     "needs_vlm": spec.needs_vlm, "vlm": spec.vlm.value,
                     "takes_constraints": spec.takes_constraints, "planner": spec.planner,
                     "carries": spec.carries})
    _emit(args, {"status": "ok", "methods": rows},
          "\n".join(f"{r['name']:<12} {r['description']}" for r in rows))
    return EXIT_OK


def cmd_list_backends(args: argparse.Namespace) -> int:
    from .planners import backends

    rows: list[dict[str, Any]] = []
    for info in backends():
        ok, why = info.available()
        rows.append({"name": info.name, "available": ok, "why_not": why,
                     "features": sorted(info.features), "description": info.description})
    text = "\n".join(
        f"{r['name']:<8} {'yes' if r['available'] else 'NO ':<4} "
        f"{', '.join(r['features'])}\n         {r['description']}"
        + (f"\n         unavailable: {r['why_not']}" if r["why_not"] else "")
        for r in rows)
    _emit(args, {"status": "ok", "backends": rows}, text)
    return EXIT_OK


# --------------------------------------------------------------------------- bench

PAPER_METHODS = "viz-coast,coast+fd,coast+z3,incremental,vlm-only,no-feedback"
#: --preset vlm-robustness: the paper's VLM comparison, 20 trials of 4 sequential Shelf
#: problems of 4-7 blocks (one per size) with K=1
PRESETS = {"vlm-robustness": {"domains": "shelf", "methods": "viz-coast",
                              "problems": "5,10,15,20", "seeds": ",".join(map(str, range(20))),
                              "feedback_size": 1}}


def _words(text: str, what: str) -> tuple[str, ...]:
    words = tuple(w.strip() for w in text.split(",") if w.strip())
    if not words:
        raise CoastZ3Error(f"--{what} names nothing")
    return words


def bench_config(args: argparse.Namespace):
    """The :class:`~coast_z3.bench.plan.BenchConfig` of ``bench``'s options (a preset fills
    what the command line leaves unset); bad options are bad input here, before any work."""
    from .bench.methods import get_method
    from .bench.plan import BenchConfig, VLMOptions, parse_seeds
    from .domains.registry import get_domain

    if args.preset is not None:
        for key, value in PRESETS[args.preset].items():
            if getattr(args, key) is None:
                setattr(args, key, value)
    if args.domains is None:
        raise CoastZ3Error("bench needs --domains (e.g. shelf,packing,cooking; see "
                           "list-domains) or a --preset")
    domains = _words(args.domains, "domains")
    for name in domains:
        get_domain(name)
    methods = _words(args.methods or PAPER_METHODS, "methods")
    for name in methods:
        get_method(name)
    if args.time_limit is not None and args.time_limit <= 0:
        raise CoastZ3Error("--time-limit must be positive")
    if args.max_failures < 1:
        raise CoastZ3Error("--max-failures is at least 1")
    if args.feedback_size is not None and args.feedback_size < 1:
        raise CoastZ3Error("--feedback-size is at least 1")
    if args.shared_outputs is not None and not any(
            "shared_outputs" in get_method(name).accepts for name in methods):
        raise CoastZ3Error("--[no-]shared-outputs is for the methods of the incremental and "
                           f"viz-coast loops; none of {', '.join(methods)} is one")
    vlm = None
    if args.provider:
        vlm = VLMOptions(args.provider, model=args.model, base_url=args.base_url,
                         script=args.script, replay=args.replay, max_tokens=args.max_tokens,
                         effort=args.effort, thinking_budget=args.thinking_budget,
                         timeout_s=args.timeout)
        vlm.make()  # a missing key or a bad option is bad input now, not in every worker
    return BenchConfig(domains, methods, args.out, problems=args.problems,
                       seeds=parse_seeds(args.seeds or "0"), planner=args.planner,
                       constraints_from=args.constraints_from,
                       feedback_size=args.feedback_size,
                       time_limit=args.time_limit or 600.0, max_failures=args.max_failures,
                       vlm=vlm, plugins=tuple(args.plugin), retry_errors=args.retry_errors,
                       execute=args.execute, shared_outputs=args.shared_outputs,
                       preset=args.preset)


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def cmd_bench(args: argparse.Namespace) -> int:
    """Methods x domains x problems x seeds, rows appended to RUN/results.jsonl."""
    from .bench.display import LineDisplay, RichDisplay, summary_text
    from .bench.executors import DaskExecutor, Executor, InProcess, LocalPool
    from .bench.plan import default_workers
    from .bench.runner import RESULTS, run_bench
    from .bench.summary import summarise

    config = bench_config(args)
    workers = default_workers() if args.workers is None else args.workers
    executor: Executor
    if args.scheduler:
        executor = DaskExecutor(args.scheduler)
    elif workers == 0:
        executor = InProcess()
    else:
        executor = LocalPool(workers)
    display = (RichDisplay() if sys.stderr.isatty() and not args.json else LineDisplay())
    # SIGTERM (kill, a batch system's stop) ends the run as Ctrl-C does: the workers are
    # stopped with it and the rows written stay; before, it left an orphan worker running
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        outcome = run_bench(config, executor, display)
    finally:
        signal.signal(signal.SIGTERM, previous)
        display.close()
    summaries = summarise(outcome.rows)
    payload = {"status": "ok", "out": args.out, "results": str(Path(args.out) / RESULTS),
               "new_rows": outcome.new_rows, "already_done": outcome.already_done,
               "skipped": outcome.skipped,
               "summary": [dataclasses.asdict(s) | {"success_rate": s.success_rate}
                           for s in summaries]}
    _emit(args, payload, summary_text(summaries) + f"\nrows: {payload['results']} "
          f"({outcome.new_rows} new)")
    return EXIT_OK


def cmd_report(args: argparse.Namespace) -> int:
    """The figures, tables, report.md and report.html of a bench run."""
    from .bench.report import write_report

    written = write_report(args.run, args.out)
    _emit(args, {"status": "ok", "out": str(written.folder), "markdown": str(written.markdown),
                 "html": str(written.html), "figures": [str(f) for f in written.figures]},
          f"wrote {written.html}, {written.markdown} and {len(written.figures)} figure file(s)")
    return EXIT_OK


# --------------------------------------------------------------------------- domains


def cmd_list_domains(args: argparse.Namespace) -> int:
    from .domains.registry import domain_names, get_domain

    rows: list[dict[str, Any]] = []
    for name in domain_names():
        bundled = get_domain(name)
        sizes = (sorted({bundled.problem_sizes(i) for i in range(bundled.size)})
                 if bundled.problem_sizes else [])
        rows.append({"name": name, "problems": bundled.size, "sizes": sizes,
                     "execute": bundled.execute is not None, "summary": bundled.summary})
    _emit(args, {"status": "ok", "domains": rows}, "\n".join(
        f"{r['name']:<8} {r['problems']:>3} problems"
        + (f" ({r['sizes'][0]}-{r['sizes'][-1]} objects)" if r["sizes"] else "")
        + (", physics replay" if r["execute"] else "") + f"\n         {r['summary']}"
        for r in rows))
    return EXIT_OK


def _bundled(name: str, index: int | None):
    """The bundled domain, the parsed domain of problem ``index`` (0 when None) and the
    problem's named objects (None when no index was asked for: a domain-level check)."""
    from .domains.registry import get_domain
    from .streams.problem import load, named_problem

    bundled = get_domain(name)
    loaded = load(bundled.problem(bundled.check_index(index or 0)))
    return bundled, loaded.domain, (named_problem(loaded) if index is not None else None)


def cmd_constraints_check(args: argparse.Namespace) -> int:
    """Validate a constraints file exactly as the planner and the VLM loop load it."""
    from .constraints.loader import load_constraints
    from .errors import ConstraintError

    _, domain, problem = _bundled(args.domain, args.problem)
    try:
        constraints = load_constraints(args.file, domain, problem, trusted=args.trust)
    except ConstraintError as error:
        if args.json:
            sys.stdout.write(json.dumps({"status": "rejected", "reason": str(error),
                                         "file": error.filename, "line": error.line,
                                         "column": error.column}) + "\n")
        sys.stderr.write(f"coast-z3: {error}\n")
        return EXIT_BAD_INPUT
    if constraints.callbacks:
        sys.stderr.write(f"coast-z3: {len(constraints.callbacks)} raw Z3 callback(s) are not "
                         "part of the JSON (they live only in a trusted process)\n")
        constraints = dataclasses.replace(constraints, callbacks=())
    sys.stdout.write(constraints.to_json(indent=None if args.json else 2) + "\n")
    return EXIT_OK


SIM_DEMO = "shelf-demo"  # a PyBullet scene to render before the PyBullet domains exist


def cmd_render(args: argparse.Namespace) -> int:
    """The picture of a problem's scene, as the VLM sees it."""
    if args.domain == SIM_DEMO:
        from .sim.scenes import demo_scene

        try:
            world, layout = demo_scene(_index(args))
        except ValueError as error:
            raise CoastZ3Error(str(error)) from None
        try:
            png = world.render_png(layout.camera)
        finally:
            world.close()
    else:
        from .domains.registry import get_domain

        bundled = get_domain(args.domain)
        png = bundled.render_png(bundled.check_index(_index(args)))
    try:
        with open(args.out, "wb") as handle:
            handle.write(png)
    except OSError as error:
        raise CoastZ3Error(f"cannot write {args.out}: {error.strerror}") from None
    _emit(args, {"status": "ok", "out": args.out, "bytes": len(png)},
          f"wrote {args.out} ({len(png)} bytes)")
    return EXIT_OK


def _index(args: argparse.Namespace) -> int:
    try:
        return int(args.problem)
    except ValueError:
        raise CoastZ3Error(f"--problem is an index into the {args.domain} benchmark set, "
                           f"got {args.problem!r}") from None


# --------------------------------------------------------------------------- parser


def cmd_example(args: argparse.Namespace) -> int:
    """Write a classical example problem: the files the README's commands use."""
    from .domains import classical

    if args.name not in classical.DOMAINS:
        raise CoastZ3Error(f"unknown example {args.name!r}; choose from "
                           f"{', '.join(classical.DOMAINS)}")
    try:
        written = classical.write_example(args.name, args.out, args.size, args.seed)
    except ValueError as error:  # a size the generator refuses
        raise CoastZ3Error(f"example {args.name}: {error}") from None
    except OSError as error:
        raise CoastZ3Error(f"cannot write {args.out}: {error.strerror}") from None
    _emit(args, {"status": "ok", "files": [str(p) for p in written]},
          "\n".join(f"wrote {p}" for p in written))
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="coast-z3",
        description="Task and motion planning with a Z3 SMT task planner and learned "
                    "constraints.")
    parser.add_argument("--version", action="version", version=f"coast-z3 {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log to stderr")
    parser.add_argument("--plugin", action="append", default=[], metavar="MODULE",
                        help="import a module (or a .py file) that registers methods or "
                             "domains first; repeatable")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    def common(p: argparse.ArgumentParser) -> None:
        p.add_argument("--json", action="store_true",
                       help="print exactly one JSON object on stdout")

    def planning(p: argparse.ArgumentParser) -> None:
        p.add_argument("--planner", default=DEFAULT_PLANNER,
                       help=f"task-planner backend (default {DEFAULT_PLANNER}; see list-backends)")
        p.add_argument("--time-limit", type=float, default=None, metavar="S",
                       help="wall-clock limit for the planner in seconds")
        p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
        p.add_argument("--encoding", choices=("seq", "exists"), default=None,
                       help="SAT encoding for the z3 and pysat planners (default exists)")
        p.add_argument("--constraints", default=None, metavar="FILE",
                       help="a constraints file (Python, def constraints(c): ...); for "
                            "solve also 'reference', the domain's hand-written file")

    p = sub.add_parser("plan", help="classical planning on PDDL files")
    p.add_argument("domain", help="domain PDDL file")
    p.add_argument("problem", help="problem PDDL file")
    planning(p)
    common(p)
    p.set_defaults(func=cmd_plan)

    def vlm(p: argparse.ArgumentParser) -> None:
        g = p.add_argument_group("VLM")
        g.add_argument("--provider", default=None,
                       help="anthropic (default model), openai (any OpenAI-compatible server), "
                            "scripted (--script), replay (--replay)")
        g.add_argument("--model", default=None, help="model name (provider default if unset)")
        g.add_argument("--base-url", default=None, metavar="U",
                       help="server URL (ANTHROPIC_BASE_URL / OPENAI_BASE_URL also work)")
        g.add_argument("--max-tokens", type=int, default=None)
        g.add_argument("--timeout", type=float, default=None, metavar="S",
                       help="seconds per VLM request (default 600)")
        g.add_argument("--effort", default=None, help="reasoning effort passed through")
        g.add_argument("--thinking-budget", type=int, default=None, metavar="N",
                       help="Anthropic extended thinking budget in tokens (>= 1024)")
        g.add_argument("--transcript", default=None, metavar="FILE",
                       help="write the conversation here (JSONL, images beside)")
        g.add_argument("--script", default=None, metavar="FILE",
                       help="scripted provider: a JSON list of reply texts")
        g.add_argument("--replay", default=None, metavar="FILE",
                       help="replay provider: the transcript to re-run")

    p = sub.add_parser("solve", help="one TAMP problem of a bundled domain (refinement loop)")
    p.add_argument("--domain", default="toy", help="bundled domain (default toy)")
    p.add_argument("--problem", default="0", help="index 0-29 in the benchmark set")
    p.add_argument("--method", default="incremental",
                   help="a registered method (default incremental; see list-methods)")
    p.add_argument("--feedback-size", type=int, default=None, metavar="K",
                   help="viz-coast: refinement failures cached before the VLM revises "
                        "(default 5)")
    p.add_argument("--coast-encoding", default=None, choices=("timesteps", "flags", "relevant"),
                   help="COAST's blocks: its timestep objects (the default of coast+fd and "
                        "coast+z3), our prefix flags, or flags counting only the steps that "
                        "can touch the failure (the default of coast)")
    p.add_argument("--shared-outputs", action=argparse.BooleanOptionalAction, default=None,
                   help="incremental, viz-coast, no-feedback: PDDLStream's shared optimistic "
                        "outputs (one object per stream until a plan uses it) or one per "
                        "stream instance (--no-shared-outputs); default: solve's")
    p.add_argument("--execute", action="store_true",
                   help="replay the plan's trajectories with physics (simulated domains); "
                        "stats.execution says whether it did what it planned")
    p.add_argument("--gif", default=None, metavar="OUT.gif",
                   help="write the executed plan as an animated GIF (implies --execute)")
    planning(p)
    vlm(p)
    common(p)
    p.set_defaults(func=cmd_solve)

    p = sub.add_parser("infer", help="the VLM writes a constraints file for a domain")
    p.add_argument("--domain", default="toy")
    p.add_argument("--problem", default="0", help="the example problem shown to the VLM")
    p.add_argument("--out", required=True, metavar="FILE", help="the constraints file to write")
    vlm(p)
    p.set_defaults(provider="anthropic")
    common(p)
    p.set_defaults(func=cmd_infer)

    p = sub.add_parser("transcript", help="VLM transcripts")
    tsub = p.add_subparsers(dest="transcript_command", metavar="SUBCOMMAND", required=True)
    q = tsub.add_parser("show", help="print a transcript readably")
    q.add_argument("file")
    q.set_defaults(func=cmd_transcript_show)

    p = sub.add_parser("bench", help="methods x domains x problems, rows appended to "
                                     "RUN/results.jsonl (resumable; local or Dask workers)")
    p.add_argument("--domains", default=None, help="comma-separated registered domains")
    p.add_argument("--methods", default=None,
                   help=f"comma-separated registered methods (default {PAPER_METHODS})")
    p.add_argument("--out", required=True, metavar="RUN", help="the run's folder")
    p.add_argument("--problems", default=None, metavar="0:10,25",
                   help="indices and slices of each domain's benchmark set (default all); "
                        "run in order of size")
    p.add_argument("--seeds", default=None, metavar="0,1", help="solver seeds (default 0)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes (default: the cores; 0: in this process)")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="run on this Dask scheduler instead (pip install 'coast-z3[dask]')")
    p.add_argument("--constraints-from", default=None, metavar="reference|DIR",
                   help="VLM methods start from the domain's hand-written file, or from "
                        "DIR/<domain>.py (labelled, e.g. viz-coast[reference])")
    p.add_argument("--feedback-size", type=int, default=None, metavar="K",
                   help="viz-coast's K (default the paper's: shelf 1, packing 5, cooking 1)")
    p.add_argument("--time-limit", type=float, default=None, metavar="S",
                   help="seconds per problem (default 600)")
    p.add_argument("--max-failures", type=int, default=100, metavar="N",
                   help="refinement failures per problem before it counts as failed "
                        "(default 100)")
    p.add_argument("--planner", default=DEFAULT_PLANNER,
                   help="task planner of the methods that do not fix one")
    p.add_argument("--preset", default=None, choices=sorted(PRESETS),
                   help="vlm-robustness: 20 trials x Shelf problems 5,10,15,20 (4-7 blocks), "
                        "K=1, viz-coast")
    p.add_argument("--retry-errors", action="store_true",
                   help="run the rows with status error again (they are removed first)")
    p.add_argument("--execute", action="store_true",
                   help="replay every solved plan with physics (simulated domains); the row's "
                        "execution says whether it did what it planned")
    p.add_argument("--shared-outputs", action=argparse.BooleanOptionalAction, default=None,
                   help="incremental, viz-coast, no-feedback: PDDLStream's shared optimistic "
                        "outputs (one object per stream until a plan uses it) or one per "
                        "stream instance (--no-shared-outputs); default: solve's; other "
                        "methods ignore it")
    g = p.add_argument_group("VLM")
    g.add_argument("--provider", default=None,
                   help="anthropic, openai (any OpenAI-compatible server), scripted, replay")
    g.add_argument("--model", default=None)
    g.add_argument("--base-url", default=None, metavar="U")
    g.add_argument("--max-tokens", type=int, default=None)
    g.add_argument("--timeout", type=float, default=None, metavar="S")
    g.add_argument("--effort", default=None)
    g.add_argument("--thinking-budget", type=int, default=None, metavar="N")
    g.add_argument("--script", default=None, metavar="FILE",
                   help="scripted provider: a JSON list of reply texts (each chain replays it)")
    g.add_argument("--replay", default=None, metavar="FILE")
    common(p)
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("report", help="figures, tables, report.md and report.html of a "
                                      "bench run (into RUN/report)")
    p.add_argument("run", metavar="RUN", help="the bench run's folder")
    p.add_argument("--out", default=None, metavar="DIR", help="default RUN/report")
    common(p)
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("list-methods", help="the refinement methods")
    common(p)
    p.set_defaults(func=cmd_list_methods)

    p = sub.add_parser("validate", help="check a plan against a domain and problem")
    p.add_argument("domain")
    p.add_argument("problem")
    p.add_argument("plan", help="plan file: one (action arg ...) per line, ';' comments")
    common(p)
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("demo", help="the main job: Shelf, viz-coast with the reference "
                                    "constraints next to coast+fd (no API key needed)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="the folder for scene.png and plan.gif (default: a new temporary one)")
    p.add_argument("--problem", default=None,
                   help=f"a Shelf benchmark index (default {DEMO_PROBLEM}, 6 blocks)")
    p.add_argument("--time-limit", type=float, default=None, metavar="S",
                   help="seconds per method (default 60)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    common(p)
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("constraints", help="constraints files")
    csub = p.add_subparsers(dest="constraints_command", metavar="SUBCOMMAND", required=True)
    q = csub.add_parser("check", help="validate a constraints file (sandboxed unless --trust); "
                                      "prints the constraint set as JSON, exit 2 if rejected")
    q.add_argument("file")
    q.add_argument("--domain", default="toy", help="bundled domain (default toy)")
    q.add_argument("--problem", type=int, default=None,
                   help="also check object names against this benchmark problem")
    q.add_argument("--trust", action="store_true",
                   help="a hand-written file: run it in this process (raw Z3 callbacks allowed)")
    common(q)
    q.set_defaults(func=cmd_constraints_check)

    p = sub.add_parser("render", help="the picture of a problem's scene (what the VLM sees)")
    p.add_argument("--domain", default="toy",
                   help=f"a bundled domain, or {SIM_DEMO} (a PyBullet shelf scene)")
    p.add_argument("--problem", default="0")
    p.add_argument("--out", required=True, metavar="F.png")
    common(p)
    p.set_defaults(func=cmd_render)

    p = sub.add_parser("pddlstream", help="run an unchanged PDDLStream script on coast-z3")
    p.add_argument("script", help="the script (its pddlstream imports are served by coast-z3)")
    p.add_argument("script_args", nargs=argparse.REMAINDER, help="the script's own arguments")
    p.set_defaults(func=cmd_pddlstream)

    p = sub.add_parser("list-domains", help="the registered TAMP domains and their sizes")
    common(p)
    p.set_defaults(func=cmd_list_domains)

    p = sub.add_parser("list-backends", help="the task-planner backends and their features")
    common(p)
    p.set_defaults(func=cmd_list_backends)

    p = sub.add_parser("example", help="write a small classical problem (domain.pddl, "
                                       "problem.pddl) to try plan and validate on")
    p.add_argument("name", help="blocksworld, gripper, logistics, briefcase, warehouse or shelf")
    p.add_argument("--size", type=int, default=None,
                   help="blocks, balls, cities, locations or zones (a small default)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=".", metavar="DIR", help="folder to write (default: here)")
    common(p)
    p.set_defaults(func=cmd_example)
    return parser


def cmd_pddlstream(args: argparse.Namespace) -> int:
    """The script's own exit status (print_solution says whether it solved)."""
    from .compat.pddlstream.run import run_script

    return run_script(args.script, args.script_args)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        stream=sys.stderr, format="%(levelname)s %(name)s: %(message)s")
    if args.command is None:
        parser.print_help(sys.stderr)
        return EXIT_BAD_INPUT
    if getattr(args, "time_limit", None) is not None and args.time_limit <= 0:
        parser.error("--time-limit must be positive")
    from . import progress

    line = None if args.verbose else progress.attach()
    try:
        if args.plugin:
            from .bench.methods import load_plugins

            load_plugins(args.plugin)
        return args.func(args)
    except CoastZ3Error as error:  # bad input: the message says where and what, no traceback
        if getattr(args, "json", False):
            sys.stdout.write(json.dumps(_result_payload("error", str(error))) + "\n")
        sys.stderr.write(f"coast-z3: error: {error}\n")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        sys.stderr.write("coast-z3: interrupted\n")
        return EXIT_NOT_SOLVED
    except Exception as error:  # a bug: say so, with the traceback, and exit 3
        traceback.print_exc(file=sys.stderr)
        if getattr(args, "json", False):
            sys.stdout.write(json.dumps(_result_payload(
                "error", f"internal error: {type(error).__name__}: {error}")) + "\n")
        return EXIT_INTERNAL
    finally:
        progress.detach(line)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
