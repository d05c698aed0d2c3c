"""Compile ``forbid``, ``never`` and ``always`` constraints into the PDDL model (for Fast Downward).

The result is a new :class:`Domain` and :class:`Problem` built on the parsed model, never by
editing PDDL text:

* ``forbid(a(args), when=c)`` adds ``(not (and <pattern equalities> c'))`` to the precondition
  of ``a``, with the pattern's variables renamed to ``a``'s parameters; ground blocks (every
  argument given, ``c`` a conjunction of ground facts: what the refinement loop learns) are
  gathered per action into one derived ``(coast-forbidden-a <a's parameters>)``, required
  false (see the comment in :func:`compile_to_pddl`);
* ``never(c)`` (and ``always(c)`` as ``never(not c)``) adds a derived predicate
  ``(coast-violates-<id>)`` defined as ``(exists (<free variables>) c)`` and requires it false
  before every action and in the goal. Every state of a plan is either the state before some
  action or the final state, so no plan passes through a violating state.

Counting, ordering, successor-state (``next``) and raw Z3 constraints have no such compact
form: they raise :class:`ConstraintError` that says to use the SAT planners.
"""

from __future__ import annotations

import re
from dataclasses import replace

from ..errors import ConstraintError
from ..pddl.model import (
    And,
    Atom,
    Axiom,
    Condition,
    Domain,
    Equal,
    Exists,
    Falsity,
    ForAll,
    Not,
    Or,
    Predicate,
    Problem,
    Truth,
    TypedName,
)
from .model import (
    Always,
    AndCond,
    Cond,
    ConstCond,
    ConstraintSet,
    EqualCond,
    ExistsCond,
    FactCond,
    ForAllCond,
    Forbid,
    Never,
    NextCond,
    NotCond,
    OrCond,
)

VIOLATES = "coast-violates-"
FORBIDDEN = "coast-forbidden-"
EXTRA_REQUIREMENTS = (":negative-preconditions", ":equality", ":disjunctive-preconditions",
                      ":existential-preconditions", ":universal-preconditions",
                      ":derived-predicates")


class _Renamer:
    """Renames constraint variables apart from the action's parameters and each other."""

    def __init__(self, prefix: str) -> None:
        self.prefix = prefix
        self.count = 0

    def fresh(self, name: str) -> str:
        self.count += 1
        return f"?{self.prefix}{self.count}-{name.lstrip('?')}"


def _condition(cond: Cond, names: dict[str, str], renamer: _Renamer, where: str) -> Condition:
    def term(t: str) -> str:
        return names.get(t, t)

    if isinstance(cond, FactCond):
        return Atom(cond.predicate, tuple(term(a) for a in cond.args))
    if isinstance(cond, EqualCond):
        return Equal(term(cond.left), term(cond.right))
    if isinstance(cond, NotCond):
        return Not(_condition(cond.body, names, renamer, where))
    if isinstance(cond, AndCond):
        return And(tuple(_condition(x, names, renamer, where) for x in cond.items))
    if isinstance(cond, OrCond):
        return Or(tuple(_condition(x, names, renamer, where) for x in cond.items))
    if isinstance(cond, (ExistsCond, ForAllCond)):
        inner = dict(names)
        variables = []
        for v in cond.variables:
            inner[v.name] = renamer.fresh(v.name)
            variables.append(TypedName(inner[v.name], v.types))
        body = _condition(cond.body, inner, renamer, where)
        kind = Exists if isinstance(cond, ExistsCond) else ForAll
        return kind(tuple(variables), body)
    if isinstance(cond, ConstCond):
        return Truth() if cond.value else Falsity()
    if isinstance(cond, NextCond):
        raise ConstraintError(f"{where}: next(...) has no PDDL form; use the z3 or pysat "
                              "planner")
    raise TypeError(cond)


def _terms(cond: Condition, out: set[str]) -> None:
    if isinstance(cond, Atom):
        out.update(a for a in cond.args if not a.startswith("?"))
    elif isinstance(cond, Equal):
        out.update(a for a in (cond.left, cond.right) if not a.startswith("?"))
    elif isinstance(cond, Not):
        _terms(cond.operand, out)
    elif isinstance(cond, (And, Or)):
        for x in cond.operands:
            _terms(x, out)
    elif isinstance(cond, (Exists, ForAll)):
        _terms(cond.body, out)


def move_to_constants(domain: Domain, problem: Problem, names: set[str],
                      source: str | None = None) -> tuple[Domain, Problem]:
    """Make the problem objects in ``names`` domain constants, so the domain may name them."""
    known = {c.name for c in domain.constants}
    moved = tuple(o for o in problem.objects if o.name in names and o.name not in known)
    unknown = names - known - {o.name for o in problem.objects}
    if unknown:
        raise ConstraintError("the constraints name unknown object(s) "
                              f"{', '.join(sorted(unknown))}", filename=source)
    return (replace(domain, constants=domain.constants + moved),
            replace(problem, objects=tuple(o for o in problem.objects if o not in moved)))


