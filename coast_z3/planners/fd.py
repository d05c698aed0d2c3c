"""Fast Downward as a task-planning backend (the planner COAST uses), run as a separate program.

Why a subprocess: Fast Downward's translator is GPL-3.0 and the ``up_fast_downward`` package
imports ``unified_planning`` when imported, so we only locate the wheel's driver script and run
it, in a private temporary directory per call (it writes ``output.sas`` and plan files there),
in its own process group so that a time limit kills the translator and search too.

The PDDL it reads is written from our parsed model (``task.domain`` / ``task.problem``), with
constraints compiled in by :func:`coast_z3.constraints.to_pddl.compile_to_pddl`; the plan is
read back and mapped onto the ground task's actions.
"""

from __future__ import annotations

import contextlib
import importlib.util
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from ..errors import PlannerError
from ..pddl.model import Domain, Problem
from ..pddl.task import GroundTask
from .base import LiftedPlan, PlanResult, PlanStatus

#: COAST's search: eager weighted A* (w = 2) with FF, preferred operators, PLUSONE costs.
#: COAST also passes ``bound=50``; that prunes plans longer than ~24 unit actions, so here the
#: bound is an option (``bound=50`` reproduces COAST exactly). The wheel's Fast Downward spells
#: COAST's ``ff(transform=adapt_costs(PLUSONE))`` as ``eval_modify_costs(ff(), plusone)``.
#: Both configurations relax negated derived predicates with ``axioms=approximate_negative``:
#: the default (``approximate_negative_cycles``) built 19 million unary operators for the
#: corridor-constrained shelf with 6 blocks (175 s instead of 0.2 s; docs/benchmarks.md).
COAST_EVALUATOR = "h=eval_modify_costs(ff(axioms=approximate_negative),cost_type=plusone)"
COAST_SEARCH = ("eager(alt([single(sum([g(),weight(h,2)])),"
                "single(sum([g(),weight(h,2)]),pref_only=true)]),"
                "preferred=[h],cost_type=PLUSONE{bound})")
#: The ``lama-first`` alias of this Fast Downward build, with the axiom option above.
LAMA_FIRST_SEARCH = (
    "let(hlm,eval_modify_costs(landmark_sum(lm_factory=lm_reasonable_orders_hps(lm_rhw()),"
    "pref=false,axioms=approximate_negative),cost_type=one),"
    "let(hff,eval_modify_costs(ff(axioms=approximate_negative),cost_type=one),"
    "lazy_greedy([hff,hlm],preferred=[hff,hlm],cost_type=one,reopen_closed=false)))")
CONFIGS = ("coast", "lama-first")

_SOLVED = {0, 1, 2, 3}
_UNSOLVABLE = {10, 11}
_INCOMPLETE = {12, 13}
_OUT_OF_RESOURCES = {20, 21, 22, 23, 24}


def driver_path() -> Path:
    """The ``fast-downward.py`` of the installed ``up-fast-downward`` wheel (not imported)."""
    spec = importlib.util.find_spec("up_fast_downward")
    if spec is None or not spec.submodule_search_locations:
        raise PlannerError("Fast Downward is not installed: pip install up-fast-downward")
    for location in spec.submodule_search_locations:
        candidate = Path(location) / "downward" / "fast-downward.py"
        if candidate.is_file():
            return candidate
    raise PlannerError("the up-fast-downward package has no downward/fast-downward.py")


