"""Shared helpers: the bundled classical domains and small generated problems."""

from __future__ import annotations

import pytest

from coast_z3.domains import classical
from coast_z3.pddl import parse_domain, parse_problem

# (domain, problem generator) pairs small enough for breadth-first search and brute force
SMALL_CASES = {
    "blocksworld-4": ("blocksworld", lambda seed: classical.blocksworld(4, seed)),
    "gripper-2": ("gripper", lambda seed: classical.gripper(2, seed)),
    "logistics-2-2": ("logistics", lambda seed: classical.logistics(2, 2, seed=seed)),
    "briefcase-3-2": ("briefcase", lambda seed: classical.briefcase(3, 2, seed)),
    "warehouse-3-3": ("warehouse", lambda seed: classical.warehouse(3, 3, seed=seed)),
}


def load_case(name: str, seed: int = 0):
    domain_name, generator = SMALL_CASES[name]
    domain = parse_domain(classical.domain_text(domain_name), f"{domain_name}.pddl")
    problem = parse_problem(generator(seed), domain, f"{name}.pddl")
    return domain, problem


@pytest.fixture(params=sorted(SMALL_CASES))
def small_case(request):
    return load_case(request.param)


# A PDDLStream toy (poses and kinematics) for the stream and refinement tests
TOY_DOMAIN = """(define (domain toy) (:requirements :strips)
  (:predicates (Block ?b) (Region ?r) (Pose ?b ?p) (AtPose ?b ?p) (Holding ?b) (HandEmpty)
               (Contained ?b ?p ?r) (In ?b ?r) (Conf ?q) (Kin ?b ?p ?q))
  (:action pick :parameters (?b ?p ?q)
    :precondition (and (AtPose ?b ?p) (HandEmpty) (Kin ?b ?p ?q))
    :effect (and (Holding ?b) (not (AtPose ?b ?p)) (not (HandEmpty))))
  (:action place :parameters (?b ?p ?r ?q)
    :precondition (and (Holding ?b) (Contained ?b ?p ?r) (Kin ?b ?p ?q))
    :effect (and (AtPose ?b ?p) (HandEmpty) (In ?b ?r) (not (Holding ?b)))))"""
TOY_STREAMS = """(define (stream toy)
  (:stream sample-pose :inputs (?b ?r) :domain (and (Block ?b) (Region ?r))
    :outputs (?p) :certified (and (Pose ?b ?p) (Contained ?b ?p ?r)))
  (:stream inverse-kinematics :inputs (?b ?p) :domain (Pose ?b ?p)
    :outputs (?q) :certified (and (Conf ?q) (Kin ?b ?p ?q))))"""


def pytest_terminal_summary(terminalreporter):
    """How many documentation snippets tests/test_docs.py ran and skipped (and why)."""
    import sys

    docs = sys.modules.get("test_docs")
    if docs is None or not docs.SEEN:
        return
    ran = [s for s in docs.SEEN if s[1] == "ran"]
    skipped = [s for s in docs.SEEN if s[1] == "skipped"]
    terminalreporter.write_line(f"docs snippets: {len(ran)} ran, {len(skipped)} skipped")
    for where, _, reason in skipped:
        terminalreporter.write_line(f"  skipped {where}: {reason}")