def _ground_block(c: Forbid) -> bool:
    """Is ``c`` a ground state-action block: every action argument a constant, the state a
    conjunction of ground facts and negated ground facts?"""
    if any(t is None or t.startswith("?") for t in c.action.args):
        return False
    stack = [] if c.when is None else [c.when]
    while stack:
        cond = stack.pop()
        if isinstance(cond, AndCond):
            stack.extend(cond.items)
        elif isinstance(cond, NotCond) and isinstance(cond.body, FactCond):
            stack.append(cond.body)
        elif not (isinstance(cond, FactCond)
                  and not any(a.startswith("?") for a in cond.args)):
            return False
    return True


def _pddl_name(constraint_id: str) -> str:
    return VIOLATES + re.sub(r"[^a-z0-9_-]+", "-", constraint_id.lower())


def compile_to_pddl(constraints: ConstraintSet, domain: Domain,
                    problem: Problem) -> tuple[Domain, Problem]:
    """The domain and problem whose plans are exactly those that keep ``constraints``."""
    extra_pre: dict[str, list[Condition]] = {a.name: [] for a in domain.actions}
    predicates: list[Predicate] = []
    axioms: list[Axiom] = []
    goal_extra: list[Condition] = []
    source = constraints.source
    forbidden: dict[str, list[Condition]] = {}  # action -> the guards of its forbids

    def fail(c, message: str) -> ConstraintError:
        return ConstraintError(f"constraint {c.id}: {message}", filename=source, line=c.line)

    if constraints.callbacks:
        raise fail(constraints.callbacks[0], "raw Z3 callbacks have no PDDL form; use the "
                   "z3 planner")
    for c in constraints.constraints:
        where = f"constraint {c.id}"
        if isinstance(c, Forbid):
            action = domain.action(c.action.name)
            if action is None:
                raise fail(c, f"unknown action {c.action.name!r}")
            names: dict[str, str] = {}
            guard: list[Condition] = []
            for term, param in zip(c.action.args, action.parameters):
                if term is None:
                    continue
                if term.startswith("?"):
                    if term in names:
                        guard.append(Equal(names[term], param.name))
                    else:
                        names[term] = param.name
                else:
                    guard.append(Equal(param.name, term))
            if c.when is not None:
                try:
                    guard.append(_condition(c.when, names, _Renamer(f"c{len(axioms)}x"),
                                            where))
                except ConstraintError as error:
                    raise fail(c, error.message.split(": ", 1)[1]) from None
            if not guard:
                extra_pre[action.name].append(Falsity())
            elif _ground_block(c):
                forbidden.setdefault(action.name, []).append(And(tuple(guard)))
            else:
                extra_pre[action.name].append(Not(And(tuple(guard))))
        elif isinstance(c, (Never, Always)):
            renamer = _Renamer(f"v{len(axioms)}x")
            names = {v.name: renamer.fresh(v.name) for v in c.variables}
            try:
                body = _condition(c.condition, names, renamer, where)
            except ConstraintError as error:
                raise fail(c, error.message.split(": ", 1)[1]) from None
            if isinstance(c, Always):
                body = Not(body)
            if c.variables:
                body = Exists(tuple(TypedName(names[v.name], v.types) for v in c.variables),
                              body)
            name = _pddl_name(c.id)
            predicates.append(Predicate(name, ()))
            axioms.append(Axiom(name, (), body))
            for pre in extra_pre.values():
                pre.append(Not(Atom(name, ())))
            goal_extra.append(Not(Atom(name, ())))
        else:
            raise fail(c, f"{c.kind} constraints have no PDDL form; use the z3 or pysat "
                       "planner")
    # the ground blocks of one action (a learned state-action block: every argument given,
    # the state a conjunction of ground facts): one derived predicate over its parameters,
    # true when one of them holds, required false. Why: Fast Downward's translator
    # multiplies negated conjunctions out into one action per combination, and four learned
    # blocks on move (7 literals each) made 7^4 copies: 11.5 s of translation for a
    # 65-state search (PDDLStream's idtmp; now 0.02 s). Not for the other forbids: on
    # Cooking's reference file (variables, quantified states) the derived form kept the
    # translator busy for minutes where the inline one takes seconds
    for name, guards in forbidden.items():
        action = domain.action(name)
        assert action is not None
        head = f"{FORBIDDEN}{name}"
        predicates.append(Predicate(head, action.parameters))
        axioms.append(Axiom(head, action.parameters,
                            guards[0] if len(guards) == 1 else Or(tuple(guards))))
        extra_pre[name].append(Not(Atom(head, tuple(p.name for p in action.parameters))))
    # objects the constraints name must be domain constants (a domain cannot see the
    # problem's objects), so they move from the problem's :objects to the domain's :constants
    named: set[str] = set()
    for extra in [*extra_pre.values(), [x.condition for x in axioms]]:
        for cond in extra:
            _terms(cond, named)
    domain, problem = move_to_constants(domain, problem, named, source)
    actions = tuple(
        a if not extra_pre[a.name] else replace(
            a, precondition=And((a.precondition, *extra_pre[a.name])))
        for a in domain.actions)
    requirements = tuple(dict.fromkeys(domain.requirements + EXTRA_REQUIREMENTS))
    new_domain = replace(domain, requirements=requirements,
                         predicates=domain.predicates + tuple(predicates),
                         actions=actions, axioms=domain.axioms + tuple(axioms))
    new_problem = replace(problem, goal=And((problem.goal, *goal_extra))) if goal_extra \
        else problem
    return new_domain, new_problem
