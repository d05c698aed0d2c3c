"""Fuzz the reader: mutated valid files raise only our typed errors, never anything else."""

import contextlib
import re

from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from test_parser import FULL, PROBLEM

from coast_z3.domains import classical
from coast_z3.errors import CoastZ3Error
from coast_z3.pddl import domain_to_pddl, ground, parse_domain, parse_problem
from coast_z3.pddl.parser import MAX_NUMBER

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

# derandomized: the same examples on every run, so a CI run cannot fail on a draw that the
# developer's run never made (a cost token "0)(" once restructured the domain in CI only)
settings.register_profile("fuzz", max_examples=250, deadline=None, database=None,
                          derandomize=True, suppress_health_check=[HealthCheck.too_slow])


def _mutate(text: str, data) -> str:
    # comments go first: joined onto one line, a header comment swallowed the whole file
    tokens = TOKEN.findall(re.sub(r";[^\n]*", "", text))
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


# ----------------------------------------------------------------------------- tokens and depth

COST_DOMAIN = """(define (domain d) (:requirements :action-costs) (:predicates (p ?x))
 (:functions (total-cost) - number)
 (:action a :parameters (?x) :precondition (and) :effect (and (p ?x) (increase (total-cost) {cost}))))"""
TOKEN_TEXT = st.text(st.characters(blacklist_categories=("Cs",)), min_size=1, max_size=12)


@settings(settings.get_profile("fuzz"), max_examples=120)
@given(cost=TOKEN_TEXT | st.from_regex(r"-?[0-9]{0,40}(\.[0-9]{0,8})?([eE]-?[0-9]{1,4})?",
                                       fullmatch=True))
def test_any_cost_token_is_a_pddl_number_or_a_typed_error(cost):
    # a token with a parenthesis or a comment is no longer one token: "0)(" closes the
    # increase and adds "()", an empty effect, to a domain that is valid PDDL
    assume(not any(c in cost for c in "();"))
    try:
        domain = parse_domain(COST_DOMAIN.format(cost=cost), "fuzz-domain.pddl")
    except CoastZ3Error:
        return
    amount = domain.actions[0].effect.effects[1].amount
    # accepted: PDDL's syntax, a value every backend can use, and the writer round-trips it
    assert re.fullmatch(r"[0-9]+(\.[0-9]+)?", cost.strip().lower(), re.ASCII)
    assert 0 <= amount <= MAX_NUMBER
    assert parse_domain(domain_to_pddl(domain)) == domain


@settings(settings.get_profile("fuzz"))
@given(name=TOKEN_TEXT)
def test_any_object_name_is_a_pddl_name_or_a_typed_error(name):
    domain = parse_domain(COST_DOMAIN.format(cost=1), "fuzz-domain.pddl")
    problem_text = (f"(define (problem x) (:domain d) (:objects {name}) (:init) "
                    f"(:goal (p {name})))")
    try:
        problem = parse_problem(problem_text, domain, "fuzz-problem.pddl")
    except CoastZ3Error:
        return
    assert all(re.fullmatch(r"@?[a-z][a-z0-9_-]*", o.name, re.ASCII) for o in problem.objects)


@settings(settings.get_profile("fuzz"), max_examples=60)
@given(ops=st.lists(st.sampled_from(["and", "or", "not", "imply", "exists (?v)", "forall (?v)"]),
                    min_size=1, max_size=400))
def test_any_nesting_of_a_goal_grounds_or_is_a_typed_error(ops):
    goal = "(p o)"
    for op in ops:
        goal = f"({op} {goal})" if op != "imply" else f"(imply (p o) {goal})"
    domain = parse_domain(COST_DOMAIN.format(cost=1), "fuzz-domain.pddl")
    _check(domain_to_pddl(domain), f"(define (problem x) (:domain d) (:objects o) (:init) "
                                   f"(:goal {goal}))")
