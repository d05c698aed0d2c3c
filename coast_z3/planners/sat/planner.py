"""SAT/SMT planning with an incremental horizon on one persistent solver.

Step ``k``'s clauses are added once; the goal at a horizon is an assumption literal, so clauses
the solver learned at horizon ``h`` keep pruning at ``h + 1``. Schedules: ``linear`` (every
horizon 0, 1, 2, ...) and ``geometric`` (horizons grow by a factor, Rintanen's observation that
skipping many short unsatisfiable horizons pays; a plan found at a longer horizon is no longer,
since steps may be empty).

A :class:`SatSession` is one task on one live solver. The planner keeps the session of the
last task it was given, so the refinement loop's repeated ``solve(task, constraints)`` calls
only ground and add the constraints that are new, retire the ones that are gone, and skip the
horizons an earlier call proved unsatisfiable under a subset of today's constraints (the
unsat core says which subset).
"""

from __future__ import annotations

import enum
import math
import time
from collections.abc import Sequence
from typing import Any, NamedTuple

from ...constraints.grounding import (
    ConstraintGrounder,
    GroundBefore,
    GroundConstraint,
    GroundInvariant,
)
from ...constraints.model import Constraint, ConstraintSet, Z3Callback
from ...errors import PlannerError
from ...pddl.invariants import mutex_groups
from ...pddl.task import GroundTask
from ..base import PlanResult, PlanStatus
from .bounds import goal_layer
from .constraint_clauses import ConstraintClauses, ConstraintEmitter, describe
from .encoding import Encoding, EncodingTimeout
from .guide import GreedyGuide
from .postprocess import PlanChecker, eliminate_actions
from .solvers import SOLVERS, check_z3_params


class Outcome(enum.Enum):
    """How a horizon search ended."""

    SAT = "sat"  # a plan at the horizon searched
    UNSAT = "unsat"  # no horizon up to the maximum has a plan
    TIMEOUT = "timeout"  # the deadline came first
    BUDGET = "budget"  # the conflict budget was spent first (deterministic, unlike time)


class Search(NamedTuple):
    """A horizon search's result: the outcome, the horizon it ended at, solver calls and
    the conflicts they met."""

    outcome: Outcome
    horizon: int
    calls: int
    conflicts: int = 0


def horizons(schedule: str, max_horizon: int, rate: float = 1.4, start: int = 1):
    """The horizons a schedule tries, always ending with ``max_horizon``."""
    if schedule == "linear":
        yield from range(0, max_horizon + 1)
        return
    if schedule != "geometric":
        raise ValueError(f"unknown horizon schedule {schedule!r}; use 'linear', 'geometric' "
                         "or 'interleaved'")
    yield 0
    h = float(start)
    last = 0
    while last < max_horizon:
        nxt = min(max_horizon, max(last + 1, math.ceil(h)))
        yield nxt
        last = nxt
        h *= rate


class _Active:
    """A constraint switched on in a session: its tracking literal and clause emitter.
    ``emitted`` is False for a *lazy* constraint whose clauses are not in the solver yet."""

    def __init__(self, constraint: Constraint | Z3Callback, track: int,
                 emitter: ConstraintEmitter | None, emitted: bool = True) -> None:
        self.constraint = constraint
        self.track = track
        self.emitter = emitter
        self.emitted = emitted
        self._checker: PlanChecker | None = None

    def checker(self, task: GroundTask) -> PlanChecker:
        if self._checker is None:
            assert self.emitter is not None
            self._checker = PlanChecker(task, [self.emitter.c])
        return self._checker


