"""Ground constraints as clauses, step by step, each guarded by its tracking literal.

Every clause that *asserts* a constraint carries ``-track``: assuming ``track`` switches the
constraint on, not assuming it switches it off, and a unit ``-track`` retires it for good.
Definitions of auxiliary variables (Tseitin variables, chains) need no guard: they are
satisfiable whatever the base variables are. So constraints are added to and removed from a
live solver without touching the task's clauses, and an unsatisfiable horizon names the
constraints in its core.

∃-step soundness. A step may hold several actions, run one after another in the encoding's
order, and a constraint must hold in every intermediate state of that linearisation:

* ``forbid(a, when=c)``: ``c`` must be false where ``a`` runs, so no action ordered before
  ``a`` in the same step may change a fact ``c`` reads (one chain per set of facts read and
  step says "a changer of one of them earlier in the order is taken"). This treats ``c`` as
  an extra precondition of ``a`` in the disabling graph, expressed against the fixed order
  so that constraints can be added later without rebuilding the order.
* state invariants and counts: at most one action per step may change the facts they read, so
  each intermediate state agrees with the step's first or last state on those facts.
* anything that reads the successor state (``c.next``): an action changing what it reads must
  be alone in its step, so the step transition *is* that action's transition.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ...constraints.grounding import (
    Formula,
    GroundBefore,
    GroundConstraint,
    GroundCount,
    GroundForbid,
    GroundInvariant,
    facts_of,
)
from ...pddl.formula import And, Lit, Not, Or, StepFact
from .encoding import Clause, Encoding, at_most_one


def at_most_k(lits: Sequence[int], k: int, new_var) -> list[Clause]:
    """Sinz's sequential counter: at most ``k`` of ``lits`` are true (O(n k) clauses)."""
    n = len(lits)
    if k >= n:
        return []
    if k == 0:
        return [[-x] for x in lits]
    # s[i][j]: at least j+1 of lits[0..i] are true (upper-bounded only)
    clauses: list[Clause] = []
    previous = [new_var() for _ in range(k)]
    clauses.append([-lits[0], previous[0]])
    for i in range(1, n):
        current = [new_var() for _ in range(k)]
        x = lits[i]
        clauses.append([-x, current[0]])
        clauses.append([-previous[0], current[0]])
        for j in range(1, k):
            clauses.append([-x, -previous[j - 1], current[j]])
            clauses.append([-previous[j], current[j]])
        clauses.append([-x, -previous[k - 1]])
        previous = current
    return clauses


