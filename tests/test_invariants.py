"""Invariant synthesis: the known invariants are found, and every group holds in reachable states."""

from __future__ import annotations

from collections import deque

import pytest
from conftest import SMALL_CASES, load_case

from coast_z3.domains import classical
from coast_z3.pddl import ground, parse_domain, parse_problem
from coast_z3.pddl.invariants import synthesise


def _task(domain_name, problem_text):
    domain = parse_domain(classical.domain_text(domain_name))
    return ground(domain, parse_problem(problem_text, domain))


def _shown(task):
    return {str(inv) for inv in synthesise(task).invariants}


def test_blocksworld_invariants():
    shown = _shown(_task("blocksworld", classical.blocksworld(6, seed=1)))
    assert "{(handempty), (holding *)}" in shown
    assert "{(holding ?p0), (on ?p0 *), (ontable ?p0)}" in shown
    assert "{(clear ?p0), (holding ?p0), (on * ?p0)}" in shown


def test_gripper_and_logistics_invariants():
    assert {"{(at ?p0 *), (carry ?p0 *)}", "{(carry * ?p0), (free ?p0)}",
            "{(at-robby *)}"} <= _shown(_task("gripper", classical.gripper(3)))
    assert "{(at ?p0 *), (in ?p0 *)}" in _shown(_task("logistics", classical.logistics(2, 3)))


def test_groups_are_ground_facts_of_one_block():
    task = _task("blocksworld", classical.blocksworld(5, seed=0))
    groups = synthesise(task).groups
    names = [{task.fact_name(f) for f in g} for g in groups]
    assert {"(handempty)", *(f"(holding b{i})" for i in range(1, 6))} in names
    # no group is a subset of another
    sets = [set(g) for g in groups]
    assert not any(a < b for a in sets for b in sets)


def _reachable(task, limit=20000):
    start = task.initial_state()
    seen = {start}
    queue = deque([start])
    while queue and len(seen) < limit:
        state = queue.popleft()
        for action in task.actions:
            if task.applicable(action, state):
                nxt = task.apply(action, state)
                if nxt not in seen:
                    seen.add(nxt)
                    queue.append(nxt)
    return seen


@pytest.mark.parametrize("name", sorted(SMALL_CASES))
@pytest.mark.parametrize("seed", [0, 1])
def test_every_reachable_state_satisfies_every_group(name, seed):
    domain, problem = load_case(name, seed)
    task = ground(domain, problem)
    groups = synthesise(task).groups
    for state in _reachable(task):
        for group in groups:
            assert sum(f in state for f in group) <= 1, [task.fact_name(f) for f in group]


def test_unbalanced_action_rejects_the_candidate():
    # "drop" makes (holding ?x) false without making anything else true, and "conjure" makes a
    # second object held without releasing the first: no invariant may group holding with
    # handempty, and holding alone is not at-most-one.
    domain = parse_domain("""
    (define (domain hands) (:requirements :strips)
      (:predicates (handempty) (holding ?x))
      (:action grab :parameters (?x) :precondition (handempty)
        :effect (and (holding ?x) (not (handempty))))
      (:action conjure :parameters (?x ?y) :precondition (holding ?x)
        :effect (holding ?y)))""")
    problem = parse_problem("""
    (define (problem p) (:domain hands) (:objects a b) (:init (handempty))
      (:goal (and (holding a) (holding b))))""", domain)
    task = ground(domain, problem)
    assert synthesise(task).groups == ()


def test_counted_initial_state_violation():
    domain = parse_domain("""
    (define (domain two) (:requirements :strips)
      (:predicates (at ?x ?l))
      (:action move :parameters (?x ?a ?b) :precondition (at ?x ?a)
        :effect (and (at ?x ?b) (not (at ?x ?a)))))""")
    problem = parse_problem("""
    (define (problem p) (:domain two) (:objects r l1 l2 l3)
      (:init (at r l1) (at r l2)) (:goal (at r l3)))""", domain)
    task = ground(domain, problem)
    assert "{(at ?p0 *)}" not in {str(i) for i in synthesise(task).invariants}