class FastDownwardPlanner:
    """``fd`` (COAST's configuration) and ``fd-lama`` (``lama-first``)."""

    def __init__(self, config: str = "coast", bound: int | None = None,
                 memory_limit_mb: int | None = None,
                 invariant_time_limit: float | None = None) -> None:
        if config not in CONFIGS:
            raise ValueError(f"unknown Fast Downward configuration {config!r}; use one of "
                             f"{', '.join(CONFIGS)}")
        if bound is not None and bound <= 0:
            raise ValueError("bound must be positive")
        self.name = "fd" if config == "coast" else "fd-lama"
        self.config = config
        self.bound = bound
        self.memory_limit_mb = memory_limit_mb
        if invariant_time_limit is not None and invariant_time_limit <= 0:
            raise ValueError("invariant_time_limit must be positive")
        # the translator's invariant synthesis (default cap 300 s) explodes on COAST's
        # rewritten domains (many 0-ary flags under conditional effects): COAST caps it
        self.invariant_time_limit = invariant_time_limit
        self.driver = driver_path()

    def _command(self, time_limit: float | None) -> list[str]:
        # no --overall-time-limit: it is a CPU rlimit that, rounded up to whole seconds, made
        # short limits end in signal exits (232); our wall-clock kill of the group is exact
        del time_limit
        command = [sys.executable, str(self.driver), "--plan-file", "plan"]
        if self.memory_limit_mb is not None:
            command += ["--overall-memory-limit", f"{self.memory_limit_mb}M"]
        command += ["domain.pddl", "problem.pddl"]
        if self.invariant_time_limit is not None:
            command += ["--translate-options", "--invariant-generation-max-time",
                        str(max(1, round(self.invariant_time_limit))), "--search-options"]
        if self.config == "lama-first":
            command += ["--search", LAMA_FIRST_SEARCH]
        else:
            bound = "" if self.bound is None else f",bound={self.bound}"
            command += ["--evaluator", COAST_EVALUATOR, "--search",
                        COAST_SEARCH.format(bound=bound)]
        return command

    def solve(self, task: GroundTask, constraints: Any = None, *,
              deadline: float | None = None, seed: int = 0) -> PlanResult:
        del seed  # both configurations are deterministic
        from ..constraints.to_pddl import compile_to_pddl

        if task.domain is None or task.problem is None:
            raise PlannerError("the Fast Downward backend needs the lifted domain and problem "
                               "the task was ground from (use coast_z3.pddl.ground)")
        domain, problem = task.domain, task.problem
        if not problem.uses_action_costs:
            # no metric: unit costs. Fast Downward would still read each cost term as a
            # precondition that its value is given, and drop every action whose term has
            # none (PDDLStream's (Dist ?q1 ?q2) on optimistic confs), so leave them out
            domain = _without_costs(domain)
        if constraints is not None and len(constraints):
            domain, problem = compile_to_pddl(constraints, domain, problem)
        lifted = self.solve_lifted(domain, problem, deadline=deadline)
        if lifted.steps is None:
            return PlanResult(lifted.status, reason=lifted.reason, stats=lifted.stats)
        index = {(a.name, a.args): a for a in task.actions}
        plan = []
        for name, args in lifted.steps:
            action = index.get((name, args))
            if action is None:
                raise PlannerError(f"Fast Downward's plan uses ({name} {' '.join(args)}), "
                                   "which is not an action of the ground task")
            plan.append(action)
        cost = sum(a.cost for a in plan) if task.uses_costs else float(len(plan))
        return PlanResult(PlanStatus.SOLVED, tuple(plan), cost, reason=lifted.reason,
                          stats=lifted.stats)

    def solve_lifted(self, domain: Domain, problem: Problem, *,
                     deadline: float | None = None) -> LiftedPlan:
        """Fast Downward on a lifted domain and problem, no ground task needed: the plan as
        (name, args) steps. Why: Fast Downward grounds for itself, so a caller that plans a
        new domain each time (COAST's rewrite) need not ground it in Python only to read the
        plan back (that was 40 % of coast+fd's time)."""
        from ..pddl.writer import domain_to_pddl, problem_to_pddl

        _check_integer_costs(domain, problem)
        start = time.perf_counter()
        remaining = None if deadline is None else deadline - time.monotonic()
        if remaining is not None and remaining <= 0:
            return LiftedPlan(PlanStatus.TIMEOUT, None, "time limit reached before the call")
        with tempfile.TemporaryDirectory(prefix="coast-z3-fd-") as tmp:
            folder = Path(tmp)
            (folder / "domain.pddl").write_text(domain_to_pddl(domain), encoding="utf-8")
            (folder / "problem.pddl").write_text(problem_to_pddl(problem), encoding="utf-8")
            returncode, output, timed_out = _run(self._command(remaining), folder, remaining)
            wall = time.perf_counter() - start
            stats: dict[str, Any] = {"config": self.config, "returncode": returncode,
                                     "search_time_s": wall, **_output_stats(output)}
            if timed_out:
                return LiftedPlan(PlanStatus.TIMEOUT, None, "time limit reached (Fast "
                                  "Downward killed)", stats)
            if returncode in _SOLVED:
                plan_text = _plan_file(folder)
                if plan_text is None:
                    return LiftedPlan(PlanStatus.ERROR, None, "Fast Downward reported success "
                                      "but wrote no plan", stats)
                steps = _parse_plan(plan_text)
                return LiftedPlan(PlanStatus.SOLVED, steps, f"plan of {len(steps)} action(s)",
                                  stats)
        if returncode in _UNSOLVABLE:
            return LiftedPlan(PlanStatus.UNSOLVABLE, None, "Fast Downward proved the task "
                              "unsolvable", stats)
        if returncode in _INCOMPLETE:
            return LiftedPlan(PlanStatus.UNSOLVABLE_WITHIN_HORIZON, None, "the search "
                              "finished without a plan (incomplete search or cost bound)", stats)
        if returncode in _OUT_OF_RESOURCES:
            return LiftedPlan(PlanStatus.TIMEOUT, None, f"Fast Downward ran out of time or "
                              f"memory (exit {returncode})", stats)
        tail = "\n".join(output.strip().splitlines()[-8:])
        return LiftedPlan(PlanStatus.ERROR, None, f"Fast Downward failed (exit {returncode}): "
                          f"{tail}", stats)


