"""An independent plan validator on the lifted semantics.

It executes a plan on the parsed domain and problem directly (no grounding, no task
compilation), so it is a check on the grounder and on every planner backend, not a restatement
of them. Derived predicates are evaluated by their rules, stratum by stratum, on demand.

The first failure is reported in plain words: which step, which action, which part of the
precondition (or of the goal) is false, with the variables replaced by the plan's objects.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass

from ..errors import PDDLSyntaxError, PlanFormatError
from . import writer
from .ground import stratify
from .model import (
    OBJECT,
    Action,
    Add,
    And,
    AndEffect,
    Atom,
    Condition,
    Delete,
    Domain,
    Effect,
    Equal,
    Exists,
    Falsity,
    ForAll,
    ForAllEffect,
    FunctionTerm,
    Imply,
    IncreaseCost,
    Not,
    Or,
    Problem,
    Truth,
    TypedName,
    When,
)
from .sexpr import SList, Symbol, read_all


def _implied_atoms(body: Condition) -> list[Atom]:
    """The positive atoms among the conjuncts of ``body``, and among those of a conjunct
    ``exists`` the ones that mention none of its variables: each must hold whenever ``body``
    does. An axiom ``(UnsafePose ?b ?p)`` whose condition is ``exists ?b2 ?p2 (and (Pose ?b
    ?p) ...)`` is then tried on the Pose atoms, not on every pair of objects (0.25 s of a
    0.6 s toy run with 8 blocks)."""
    found: list[Atom] = []
    for part in (body.operands if isinstance(body, And) else (body,)):
        if isinstance(part, Atom):
            found.append(part)
        elif isinstance(part, Exists):
            names = {v.name for v in part.variables}
            found.extend(a for a in _implied_atoms(part.body) if not names.intersection(a.args))
    return found


@dataclass(frozen=True, slots=True)
class PlanStep:
    """One plan step as written: an action name and its arguments (object names)."""

    name: str
    args: tuple[str, ...]
    line: int | None = None

    def __str__(self) -> str:
        return "(" + " ".join((self.name,) + self.args) + ")"


@dataclass(frozen=True, slots=True)
class ValidationResult:
    valid: bool
    message: str
    failed_step: int | None = None  # 1-based, None when the plan is valid or the goal failed
    steps_executed: int = 0
    cost: float = 0.0
    final_state: frozenset[Atom] = frozenset()

    def __bool__(self) -> bool:
        return self.valid


def read_plan(text: str, filename: str | None = None) -> list[PlanStep]:
    """Read a plan file: one ``(action arg ...)`` per line, ``;`` starts a comment."""
    try:
        nodes = read_all(text, filename)
    except PDDLSyntaxError as error:
        raise PlanFormatError(error.message, filename=filename, line=error.line,
                              column=error.column) from None
    steps: list[PlanStep] = []
    for node in nodes:
        if isinstance(node, Symbol):
            raise PlanFormatError(f"expected '(action arg ...)', found {node.raw!r}",
                                  filename=filename, line=node.line, column=node.column)
        if not node.items:
            raise PlanFormatError("empty step '()'", filename=filename, line=node.line,
                                  column=node.column)
        for item in node.items:
            if isinstance(item, SList):
                raise PlanFormatError("a plan step holds an action name and object names only",
                                      filename=filename, line=item.line, column=item.column)
        symbols = [item.text for item in node.items]  # type: ignore[union-attr]
        steps.append(PlanStep(symbols[0], tuple(symbols[1:]), node.line))
    return steps


def _as_step(step) -> PlanStep:
    if isinstance(step, PlanStep):
        return step
    if hasattr(step, "name") and hasattr(step, "args"):
        return PlanStep(str(step.name).lower(), tuple(str(a).lower() for a in step.args))
    name, args = step
    return PlanStep(str(name).lower(), tuple(str(a).lower() for a in args))


class _Evaluator:
    """Lifted truth of conditions in one state; derived atoms computed lazily per state."""

    def __init__(self, domain: Domain, problem: Problem) -> None:
        self.domain = domain
        self.parents = domain.supertypes()
        self.objects: dict[str, tuple[str, ...]] = {}
        for obj in domain.constants + problem.objects:
            self.objects.setdefault(obj.name, obj.types)
        self.derived_names = domain.derived_predicates
        self.strata = stratify(domain)
        self.axioms_by_stratum: dict[int, list] = {}
        for axiom in domain.axioms:
            self.axioms_by_stratum.setdefault(self.strata[axiom.name], []).append(axiom)
        self.numeric = dict(problem.init_numeric)
        self.uses_costs = problem.uses_action_costs
        self.state: frozenset[Atom] = frozenset()
        self._derived: set[Atom] | None = None

    def is_instance(self, obj: str, types: Sequence[str]) -> bool:
        own = self.objects.get(obj)
        if own is None:
            return False
        for start in own:
            current: str | None = start
            while current is not None:
                if current in types or OBJECT in types:
                    return True
                current = self.parents.get(current)
        return False

    def objects_of(self, types: Sequence[str]) -> list[str]:
        return sorted(o for o in self.objects if self.is_instance(o, types))

    def bindings(self, variables: Sequence[TypedName], binding: dict[str, str]
                 ) -> Iterator[dict[str, str]]:
        for values in itertools.product(*(self.objects_of(v.types) for v in variables)):
            inner = dict(binding)
            inner.update(zip((v.name for v in variables), values))
            yield inner

    def set_state(self, state: frozenset[Atom]) -> None:
        self.state = state
        self._derived = None
        self._index: dict[str, list[tuple[str, ...]]] | None = None

    def _by_predicate(self) -> dict[str, list[tuple[str, ...]]]:
        if getattr(self, "_index", None) is None:
            index: dict[str, list[tuple[str, ...]]] = {}
            for atom in self.state:
                index.setdefault(atom.predicate, []).append(atom.args)
            self._index = index
        return self._index  # type: ignore[return-value]

    def supported_bindings(self, variables: Sequence[TypedName], body: Condition,
                           binding: dict[str, str]) -> Iterator[dict[str, str]]:
        """The bindings of ``variables`` under which ``body`` can be true: those that make
        its positive top-level atoms over basic predicates true in the state (a false one
        makes a conjunction false), the other variables enumerated over their types. The
        same answers as :meth:`bindings`, without the cross product."""
        names = {v.name for v in variables}
        join = [c for c in _implied_atoms(body)
                if c.predicate not in self.derived_names and any(t in names for t in c.args)]
        if not join:
            yield from self.bindings(variables, binding)
            return
        types = {v.name: v.types for v in variables}
        index = self._by_predicate()

        def extend(i: int, current: dict[str, str]) -> Iterator[dict[str, str]]:
            if i == len(join):
                yield current
                return
            atom = join[i]
            for candidate in index.get(atom.predicate, ()):
                if len(candidate) != len(atom.args):
                    continue
                new = dict(current)
                for term, value in zip(atom.args, candidate):
                    bound = new.get(term) if term.startswith("?") else term
                    if bound is None:
                        if term not in types or not self.is_instance(value, types[term]):
                            break
                        new[term] = value
                    elif bound != value:
                        break
                else:
                    yield from extend(i + 1, new)

        rest = [v for v in variables if not any(v.name in c.args for c in join)]
        for found in extend(0, dict(binding)):
            yield from (self.bindings(rest, found) if rest else iter([found]))

    def _axiom_bindings(self, axiom) -> Iterator[dict[str, str]]:
        """Candidate head bindings of an axiom. ``(:derived (Unsafe ?o ?p) (exists (?o2 ?p2)
        (and (Pose ?o ?p) (AtPose ?o2 ?p2) ...)))``: the existential's atoms bind the head's
        variables too (joined with its own, then projected), instead of every object tuple."""
        cond = axiom.condition
        names = {p.name for p in axiom.parameters}
        if not isinstance(cond, Exists) or {v.name for v in cond.variables} & names:
            yield from self.supported_bindings(axiom.parameters, cond, {})
            return
        seen: set[tuple[str, ...]] = set()
        for found in self.supported_bindings(tuple(axiom.parameters) + tuple(cond.variables),
                                             cond.body, {}):
            key = tuple(found[p.name] for p in axiom.parameters)
            if key not in seen:
                seen.add(key)
                yield {p.name: found[p.name] for p in axiom.parameters}

    def derived(self) -> set[Atom]:
        if self._derived is None:
            derived: set[Atom] = set()
            self._derived = derived
            for stratum in sorted(self.axioms_by_stratum):
                changed = True
                while changed:
                    changed = False
                    for axiom in self.axioms_by_stratum[stratum]:
                        for binding in self._axiom_bindings(axiom):
                            head = Atom(axiom.name, tuple(binding[p.name]
                                                          for p in axiom.parameters))
                            if head not in derived and self.truth(axiom.condition, binding):
                                derived.add(head)
                                changed = True
        return self._derived

    def ground_atom(self, atom: Atom, binding: dict[str, str]) -> Atom:
        return Atom(atom.predicate, tuple(binding.get(t, t) for t in atom.args))

    def truth(self, cond: Condition, binding: dict[str, str]) -> bool:
        if isinstance(cond, Atom):
            atom = self.ground_atom(cond, binding)
            if cond.predicate in self.derived_names:
                return atom in self.derived()
            return atom in self.state
        if isinstance(cond, Equal):
            return binding.get(cond.left, cond.left) == binding.get(cond.right, cond.right)
        if isinstance(cond, Not):
            return not self.truth(cond.operand, binding)
        if isinstance(cond, And):
            return all(self.truth(c, binding) for c in cond.operands)
        if isinstance(cond, Or):
            return any(self.truth(c, binding) for c in cond.operands)
        if isinstance(cond, Imply):
            return not self.truth(cond.antecedent, binding) or self.truth(cond.consequent,
                                                                          binding)
        if isinstance(cond, Exists):
            return any(self.truth(cond.body, b)
                       for b in self.supported_bindings(cond.variables, cond.body, binding))
        if isinstance(cond, ForAll):
            return all(self.truth(cond.body, b) for b in self.bindings(cond.variables, binding))
        if isinstance(cond, Truth):
            return True
        if isinstance(cond, Falsity):
            return False
        raise TypeError(f"not a condition: {cond!r}")

    def explain(self, cond: Condition, binding: dict[str, str]) -> str:
        """Why ``cond`` is false under ``binding`` (assumes it is)."""
        if isinstance(cond, Atom):
            return f"{self.ground_atom(cond, binding)} is false"
        if isinstance(cond, Equal):
            return (f"{binding.get(cond.left, cond.left)} and "
                    f"{binding.get(cond.right, cond.right)} are different objects")
        if isinstance(cond, Not):
            inner = cond.operand
            if isinstance(inner, Atom):
                return f"{self.ground_atom(inner, binding)} is true"
            if isinstance(inner, Equal):
                return (f"{binding.get(inner.left, inner.left)} and "
                        f"{binding.get(inner.right, inner.right)} are the same object")
            return f"{self.text(inner, binding)} holds but must not"
        if isinstance(cond, And):
            for part in cond.operands:
                if not self.truth(part, binding):
                    return self.explain(part, binding)
        if isinstance(cond, Or):
            return f"none of the alternatives of {self.text(cond, binding)} holds"
        if isinstance(cond, Imply):
            return (f"{self.text(cond.antecedent, binding)} holds, so "
                    f"{self.text(cond.consequent, binding)} must hold, but "
                    f"{self.explain(cond.consequent, binding)}")
        if isinstance(cond, Exists):
            names = " ".join(v.name for v in cond.variables)
            return f"no value of {names} makes {self.text(cond.body, binding)} true"
        if isinstance(cond, ForAll):
            for bound in self.bindings(cond.variables, binding):
                if not self.truth(cond.body, bound):
                    values = ", ".join(f"{v.name} = {bound[v.name]}" for v in cond.variables)
                    return f"for {values}: {self.explain(cond.body, bound)}"
        if isinstance(cond, Falsity):
            return "the condition (or) is never true"
        return f"{self.text(cond, binding)} is false"

    def text(self, cond: Condition, binding: dict[str, str]) -> str:
        return writer.condition(_substitute(cond, binding))

    def effects(self, effect: Effect, binding: dict[str, str], adds: set[Atom],
                deletes: set[Atom]) -> float:
        cost = 0.0
        if isinstance(effect, AndEffect):
            for part in effect.effects:
                cost += self.effects(part, binding, adds, deletes)
        elif isinstance(effect, Add):
            adds.add(self.ground_atom(effect.atom, binding))
        elif isinstance(effect, Delete):
            deletes.add(self.ground_atom(effect.atom, binding))
        elif isinstance(effect, When):
            if self.truth(effect.condition, binding):
                cost += self.effects(effect.effect, binding, adds, deletes)
        elif isinstance(effect, ForAllEffect):
            for inner in self.bindings(effect.variables, binding):
                cost += self.effects(effect.effect, inner, adds, deletes)
        elif isinstance(effect, IncreaseCost):
            amount = effect.amount
            if isinstance(amount, FunctionTerm):
                term = FunctionTerm(amount.name, tuple(binding.get(t, t) for t in amount.args))
                if term not in self.numeric:
                    raise KeyError(term)
                cost += self.numeric[term]
            else:
                cost += amount
        return cost


def _substitute(cond: Condition, binding: dict[str, str]) -> Condition:
    if isinstance(cond, Atom):
        return Atom(cond.predicate, tuple(binding.get(t, t) for t in cond.args))
    if isinstance(cond, Equal):
        return Equal(binding.get(cond.left, cond.left), binding.get(cond.right, cond.right))
    if isinstance(cond, Not):
        return Not(_substitute(cond.operand, binding))
    if isinstance(cond, And):
        return And(tuple(_substitute(c, binding) for c in cond.operands))
    if isinstance(cond, Or):
        return Or(tuple(_substitute(c, binding) for c in cond.operands))
    if isinstance(cond, Imply):
        return Imply(_substitute(cond.antecedent, binding), _substitute(cond.consequent, binding))
    if isinstance(cond, (Exists, ForAll)):
        inner = {k: v for k, v in binding.items() if k not in {x.name for x in cond.variables}}
        return type(cond)(cond.variables, _substitute(cond.body, inner))
    return cond


class Simulator:
    """Executes actions on the lifted semantics, one step at a time.

    The validator is built on it; tests use it to compare the ground task's semantics with the
    lifted ones state by state.
    """

    def __init__(self, domain: Domain, problem: Problem) -> None:
        self.domain = domain
        self.problem = problem
        self._evaluator = _Evaluator(domain, problem)
        self._actions: dict[str, Action] = {a.name: a for a in domain.actions}
        self.state: frozenset[Atom] = frozenset(problem.init)
        self.cost = 0.0

    @property
    def objects(self) -> dict[str, tuple[str, ...]]:
        return self._evaluator.objects

    def objects_of(self, types: Sequence[str]) -> list[str]:
        return self._evaluator.objects_of(types)

    def derived_atoms(self) -> frozenset[Atom]:
        """The derived atoms true in the current state."""
        self._evaluator.set_state(self.state)
        return frozenset(self._evaluator.derived())

    def _bind(self, step: PlanStep) -> tuple[Action, dict[str, str]] | str:
        action = self._actions.get(step.name)
        if action is None:
            return (f"unknown action {step.name!r}; the domain has "
                    f"{', '.join(sorted(self._actions)) or 'no actions'}")
        if len(step.args) != len(action.parameters):
            return (f"action {action.name!r} takes {len(action.parameters)} argument(s), "
                    f"got {len(step.args)}")
        binding: dict[str, str] = {}
        for param, value in zip(action.parameters, step.args):
            if value not in self.objects:
                return f"unknown object {value!r}"
            if not self._evaluator.is_instance(value, param.types):
                return (f"argument {value!r} for {param.name} must be of type "
                        f"{'/'.join(param.types)}, but is of type "
                        f"{'/'.join(self.objects[value])}")
            binding[param.name] = value
        return action, binding

    def _check(self, step) -> tuple[Action, dict[str, str]] | str:
        """The bound action when ``step`` is applicable now, else the reason it is not."""
        bound = self._bind(_as_step(step))
        if isinstance(bound, str):
            return bound
        action, binding = bound
        self._evaluator.set_state(self.state)
        if not self._evaluator.truth(action.precondition, binding):
            return "precondition not satisfied: " + self._evaluator.explain(
                action.precondition, binding)
        return bound

    def why_not(self, step) -> str | None:
        """None when ``step`` is applicable now, else the reason in plain words."""
        checked = self._check(step)
        return checked if isinstance(checked, str) else None

    def apply(self, step) -> str | None:
        """Apply ``step`` if applicable; returns the reason it is not, else None."""
        checked = self._check(step)
        if isinstance(checked, str):
            return checked
        action, binding = checked
        adds: set[Atom] = set()
        deletes: set[Atom] = set()
        try:
            cost = self._evaluator.effects(action.effect, binding, adds, deletes)
        except KeyError as error:
            term = error.args[0]
            return f"cost ({term.name} {' '.join(term.args)}) has no value in :init"
        self.cost += cost if self._evaluator.uses_costs else 1.0
        self.state = (self.state - deletes) | adds
        return None

    def goal_failure(self) -> str | None:
        """None when the goal holds in the current state, else why not."""
        self._evaluator.set_state(self.state)
        if self._evaluator.truth(self.problem.goal, {}):
            return None
        return self._evaluator.explain(self.problem.goal, {})


def validate_plan(domain: Domain, problem: Problem, plan: Iterable) -> ValidationResult:
    """Execute ``plan`` from the initial state and check every precondition and the goal.

    ``plan`` holds :class:`PlanStep` objects, ``(name, args)`` pairs, or anything with ``name``
    and ``args`` attributes (for example a :class:`GroundAction`).
    """
    simulator = Simulator(domain, problem)
    steps = [_as_step(step) for step in plan]
    for number, step in enumerate(steps, start=1):
        reason = simulator.apply(step)
        if reason is not None:
            where = f"step {number} {step}" + (f" (line {step.line})" if step.line else "")
            return ValidationResult(False, f"{where}: {reason}", number, number - 1,
                                    simulator.cost, simulator.state)
    reason = simulator.goal_failure()
    if reason is not None:
        return ValidationResult(False, f"goal not satisfied after the last step: {reason}",
                                None, len(steps), simulator.cost, simulator.state)
    return ValidationResult(True, f"valid plan: {len(steps)} step(s), cost {simulator.cost:g}",
                            None, len(steps), simulator.cost, simulator.state)