class SatSession:
    """One ground task encoded on one persistent solver, with constraints that come and go."""

    def __init__(self, task: GroundTask, solver: str = "z3", encoding: str = "exists",
                 mutexes: bool = True, context=None, symmetry: bool = True,
                 deadline: float | None = None,
                 z3_params: dict[str, int | bool | str] | None = None) -> None:
        self.task = task
        t0 = time.perf_counter()
        self.groups = mutex_groups(task) if mutexes else ()
        self.invariant_time_s = time.perf_counter() - t0
        self.encoding = Encoding(task, encoding, self.groups, symmetry=symmetry,
                                 deadline=deadline)
        if solver == "z3":
            self.solver = SOLVERS[solver](context=context, params=z3_params)
        else:
            self.solver = SOLVERS[solver]()
        self.solver_name = solver
        self.helper = ConstraintClauses(self.encoding)
        self.active: dict[str, _Active] = {}
        self.clauses = 0
        self.encode_s = 0.0
        self._goals: dict[int, int] = {}
        # horizon -> unsat cores, as tracking literals: a literal names one activation of a
        # constraint, so a constraint re-added with other content under the same id is new
        self._unsat: dict[int, list[frozenset[int]]] = {}
        self._track_ids: dict[int, str] = {}
        self.source: str | None = None
        self._grounder: ConstraintGrounder | None = None
        self.solved = False  # any solve yet: constraints known before the first are lazy
        self._bound: int | None = None
        self._bound_known = False
        self.activations = 0  # lazy constraints a plan broke, emitted then
        self._plans: dict[int, list[int]] = {}  # horizon -> plan of its last satisfiable call
        self.guide_expansions = 0
        self.plans_taken = 0  # guide plans taken without a solver call (take)
        t0 = time.perf_counter()
        self._add(self.encoding.initial())
        self.encode_s += time.perf_counter() - t0

    @property
    def lower_bound(self) -> int | None:
        """No plan is shorter than this (the goal's layer in the delete relaxation, see
        :mod:`.bounds`); None when the relaxation never reaches the goal."""
        if not self._bound_known:  # lazily: a 10k-action task pays it only when solved
            self._bound, self._bound_known = goal_layer(self.task), True
        return self._bound

    @property
    def unreachable(self) -> bool:
        cv = self.encoding.constant_value
        return any(cv.get(f) is False for f in self.task.goal_pos) or any(
            cv.get(f) is True for f in self.task.goal_neg)

    def _add(self, clauses: list[list[int]]) -> None:
        self.solver.add(clauses, self.encoding.vars.count)
        self.clauses += len(clauses)

    # ------------------------------------------------------------------ constraints
    def sync(self, constraints: ConstraintSet | None) -> tuple[int, int]:
        """Make the active constraints equal to ``constraints``; returns (added, removed)."""
        wanted: dict[str, Constraint | Z3Callback] = {}
        if constraints is not None:
            self.source = constraints.source
            every: tuple[Constraint | Z3Callback, ...] = (*constraints.constraints,
                                                          *constraints.callbacks)
            for c in every:
                wanted[c.id] = c
        removed = [cid for cid, act in self.active.items()
                   if cid not in wanted or not _same(act.constraint, wanted[cid])]
        for cid in removed:
            self.remove(cid)
        added = 0
        for cid, c in wanted.items():
            if cid not in self.active:
                self.add(c, lazy=not self.solved)
                added += 1
        return added, len(removed)

    def add(self, constraint: Constraint | Z3Callback, lazy: bool = False) -> None:
        """Switch ``constraint`` on. ``lazy``: ground it now but emit its clauses only when a
        plan breaks it (:meth:`solve` checks every plan against the lazy ones). Why: a
        constraints file mostly forbids what the planner would not do anyway (the corridor
        rule on an open shelf), and its clauses then only slow the solver down; a learned
        block, added after the plan that broke it, is emitted at once (``sync`` makes the
        constraints known before the first solve lazy, later ones eager)."""
        if constraint.id in self.active:
            raise ValueError(f"constraint {constraint.id!r} is already active")
        t0 = time.perf_counter()
        track = self.encoding.vars.new()
        emitter = None
        if isinstance(constraint, Z3Callback):
            if self.solver_name != "z3":
                raise PlannerError(f"constraint {constraint.id}: raw Z3 callbacks need the z3 "
                                   f"backend, not {self.solver_name}")
            self.active[constraint.id] = _Active(constraint, track, None)
            self._add([])  # declare the tracking variable
            for t in range(self.encoding.horizon):
                self._callback(constraint, track, t)
        else:
            if self._grounder is None or self._grounder.source != self.source:
                self._grounder = ConstraintGrounder(self.task, self.source)
            emitter = ConstraintEmitter(self.helper, self._grounder.ground(constraint), track)
            self.active[constraint.id] = _Active(constraint, track, emitter, emitted=not lazy)
            if not lazy:
                self._emit(emitter)
        self._track_ids[track] = constraint.id
        self.encode_s += time.perf_counter() - t0

    def _emit(self, emitter: ConstraintEmitter) -> None:
        """A declarative constraint's clauses for every step encoded so far."""
        clauses: list[list[int]] = []
        for t in range(self.encoding.horizon + 1):
            emitter.state(t, clauses)
            if t < self.encoding.horizon:
                emitter.transition(t, clauses)
        self._add(clauses)

    def _broken(self, horizon: int) -> list[_Active]:
        """The lazy constraints that the plan found at ``horizon`` breaks (checked on its
        linearisation, in every intermediate state: that is the plan returned)."""
        lazy = [act for act in self.active.values() if not act.emitted]
        if not lazy:
            return []
        plan = self.plan(horizon)
        states = [self.task.initial_state()]
        for a in plan:
            states.append(self.task.apply(self.task.actions[a], states[-1]))
        return [act for act in lazy if not act.checker(self.task).ok(plan, states)]

    def remove(self, constraint_id: str) -> None:
        act = self.active.pop(constraint_id)
        self._add([[-act.track]])  # retired for good: its clauses are satisfied from now on

    def _callback(self, constraint: Z3Callback, track: int, t: int) -> None:
        import z3

        view = _Z3View(self, t)
        try:
            expr = constraint.function(t, view)
        except Exception as exc:
            raise PlannerError(f"raw Z3 constraint {constraint.id} (line {constraint.line}) "
                               f"raised {type(exc).__name__}: {exc}") from exc
        if isinstance(expr, bool):
            expr = z3.BoolVal(expr, self.solver.ctx)
        if not isinstance(expr, z3.BoolRef) or expr.ctx != self.solver.ctx:
            raise PlannerError(f"raw Z3 constraint {constraint.id} must return a z3 Boolean "
                               f"built from v.fact(...) / v.action(...), got {expr!r}")
        self.solver.add_expr(z3.Or(z3.Not(self.solver.boolean(track)), expr))

    # ------------------------------------------------------------------ horizon
    def extend_to(self, horizon: int, deadline: float | None = None) -> bool:
        """Encode the steps up to ``horizon``; False when ``deadline`` came first (a large
        task's steps take seconds each to encode: COAST's Shelf rewrite, 10k actions, ran
        past its limit by minutes encoding before its first solver call)."""
        t0 = time.perf_counter()
        while self.encoding.horizon < horizon:
            if deadline is not None and time.monotonic() > deadline:
                self.encode_s += time.perf_counter() - t0
                return False
            clauses = self.encoding.extend()
            t = self.encoding.horizon - 1
            for act in self.active.values():
                if act.emitter is not None and act.emitted:
                    act.emitter.transition(t, clauses)
                    act.emitter.state(t + 1, clauses)
            self._add(clauses)
            for act in self.active.values():
                if act.emitter is None:
                    self._callback(act.constraint, act.track, t)  # type: ignore[arg-type]
        self.encode_s += time.perf_counter() - t0
        return True

    def goal(self, horizon: int) -> int:
        g = self._goals.get(horizon)
        if g is None:
            g, clauses = self.encoding.goal(horizon)
            self._add(clauses)
            self._goals[horizon] = g
        return g

    def symmetry_on(self) -> bool:
        """Is the symmetry-breaking literal assumed under today's constraints? Only once a
        declarative constraint is emitted (measured: the corridor-constrained long shelf
        tasks 1.9x faster with it, unconstrained blocksworld-12 1.35x slower), and not with
        an ordering constraint (dropping an inverse pair may drop its first action), a
        transition invariant (moving empty steps changes which states repeat) or a raw Z3
        callback (opaque)."""
        if not self.encoding.symmetry:
            return False
        emitted = False
        for act in self.active.values():
            if act.emitter is None or not _symmetry_safe(act.emitter.c, self.helper):
                return False
            emitted = emitted or act.emitted
        return emitted

    def _active_tracks(self) -> set[int]:
        tracks = {act.track for act in self.active.values()}
        if self.symmetry_on():
            tracks.add(self.encoding.symmetry)  # cores may name it: see solve
        return tracks

    def known_unsat(self, horizon: int) -> bool:
        tracks = self._active_tracks()
        return any(core <= tracks for core in self._unsat.get(horizon, ()))

    def solve(self, horizon: int, deadline: float | None,
              conflicts: int | None = None, fixed: Sequence[int] = ()) -> bool | None:
        """Is there a plan of ``horizon`` steps under the active constraints? A plan that
        breaks a lazy constraint emits that constraint and asks again (at most once per
        lazy constraint), so True means a plan that keeps them all. ``fixed``: literals
        assumed as well (a guide's actions); an unsat answer under them proves nothing
        about the horizon, so it is not recorded."""
        self.solved = True
        if not self.extend_to(horizon, deadline):
            return None
        goal = self.goal(horizon)
        while True:
            tracks = [act.track for act in self.active.values() if act.emitted]
            symmetry = self.encoding.symmetry if self.symmetry_on() else 0
            if symmetry:
                if not self.encoding.symmetry_started:
                    t0 = time.perf_counter()
                    self._add(self.encoding.start_symmetry())
                    self.encode_s += time.perf_counter() - t0
                tracks.append(symmetry)
            try:
                answer = self.solver.solve([goal, *tracks, *fixed], deadline, conflicts)
            except PlannerError as exc:  # a raw callback's terms (Z3Solver.solve): name them
                raw = [act.constraint for act in self.active.values()
                       if isinstance(act.constraint, Z3Callback)]
                names = ", ".join(f"{c.id} (line {c.line})" for c in raw) or "none"
                raise PlannerError(f"raw Z3 constraints {names}: {exc}") from exc
            self._plans.pop(horizon, None)
            if answer is False and not fixed:
                failed = set(self.solver.failed_assumptions())
                # the symmetry literal stays in the core: without it the horizon may be sat
                core = frozenset(v for v in failed if v in self._track_ids or v == symmetry)
                self._unsat.setdefault(horizon, []).append(core)
            if not answer:
                return answer
            broken = self._broken(horizon)
            if not broken:
                return True
            t0 = time.perf_counter()
            for act in broken:
                act.emitted = True
                self._emit(act.emitter)  # type: ignore[arg-type]
                self.activations += 1
            self.encode_s += time.perf_counter() - t0

    def guide(self, max_evaluations: int, deadline: float | None = None) -> list[int] | None:
        """A greedy plan under the active declarative constraints, lazy ones included (see
        :mod:`.guide`), or None within ``max_evaluations``; raw Z3 callbacks are not seen by
        it (the solver still enforces them)."""
        grounded = [act.emitter.c for act in self.active.values() if act.emitter is not None]
        guide = GreedyGuide(self.task, grounded, self.helper.simplify)
        plan = guide.search(max_evaluations, deadline)
        self.guide_expansions += guide.expansions
        return plan

    def take(self, plan: list[int]) -> bool:
        """Take a plan found outside the solver (the guide's) as the plan at its length, with
        no solver call, when every active constraint can be evaluated on it (no raw Z3
        callback) and it keeps them all; True when taken. Why: the check that the solver
        would make, at that horizon with the plan's actions assumed, proves nothing more for
        declarative constraints (the plan checker evaluates exactly what their clauses say on
        a plan of one action a step), and it cost as much as the search before it: the
        horizons up to the plan's length encoded, and on Z3 their clauses loaded and
        internalised (~0.13 s of 0.5 s on shelf-long-8-4, docs/benchmarks.md session 10)."""
        checker = self.checker()
        if checker.opaque:
            return False
        task = self.task
        states = [task.initial_state()]
        for a in plan:
            if not task.applicable(task.actions[a], states[-1]):
                return False
            states.append(task.apply(task.actions[a], states[-1]))
        if not task.goal_reached(states[-1]) or not checker.ok(plan, states):
            return False
        self._plans[len(plan)] = list(plan)
        self.plans_taken += 1
        return True

    def set_phases(self, plan: list[int]) -> None:
        """The solver's phases at the steps of ``plan`` (a sequential plan, one action a
        step): its actions true, every other action false, the facts of its states."""
        self.extend_to(len(plan))
        task, steps = self.task, self.encoding.steps
        lits: list[int] = []
        state = task.initial_state()
        for t in range(len(plan) + 1):
            for f, v in enumerate(steps[t].facts):
                if v:
                    lits.append(v if f in state else -v)
            if t < len(plan):
                for i, v in enumerate(steps[t].actions):
                    if v:
                        lits.append(v if i == plan[t] else -v)
                state = task.apply(task.actions[plan[t]], state)
        self.solver.set_phases(lits)

    def plan_literals(self, plan: list[int], deadline: float | None = None
                      ) -> list[int] | None:
        """The action variables of a sequential plan, one action a step from step 0 (None
        when ``deadline`` came before its steps were encoded)."""
        if not self.extend_to(len(plan), deadline):
            return None
        return [self.encoding.steps[t].actions[a] for t, a in enumerate(plan)]

    def last_core(self, horizon: int) -> list[str]:
        tracks = self._active_tracks()
        cores = [c for c in self._unsat.get(horizon, ()) if c <= tracks]
        if not cores:
            return []
        return sorted(self._track_ids[v] for v in min(cores, key=len) if v in self._track_ids)

    def checker(self) -> PlanChecker:
        """Checks a sequential plan against the active declarative constraints (raw Z3
        callbacks cannot be evaluated outside the solver: with any, nothing is dropped)."""
        grounded = []
        for act in self.active.values():
            if act.emitter is None:
                return PlanChecker(self.task, (), opaque=True)
            grounded.append(act.emitter.c)
        return PlanChecker(self.task, grounded)

    def helper_index(self) -> dict[tuple[str, tuple[str, ...]], int]:
        """(action name, args) -> action index, for raw Z3 callbacks."""
        index = getattr(self, "_action_index", None)
        if index is None:
            index = {(a.name, a.args): i for i, a in enumerate(self.task.actions)}
            self._action_index = index
        return index

    def plan(self, horizon: int) -> list[int]:
        """The linearised plan of the last satisfiable call at ``horizon``."""
        plan = self._plans.get(horizon)
        if plan is None:
            true = self.solver.true_among(self.encoding.action_variables(horizon))
            plan = self._plans[horizon] = self.encoding.decode(true, horizon)
        return plan


