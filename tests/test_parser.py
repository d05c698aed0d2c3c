import time

import pytest

from coast_z3.domains import classical
from coast_z3.errors import (
    ArityMismatch,
    DuplicateName,
    PDDLSemanticError,
    PDDLSyntaxError,
    TypeMismatch,
    UndeclaredPredicate,
    UnknownObject,
    UnknownType,
    UnsupportedRequirement,
)
from coast_z3.pddl import parse_domain, parse_problem
from coast_z3.pddl.model import (
    Add,
    And,
    Atom,
    Delete,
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
    Truth,
    TypedName,
    When,
)

FULL = """
(define (domain Full)
  (:requirements :adl :derived-predicates :action-costs)
  (:types block tile - place  place)
  (:constants Table - place)
  (:predicates (on ?b - block ?p - place) (clear ?p - place) (above ?x ?y - block)
               (marked ?p) (any-marked))
  (:functions (total-cost) - number (weight ?b - block) - number)
  (:derived (above ?x ?y - block) (or (on ?x ?y) (exists (?z - block) (and (on ?x ?z) (above ?z ?y)))))
  (:derived (any-marked) (exists (?p) (marked ?p)))
  (:action Move
    :parameters (?b - block ?from ?to - place)
    :precondition (and (on ?b ?from) (clear ?b) (clear ?to) (not (= ?from ?to))
                       (imply (marked ?to) (forall (?o - block) (not (on ?o ?to)))))
    :effect (and (on ?b ?to) (not (on ?b ?from)) (clear ?from)
                 (when (not (= ?to Table)) (not (clear ?to)))
                 (forall (?x - block) (when (above ?x ?b) (marked ?x)))
                 (increase (total-cost) (weight ?b))))
  (:action noop :parameters () :precondition () :effect (increase (total-cost) 2.5)))
"""

PROBLEM = """
(define (problem P1) (:domain full)
  (:objects A B - block t1 - tile)
  (:init (on a table) (on b a) (clear b) (clear t1) (clear table) (= (weight a) 3)
         (= (weight b) 1) (= (total-cost) 0))
  (:goal (and (on a t1) (not (marked t1)) (or (clear a) (any-marked))))
  (:metric minimize (total-cost)))
"""


def test_full_domain_features():
    domain = parse_domain(FULL, "full.pddl")
    assert domain.name == "full"
    assert ":adl" in domain.requirements
    assert {t.name: t.parent for t in domain.types} == {"block": "place", "tile": "place",
                                                       "place": "object"}
    assert domain.constants == (TypedName("table", ("place",)),)
    assert domain.predicate("above").parameters == (TypedName("?x", ("block",)),
                                                     TypedName("?y", ("block",)))
    assert domain.predicate("marked").parameters == (TypedName("?p"),)  # untyped: object
    assert [f.name for f in domain.functions] == ["total-cost", "weight"]
    above = domain.axioms[0]
    assert isinstance(above.condition, Or)
    assert isinstance(above.condition.operands[1], Exists)
    move = domain.action("move")  # names are case-insensitive
    pre = move.precondition
    assert isinstance(pre, And)
    assert Not(Equal("?from", "?to")) in pre.operands
    imply = pre.operands[-1]
    assert isinstance(imply, Imply) and isinstance(imply.consequent, ForAll)
    effects = move.effect.effects
    assert Add(Atom("on", ("?b", "?to"))) in effects
    assert Delete(Atom("on", ("?b", "?from"))) in effects
    assert When(Not(Equal("?to", "table")), Delete(Atom("clear", ("?to",)))) in effects
    assert any(isinstance(e, ForAllEffect) for e in effects)
    assert IncreaseCost(FunctionTerm("weight", ("?b",))) in effects
    noop = domain.action("noop")
    assert noop.precondition == Truth() and noop.effect == IncreaseCost(2.5)


def test_problem_features():
    domain = parse_domain(FULL, "full.pddl")
    problem = parse_problem(PROBLEM, domain, "p.pddl")
    assert problem.name == "p1" and problem.domain_name == "full"
    assert [o.name for o in problem.objects] == ["a", "b", "t1"]
    assert Atom("on", ("a", "table")) in problem.init
    assert dict(problem.init_numeric)[FunctionTerm("weight", ("a",))] == 3.0
    assert problem.uses_action_costs
    assert isinstance(problem.goal, And)


