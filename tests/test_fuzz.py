"""Fuzz the reader: mutated valid files raise only our typed errors, never anything else."""

import contextlib
import re

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_parser import FULL, PROBLEM

from coast_z3.domains import classical
from coast_z3.errors import CoastZ3Error
from coast_z3.pddl import ground, parse_domain, parse_problem

SOURCES = [
    (FULL, PROBLEM),
    (classical.domain_text("briefcase"), classical.briefcase(3, 2, 0)),
    (classical.domain_text("warehouse"), classical.warehouse(2, 2, seed=0)),
    (classical.domain_text("logistics"), classical.logistics(2, 2, seed=0)),
]
TOKEN = re.compile(r"\(|\)|[^\s()]+")
POOL = ["(", ")", "-", "?x", ":action", ":parameters", "and", "or", "not", "either", "forall",
        "exists", "when", "=", "(=", "increase", "1e999", "nan", "object", ":derived", "(and)",
        ";", "\x00", "é", ":types", ":requirements", ":fluents"]

settings.register_profile("fuzz", max_examples=250, deadline=None, database=None,
                          suppress_health_check=[HealthCheck.too_slow])


def _mutate(text: str, data) -> str:
    tokens = TOKEN.findall(text)
    kind = data.draw(st.sampled_from(["truncate", "swap", "delete", "insert", "duplicate"]))
    if kind == "truncate":
        return text[: data.draw(st.integers(0, len(text)))]
    i = data.draw(st.integers(0, len(tokens) - 1))
    if kind == "swap":
        j = data.draw(st.integers(0, len(tokens) - 1))
        tokens[i], tokens[j] = tokens[j], tokens[i]
    elif kind == "delete":
        del tokens[i]
    elif kind == "insert":
        tokens.insert(i, data.draw(st.sampled_from(POOL)))
    else:
        tokens.insert(i, tokens[i])
    return " ".join(tokens)


def _check(domain_text: str, problem_text: str) -> None:
    try:
        domain = parse_domain(domain_text, "fuzz-domain.pddl")
        problem = parse_problem(problem_text, domain, "fuzz-problem.pddl")
    except CoastZ3Error as error:
        assert str(error)  # every typed error renders a message
        return
    # a mutation that still parses must also ground or fail with a typed error
    with contextlib.suppress(CoastZ3Error):
        ground(domain, problem)


@settings(settings.get_profile("fuzz"))
@given(source=st.sampled_from(SOURCES), data=st.data())
def test_mutated_domains_raise_only_typed_errors(source, data):
    domain_text, problem_text = source
    _check(_mutate(domain_text, data), problem_text)


@settings(settings.get_profile("fuzz"))
@given(source=st.sampled_from(SOURCES), data=st.data())
def test_mutated_problems_raise_only_typed_errors(source, data):
    domain_text, problem_text = source
    _check(domain_text, _mutate(problem_text, data))
