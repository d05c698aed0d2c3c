"""Cross-check our parser against the independent ``pddl`` package (AI-Planning)."""

import pytest

pddl = pytest.importorskip("pddl")
from pddl import parse_domain as their_domain  # noqa: E402
from pddl import parse_problem as their_problem  # noqa: E402

from coast_z3.domains import classical  # noqa: E402
from coast_z3.pddl import parse_domain, parse_problem  # noqa: E402

CASES = {
    "blocksworld": lambda: classical.blocksworld(6, 3),
    "gripper": lambda: classical.gripper(3),
    "logistics": lambda: classical.logistics(2, 3, seed=1),
    # briefcase is left out: the pddl package demands :numeric-fluents for per-object cost
    # functions, which IPC's :action-costs allows
    "warehouse": lambda: classical.warehouse(3, 3, seed=2),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_same_declarations_as_pddl_package(name, tmp_path):
    domain_text = classical.domain_text(name)
    problem_text = CASES[name]()
    (tmp_path / "d.pddl").write_text(domain_text)
    (tmp_path / "p.pddl").write_text(problem_text)
    theirs = their_domain(str(tmp_path / "d.pddl"))
    their_p = their_problem(str(tmp_path / "p.pddl"))
    ours = parse_domain(domain_text)
    our_p = parse_problem(problem_text, ours)

    assert {p.name: p.arity for p in ours.predicates} == {
        str(p.name): p.arity for p in theirs.predicates} | {
        str(p.name): p.arity for p in getattr(theirs, "derived_predicates", ())
        if hasattr(p, "arity")}
    assert {a.name: len(a.parameters) for a in ours.actions} == {
        str(a.name): len(a.parameters) for a in theirs.actions}
    assert {t.name for t in ours.types} == {str(t) for t in theirs.types} - {"object"}
    assert {o.name for o in our_p.objects} == {str(o.name) for o in their_p.objects}
    their_init = {str(f) for f in their_p.init if type(f).__name__ == "Predicate"}
    assert {str(a) for a in our_p.init} == their_init
