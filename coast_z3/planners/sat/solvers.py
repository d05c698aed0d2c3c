"""Incremental SAT back ends behind one small interface: Z3 and PySAT (CaDiCaL).

Both take clauses as DIMACS integer lists. Z3 receives them in bulk as DIMACS text (one
string per chunk, parsed in C: building ``z3.Or`` objects one by one from Python costs 15-30x
more, see NOTES.md) in a private ``z3.Context``, so solvers never share global state. Goals and,
later, constraints are passed as assumption literals, so everything the solver learns survives
from one horizon, or one replanning call, to the next.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any, Protocol

from ...errors import PlannerError

Clause = list[int]


class SatSolver(Protocol):
    name: str

    def add(self, clauses: Sequence[Clause], num_vars: int) -> None:
        """Add clauses over variables 1..num_vars (new variables are declared as needed)."""

    def solve(self, assumptions: Sequence[int], deadline: float | None,
              conflicts: int | None = None) -> bool | None:
        """True (sat), False (unsat under the assumptions) or None (the deadline or the
        conflict budget was reached first)."""

    def true_among(self, variables: Sequence[int]) -> set[int]:
        """Of ``variables``, those true in the last model."""

    def failed_assumptions(self) -> list[int]:
        """After an unsat answer: a subset of the assumptions that is already unsat."""

    def conflicts(self) -> int:
        """Conflicts met so far, over every solve call (a machine-independent measure of
        the search's work)."""

    def set_phases(self, literals: Sequence[int]) -> None:
        """Branch on each literal's variable with that sign first (a hint, not a clause:
        the solver is free to flip it), from the next solve on."""


def _remaining_ms(deadline: float | None) -> int | None:
    if deadline is None:
        return None
    return max(1, int((deadline - time.monotonic()) * 1000))


class Z3Solver:
    """Z3's incremental SAT core fed DIMACS text (a small chunk through the C API).

    Clauses go in as DIMACS (``Z3_solver_from_string`` reads it, and successive calls share
    the variables): 2.5x faster for Z3 to parse than the same clauses in SMT-LIB2, and the
    text is cheaper to build. A chunk of a few clauses on a large session goes through the
    C API instead, in the reader's own order (:meth:`_flush`). DIMACS variable ``n`` is the
    Z3 constant with the *integer* symbol ``n`` (printed ``k!n``), which is how assumptions,
    model reads and raw callbacks name it.

    Which Z3 solver (``core``): ``"fd"`` (the default) is ``SolverFor("QF_FD")``, Z3's SAT
    solver behind three rewriting layers (enumerations, pseudo-Boolean terms and bounded
    integers to bits) that re-read every clause at the next check. ``"sat"`` is the SAT
    solver on its own: Z3's API has no constructor for it, but ``SolverFor("QF_BV")`` makes a
    combined solver whose incremental half it is, and ``ignore_solver1`` sends every check
    there. The bare solver spends 20-30 % less time in Z3 on recorded planning sessions (whole
    z3 runs 0.86-0.91x at the median, docs/benchmarks.md, session 11), but the layers sort
    each clause's literals (positive ones first), so the two number their SAT variables in
    different orders and search differently: equal conflicts in total over 76 small and
    medium tasks, but up to 2.5x the conflicts on hard blocksworld ∃-step tasks
    (blocksworld-16 of the planner table 3.1 -> 6.4 s) and gripper-10 ∃-step 914 -> 5,601.
    Neither order is better in principle, but the planner table's rows may not get slower,
    so ``"fd"`` stays; ``"sat"`` is kept for that comparison
    (``benchmarks/sat_defaults.py --reference sat-core``).

    Integer or real variables in a raw callback end in a :class:`PlannerError` at the
    solver's first check: under the constraint's guard literal neither solver can take them
    (Z3: ``sat.giveup``), and Z3 would answer "unknown" at every horizon until the deadline.
    Booleans, ``z3.If`` sums compared with constants, ``z3.AtMost`` / ``z3.PbLe`` and
    bit-vectors are fine."""

    name = "z3"
    #: Parameters of Z3's SAT core set on every solver. At Z3's defaults every incremental
    #: check of the interleaved schedule (budgets of 200-4,000 conflicts) ran a 100-conflict
    #: "burst" and then simplified the whole clause database, so short calls paid a global
    #: simplification each. ``sat.burst_search=0`` with ``sat.simplify.delay=4000`` (one
    #: round's budget) keeps Z3's simplifications for long calls only: in one alternating
    #: run over the planner table no z3 row was more than 8 % slower, the long shelf and
    #: blocksworld-16/20 0.5-0.8x (docs/benchmarks.md, session 10). A 4,000-conflict burst
    #: alone was faster still on blocksworld-20 (0.49x) but gripper-10 ∃-step 1.44x slower
    #: (441 conflicts became 1,352); session 9's ``simplify.delay=1000`` (burst kept) made
    #: blocksworld-16/20 1.3-2.3x slower.
    PARAMS: dict[str, int | bool | str] = {"sat.burst_search": 0, "sat.simplify.delay": 4000}
    CORES = ("sat", "fd")
    DEFAULT_CORE = "fd"

    def __init__(self, core: str | None = None, context=None,
                 params: dict[str, int | bool | str] | None = None) -> None:
        import z3

        core = self.DEFAULT_CORE if core is None else core
        if core not in self.CORES:
            raise ValueError(f"unknown Z3 core {core!r}; choose from {', '.join(self.CORES)}")
        self._z3 = z3
        # a Z3 context costs ~1-13 ms to make: a planner passes one for all its solvers
        self.ctx = context if context is not None else z3.Context()
        self._params = dict(self.PARAMS if params is None else params)
        self.core = core
        self.solver = self._make(core)
        self.declared = 0
        self._model: Any = None  # a z3.ModelRef after a satisfiable solve
        self._core: list[int] = []
        self._bools: dict[int, object] = {}
        self._decls: dict[int, object] = {}  # variable -> raw func_decl pointer (ref held)
        self._bool_sort = None
        self._no_sorts = (z3.Sort * 0)()
        self._pending: list[int] = []  # DIMACS literals, each clause ended by 0
        self._count = 0  # clauses in _pending
        self._literal_asts: dict[int, Any] = {}  # DIMACS literal -> its Z3 term (pointer)

    def _make(self, core: str):
        z3 = self._z3
        solver = z3.SolverFor("QF_BV" if core == "sat" else "QF_FD", ctx=self.ctx)
        options = dict(self._params)
        if core == "sat":
            options["ignore_solver1"] = True
        if options:
            solver.set(**options)
        return solver

    def add(self, clauses: Sequence[Clause], num_vars: int) -> None:
        # buffered until the next solve: every from_string call costs ~2 ms on its own
        self.declared = max(self.declared, num_vars)
        pending = self._pending
        for clause in clauses:  # one flat list, joined once at the flush (30 % faster)
            pending.extend(clause)
            pending.append(0)
        self._count += len(clauses)

    #: Costs that decide how a chunk goes in (µs, measured in session 11): Z3's DIMACS reader
    #: makes one constant per variable up to the chunk's largest on every call (~0.35 each,
    #: so ten clauses for a live session of 8,000 variables cost ~3 ms), then ~2 a clause;
    #: a clause asserted through the C API costs ~5, or ~12 when its literals are new to
    #: this path. A chunk takes the C API when that is cheaper even at 12: a replan's few
    #: new clauses, not a new step's thousands.
    DIMACS_US_PER_VARIABLE = 0.35
    ASSERT_US_PER_CLAUSE = 12.0

    def _flush(self) -> None:
        if not self._pending:
            return
        clauses = None
        if self._count * self.ASSERT_US_PER_CLAUSE < self.declared * self.DIMACS_US_PER_VARIABLE:
            clauses = _as_read_from_dimacs(self._pending)
        if clauses is not None:
            self._assert_clauses(clauses)
        else:
            header = f"p cnf {self.declared} {self._count}\n"
            self.solver.from_string(header + " ".join(map(str, self._pending)))
        self._pending, self._count = [], 0

    def _assert_clauses(self, clauses: list[list[int]]) -> None:
        """Assert clauses one by one through the C API, in the order and literal order in
        which Z3's DIMACS reader would have asserted them (:func:`_as_read_from_dimacs`),
        so the solver sees the same formula either way and searches alike."""
        z3, ctx = self._z3, self.ctx.ref()
        mk_or, assert_ = _unchecked(z3.Z3_mk_or), _unchecked(z3.Z3_solver_assert)
        inc_ref, dec_ref = _unchecked(z3.Z3_inc_ref), _unchecked(z3.Z3_dec_ref)
        solver, asts = self.solver.solver, self._literal_asts
        for clause in clauses:
            args = (z3.Ast * len(clause))(*[asts.get(lit) or self._literal_ast(lit)
                                            for lit in clause])
            formula = mk_or(ctx, len(clause), args)
            inc_ref(ctx, formula)
            assert_(ctx, solver, formula)
            dec_ref(ctx, formula)
        _raise_z3_error(ctx)

    def _literal_ast(self, lit: int):
        """The term of a DIMACS literal, made through the C API (Z3's Python objects cost
        ~10x more) and referenced for the context's lifetime, as the model reads' decls."""
        z3, ctx = self._z3, self.ctx.ref()
        inc_ref = _unchecked(z3.Z3_inc_ref)
        positive = self._literal_asts.get(abs(lit))
        if positive is None:
            positive = _unchecked(z3.Z3_mk_const)(
                ctx, _unchecked(z3.Z3_mk_int_symbol)(ctx, abs(lit)), self._bool())
            inc_ref(ctx, positive)
            self._literal_asts[abs(lit)] = positive
        if lit > 0:
            return positive
        negative = _unchecked(z3.Z3_mk_not)(ctx, positive)
        inc_ref(ctx, negative)
        self._literal_asts[lit] = negative
        return negative

    def add_expr(self, expr) -> None:
        """Assert a z3 Boolean built in this solver's context (raw callbacks)."""
        self._flush()
        self.solver.add(expr)

    def boolean(self, var: int) -> Any:
        """The z3 Boolean of DIMACS variable ``var`` in this solver's context."""
        ref = self._bools.get(var)
        if ref is None:
            z3, ctx = self._z3, self.ctx.ref()
            ref = z3.BoolRef(z3.Z3_mk_const(ctx, z3.Z3_mk_int_symbol(ctx, var),
                                            z3.Z3_mk_bool_sort(ctx)), self.ctx)
            self._bools[var] = ref
        return ref

    def solve(self, assumptions: Sequence[int], deadline: float | None,
              conflicts: int | None = None) -> bool | None:
        z3 = self._z3
        self._flush()
        ms = _remaining_ms(deadline)
        limits: dict[str, int | bool] = {
            "timeout": ms if ms is not None else 4294967295,
            "max_conflicts": conflicts if conflicts is not None else 4294967295}
        if self.core == "sat":  # the combined solver re-reads its own options at every set
            limits["ignore_solver1"] = True
        self.solver.set(**limits)
        lits = [self.boolean(a) if a > 0 else z3.Not(self.boolean(-a)) for a in assumptions]
        answer = self.solver.check(*lits)
        if answer == z3.unknown and "sat.giveup" in self.solver.reason_unknown():
            raise PlannerError("Z3's SAT solver cannot take a raw Z3 constraint's terms "
                               "(integer or real variables?); write it with Booleans, "
                               "z3.If sums compared with constants, z3.AtMost or z3.PbLe. "
                               "Z3: " + " ".join(self.solver.reason_unknown().split()))
        if answer == z3.sat:
            self._model = self.solver.model()
            return True
        if answer == z3.unsat:
            core = {str(x) for x in self.solver.unsat_core()}
            self._core = [a for a in assumptions
                          if (f"k!{a}" if a > 0 else f"Not(k!{-a})") in core]
            return False
        return None

    def true_among(self, variables: Sequence[int]) -> set[int]:
        # Only the asked variables, through the C API: printing the whole model (or creating
        # a Python Bool per variable) costs 10x more on planning-sized models (NOTES.md).
        # Z3's Python wrappers ask Z3 for its error code after every call, which doubled the
        # cost of this loop (~5 µs a variable on its first read, the func_decl made; 1.4
        # after): the loop calls the C functions themselves and looks at the error code
        # once at the end.
        z3, ctx, model = self._z3, self.ctx.ref(), self._model.model
        interp = _unchecked(z3.Z3_model_get_const_interp)
        value = _unchecked(z3.Z3_get_bool_value)
        decls = self._decls
        missing = [var for var in variables if var not in decls]
        if missing:
            symbol = _unchecked(z3.Z3_mk_int_symbol)
            func_decl = _unchecked(z3.Z3_mk_func_decl)
            inc_ref, to_ast = _unchecked(z3.Z3_inc_ref), _unchecked(z3.Z3_func_decl_to_ast)
            bool_sort, no_sorts = self._bool(), self._no_sorts
            for var in missing:
                decl = func_decl(ctx, symbol(ctx, var), 0, no_sorts, bool_sort)
                inc_ref(ctx, to_ast(ctx, decl))  # lives with the context
                decls[var] = decl
        true: set[int] = set()
        for var in variables:
            ast = interp(ctx, model, decls[var])
            if ast and value(ctx, ast) == 1:  # Z3_L_TRUE; absent from the model: don't care
                true.add(var)
        _raise_z3_error(ctx)
        return true

    def _bool(self):
        """Z3's Boolean sort in this context, made once and referenced (raw pointer)."""
        if self._bool_sort is None:
            z3, ctx = self._z3, self.ctx.ref()
            self._bool_sort = z3.Z3_mk_bool_sort(ctx)
            z3.Z3_inc_ref(ctx, z3.Z3_sort_to_ast(ctx, self._bool_sort))
        return self._bool_sort

    def failed_assumptions(self) -> list[int]:
        return list(self._core)

    def set_phases(self, literals: Sequence[int]) -> None:
        # Z3's initial values are its SAT core's phases (both cores; checked in the tests)
        z3, ctx = self._z3, self.ctx.ref()
        self._flush()
        true, false = z3.BoolVal(True, self.ctx), z3.BoolVal(False, self.ctx)
        solver = self.solver.solver
        for lit in literals:
            z3.Z3_solver_set_initial_value(ctx, solver, self.boolean(abs(lit)).as_ast(),
                                           (true if lit > 0 else false).as_ast())

    def conflicts(self) -> int:
        stats = self.solver.statistics()
        names = list(stats.keys())  # a z3 Statistics object: names, then values by name
        for key in ("sat conflicts", "conflicts"):
            if key in names:
                return int(stats.get_key_value(key))
        return 0


def _as_read_from_dimacs(flat: list[int]) -> list[list[int]] | None:
    """The clauses of a DIMACS literal list (each clause ended by 0) in the order in which
    Z3's DIMACS reader hands them to the solver, or None for a chunk it would transform.

    The reader fills a scratch SAT solver and converts it back (``sat2goal``): binary
    clauses first, as its watch lists hold them (by the index of the negated smaller
    literal, where v has index 2v and -v 2v+1; in the order given within one list), then
    the longer clauses in the order given; every clause's literals sorted by that index.
    A chunk with a unit, an empty clause, a repeated variable in a clause or a tautology
    is propagated or simplified there first, so it stays on the DIMACS path."""
    binary: list[list[int]] = []
    longer: list[list[int]] = []
    clause: list[int] = []
    for lit in flat:
        if lit:
            clause.append(lit)
            continue
        if len(clause) < 2 or len({abs(x) for x in clause}) != len(clause):
            return None
        clause.sort(key=_literal_index)
        (binary if len(clause) == 2 else longer).append(clause)
        clause = []
    binary.sort(key=lambda c: _literal_index(c[0]) ^ 1)  # the watch list of its negation
    return binary + longer


def _literal_index(lit: int) -> int:
    return 2 * lit if lit > 0 else -2 * lit + 1


def _unchecked(function):
    """The ctypes function behind one of Z3's Python wrappers (``z3core``), which call Z3's
    ``Z3_get_error_code`` after every call; the wrapper itself where it has another form."""
    defaults = getattr(function, "__defaults__", None) or ()
    raw = getattr(defaults[0], "f", None) if defaults else None
    return raw if callable(raw) else function


def _raise_z3_error(ctx) -> None:
    """Raise Z3's pending error, as its wrappers do after each call."""
    import z3

    code = _unchecked(z3.Z3_get_error_code)(ctx)
    if code != z3.Z3_OK:
        raise z3.Z3Exception(_unchecked(z3.Z3_get_error_msg)(ctx, code))


def check_z3_params(params: dict[str, int | bool | str]) -> None:
    """Raise ValueError naming the first parameter Z3's SAT solver does not have, or one
    whose value has the wrong type. Why here: Z3 itself checks them only at the solver's
    first call, with a message listing all 150 of its parameters."""
    import z3

    descrs = z3.SolverFor("QF_FD", ctx=z3.Context()).param_descrs()
    known = {descrs.get_name(i) for i in range(descrs.size())}
    kinds = {z3.Z3_PK_UINT: (int,), z3.Z3_PK_BOOL: (bool,), z3.Z3_PK_DOUBLE: (int, float),
             z3.Z3_PK_SYMBOL: (str,), z3.Z3_PK_STRING: (str,)}
    for key, value in params.items():
        name = key[4:] if key.startswith("sat.") else key
        if name not in known:
            raise ValueError(f"unknown Z3 SAT parameter {key!r} "
                             "(z3.SolverFor('QF_FD').help() lists them)")
        wanted = kinds.get(descrs.get_kind(name), ())
        if wanted and (not isinstance(value, wanted)
                       or (isinstance(value, bool) and bool not in wanted)):
            raise ValueError(f"Z3 parameter {key!r} takes "
                             f"{' or '.join(w.__name__ for w in wanted)}, got {value!r}")


class PySatSolver:
    """CaDiCaL 1.9.5 (or another PySAT solver) with assumptions and a deadline.

    PySAT's CaDiCaL cannot be interrupted from another thread, so a deadline is kept by
    solving in slices of a conflict budget (growing by half each slice, up to ten times the
    first) and looking at the
    clock in between; learned clauses survive from slice to slice."""

    name = "pysat"
    first_budget = 20000  # conflicts; a few tens of milliseconds on planning CNFs

    def __init__(self, engine: str = "cadical195") -> None:
        from pysat.solvers import Solver

        self.solver = Solver(name=engine)
        self._model: set[int] = set()

    def add(self, clauses: Sequence[Clause], num_vars: int) -> None:
        del num_vars  # PySAT grows its variable set from the clauses
        self.solver.append_formula(clauses)

    def solve(self, assumptions: Sequence[int], deadline: float | None,
              conflicts: int | None = None) -> bool | None:
        self._model = set()
        assumptions = list(assumptions)
        if conflicts is not None:
            if deadline is not None and time.monotonic() > deadline:
                return None
            self.solver.conf_budget(conflicts)
            answer = self.solver.solve_limited(assumptions=assumptions)
            if answer is None:
                return None
        elif deadline is None:
            answer = self.solver.solve(assumptions=assumptions)
        else:
            budget = self.first_budget
            while True:
                if time.monotonic() > deadline:
                    return None
                self.solver.conf_budget(budget)
                answer = self.solver.solve_limited(assumptions=assumptions)
                if answer is not None:
                    break
                budget = min(budget + budget // 2, 10 * self.first_budget)
        if answer:
            self._model = {lit for lit in self.solver.get_model() or () if lit > 0}
        return answer

    def true_among(self, variables: Sequence[int]) -> set[int]:
        return self._model.intersection(variables)

    def failed_assumptions(self) -> list[int]:
        return list(self.solver.get_core() or ())

    def set_phases(self, literals: Sequence[int]) -> None:
        self.solver.set_phases(list(literals))

    def conflicts(self) -> int:
        return int((self.solver.accum_stats() or {}).get("conflicts", 0))

    def __del__(self) -> None:
        solver = getattr(self, "solver", None)
        if solver is not None:
            solver.delete()


SOLVERS = {"z3": Z3Solver, "pysat": PySatSolver}