def _symmetry_safe(c: GroundConstraint, helper: ConstraintClauses) -> bool:
    if isinstance(c, GroundBefore):
        return False
    if isinstance(c, GroundInvariant):
        return not any(helper.reads_next(x) for x in c.formulas)
    return True


def _same(a: Constraint | Z3Callback, b: Constraint | Z3Callback) -> bool:
    if isinstance(a, Z3Callback) or isinstance(b, Z3Callback):
        return type(a) is type(b) and a.function is b.function  # type: ignore[union-attr]
    return a == b


class _Z3View:
    """What a raw Z3 callback sees at step ``t``: facts at t (and t + 1) and actions at t."""

    def __init__(self, session: SatSession, t: int) -> None:
        self._s = session
        self.step = t

    def _fact(self, t: int, predicate: str, args: tuple[str, ...]):
        import z3

        from ...pddl.model import Atom

        atom = Atom(predicate.lower(), tuple(a.lower() for a in args))
        task, ctx = self._s.task, self._s.solver.ctx
        f = task.fact_id(atom)
        if f is None:
            return z3.BoolVal(atom in task.static_atoms, ctx)
        constant = self._s.encoding.constant_value.get(f)
        if constant is not None:
            return z3.BoolVal(constant, ctx)
        return self._s.solver.boolean(self._s.encoding.steps[t].facts[f])

    def fact(self, predicate: str, *args: str):
        """The fact in the state of this step."""
        return self._fact(self.step, predicate, args)

    def next_fact(self, predicate: str, *args: str):
        """The fact in the state after this step."""
        return self._fact(self.step + 1, predicate, args)

    def action(self, name: str, *args: str):
        """The ground action taken at this step (False if the task has no such action)."""
        import z3

        key = (name.lower(), tuple(a.lower() for a in args))
        index = self._s.helper_index().get(key)
        if index is None:
            return z3.BoolVal(False, self._s.solver.ctx)
        return self._s.solver.boolean(self._s.encoding.steps[self.step].actions[index])


