"""Print the model back to PDDL text.

The output parses back to an equal model (round-trip tested), which is what the Fast Downward
backend and COAST's rewritten domains rely on: PDDL is produced from the model, never by
editing a user's file as a string.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from decimal import Decimal

from .model import (
    OBJECT,
    Action,
    Add,
    And,
    AndEffect,
    Atom,
    Axiom,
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


def _type_ref(types: Sequence[str]) -> str:
    return types[0] if len(types) == 1 else "(either " + " ".join(types) + ")"


def typed_list(names: Iterable[TypedName]) -> str:
    """``?a ?b - t ?c - u``: consecutive names of the same type share one ``- type``."""
    parts: list[str] = []
    group: list[str] = []
    group_types: tuple[str, ...] | None = None
    for item in names:
        if group and item.types != group_types:
            parts.append(_group(group, group_types))
            group = []
        group.append(item.name)
        group_types = item.types
    if group:
        parts.append(_group(group, group_types))
    return " ".join(parts)


def _group(names: list[str], types: tuple[str, ...] | None) -> str:
    if types is None or types == (OBJECT,):
        return " ".join(names)
    return " ".join(names) + " - " + _type_ref(types)


def function_term(term: FunctionTerm) -> str:
    return "(" + " ".join((term.name,) + term.args) + ")"


def _number(value: float) -> str:
    # positional, never '1e-07': the reader takes PDDL's digits-and-point numbers only
    if float(value).is_integer():
        return str(int(value))
    return format(Decimal(repr(float(value))), "f")


def condition(cond: Condition) -> str:
    """One condition as PDDL text."""
    if isinstance(cond, Atom):
        return str(cond)
    if isinstance(cond, Truth):
        return "(and)"
    if isinstance(cond, Falsity):
        return "(or)"
    if isinstance(cond, Equal):
        return f"(= {cond.left} {cond.right})"
    if isinstance(cond, Not):
        return f"(not {condition(cond.operand)})"
    if isinstance(cond, And):
        return "(and " + " ".join(condition(c) for c in cond.operands) + ")"
    if isinstance(cond, Or):
        return "(or " + " ".join(condition(c) for c in cond.operands) + ")"
    if isinstance(cond, Imply):
        return f"(imply {condition(cond.antecedent)} {condition(cond.consequent)})"
    if isinstance(cond, Exists):
        return f"(exists ({typed_list(cond.variables)}) {condition(cond.body)})"
    if isinstance(cond, ForAll):
        return f"(forall ({typed_list(cond.variables)}) {condition(cond.body)})"
    raise TypeError(f"not a condition: {cond!r}")


def effect(eff: Effect) -> str:
    """One effect as PDDL text."""
    if isinstance(eff, Add):
        return str(eff.atom)
    if isinstance(eff, Delete):
        return f"(not {eff.atom})"
    if isinstance(eff, AndEffect):
        return "(and " + " ".join(effect(e) for e in eff.effects) + ")"
    if isinstance(eff, When):
        return f"(when {condition(eff.condition)} {effect(eff.effect)})"
    if isinstance(eff, ForAllEffect):
        return f"(forall ({typed_list(eff.variables)}) {effect(eff.effect)})"
    if isinstance(eff, IncreaseCost):
        amount = eff.amount if isinstance(eff.amount, FunctionTerm) else None
        text = function_term(amount) if amount is not None else _number(eff.amount)  # type: ignore
        return f"(increase {function_term(eff.target)} {text})"
    raise TypeError(f"not an effect: {eff!r}")


def _action(action: Action) -> str:
    return (
        f"  (:action {action.name}\n"
        f"    :parameters ({typed_list(action.parameters)})\n"
        f"    :precondition {condition(action.precondition)}\n"
        f"    :effect {effect(action.effect)})"
    )


def _axiom(axiom: Axiom) -> str:
    head = " ".join([axiom.name, typed_list(axiom.parameters)]).strip()
    return f"  (:derived ({head})\n    {condition(axiom.condition)})"


def domain_to_pddl(domain: Domain) -> str:
    """The domain as a PDDL file."""
    lines = [f"(define (domain {domain.name})"]
    if domain.requirements:
        lines.append("  (:requirements " + " ".join(domain.requirements) + ")")
    if domain.types:
        lines.append("  (:types " + " ".join(
            f"{t.name} - {t.parent}" if t.parent not in (None, OBJECT) else t.name
            for t in domain.types) + ")")
    if domain.constants:
        lines.append(f"  (:constants {typed_list(domain.constants)})")
    if domain.predicates:
        lines.append("  (:predicates")
        for predicate in domain.predicates:
            inner = " ".join([predicate.name, typed_list(predicate.parameters)]).strip()
            lines.append(f"    ({inner})")
        lines.append("  )")
    if domain.functions:
        lines.append("  (:functions " + " ".join(
            "(" + " ".join([f.name, typed_list(f.parameters)]).strip() + ") - number"
            for f in domain.functions) + ")")
    lines.extend(_axiom(axiom) for axiom in domain.axioms)
    lines.extend(_action(action) for action in domain.actions)
    lines.append(")")
    return "\n".join(lines) + "\n"


def problem_to_pddl(problem: Problem) -> str:
    """The problem as a PDDL file."""
    lines = [f"(define (problem {problem.name})", f"  (:domain {problem.domain_name})"]
    if problem.requirements:
        lines.append("  (:requirements " + " ".join(problem.requirements) + ")")
    if problem.objects:
        lines.append(f"  (:objects {typed_list(problem.objects)})")
    lines.append("  (:init")
    lines.extend(f"    {atom}" for atom in problem.init)
    lines.extend(f"    (= {function_term(term)} {_number(value)})"
                 for term, value in problem.init_numeric)
    lines.append("  )")
    lines.append(f"  (:goal {condition(problem.goal)})")
    if problem.metric is not None:
        lines.append(f"  (:metric {problem.metric.direction} "
                     f"{function_term(problem.metric.expression)})")
    lines.append(")")
    return "\n".join(lines) + "\n"