def _strip_costs(effect):
    from ..pddl.model import AndEffect, ForAllEffect, IncreaseCost, When

    if isinstance(effect, AndEffect):
        return AndEffect(tuple(_strip_costs(e) for e in effect.effects
                               if not isinstance(e, IncreaseCost)))
    if isinstance(effect, When):
        return When(effect.condition, _strip_costs(effect.effect))
    if isinstance(effect, ForAllEffect):
        return ForAllEffect(effect.variables, _strip_costs(effect.effect))
    return AndEffect(()) if isinstance(effect, IncreaseCost) else effect


def _without_costs(domain: Domain) -> Domain:
    """``domain`` with its ``(increase (total-cost) ...)`` effects removed."""
    from dataclasses import replace

    return replace(domain, actions=tuple(replace(a, effect=_strip_costs(a.effect))
                                         for a in domain.actions))


def _check_integer_costs(domain: Domain, problem: Problem) -> None:
    """Fast Downward reads integer costs only (its translator failed on 2.5 and ended the
    run with exit 3); the other backends take any non-negative cost the reader accepts, so
    this backend says so before it starts."""
    from ..pddl.model import AndEffect, ForAllEffect, IncreaseCost, When

    def fractional(value: float) -> bool:
        return not float(value).is_integer()

    for term, value in problem.init_numeric:
        if fractional(value):
            raise PlannerError(f"Fast Downward takes integer costs only, but the problem sets "
                               f"({' '.join((term.name, *term.args))}) to {value:g}; use "
                               "another planner (--planner auto) or scale the costs")
    for action in domain.actions:
        stack = [action.effect]
        while stack:
            effect = stack.pop()
            if isinstance(effect, AndEffect):
                stack.extend(effect.effects)
            elif isinstance(effect, (When, ForAllEffect)):
                stack.append(effect.effect)
            elif isinstance(effect, IncreaseCost) and isinstance(effect.amount, (int, float)) \
                    and fractional(effect.amount):
                raise PlannerError(f"Fast Downward takes integer costs only, but action "
                                   f"{action.name!r} costs {effect.amount:g}; use another "
                                   "planner (--planner auto) or scale the costs")


def _run(command: list[str], folder: Path, timeout: float | None) -> tuple[int, str, bool]:
    """Run in a new process group; on timeout kill the whole group (translator, search)."""
    proc = subprocess.Popen(command, cwd=folder, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        output, _ = proc.communicate(timeout=timeout)
        return proc.returncode, output, False
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        output, _ = proc.communicate()
        return proc.returncode, output or "", True


def _plan_file(folder: Path) -> str | None:
    single = folder / "plan"
    if single.is_file():
        return single.read_text(encoding="utf-8")
    numbered = sorted(folder.glob("plan.*"), key=lambda p: int(p.suffix[1:] or 0))
    return numbered[-1].read_text(encoding="utf-8") if numbered else None


def _parse_plan(text: str) -> tuple[tuple[str, tuple[str, ...]], ...]:
    steps = []
    for line in text.splitlines():
        line = line.split(";", 1)[0].strip()
        if line:
            name, *args = line.strip("()").lower().split()
            steps.append((name, tuple(args)))
    return tuple(steps)


_STAT_PATTERNS = {
    "expanded": re.compile(r"Expanded (\d+) state"),
    "translator_time_s": re.compile(r"Done! \[([\d.]+)s CPU"),
    "fd_search_time_s": re.compile(r"Search time: ([\d.]+)s"),
}


def _output_stats(output: str) -> dict[str, float]:
    stats: dict[str, float] = {}
    for key, pattern in _STAT_PATTERNS.items():
        found = pattern.findall(output)
        if found:
            stats[key] = float(found[-1])
    return stats


def fd_planner(bound: int | None = None, memory_limit_mb: int | None = None,
               invariant_time_limit: float | None = None) -> FastDownwardPlanner:
    return FastDownwardPlanner("coast", bound, memory_limit_mb, invariant_time_limit)


def fd_lama_planner(memory_limit_mb: int | None = None,
                    invariant_time_limit: float | None = None) -> FastDownwardPlanner:
    return FastDownwardPlanner("lama-first", None, memory_limit_mb, invariant_time_limit)