class ConstraintClauses:
    """Per-encoding helper: literals of formulas, changer chains, "alone in its step"."""

    def __init__(self, encoding: Encoding) -> None:
        self.enc = encoding
        self.exists = encoding.semantics == "exists"
        self.position = {a: i for i, a in enumerate(encoding.order)}
        changers: dict[int, set[int]] = {}
        for table in (encoding.adders, encoding.deleters):
            for f, entries in table.items():
                changers.setdefault(f, set()).update(a for a, _ in entries)
        self.changers = {f: sorted(acts, key=self.position.__getitem__)
                         for f, acts in changers.items()}
        self._lits: dict[tuple[Formula, int], int | bool] = {}
        self._chains: dict[tuple[frozenset[int], int], list[tuple[int, int]]] = {}
        self._alone: dict[int, tuple[list[int], list[int]]] = {}
        self._support: dict[Formula, frozenset[int]] = {}
        self._relevant: dict[tuple[frozenset[int], int], list[int]] = {}
        self._changers_of: dict[frozenset[int], list[int]] = {}
        self._reads_next: dict[Formula, bool] = {}
        # exactly-one groups, member -> its groups; made on the first simplify
        self._group_of: dict[int, list[frozenset[int]]] | None = None
        self._simple: dict[Formula, Formula] = {}

    def simplify(self, x: Formula) -> Formula:
        """``x`` with every disjunction that holds all members of an exactly-one group but
        one, ``m``, over the same step, rewritten to ``not m`` (equivalent in every reachable
        state). The corridor rule's "some block stands on f" becomes "f is not free"."""
        if x is True or x is False or type(x) is Lit:
            return x
        if self._group_of is None:
            self._group_of = {}
            for group in self.enc.exactly_one:
                for m in group:
                    self._group_of.setdefault(m, []).append(frozenset(group))
        if not self._group_of:
            return x
        cached = self._simple.get(x)
        if cached is not None:
            return cached
        result: Formula
        if type(x) is Not:
            result = Not(self.simplify(x.operand))
        else:
            parts = [self.simplify(y) for y in x.parts]
            if type(x) is Or:
                parts = self._merge_groups(parts)
            if len(parts) == 1:
                result = parts[0]
            else:  # rebuilt as it was, not simplified again (the encoder's formula, kept)
                result = Or(tuple(parts)) if type(x) is Or else And(tuple(parts))
        self._simple[x] = result
        return result

    def _merge_groups(self, parts: list[Formula]) -> list[Formula]:
        groups = self._group_of or {}
        by_group: dict[tuple[frozenset[int], int], set[int]] = {}
        for y in parts:
            if type(y) is Lit and y.positive:
                for members in groups.get(y.atom.fact, ()):
                    by_group.setdefault((members, y.atom.offset), set()).add(y.atom.fact)
        replaced: dict[StepFact, Formula] = {}  # a positive leaf's atom -> its replacement
        for (members, offset), present in by_group.items():
            missing = members - present
            if len(missing) == 1:
                (m,) = missing
                for f in present:
                    replaced.setdefault(StepFact(f, offset), Lit(StepFact(m, offset), False))
        if not replaced:
            return parts
        out: list[Formula] = []
        seen: set[Formula] = set()
        for y in parts:
            if type(y) is Lit and y.positive:
                y = replaced.get(y.atom, y)
            if y not in seen:
                seen.add(y)
                out.append(y)
        return out

    # ------------------------------------------------------------------ formulas
    def literal(self, x: Formula, t: int, clauses: list[Clause]) -> int | bool:
        """A literal equivalent to formula ``x`` at step ``t`` (Tseitin, cached per step)."""
        if x is True or x is False:
            return x
        key = (x, t)
        cached = self._lits.get(key)
        if cached is not None:
            return cached
        result: int | bool
        if type(x) is Lit:
            f, offset = x.atom
            value = self.enc.constant_value.get(f)
            result = value if value is not None else self.enc.steps[t + offset].facts[f]
            if not x.positive:
                result = (not result) if isinstance(result, bool) else -result
        elif type(x) is Not:
            inner = self.literal(x.operand, t, clauses)
            result = (not inner) if isinstance(inner, bool) else -inner
        else:
            parts = [self.literal(y, t, clauses) for y in x.parts]
            conjunction = type(x) is And
            if any(p is (not conjunction) for p in parts):
                result = not conjunction
            else:
                lits = [p for p in parts if not isinstance(p, bool)]
                if not lits:
                    result = conjunction
                elif len(lits) == 1:
                    result = lits[0]
                else:
                    v = self.enc.vars.new()
                    if conjunction:
                        clauses.extend([-v, p] for p in lits)
                        clauses.append([v] + [-p for p in lits])
                    else:
                        clauses.extend([v, -p] for p in lits)
                        clauses.append([-v] + lits)
                    result = v
        self._lits[key] = result
        return result

    def support(self, x: Formula, offset: int | None = None) -> set[int]:
        """Basic facts whose change can change the formula's value."""
        result: set[int] = set()
        for f in facts_of(x, offset):
            if f in self.enc.constant_value:
                continue
            if f in self.enc.task.derived:
                result |= self.enc.support.get(f, set())
            else:
                result.add(f)
        return result

    def reads_next(self, x: Formula) -> bool:
        cached = self._reads_next.get(x)
        if cached is None:
            cached = self._reads_next[x] = bool(facts_of(x, 1))
        return cached

    def support_set(self, x: Formula) -> frozenset[int]:
        cached = self._support.get(x)
        if cached is None:
            cached = self._support[x] = frozenset(self.support(x))
        return cached

    def changers_of(self, facts: set[int] | frozenset[int]) -> list[int]:
        key = frozenset(facts)
        cached = self._changers_of.get(key)
        if cached is None:
            acts: set[int] = set()
            for f in key:
                acts.update(self.changers.get(f, ()))
            cached = self._changers_of[key] = sorted(acts, key=self.position.__getitem__)
        return cached

    # ------------------------------------------------------------------ ∃-step helpers
    def changed_before(self, facts: frozenset[int], a: int, t: int,
                       clauses: list[Clause]) -> int | None:
        """A variable that is true when an action that changes one of ``facts`` and is
        ordered before ``a`` is taken at step ``t`` (None when there is no such action).
        One chain per (fact set, step), shared by every action whose condition reads that
        set (all ``pick(?b, t3)`` share the facts in front of ``t3``)."""
        key = (facts, a)
        relevant = self._relevant.get(key)
        if relevant is None:  # changers before a that the encoding lets share a step with it
            p = self.position[a]
            relevant = [b for b in self.changers_of(facts)
                        if self.position[b] < p and not self.enc.never_together(a, b)]
            self._relevant[key] = relevant
        if not relevant:
            return None
        if len(relevant) <= 2:
            # few: a direct "not both" per changer is cheaper than the shared chain
            v = self.enc.vars.new()
            actions = self.enc.steps[t].actions
            clauses.extend([-actions[b], v] for b in relevant)
            return v
        chain = self._chains.get((facts, t))
        if chain is None:
            chain = []
            actions = self.enc.steps[t].actions
            previous = 0
            for b in self.changers_of(set(facts)):
                v = self.enc.vars.new()
                clauses.append([-actions[b], v])
                if previous:
                    clauses.append([-previous, v])
                chain.append((self.position[b], v))
                previous = v
            self._chains[(facts, t)] = chain
        p = self.position[a]
        last = None
        for position, v in chain:
            if position >= p:
                break
            last = v
        return last

    def alone(self, a: int, t: int, clauses: list[Clause]) -> list[Clause]:
        """Clauses (to be guarded) that make action ``a`` the only action of step ``t``."""
        chains = self._alone.get(t)
        actions = self.enc.steps[t].actions
        order = self.enc.order
        if chains is None:
            # prefix[i]: some action before order position i; suffix[i]: some after it
            n = len(order)
            prefix = [self.enc.vars.new() for _ in range(n)]
            suffix = [self.enc.vars.new() for _ in range(n)]
            for i in range(1, n):
                clauses.append([-actions[order[i - 1]], prefix[i]])
                clauses.append([-prefix[i - 1], prefix[i]])
            for i in range(n - 2, -1, -1):
                clauses.append([-actions[order[i + 1]], suffix[i]])
                clauses.append([-suffix[i + 1], suffix[i]])
            chains = (prefix, suffix)
            self._alone[t] = chains
        i = self.position[a]
        return [[-actions[a], -chains[0][i]], [-actions[a], -chains[1][i]]]


