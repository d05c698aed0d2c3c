"""Propositional encodings of a ground task over a growing horizon (SATPlan and ∃-step).

Clauses are lists of non-zero integers (DIMACS literals), produced step by step so that a
solver can be extended one transition at a time and keep what it learned. Two encodings:

* ``seq``: at most one action per step (a ladder at-most-one constraint, linear size).
* ``exists``: Rintanen's ∃-step semantics. Several actions may share a step if, in one fixed
  order, no action disables a later one. The order comes from the *disabling graph* (a → b when
  a can falsify a condition of b: delete a positive precondition, add a negative one, change a
  fact an effect condition or a derived precondition reads). An action that disables another is
  ordered after it; only within a strongly connected component does interference need clauses:
  a binary clause per pair when there are few (none for mutually exclusive preconditions),
  else a linear-size chain per fact.

Symmetry breaking (both encodings), guarded by one literal (:attr:`Encoding.symmetry`) that the
planner assumes while the constraints allow it: empty steps come last (a plan of ``k`` steps
fits a horizon ``h`` in C(h, k) ways otherwise, and an unsatisfiable horizon must refute every
one), and an action is never followed at the next step by its *inverse* (pick a block and put
it back), when both run alone in their steps. Any plan becomes one of that form, no longer, by
dropping inverse pairs and moving empty steps to the end: the states that remain are states of
the original plan, so constraints over states and over the actions taken in them still hold.

Both use explanatory frame axioms: a basic fact changes only if an action that changes it is
taken (conditional effects get a *firing* variable each). Static facts are not variables at all
(the grounder removed them). Derived facts are defined at every step by their axioms: Clark
completion for facts outside positive cycles, and for a positive cycle an unrolling of its
least fixpoint (one copy per member of the cycle), which keeps recursive rules sound. Derived
facts that no basic fact influences are constants, computed once.
"""

from __future__ import annotations

import gc
import time
from collections import defaultdict
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

from ...pddl.task import GroundTask

Clause = list[int]


@dataclass(frozen=True, slots=True)
class StepVariables:
    """The variable numbers of one step: facts at ``t``, actions from ``t`` to ``t + 1``."""

    facts: tuple[int, ...]  # per fact id; 0 for a constant fact (see constant_value)
    actions: tuple[int, ...]  # per action index (empty for the last step)


class Vars:
    """DIMACS variables, allocated one by one (or in blocks) from 1: the encoding and the
    constraint clauses share one counter so that every variable of a session is unique."""

    def __init__(self) -> None:
        self.count = 0

    def new(self) -> int:
        self.count += 1
        return self.count

    def block(self, n: int) -> list[int]:
        start = self.count + 1
        self.count += n
        return list(range(start, start + n))


@dataclass(slots=True)
class StepTemplate:
    """One transition's clauses, flattened (``offsets``: where each clause starts), with the
    variables it made (its actions, the facts after it, its "some action" literal) and
    whether the next transition was checked to be these clauses shifted (``valid``)."""

    t: int
    flat: list[int]
    offsets: list[int]
    actions: tuple[int, ...]
    facts: tuple[int, ...]
    nonempty: int
    symmetry: bool
    valid: bool = False


@contextmanager
def _no_cyclic_gc() -> Iterator[None]:
    """The cyclic garbage collector off while a step's clauses are made: a list per clause,
    hundreds of thousands at once, made it walk the whole heap again and again (PDDLStream's
    kitchen, a heap of a million ground facts: 0.25 s of a step's 0.27 s). Lists of ints
    make no cycles; the collector is switched back on as it was."""
    collecting = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if collecting:
            gc.enable()


def _flatten(clauses: list[Clause]) -> tuple[list[int], list[int]]:
    offsets = [0]
    for clause in clauses:
        offsets.append(offsets[-1] + len(clause))
    return [lit for clause in clauses for lit in clause], offsets


class EncodingTimeout(TimeoutError):
    """The deadline came while the encoding was being built (its ∃-step order on a large
    task: COAST's timestep rewrite of Shelf, 10.8k actions, took 306 s)."""


def _check(deadline: float | None) -> None:
    if deadline is not None and time.monotonic() > deadline:
        raise EncodingTimeout("time limit reached while building the SAT encoding")