def test_empty_or_and():
    domain = parse_domain("(define (domain d) (:predicates (p)) (:action a :parameters () "
                          ":precondition (or) :effect (and)))")
    assert domain.actions[0].precondition == Falsity()


def test_untyped_pddlstream_style_domain():
    text = """(define (domain pick-and-place)
      (:requirements :strips :equality)
      (:predicates (Conf ?q) (Block ?b) (Pose ?b ?p) (Kin ?b ?q ?p) (AtPose ?b ?p)
                   (AtConf ?q) (Holding ?b) (HandEmpty) (CanMove) (Unsafe ?b ?p))
      (:derived (Unsafe ?b ?p) (exists (?b2 ?p2) (and (Pose ?b2 ?p2) (AtPose ?b2 ?p2)
                                                    (not (= ?b ?b2)))))
      (:action pick :parameters (?b ?p ?q)
        :precondition (and (Kin ?b ?q ?p) (AtPose ?b ?p) (HandEmpty) (AtConf ?q))
        :effect (and (Holding ?b) (CanMove) (not (AtPose ?b ?p)) (not (HandEmpty)))))"""
    domain = parse_domain(text)
    assert domain.action("pick").parameters == tuple(TypedName(n) for n in ("?b", "?p", "?q"))


def test_parse_speed_thirty_blocks():
    text = classical.domain_text("blocksworld")
    problem = classical.blocksworld(30, seed=0)
    best = float("inf")
    for _ in range(5):  # best of five: the machine is shared, the target is 10 ms
        start = time.perf_counter()
        domain = parse_domain(text)
        parse_problem(problem, domain)
        best = min(best, time.perf_counter() - start)
    assert best < 0.05, f"parse took {best * 1000:.1f} ms"


def _domain(body: str, requirements: str = ":adl") -> str:
    return f"(define (domain d)\n  (:requirements {requirements})\n{body})"


BASE = """  (:types block)
  (:predicates (on ?x ?y - block) (clear ?x - block))
"""


@pytest.mark.parametrize("text, error, line, column, fragment", [
    (_domain(BASE + "  (:action a :parameters (?x - block) :precondition (onn ?x ?x) "
             ":effect ())"), UndeclaredPredicate, 5, 54, "undeclared predicate 'onn'"),
    (_domain(BASE + "  (:action a :parameters (?x - block) :precondition (on ?x) "
             ":effect ())"), ArityMismatch, 5, 53, "takes 2 argument(s), found 1"),
    (_domain(BASE + "  (:action a :parameters (?x - blok) :precondition () :effect ())"),
     UnknownType, 5, 32, "unknown type 'blok'"),
    (_domain(BASE + "  (:action a :parameters (?x - block) :precondition (clear ?y) "
             ":effect ())"), UnknownObject, 5, 60, "variable '?y' is not bound"),
    (_domain(BASE + "  (:action a :parameters (?x - block) :precondition (clear c1) "
             ":effect ())"), UnknownObject, 5, 60, "unknown object or constant 'c1'"),
    (_domain(BASE + "  (:action a :parameters (?x ?x - block) :precondition () :effect ())"),
     DuplicateName, 5, 30, "declared twice"),
    (_domain(BASE + "  (:action a :parameters () :precondition () :effect ())\n"
             "  (:action A :parameters () :precondition () :effect ())"), DuplicateName, 6, 3,
     "defined twice"),
    (_domain("  (:types block)\n  (:predicates (p ?x) (p ?y))\n"), DuplicateName, 4, 23,
     "declared twice"),
    (_domain(BASE, ":strips :fluents"), UnsupportedRequirement, 2, 26, "not supported"),
    (_domain(BASE, ":strips :typo"), UnsupportedRequirement, 2, 26, "unknown requirement"),
    (_domain(BASE + "  (:action a :parameters (?x - block) :precondition (< 1 2) :effect ())"),
     UnsupportedRequirement, 5, 53, "numeric comparison"),
    (_domain(BASE + "  (:action a :parameters () :precondition () :effect (decrease (x) 1))"),
     UnsupportedRequirement, 5, 54, "numeric effect"),
    (_domain(BASE + "  (:action a :parameters () :precondition (and (when (clear ?x) (on ?x ?x))) "
             ":effect ())"), PDDLSyntaxError, 5, 48, "not allowed in a condition"),
    (_domain(BASE + "  (:action a :parameters () :precondition () :effect (or))"),
     PDDLSyntaxError, 5, 54, "not allowed in an effect"),
    (_domain(BASE + "  (:action a :parameters () :bogus ())"), PDDLSyntaxError, 5, 29,
     "unexpected ':bogus'"),
    (_domain(BASE + "  (:derived (d ?x) (clear ?x))"), UndeclaredPredicate, 5, 13,
     "must be declared in :predicates"),
    (_domain("  (:types block)\n  (:predicates (d ?x - block) (c ?x - block))\n"
             "  (:derived (d ?x) (c ?x))\n"
             "  (:action a :parameters (?x - block) :precondition () :effect (d ?x))"),
     PDDLSemanticError, 6, 64, "cannot be changed by an effect"),
    (_domain("  (:types a - b b - a)\n"), PDDLSemanticError, 3, 11, "its own supertype"),
    (_domain("  (:types block room)\n  (:predicates (in ?b - block))\n"
             "  (:action a :parameters (?r - room) :precondition (in ?r) :effect ())"),
     TypeMismatch, 5, 56, "has type room"),
    ("(define (problem p) (:domain d))", PDDLSyntaxError, 1, 9, "is this a problem file?"),
    ("(domain d)", PDDLSyntaxError, 1, 1, "expected '(define ...)'"),
    (_domain("  (:predicates (p))\n  (:predicates (q))\n"), DuplicateName, 4, 3,
     "appears twice"),
    (_domain("  (:widgets)\n"), PDDLSyntaxError, 3, 3, "unexpected section ':widgets'"),
])
def test_domain_errors(text, error, line, column, fragment):
    with pytest.raises(error) as info:
        parse_domain(text, "d.pddl")
    got = info.value
    assert fragment in got.message, got.message
    assert (got.filename, got.line, got.column) == ("d.pddl", line, column), str(got)