class ConstraintEmitter:
    """Emits the clauses of one ground constraint, guarded by ``track``, step by step."""

    def __init__(self, helper: ConstraintClauses, constraint: GroundConstraint,
                 track: int) -> None:
        self.h = helper
        self.c = constraint
        self.track = track
        self._done: list[int] = []  # GroundBefore: per entry the "first taken before" var
        self._done_at: dict[tuple[int, int], int | bool] = {}

    def _guard(self, clauses: list[Clause], body: list[Clause]) -> None:
        clauses.extend([-self.track] + c for c in body)

    def state(self, t: int, clauses: list[Clause]) -> None:
        """Clauses about the state at step ``t`` alone."""
        h, c = self.h, self.c
        if isinstance(c, GroundInvariant):
            for x in c.formulas:
                if h.reads_next(x):
                    continue  # a transition formula: see transition()
                lit = h.literal(x, t, clauses)
                if lit is not True:
                    self._guard(clauses, [[] if lit is False else [lit]])
        elif isinstance(c, GroundCount):
            for bound, formulas in c.entries:
                lits = [h.literal(x, t, clauses) for x in formulas]
                fixed = sum(1 for x in lits if x is True)
                free = [x for x in lits if not isinstance(x, bool)]
                if c.at_most:
                    k, items = bound - fixed, free
                else:  # at least bound: at most (count - bound) of the free ones are false
                    k, items = len(free) + fixed - bound, [-x for x in free]
                if k < 0:
                    self._guard(clauses, [[]])
                else:
                    self._guard(clauses, at_most_k(items, k, h.enc.vars.new))

    def transition(self, t: int, clauses: list[Clause]) -> None:
        """Clauses about the actions of step ``t`` (and the states ``t``, ``t + 1``)."""
        h, c = self.h, self.c
        actions = h.enc.steps[t].actions
        if isinstance(c, GroundForbid):
            for a, when in c.instances:
                simple = h.simplify(when)
                if type(simple) is Or:
                    # "a -> not (d1 or d2 ...)" as one clause per disjunct: no Tseitin variable
                    for d in simple.parts:
                        lit = h.literal(d, t, clauses)
                        if lit is not False:
                            self._guard(clauses, [[-actions[a]] + ([] if lit is True else [-lit])])
                else:
                    lit = h.literal(simple, t, clauses)
                    if lit is False:
                        continue
                    self._guard(clauses, [[-actions[a]] + ([] if lit is True else [-lit])])
                if not h.exists:
                    continue
                if h.reads_next(when):
                    self._guard(clauses, h.alone(a, t, clauses))
                else:
                    v = h.changed_before(h.support_set(when), a, t, clauses)
                    if v is not None:
                        self._guard(clauses, [[-actions[a], -v]])
        elif isinstance(c, GroundInvariant):
            for x in c.formulas:
                reads_next = h.reads_next(x)
                if reads_next:
                    lit = h.literal(x, t, clauses)
                    if lit is not True:
                        self._guard(clauses, [[] if lit is False else [lit]])
                if h.exists:
                    self._one_changer(t, h.support(x), reads_next, clauses)
        elif isinstance(c, GroundCount):
            if h.exists:
                support: set[int] = set()
                for _, formulas in c.entries:
                    for x in formulas:
                        support |= h.support(x)
                self._one_changer(t, support, False, clauses)
        elif isinstance(c, GroundBefore):
            for e, (firsts, seconds) in enumerate(c.entries):
                done = self._done_var(e, t, clauses)
                for s in seconds:
                    self._guard(clauses, [[-actions[s]] + ([] if done is False else [done])])
                nxt = h.enc.vars.new()  # "a first action was taken before step t + 1"
                clauses.append([-nxt] + ([] if done is False else [done])
                               + [actions[f] for f in firsts])
                self._done_at[(e, t + 1)] = nxt

    def _done_var(self, entry: int, t: int, clauses: list[Clause]) -> int | bool:
        if t == 0:
            return False
        return self._done_at[(entry, t)]

    def _one_changer(self, t: int, support: set[int], alone: bool,
                     clauses: list[Clause]) -> None:
        h = self.h
        changers = h.changers_of(support)
        if not changers:
            return
        actions = h.enc.steps[t].actions
        if alone:
            for a in changers:
                self._guard(clauses, h.alone(a, t, clauses))
        elif len(changers) > 1:
            self._guard(clauses, at_most_one([actions[a] for a in changers], h.enc.vars))


def describe(constraint: Any) -> dict[str, Any]:
    """The diagnostic record of a constraint: id, kind, reason and line."""
    return {"id": constraint.id, "kind": constraint.kind, "reason": constraint.reason,
            "line": constraint.line}
