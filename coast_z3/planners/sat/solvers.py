"""Incremental SAT back ends behind one small interface: Z3 and PySAT (CaDiCaL).

Both take clauses as DIMACS integer lists. Z3 receives them in bulk as SMT-LIB2 text (one
string per chunk, parsed in C: building ``z3.Or`` objects one by one from Python costs 15-30x
more, see NOTES.md) in a private ``z3.Context``, so solvers never share global state. Goals and,
later, constraints are passed as assumption literals, so everything the solver learns survives
from one horizon, or one replanning call, to the next.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from typing import Protocol

Clause = list[int]


class SatSolver(Protocol):
    name: str

    def add(self, clauses: Sequence[Clause], num_vars: int) -> None:
        """Add clauses over variables 1..num_vars (new variables are declared as needed)."""

    def solve(self, assumptions: Sequence[int], deadline: float | None) -> bool | None:
        """True (sat), False (unsat under the assumptions) or None (time limit reached)."""

    def true_among(self, variables: Sequence[int]) -> set[int]:
        """Of ``variables``, those true in the last model."""

    def failed_assumptions(self) -> list[int]:
        """After an unsat answer: a subset of the assumptions that is already unsat."""


def _remaining_ms(deadline: float | None) -> int | None:
    if deadline is None:
        return None
    return max(1, int((deadline - time.monotonic()) * 1000))


class Z3Solver:
    """Z3 through SMT-LIB2 text; ``logic='QF_FD'`` selects its SAT-core (fastest here)."""

    name = "z3"

    def __init__(self, logic: str | None = "QF_FD") -> None:
        import z3

        self._z3 = z3
        self.ctx = z3.Context()
        self.solver = z3.SolverFor(logic, ctx=self.ctx) if logic else z3.Solver(ctx=self.ctx)
        self.declared = 0
        self._model = None
        self._core: list[int] = []
        self._bools: dict[int, object] = {}
        self._decls: dict[int, object] = {}  # variable -> raw func_decl pointer (ref held)

    def _literal(self, lit: int) -> str:
        return f"v{lit}" if lit > 0 else f"(not v{-lit})"

    def add(self, clauses: Sequence[Clause], num_vars: int) -> None:
        parts: list[str] = []
        if num_vars > self.declared:
            parts.extend(f"(declare-const v{i} Bool)"
                         for i in range(self.declared + 1, num_vars + 1))
            self.declared = num_vars
        lit = self._literal
        for clause in clauses:
            if len(clause) == 1:
                parts.append(f"(assert {lit(clause[0])})")
            elif not clause:
                parts.append("(assert false)")
            else:
                parts.append("(assert (or " + " ".join(map(lit, clause)) + "))")
        if parts:
            self.solver.from_string("\n".join(parts))

    def add_expr(self, expr) -> None:
        """Assert a z3 Boolean built in this solver's context (raw callbacks)."""
        self.solver.add(expr)

    def bool(self, var: int):
        ref = self._bools.get(var)
        if ref is None:
            ref = self._z3.Bool(f"v{var}", self.ctx)
            self._bools[var] = ref
        return ref

    def solve(self, assumptions: Sequence[int], deadline: float | None) -> bool | None:
        z3 = self._z3
        ms = _remaining_ms(deadline)
        self.solver.set("timeout", ms if ms is not None else 4294967295)
        lits = [self.bool(a) if a > 0 else z3.Not(self.bool(-a)) for a in assumptions]
        answer = self.solver.check(*lits)
        if answer == z3.sat:
            self._model = self.solver.model()
            return True
        if answer == z3.unsat:
            core = {str(x) for x in self.solver.unsat_core()}
            self._core = [a for a in assumptions
                          if (f"v{a}" if a > 0 else f"Not(v{-a})") in core]
            return False
        return None

    def _decl(self, var: int):
        decl = self._decls.get(var)
        if decl is None:
            z3, ctx = self._z3, self.ctx.ref()
            decl = z3.Z3_mk_func_decl(ctx, z3.Z3_mk_string_symbol(ctx, f"v{var}"), 0,
                                      (z3.Sort * 0)(), z3.Z3_mk_bool_sort(ctx))
            z3.Z3_inc_ref(ctx, z3.Z3_func_decl_to_ast(ctx, decl))  # lives with the context
            self._decls[var] = decl
        return decl

    def true_among(self, variables: Sequence[int]) -> set[int]:
        # Only the asked variables, through the C API: printing the whole model (or creating
        # a Python Bool per variable) costs 10x more on planning-sized models (NOTES.md).
        z3, ctx, model = self._z3, self.ctx.ref(), self._model.model
        interp, value = z3.Z3_model_get_const_interp, z3.Z3_get_bool_value
        true: set[int] = set()
        for var in variables:
            ast = interp(ctx, model, self._decl(var))
            if ast and value(ctx, ast) == 1:  # Z3_L_TRUE; absent from the model: don't care
                true.add(var)
        return true

    def failed_assumptions(self) -> list[int]:
        return list(self._core)


class PySatSolver:
    """CaDiCaL 1.9.5 (or another PySAT solver) with assumptions and interruption."""

    name = "pysat"

    def __init__(self, engine: str = "cadical195") -> None:
        from pysat.solvers import Solver

        self.solver = Solver(name=engine)
        # PySAT's CaDiCaL cannot be interrupted: the deadline is then checked between calls
        self.interruptible = not engine.startswith(("cd", "cadical"))
        self._model: set[int] = set()

    def add(self, clauses: Sequence[Clause], num_vars: int) -> None:
        del num_vars  # PySAT grows its variable set from the clauses
        self.solver.append_formula(clauses)

    def solve(self, assumptions: Sequence[int], deadline: float | None) -> bool | None:
        self._model = set()
        if deadline is None or not self.interruptible:
            if deadline is not None and time.monotonic() > deadline:
                return None
            answer = self.solver.solve(assumptions=list(assumptions))
        else:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return None
            timer = threading.Timer(remaining, self.solver.interrupt)
            timer.start()
            try:
                answer = self.solver.solve_limited(assumptions=list(assumptions),
                                                   expect_interrupt=True)
            finally:
                timer.cancel()
                self.solver.clear_interrupt()
        if answer:
            self._model = {lit for lit in self.solver.get_model() or () if lit > 0}
        return answer

    def true_among(self, variables: Sequence[int]) -> set[int]:
        return self._model.intersection(variables)

    def failed_assumptions(self) -> list[int]:
        return list(self.solver.get_core() or ())

    def __del__(self) -> None:
        solver = getattr(self, "solver", None)
        if solver is not None:
            solver.delete()


SOLVERS = {"z3": Z3Solver, "pysat": PySatSolver}