DOMAIN = _domain(BASE + "  (:constants t - block)\n")


@pytest.mark.parametrize("text, error, line, column, fragment", [
    ("(define (problem p) (:domain other) (:goal ()))", PDDLSemanticError, 1, 30,
     "for domain 'other'"),
    ("(define (problem p) (:domain d) (:objects a - block a - block) (:goal ()))",
     DuplicateName, 1, 53, "declared twice"),
    ("(define (problem p) (:domain d) (:objects a - block) (:init (on a b)) (:goal ()))",
     UnknownObject, 1, 67, "unknown object"),
    ("(define (problem p) (:domain d) (:objects a - block) (:init (on a)) (:goal ()))",
     ArityMismatch, 1, 61, "takes 2"),
    ("(define (problem p) (:domain d) (:objects a - block) (:init (no a)) (:goal ()))",
     UndeclaredPredicate, 1, 62, "undeclared predicate"),
    ("(define (problem p) (:domain d) (:objects a - blk) (:goal ()))", UnknownType, 1, 47,
     "unknown type"),
    ("(define (problem p) (:domain d) (:objects a - block))", PDDLSyntaxError, 1, 1,
     "missing (:goal"),
    ("(define (problem p) (:objects a - block) (:goal ()))", PDDLSyntaxError, 1, 1,
     "missing (:domain"),
    ("(define (problem p) (:domain d) (:goal (clear ?x)))", UnknownObject, 1, 47, "not bound"),
    ("(define (problem p) (:domain d) (:init (= (cost) 1)) (:goal ()))", UndeclaredPredicate,
     1, 43, "undeclared function"),
    ("(define (problem p) (:domain d) (:objects t - place) (:goal ()))", UnknownType, 1, 47,
     "unknown type"),
])
def test_problem_errors(text, error, line, column, fragment):
    domain = parse_domain(DOMAIN)
    with pytest.raises(error) as info:
        parse_problem(text, domain, "p.pddl")
    got = info.value
    assert fragment in got.message, got.message
    assert (got.line, got.column) == (line, column), str(got)


def test_constant_redeclared_as_object_of_same_type_is_accepted():
    domain = parse_domain(DOMAIN)
    problem = parse_problem("(define (problem p) (:domain d) (:objects t - block) (:goal ()))",
                            domain)
    assert problem.objects == (TypedName("t", ("block",)),)


def test_bundled_domains_parse():
    for name in classical.DOMAINS:
        domain = parse_domain(classical.domain_text(name), name)
        assert domain.name == name