def _sccs(nodes: Sequence[int], edges: dict[int, set[int]],
          deadline: float | None = None) -> list[list[int]]:
    """Tarjan's strongly connected components, iterative; returned in reverse topological order
    (a component comes before every component that has an edge into it)."""
    index: dict[int, int] = {}
    low: dict[int, int] = {}
    on_stack: set[int] = set()
    stack: list[int] = []
    result: list[list[int]] = []
    counter = steps = 0
    for root in nodes:
        if root in index:
            continue
        _check(deadline)
        work = [(root, iter(edges.get(root, ())))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            steps += 1
            if not steps % 64:  # one component can hold every action, each with 10k edges
                _check(deadline)
            node, children = work[-1]
            advanced = False
            for child in children:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(edges.get(child, ()))))
                    advanced = True
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            if advanced:
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                result.append(component)
    return result


class Encoding:
    """Builds the clauses of a task step by step. One instance per (task, semantics)."""

    #: ∃-step interference uses pair clauses while there are at most this many per member of
    #: the chain it would otherwise build (tests set it to 0 or a huge value to force one kind)
    pair_factor = 2
    #: above this many (falsifier, reader) pairs the ∃-step analysis leaves out the actions
    #: that always run alone (see _solitary) and keeps them alone with one linear constraint
    #: per step: COAST's timestep rewrite has a clock fact every action reads and deletes,
    #: 10.8k x 10.8k pairs on the Shelf, 40 s of set updates for a result known in advance.
    #: Below it the exact analysis stays, on which the planner table was tuned (tests set 0)
    solitary_above = 200_000
    #: make a transition by shifting a checked one (see extend); False: encode each (tests)
    shift_steps = True

    def __init__(self, task: GroundTask, semantics: str = "exists",
                 mutexes: Iterable[Sequence[int]] = (), symmetry: bool = True,
                 deadline: float | None = None) -> None:
        if semantics not in ("seq", "exists"):
            raise ValueError(f"unknown encoding {semantics!r}; use 'seq' or 'exists'")
        self.task = task
        self.semantics = semantics
        self.deadline = deadline  # for building it: EncodingTimeout when it comes first
        self.vars = Vars()
        self.steps: list[StepVariables] = []
        self.mutexes = [tuple(group) for group in mutexes if len(group) > 1]
        self._analyse_axioms()
        self._analyse_effects()
        #: actions kept alone in their step by one "solitary" constraint (∃-step, big tasks)
        self._alone: list[int] = []
        self._sequential: bool | None = None
        if semantics == "exists":
            self._order, self._exclusions, self._chains = self._exists_step_order()
        else:
            self._order, self._exclusions, self._chains = list(range(len(task.actions))), [], []
        #: the literal that switches the symmetry-breaking clauses on (0: none were made)
        self.symmetry = self.vars.new() if symmetry else 0
        # analyses made on first use: a short unconstrained task never needs them (2-3 ms)
        self._exactly_one_groups: list[tuple[int, ...]] | None = None
        self._inverse: list[tuple[int, int]] | None = None
        self._nonempty: list[int] = []  # per step: "some action is taken at this step"
        self.symmetry_started = False  # are the clauses made (start_symmetry)?
        #: per transition: the variables it allocated, [start, end)
        self._blocks: list[tuple[int, int]] = []
        self._template: StepTemplate | None = None  # see extend

    @property
    def exactly_one(self) -> list[tuple[int, ...]]:
        """Mutex groups of which exactly one member is always true (see _exactly_one)."""
        if self._exactly_one_groups is None:
            self._exactly_one_groups = self._exactly_one()
        return self._exactly_one_groups

    @property
    def inverse_pairs(self) -> list[tuple[int, int]]:
        """(a, b): b right after a restores the state, both alone in their steps."""
        if self._inverse is None:
            self._inverse = self._inverse_pairs() if self.symmetry else []
        return self._inverse

    def _exactly_one(self) -> list[tuple[int, ...]]:
        """The mutex groups that are never empty: one member true initially, and every
        action that deletes a member adds one (no conditional effect deletes one). Why: the
        "at least one" half is then a clause per step that the solver would otherwise have to
        learn (a tile is free or a block is on it; made with the symmetry clauses, see
        start_symmetry), and constraints that read "some block on
        f" become "f not free" (ConstraintClauses), binary clauses instead of a disjunction."""
        task = self.task
        result = []
        for group in self.mutexes:
            members = set(group)
            if len(members & task.init) != 1 or members & task.derived:
                continue
            if all(not (members & (set(a.delete) - set(a.add))) or members & set(a.add)
                   for a in task.actions) and not any(
                    members & set(e.delete) for a in task.actions for e in a.conditional):
                result.append(tuple(group))
        return result

    # ----------------------------------------------------------------- symmetry
    @property
    def sequential(self) -> bool:
        """Does every step hold at most one action (``seq``, or ∃-step on a one-hand task:
        every action solitary)? Then a sequential plan's length is the horizon it needs."""
        if self._sequential is None:
            self._sequential = all(self._solitary())
        return self._sequential

    def _solitary(self) -> list[bool]:
        """Per action: does the encoding keep it alone in its step? Always with ``seq``. With
        ∃-step, when a mutex group has a member in every action's precondition (the hand of
        a one-hand domain) and every action that requires this action's member also deletes
        it: then each such pair disables one another whichever runs first, and actions that
        require another member of the group exclude it. O(actions x groups), no pair test."""
        n = len(self.task.actions)
        if self.semantics == "seq":
            return [True] * n
        result = [False] * n
        for group in self.mutexes:
            members = set(group)
            required: list[int] = []  # per action, the one member of the group it requires
            for action in self.task.actions:
                mine = [f for f in action.pre_pos if f in members]
                if len(mine) != 1:
                    break
                required.append(mine[0])
            else:
                all_delete: dict[int, bool] = {}  # member -> every requirer deletes it
                for action, f in zip(self.task.actions, required):
                    deletes = f in action.delete and f not in action.add
                    all_delete[f] = all_delete.get(f, True) and deletes
                for a, f in enumerate(required):
                    result[a] = result[a] or all_delete[f]
        return result

    def _inverse_pairs(self) -> list[tuple[int, int]]:
        """(a, b) where b right after a restores the state a ran in, whatever it was: a's
        adds were false before (negative precondition, or excluded by a required fact of the
        same mutex group), its deletes true (required), and b adds exactly what a deleted,
        deletes exactly what a added, and needs only what holds after a. Only basic facts,
        no conditional effects; both actions alone in their steps."""
        task = self.task
        group_of: dict[int, list[int]] = defaultdict(list)
        for gi, group in enumerate(self.mutexes):
            for f in group:
                group_of[f].append(gi)
        solitary = self._solitary()
        by_effects: dict[tuple[frozenset[int], frozenset[int]], list[int]] = defaultdict(list)
        plain = []
        for i, action in enumerate(task.actions):
            facts = (*action.pre_pos, *action.pre_neg, *action.add, *action.delete)
            ok = (solitary[i] and not action.conditional
                  and not any(f in task.derived for f in facts))
            plain.append(ok)
            if ok:
                adds = frozenset(action.add)
                by_effects[(adds, frozenset(action.delete) - adds)].append(i)
        pairs = []
        for i, a in enumerate(task.actions):
            if not plain[i]:
                continue
            adds = frozenset(a.add)
            dels = frozenset(a.delete) - adds
            if not dels <= set(a.pre_pos):
                continue
            required_groups = {gi for p in a.pre_pos for gi in group_of.get(p, ())}
            if not all(f in a.pre_neg or (f not in a.pre_pos and any(
                    gi in required_groups for gi in group_of.get(f, ()))) for f in adds):
                continue
            after_pos = adds | (set(a.pre_pos) - dels)
            after_neg = dels | (set(a.pre_neg) - adds)
            for j in by_effects.get((dels, adds), ()):
                b = task.actions[j]
                if set(b.pre_pos) <= after_pos and set(b.pre_neg) <= after_neg:
                    pairs.append((i, j))
        return pairs

    def start_symmetry(self) -> list[Clause]:
        """Make the symmetry-breaking clauses, and the at-least-one clauses of the
        exactly-one groups, for every step so far and from now on. The planner starts them
        only when it will assume the literal (an emitted constraint): on unconstrained tasks
        both cost more than they prune (in-process A/B: blocksworld-12 1.35x slower with the
        symmetry clauses, gripper-10 seq 1.7x with the at-least-one clauses)."""
        clauses: list[Clause] = []
        if self.symmetry and not self.symmetry_started:
            self.symmetry_started = True
            for t in range(self.horizon):
                self._symmetry_clauses(t, clauses)
        return clauses

    def _symmetry_clauses(self, t: int, clauses: list[Clause]) -> None:
        actions = self.steps[t].actions
        nonempty = self.vars.new()
        # the definitions need no guard: nonempty may always be taken as "some action"
        clauses.extend([-x, nonempty] for x in actions)
        clauses.append([-nonempty, *actions])
        self._nonempty.append(nonempty)
        facts = self.steps[t + 1].facts
        for group in self.exactly_one:  # implied by the encoding: no guard
            clauses.append([facts[f] for f in group])
        g = self.symmetry
        if t > 0:
            clauses.append([-g, -nonempty, self._nonempty[t - 1]])
            before = self.steps[t - 1].actions
            clauses.extend([-g, -before[a], -actions[b]] for a, b in self.inverse_pairs)

    # ----------------------------------------------------------------- analysis
    def _analyse_axioms(self) -> None:
        task = self.task
        basic = [f for f in range(task.num_facts) if f not in task.derived]
        self.basic = basic
        rules: dict[int, list] = defaultdict(list)
        for axiom in task.axioms:
            rules[axiom.head].append(axiom)
        self.rules = rules
        # derived facts no basic fact can influence are constants: their initial value
        influenced: set[int] = set()
        changed = True
        while changed:
            changed = False
            for axiom in task.axioms:
                if axiom.head in influenced:
                    continue
                if any(f not in task.derived or f in influenced
                       for f in axiom.body_pos + axiom.body_neg):
                    influenced.add(axiom.head)
                    changed = True
        initial = task.initial_state()
        self.constant_value = {f: (f in initial) for f in task.derived if f not in influenced}
        # positive cycles among the remaining derived facts
        derived = sorted(f for f in task.derived if f not in self.constant_value)
        edges: dict[int, set[int]] = defaultdict(set)
        for axiom in task.axioms:
            if axiom.head in self.constant_value:
                continue
            # negative dependencies order the layers too; stratification keeps them off cycles
            for f in axiom.body_pos + axiom.body_neg:
                if f in task.derived and f not in self.constant_value:
                    edges[axiom.head].add(f)
        # dependencies first: Tarjan emits a component after everything it points to
        self.derived_components = _sccs(derived, edges)
        self.cyclic = {f for comp in self.derived_components for f in comp
                       if len(comp) > 1 or f in edges.get(f, ())}
        # basic facts each derived fact depends on (for the disabling graph)
        support: dict[int, set[int]] = {}

        def depends(fact: int, seen: set[int]) -> set[int]:
            if fact in support:
                return support[fact]
            result: set[int] = set()
            seen.add(fact)
            for axiom in rules.get(fact, ()):
                for f in axiom.body_pos + axiom.body_neg:
                    if f not in task.derived:
                        result.add(f)
                    elif f not in seen:
                        result |= depends(f, seen)
            support[fact] = result
            return result

        self.support = {f: depends(f, set()) for f in derived}

    def _analyse_effects(self) -> None:
        task = self.task
        adders: dict[int, list] = defaultdict(list)  # fact -> [(action, effect index or -1)]
        deleters: dict[int, list] = defaultdict(list)
        for a, action in enumerate(task.actions):
            adds = set(action.add)
            for f in action.add:
                adders[f].append((a, -1))
            for f in action.delete:
                if f not in adds:
                    deleters[f].append((a, -1))
            for e, effect in enumerate(action.conditional):
                for f in effect.add:
                    if f not in adds:
                        adders[f].append((a, e))
                for f in effect.delete:
                    if f not in adds:
                        deleters[f].append((a, e))
        self.adders, self.deleters = adders, deleters

    def _conditions(self, a: int) -> tuple[set[int], set[int]]:
        """Basic facts whose truth action ``a`` needs (positively, negatively) or reads."""
        action = self.task.actions[a]
        pos, neg = set(), set()
        read: set[int] = set()
        for f in action.pre_pos:
            (read.update(self.support.get(f, ())) if f in self.task.derived else pos.add(f))
        for f in action.pre_neg:
            (read.update(self.support.get(f, ())) if f in self.task.derived else neg.add(f))
        for effect in action.conditional:
            for f in effect.cond_pos + effect.cond_neg:
                if f in self.task.derived:
                    read.update(self.support.get(f, ()))
                else:
                    read.add(f)
        return pos | read, neg | read

    def _exists_step_order(self) -> tuple[list[int], list[tuple[int, int]],
                                          list[list[tuple[int, bool, bool]]]]:
        """The ∃-step execution order and what keeps one step executable in that order.

        For a fact ``f`` and one strongly connected component in its order, let E be the
        members that can falsify the condition "f" (or "not f") and R those that need it. Any
        taken E member must not precede a taken R member. When few pairs are involved they get
        one binary clause each (skipping pairs whose preconditions are mutually exclusive);
        otherwise a *chain* over the component's order expresses the same in linear size
        (Rintanen, Heljanko and Niemelä 2006): ``chain_i`` means "some E member at or before
        position i is taken", and every R member after it is then forbidden.
        """
        task = self.task
        n = len(task.actions)
        mutex_of: dict[int, set[int]] = defaultdict(set)
        for gi, group in enumerate(self.mutexes):
            for f in group:
                mutex_of[f].add(gi)
        needs_true: dict[int, list[int]] = defaultdict(list)  # fact -> actions reading it true
        needs_false: dict[int, list[int]] = defaultdict(list)
        for a in range(n):
            pos, neg = self._conditions(a)
            for f in pos:
                needs_true[f].append(a)
            for f in neg:
                needs_false[f].append(a)
        edges: dict[int, set[int]] = defaultdict(set)  # a -> b: a can disable b
        # (falsifiers, readers) per condition: "f true" and "f false"
        conditions: list[tuple[list[int], list[int]]] = []
        for f, changers in self.deleters.items():
            falsifiers = sorted({a for a, _ in changers})
            conditions.append((falsifiers, needs_true.get(f, [])))
        for f, changers in self.adders.items():
            falsifiers = sorted({a for a, _ in changers})
            conditions.append((falsifiers, needs_false.get(f, [])))
        if sum(len(fs) * len(rs) for fs, rs in conditions) > self.solitary_above:
            solitary = self._solitary()
            self._alone = [a for a in range(n) if solitary[a]]
            if self._alone:  # they interfere with no one: the constraint keeps them alone
                conditions = [([a for a in fs if not solitary[a]],
                               [b for b in rs if not solitary[b]]) for fs, rs in conditions]
        for falsifiers, readers in conditions:
            for a in falsifiers:  # a clock fact: every action reads and deletes it (10k x 10k)
                _check(self.deadline)
                edges[a].update(b for b in readers if b != a)
        pre_pos = [set(task.actions[a].pre_pos) for a in range(n)]
        pre_neg = [set(task.actions[a].pre_neg) for a in range(n)]
        # per action, the member of each mutex group its precondition requires (an action
        # that required two members of one group could never run; it keeps them all)
        group_members: list[dict[int, int]] = []
        for a in range(n):
            required: dict[int, int] = {}
            for f in pre_pos[a]:
                for gi in mutex_of.get(f, ()):
                    required[gi] = f if gi not in required else -1
            group_members.append(required)

        def exclusive(a: int, b: int) -> bool:
            if pre_pos[a] & pre_neg[b] or pre_neg[a] & pre_pos[b]:
                return True
            mine, theirs = group_members[a], group_members[b]
            if len(theirs) < len(mine):
                mine, theirs = theirs, mine
            for gi, f in mine.items():  # two different members of one mutex group
                g = theirs.get(gi)
                if g is not None and g != f and f != -1 and g != -1:
                    return True
            return False

        # Tarjan yields components dependencies-first: if a disables b, b's component comes
        # first, which is the execution order we need (b must run before a).
        order: list[int] = []
        component_of: dict[int, int] = {}
        for ci, component in enumerate(_sccs(list(range(n)), edges, self.deadline)):
            component.sort()
            for a in component:
                component_of[a] = ci
            order.extend(component)
        position = {a: i for i, a in enumerate(order)}
        pairs: set[tuple[int, int]] = set()
        chains: list[list[tuple[int, bool, bool]]] = []
        for falsifiers, readers in conditions:
            by_component: dict[int, tuple[set[int], set[int]]] = defaultdict(
                lambda: (set(), set()))
            for a in falsifiers:
                by_component[component_of[a]][0].add(a)
            for b in readers:
                by_component[component_of[b]][1].add(b)
            for fs, rs in by_component.values():
                if not fs or not rs:
                    continue
                _check(self.deadline)
                members = sorted(fs | rs, key=position.__getitem__)
                local = [(a, b) for a in fs for b in rs
                         if a != b and position[a] < position[b]]
                if not local:
                    continue
                if len(local) <= self.pair_factor * len(members):
                    pairs.update(x for x in local if not exclusive(*x))
                else:
                    chains.append([(x, x in fs, x in rs) for x in members])
        self._edges, self._component_of, self.exclusive = edges, component_of, exclusive
        self._alone_set = frozenset(self._alone)
        self._position = position
        return order, sorted(pairs), chains

    # ----------------------------------------------------------------- clauses
    def _fact_layer(self, clauses: list[Clause], basic_vars: dict[int, int]) -> tuple[int, ...]:
        """Variables for every fact of one step: basic given, derived defined by axioms."""
        task = self.task
        facts = [0] * task.num_facts
        for f, v in basic_vars.items():
            facts[f] = v

        def body(axiom, current=None) -> list[int] | None:
            return self._conjunction(facts, axiom.body_pos, axiom.body_neg, current)

        def define(head_var: int, bodies: list[list[int]]) -> None:
            # head <-> OR of conjunctions
            alternatives = []
            for lits in bodies:
                if not lits:
                    clauses.append([head_var])
                    return
                if len(lits) == 1:
                    alternatives.append(lits[0])
                    clauses.append([-lits[0], head_var])
                    continue
                r = self.vars.new()
                for x in lits:
                    clauses.append([-r, x])
                clauses.append([r] + [-x for x in lits])
                clauses.append([-r, head_var])
                alternatives.append(r)
            clauses.append([-head_var] + alternatives)

        for component in self.derived_components:
            if not any(f in self.cyclic for f in component):
                (f,) = component
                v = self.vars.new()
                facts[f] = v
                bodies = [b for b in (body(x) for x in self.rules.get(f, ())) if b is not None]
                define(v, bodies)
                continue
            # least fixpoint of a positive cycle, unrolled |component| times
            previous: dict[int, int] = {}
            for _ in range(len(component)):
                current: dict[int, int] = {}
                for f in component:
                    current[f] = self.vars.new()
                members = set(component)
                for f in component:
                    bodies = []
                    for axiom in self.rules.get(f, ()):
                        if not previous and members.intersection(axiom.body_pos):
                            continue  # round 0: the members are still false
                        lits = body(axiom, previous)
                        if lits is not None:
                            bodies.append(lits)
                    define(current[f], bodies)
                previous = current
            for f in component:
                facts[f] = previous[f]
        return tuple(facts)

    def _lit(self, facts: Sequence[int], f: int, positive: bool,
             override: dict[int, int] | None = None) -> int | bool:
        """The literal of fact ``f``, or its truth value when it is a constant."""
        if f in self.constant_value:
            return self.constant_value[f] == positive
        v = override[f] if override and f in override else facts[f]
        return v if positive else -v

    def _conjunction(self, facts: Sequence[int], pos: Iterable[int], neg: Iterable[int],
                     override: dict[int, int] | None = None) -> list[int] | None:
        """The literals of a conjunction, without true constants; None if a constant is false."""
        lits: list[int] = []
        for f, positive in [(f, True) for f in pos] + [(f, False) for f in neg]:
            value = self._lit(facts, f, positive, override)
            if value is False:
                return None
            if value is not True:
                lits.append(value)
        return lits

    def _implies(self, clauses: list[Clause], premise: Sequence[int], facts: Sequence[int],
                 pos: Iterable[int], neg: Iterable[int]) -> None:
        """premise-conjunction -> each literal (skipping constants; false constants block)."""
        for f, positive in [(f, True) for f in pos] + [(f, False) for f in neg]:
            value = self._lit(facts, f, positive)
            if value is True:
                continue
            clauses.append([-p for p in premise] + ([] if value is False else [value]))

    def initial(self) -> list[Clause]:
        """Clauses of step 0: the initial state."""
        clauses: list[Clause] = []
        basic_vars = {f: self.vars.new() for f in self.basic}
        for f, v in basic_vars.items():
            clauses.append([v] if f in self.task.init else [-v])
        facts = self._fact_layer(clauses, basic_vars)
        self.steps.append(StepVariables(facts, ()))
        return clauses

    def extend(self) -> list[Clause]:
        """Clauses of one more transition: actions at the current last step, facts after it.

        Every transition is the same clauses over shifted variables, so once one step's
        clauses have been checked to be the previous step's shifted (:class:`StepTemplate`),
        the next steps are made by shifting instead of encoding again: encoding was most of
        the SAT phase on large tasks (PDDLStream's kitchen: 4.0 s of 7.5 s, 15 steps)."""
        t = len(self.steps) - 1
        template = self._template
        if template is not None and template.valid and template.symmetry == self.symmetry_started \
                and self.shift_steps:
            return self._extend_from(template, t)
        start = self.vars.count + 1
        nonempty = len(self._nonempty)
        with _no_cyclic_gc():
            clauses = self._encode_transition()
        self._blocks.append((start, self.vars.count + 1))
        self._learn(t, clauses, self._nonempty[-1] if len(self._nonempty) > nonempty else 0)
        return clauses

    def _learn(self, t: int, clauses: list[Clause], nonempty: int) -> None:
        """Check step ``t``'s clauses against the template of step ``t - 1`` (valid when
        they are its shift), or make them the template to check the next step against."""
        if t < 1:  # the first transition reads the initial layer, laid out differently
            return
        flat, offsets = _flatten(clauses)
        candidate = StepTemplate(t, flat, offsets, self.steps[t].actions,
                                 self.steps[t + 1].facts, nonempty, self.symmetry_started)
        old = self._template
        if old is not None and old.t == t - 1 and old.symmetry == self.symmetry_started \
                and old.offsets == offsets:
            mapped = self._shift(old, t, self._blocks[t][0])
            if mapped is not None and mapped(old.flat) == flat \
                    and mapped(old.actions) == list(candidate.actions) \
                    and mapped(old.facts) == list(candidate.facts) \
                    and mapped([old.nonempty]) == [nonempty]:
                old.valid = True
                return
        self._template = candidate

    def _shift(self, template: StepTemplate, t: int, start: int):
        """The variable renaming that takes the template's transition to step ``t``'s, its
        own block starting at ``start``: the previous transition's variables (the facts at
        the step, its actions) and the template's own ones each move by a constant; the
        session's global variables stay. None when the previous blocks differ in size."""
        p0, p1 = self._blocks[template.t - 1]
        q0, q1 = self._blocks[t - 1]
        if p1 - p0 != q1 - q0:
            return None
        c0, c1 = self._blocks[template.t]
        lo, hi = p0, c1
        delta = [0] * (hi - lo)  # by variable from lo: how far it moves
        delta[0:p1 - p0] = [q0 - p0] * (p1 - p0)
        delta[c0 - lo:c1 - lo] = [start - c0] * (c1 - c0)

        def mapped(lits: Sequence[int]) -> list[int]:
            return [x + delta[x - lo] if lo <= x < hi
                    else (x - delta[-x - lo] if lo <= -x < hi else x) for x in lits]

        return mapped

    def _extend_from(self, template: StepTemplate, t: int) -> list[Clause]:
        start = self.vars.count + 1
        mapped = self._shift(template, t, start)
        if mapped is None:  # cannot happen while steps stay alike; encode, and check again
            template.valid = False
            return self.extend()
        c0, c1 = self._blocks[template.t]
        self.vars.count += c1 - c0
        self._blocks.append((start, self.vars.count + 1))
        before = self.steps[t].facts
        self.steps[t] = StepVariables(before, tuple(mapped(template.actions)))
        self.steps.append(StepVariables(tuple(mapped(template.facts)), ()))
        if template.nonempty:
            self._nonempty.extend(mapped([template.nonempty]))
        offsets = template.offsets
        with _no_cyclic_gc():
            flat = mapped(template.flat)
            return [flat[a:b] for a, b in zip(offsets, offsets[1:])]

    def _encode_transition(self) -> list[Clause]:
        """:meth:`extend`'s clauses, encoded from the task."""
        task = self.task
        t = len(self.steps) - 1
        before = self.steps[t].facts
        clauses: list[Clause] = []
        actions = tuple(self.vars.block(len(task.actions)))
        basic_vars = {f: self.vars.new() for f in self.basic}
        firing: dict[tuple[int, int], int] = {}
        for a, action in enumerate(task.actions):
            av = actions[a]
            self._implies(clauses, [av], before, action.pre_pos, action.pre_neg)
            adds = set(action.add)
            for f in action.add:
                clauses.append([-av, basic_vars[f]])
            for e in range(len(action.conditional)):
                firing[(a, e)] = self.vars.new()

            def rescuers(f: int, a: int = a, action=action) -> list[int]:
                # PDDL: an add wins over a delete of the same fact by the same action
                return [firing[(a, e)] for e, other in enumerate(action.conditional)
                        if f in other.add]

            for f in action.delete:
                if f not in adds:
                    clauses.append([-av, -basic_vars[f]] + rescuers(f))
            for e, effect in enumerate(action.conditional):
                fv = firing[(a, e)]
                clauses.append([-fv, av])
                condition = self._conjunction(before, effect.cond_pos, effect.cond_neg)
                if condition is None:
                    clauses.append([-fv])
                    continue
                for x in condition:
                    clauses.append([-fv, x])
                clauses.append([fv, -av] + [-x for x in condition])
                for f in effect.add:
                    if f not in adds:
                        clauses.append([-fv, basic_vars[f]])
            for e, effect in enumerate(action.conditional):
                for f in effect.delete:
                    if f not in adds:
                        clauses.append([-firing[(a, e)], -basic_vars[f]] + rescuers(f))

        def changer(entry: tuple[int, int]) -> int:
            a, e = entry
            return actions[a] if e < 0 else firing[(a, e)]

        for f, v in basic_vars.items():
            previous = before[f]
            clauses.append([previous, -v] + [changer(x) for x in self.adders.get(f, ())])
            clauses.append([-previous, v] + [changer(x) for x in self.deleters.get(f, ())])
        if self.semantics == "seq":
            clauses.extend(at_most_one(actions, self.vars))
        else:
            if self._alone:
                self._alone_clauses(actions, clauses)
            for a, b in self._exclusions:
                clauses.append([-actions[a], -actions[b]])
            for chain in self._chains:
                previous = 0
                for a, falsifies, reads in chain:
                    if reads and previous:
                        clauses.append([-previous, -actions[a]])
                    if falsifies:
                        current = self.vars.new()
                        clauses.append([-actions[a], current])
                        if previous:
                            clauses.append([-previous, current])
                        previous = current
        facts = self._fact_layer(clauses, basic_vars)
        self.steps[t] = StepVariables(before, actions)
        self.steps.append(StepVariables(facts, ()))
        if self.symmetry_started:
            self._symmetry_clauses(t, clauses)
        for group in self.mutexes:  # invariants at the new step (redundant but strong)
            lits = [facts[f] for f in group if facts[f]]
            clauses.extend(at_most_one(lits, self.vars))
        return clauses

    def _alone_clauses(self, actions: Sequence[int], clauses: list[Clause]) -> None:
        """At most one solitary action per step, and none beside any other action: linear
        (a ladder and one literal "a solitary action runs") instead of pairs."""
        alone = [actions[a] for a in self._alone]
        clauses.extend(at_most_one(alone, self.vars))
        if len(alone) < len(actions):
            busy = self.vars.new()
            clauses.extend([-x, busy] for x in alone)
            solitary = set(alone)
            clauses.extend([-busy, -x] for x in actions if x not in solitary)

    def goal(self, t: int) -> tuple[int, list[Clause]]:
        """A literal that, assumed true, demands the goal at step ``t``, and its clauses."""
        g = self.vars.new()
        clauses: list[Clause] = []
        self._implies(clauses, [g], self.steps[t].facts, self.task.goal_pos, self.task.goal_neg)
        return g, clauses

    def never_together(self, a: int, b: int) -> bool:
        """True when the encoding already keeps ``a`` and ``b`` out of one step (∃-step):
        they interfere inside one component, where the order admits no pair in which one
        disables the other after it ran, or their preconditions exclude each other."""
        if self.semantics != "exists":
            return a != b
        if self._alone and a != b and (a in self._alone_set or b in self._alone_set):
            return True
        if self._component_of[a] == self._component_of[b]:
            first, second = (a, b) if self._position[a] < self._position[b] else (b, a)
            if second in self._edges.get(first, ()):  # the earlier would disable the later
                return True
        return self.exclusive(a, b)

    @property
    def order(self) -> list[int]:
        """Action indices in the order actions of one step execute (∃-step), else 0..n-1."""
        return self._order

    @property
    def horizon(self) -> int:
        return len(self.steps) - 1

    def decode(self, true_vars: set[int], horizon: int) -> list[int]:
        """The plan (action indices) in a model: per step, the actions in ∃-step order."""
        plan: list[int] = []
        for t in range(horizon):
            actions = self.steps[t].actions
            plan.extend(a for a in self._order if actions[a] in true_vars)
        return plan

    def action_variables(self, horizon: int) -> list[int]:
        return [v for t in range(horizon) for v in self.steps[t].actions]


def at_most_one(lits: Sequence[int], vars_: Vars) -> list[Clause]:
    """Sequential-counter (ladder) at-most-one: 3n clauses and n auxiliary variables."""
    n = len(lits)
    if n <= 1:
        return []
    if n <= 5:
        return [[-lits[i], -lits[j]] for i in range(n) for j in range(i + 1, n)]
    clauses: list[Clause] = []
    s = vars_.block(n - 1)
    clauses.append([-lits[0], s[0]])
    for i in range(1, n - 1):
        clauses.append([-lits[i], s[i]])
        clauses.append([-s[i - 1], s[i]])
        clauses.append([-lits[i], -s[i - 1]])
    clauses.append([-lits[n - 1], -s[n - 2]])
    return clauses