class SatPlanner:
    """The ``z3`` and ``pysat`` backends: same encodings, different solvers."""

    def __init__(self, solver: str = "z3", encoding: str = "exists", schedule: str = "interleaved",
                 max_horizon: int = 200, mutexes: bool = True, step: int = 5,
                 symmetry: bool = True, guide: bool = True,
                 z3_params: dict[str, int | bool | str] | None = None) -> None:
        if solver not in SOLVERS:
            raise ValueError(f"unknown SAT solver {solver!r}; use one of {sorted(SOLVERS)}")
        if encoding not in ("seq", "exists"):
            raise ValueError(f"unknown encoding {encoding!r}; use 'seq' or 'exists'")
        if max_horizon < 0:
            raise ValueError("max_horizon must be >= 0")
        if step < 1:
            raise ValueError("step must be >= 1")
        if z3_params is not None and solver != "z3":
            raise ValueError(f"z3_params are for the z3 backend, not {solver}")
        if z3_params:
            check_z3_params(z3_params)
        # Z3's SAT-core parameters for this planner's solvers; None: Z3Solver.PARAMS
        self.z3_params = z3_params
        self.step = step
        self.name = solver
        self.solver_name = solver
        self.encoding = encoding
        self.schedule = schedule
        self.max_horizon = max_horizon
        self.use_mutexes = mutexes
        self.symmetry = symmetry
        # the greedy guide of the interleaved schedule (.guide): bounded in expansions (the
        # same on any machine) and in seconds (a task of 10k actions expands slowly)
        self.guide = guide
        # work = heuristic evaluations x ground actions (each evaluation explores them all):
        # the long shelf tasks need 300-420 evaluations of 192-216 actions (30-50 ms);
        # blocksworld-16, where greedy search needs thousands, gives up after ~0.1 s
        self.guide_work = 250_000
        self.guide_seconds = 1.0
        # a guide plan that keeps every declarative constraint is the plan (SatSession.take);
        # False: the solver checks it at its horizon with its actions assumed (as with raw
        # Z3 callbacks, which only the solver can evaluate)
        self.take_guided = True
        # no solver call below the goal's layer in the delete relaxation (.bounds)
        self.use_lower_bound = True
        self.round_budget = 4000  # interleaved: conflicts of the first open horizon a round
        self.session: SatSession | None = None
        self._context = None
        if schedule != "interleaved":
            list(horizons(schedule, 1))  # validate the schedule name now, not mid-search

    def session_for(self, task: GroundTask, deadline: float | None = None
                    ) -> tuple[SatSession, bool]:
        """The live session of ``task`` (kept from the last call) or a new one, built by
        ``deadline`` (:class:`EncodingTimeout` otherwise)."""
        if self.session is not None and self.session.task is task:
            return self.session, True
        if self.solver_name == "z3" and self._context is None:
            import z3

            self._context = z3.Context()  # shared by this planner's sessions, one per task
        self.session = None  # a session cut short by the deadline is not kept
        self.session = SatSession(task, self.solver_name, self.encoding, self.use_mutexes,
                                  context=self._context, symmetry=self.symmetry,
                                  deadline=deadline, z3_params=self.z3_params)
        return self.session, False

    def solve(self, task: GroundTask, constraints: ConstraintSet | None = None, *,
              deadline: float | None = None, seed: int = 0,
              conflict_budget: int | None = None) -> PlanResult:
        """Plan ``task`` under ``constraints``. ``conflict_budget``: stop (status timeout,
        ``stats["budget_spent"]``) once the solver calls met that many conflicts in all
        (a call never gets more than is left); unlike ``deadline`` it ends at the same point
        on any machine and load."""
        del seed  # the encodings and both solvers are deterministic
        if constraints is not None and not isinstance(constraints, ConstraintSet):
            raise TypeError("constraints must be a ConstraintSet (see coast_z3.constraints)")
        start = time.perf_counter()
        try:
            session, reused = self.session_for(task, deadline)
        except EncodingTimeout as timeout:
            return PlanResult(PlanStatus.TIMEOUT, reason=str(timeout),
                              stats={"encoding": self.encoding, "solver": self.solver_name})
        encode_before, calls = session.encode_s, 0
        added, removed = session.sync(constraints)
        stats: dict[str, Any] = {"encoding": self.encoding, "solver": self.solver_name,
                                 "schedule": self.schedule, "mutex_groups": len(session.groups),
                                 "invariant_time_s": 0.0 if reused else session.invariant_time_s,
                                 "reused_session": reused, "constraints": len(session.active),
                                 "constraints_added": added, "constraints_removed": removed}
        activations_before = session.activations
        if session.unreachable:
            return PlanResult(PlanStatus.UNSOLVABLE, reason="the goal is unreachable even when "
                              "delete effects are ignored (relaxed reachability)", stats=stats)
        t0 = time.perf_counter()
        search = self._interleaved if self.schedule == "interleaved" else self._in_order
        outcome, horizon, calls, conflicts = search(session, deadline, conflict_budget)
        solve_s = time.perf_counter() - t0
        stats["conflicts"] = conflicts
        stats["budget_spent"] = outcome is Outcome.BUDGET
        stats.update(variables=session.encoding.vars.count, solver_calls=calls,
                     symmetry=session.symmetry_on(), guide_expansions=session.guide_expansions,
                     guide_plans_taken=session.plans_taken,
                     lower_bound=session.lower_bound,
                     constraints_emitted=sum(a.emitted for a in session.active.values()),
                     lazy_activations=session.activations - activations_before)
        if outcome is Outcome.SAT:
            t0 = time.perf_counter()
            found = session.plan(horizon)
            stats["extract_time_s"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            kept = eliminate_actions(task, found, session.checker())
            stats["eliminate_time_s"] = time.perf_counter() - t0
            stats["eliminated_actions"] = len(found) - len(kept)
            plan = tuple(task.actions[a] for a in kept)
            stats.update(horizon=horizon, clauses=session.clauses,
                         encode_time_s=session.encode_s - encode_before,
                         solve_time_s=solve_s, search_time_s=time.perf_counter() - start)
            cost = (sum(a.cost for a in plan) if task.uses_costs else float(len(plan)))
            return PlanResult(PlanStatus.SOLVED, plan, cost,
                              reason=f"plan of {len(plan)} action(s) at horizon {horizon}",
                              stats=stats)
        diagnostics: dict[str, Any] = {}
        if outcome is Outcome.TIMEOUT:
            status, reason = PlanStatus.TIMEOUT, f"time limit reached at horizon {horizon}"
        elif outcome is Outcome.BUDGET:
            status = PlanStatus.TIMEOUT
            reason = f"conflict budget of {conflict_budget} spent at horizon {horizon}"
        else:
            status = PlanStatus.UNSOLVABLE_WITHIN_HORIZON
            core = session.last_core(self.max_horizon)
            records = [describe(session.active[cid].constraint) for cid in core]
            diagnostics = {"horizon": self.max_horizon, "conflicting_constraints": records}
            # the horizon is a bound on the plan length, not a proof: say so in the reason
            bound = (f"no plan of up to {self.max_horizon} steps (the horizon: a bound on the "
                     "plan length, not a proof that none exists)")
            if records:
                reason = f"{bound} under the constraints {', '.join(core)} (unsat core)"
            else:
                reason = f"{bound}, even without constraints"
        stats.update(horizon=session.encoding.horizon, clauses=session.clauses,
                     encode_time_s=session.encode_s - encode_before, solve_time_s=solve_s,
                     search_time_s=time.perf_counter() - start)
        return PlanResult(status, reason=reason, stats=stats, diagnostics=diagnostics)

    def _in_order(self, session: SatSession, deadline: float | None,
                  conflict_budget: int | None = None) -> Search:
        """Linear or geometric: one horizon after the other, each to its answer (or, with
        ``conflict_budget``, with what is left of it)."""
        calls = 0
        horizon = 0
        start = session.solver.conflicts()
        low = (session.lower_bound or 0) if self.use_lower_bound else 0
        for horizon in horizons(self.schedule, self.max_horizon):
            if horizon < low or session.known_unsat(horizon):
                continue  # below the relaxed goal layer: no plan that short
            spent = session.solver.conflicts() - start
            if deadline is not None and time.monotonic() > deadline:
                return Search(Outcome.TIMEOUT, horizon, calls, spent)
            left = None if conflict_budget is None else conflict_budget - spent
            if left is not None and left <= 0:
                return Search(Outcome.BUDGET, horizon, calls, spent)
            answer = session.solve(horizon, deadline, left)
            calls += 1
            if answer is None:
                spent = session.solver.conflicts() - start
                out = (Outcome.BUDGET if conflict_budget is not None
                       and spent >= conflict_budget else Outcome.TIMEOUT)
                return Search(out, horizon, calls, spent)
            if answer:
                return Search(Outcome.SAT, horizon, calls, session.solver.conflicts() - start)
        return Search(Outcome.UNSAT, horizon, calls, session.solver.conflicts() - start)

    def _interleaved(self, session: SatSession, deadline: float | None,
                     conflict_budget: int | None = None) -> Search:
        """Rintanen's algorithm B on one solver: several horizons (0, s, 2s, ...) are open at
        once and share the effort, horizon of rank i getting a conflict budget of
        ``budget * gamma**i`` per round. A hard unsatisfiable horizon then no longer blocks
        an easy satisfiable one further out, and everything learned on one horizon's
        clauses helps the others (they share the solver)."""
        step, window, gamma, budget = self.step, 8, 0.8, self.round_budget
        # every horizon below one step (short plans stay short), then every step-th one
        candidates = sorted(set(range(0, min(step, self.max_horizon + 1)))
                            | set(range(0, self.max_horizon + 1, step)))
        if candidates[-1] != self.max_horizon:
            candidates.append(self.max_horizon)
        pending = [h for h in candidates if not session.known_unsat(h)]
        # below the relaxed goal layer (.bounds) a horizon closes without a solver call; it
        # keeps its rank in the first round, so the others' budgets stay as they were (the
        # horizons dropped from the window instead: blocksworld-16/20 1.06-1.26x slower)
        low = (session.lower_bound or 0) if self.use_lower_bound else 0
        # the guide only where steps hold one action anyway: elsewhere (gripper, logistics
        # with ∃-step) its sequential plan needs a horizon 3x the parallel one (gripper-20:
        # 77 steps at horizon 77, against 61 at horizon 25 without it)
        guided = not (self.guide and session.encoding.sequential)
        calls = 0
        last = 0
        start = session.solver.conflicts()
        while pending:
            for rank, horizon in enumerate(list(pending[:window])):
                if horizon < low:
                    pending.remove(horizon)
                    continue
                spent = session.solver.conflicts() - start
                if deadline is not None and time.monotonic() > deadline:
                    return Search(Outcome.TIMEOUT, horizon, calls, spent)
                conflicts = max(min(200, budget), int(budget * gamma ** rank))
                if conflict_budget is not None:
                    if spent >= conflict_budget:
                        return Search(Outcome.BUDGET, horizon, calls, spent)
                    conflicts = min(conflicts, conflict_budget - spent)
                last = horizon
                answer = session.solve(horizon, deadline, conflicts)
                calls += 1
                if answer:
                    return Search(Outcome.SAT, horizon, calls,
                                  session.solver.conflicts() - start)
                if answer is False:
                    pending.remove(horizon)
                elif not guided and (conflict_budget is None or conflict_budget
                                     > session.solver.conflicts() - start):
                    # the first horizon that ran out of its budget: the task is hard enough
                    # for a greedy plan to pay (see .guide); easy ones never get here. Why
                    # not sooner, with a smaller first budget: that changed the schedule of
                    # the tasks where the guide fails, and blocksworld-20 took 1.9x longer
                    guided = True
                    left = (None if conflict_budget is None
                            else conflict_budget - (session.solver.conflicts() - start))
                    taken = session.plans_taken
                    found = self._guided(session, deadline, left)
                    if found is not None:
                        calls += session.plans_taken == taken  # a solver call, not taken
                        if found[1]:
                            return Search(Outcome.SAT, found[0], calls,
                                          session.solver.conflicts() - start)
                        if found[0] not in pending and not session.known_unsat(found[0]):
                            pending.append(found[0])  # searched from now on, phases set
                            pending.sort()
        return Search(Outcome.UNSAT, last, calls, session.solver.conflicts() - start)

    def _guided(self, session: SatSession, deadline: float | None,
                conflicts: int | None = None) -> tuple[int, bool | None] | None:
        """A greedy plan, taken as it is when it keeps every declarative constraint
        (:meth:`SatSession.take`); with a raw Z3 callback active (or ``take_guided`` off),
        a solve at its length with its actions assumed, where the solver checks it against
        every clause by propagation. The (horizon, answer), or None when the greedy search
        found no plan. When the check fails the plan becomes the solver's phases and its
        horizon one of the schedule's.
        Why assumptions rather than phases alone: Z3's SAT core does not follow initial
        values closely (the long shelf tasks: 1,600-4,000 conflicts at the plan's horizon
        with phases, where CaDiCaL needed 8-300)."""
        limit = time.monotonic() + self.guide_seconds
        # (floor 20, not 100: COAST's Shelf rewrite, 10.8k actions, gets 23 evaluations)
        evaluations = max(20, self.guide_work // max(1, len(session.task.actions)))
        plan = session.guide(evaluations,
                             limit if deadline is None else min(deadline, limit))
        if plan is None or len(plan) > self.max_horizon or session.known_unsat(len(plan)):
            return None
        if self.take_guided and session.take(plan):
            return len(plan), True
        fixed = session.plan_literals(plan, deadline)
        if fixed is None:
            return None
        answer = session.solve(len(plan), deadline, min(1000, conflicts or 1000), fixed=fixed)
        if not answer:
            session.set_phases(plan)  # a raw Z3 callback refused it: a hint for the search
        return len(plan), answer


def z3_planner(encoding: str = "exists", schedule: str = "interleaved", max_horizon: int = 200,
               mutexes: bool = True, step: int = 5, symmetry: bool = True,
               guide: bool = True,
               z3_params: dict[str, int | bool | str] | None = None) -> SatPlanner:
    return SatPlanner("z3", encoding, schedule, max_horizon, mutexes, step, symmetry, guide,
                      z3_params=z3_params)


def pysat_planner(encoding: str = "exists", schedule: str = "interleaved", max_horizon: int = 200,
                  mutexes: bool = True, step: int = 5, symmetry: bool = True,
                  guide: bool = True) -> SatPlanner:
    return SatPlanner("pysat", encoding, schedule, max_horizon, mutexes, step, symmetry, guide)
