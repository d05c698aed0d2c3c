"""The ground-formula type shared by the grounder and the constraint compiler."""

import itertools

import pytest

from coast_z3.pddl.formula import (
    And,
    Lit,
    Not,
    Or,
    StepFact,
    conjoin,
    disjoin,
    evaluate,
    literals,
    negate,
)

a, b, c = Lit("a"), Lit("b"), Lit("c")


def test_constructors_fold_constants_flatten_and_drop_duplicates():
    assert conjoin([]) is True and disjoin([]) is False
    assert conjoin([True, a, True]) == a and disjoin([False, a]) == a
    assert conjoin([a, False, b]) is False and disjoin([a, True]) is True
    assert conjoin([a, conjoin([b, c]), a]) == And((a, b, c))
    assert disjoin([disjoin([a, b]), c, b]) == Or((a, b, c))
    assert conjoin([a, a]) == a
    assert conjoin([disjoin([a, b])]) == Or((a, b))  # a single part is not wrapped


def test_constructors_stop_at_the_deciding_constant():
    consumed = []

    def parts(values):
        for value in values:
            consumed.append(value)
            yield value

    assert conjoin(parts([a, False, b])) is False and consumed == [a, False]
    consumed.clear()
    assert disjoin(parts([True, a])) is True and consumed == [True]


def test_kinds_are_distinct_values_and_hashable():
    assert And((a, b)) != Or((a, b)) and hash(And((a, b))) == hash(And((a, b)))
    assert Lit("a") == Lit("a", True) != Lit("a", False)
    assert len({And((a, b)), And((a, b)), Or((a, b)), Not(Or((a, b)))}) == 3
    with pytest.raises(AttributeError):
        a.positive = False  # frozen


def test_negation():
    assert negate(True) is False and negate(False) is True
    assert negate(a) == Lit("a", False) and negate(negate(a)) == a
    x = Or((a, b))
    assert negate(x) == Not(x) and negate(negate(x)) == x


def test_evaluate_and_literals_agree_with_python_logic():
    x = conjoin([disjoin([a, negate(b)]), negate(disjoin([c, b]))])
    assert [lit.atom for lit in literals(x)] == ["a", "b", "c", "b"]
    for values in itertools.product([False, True], repeat=3):
        truth = dict(zip("abc", values))
        expected = (truth["a"] or not truth["b"]) and not (truth["c"] or truth["b"])
        assert evaluate(x, truth.__getitem__) is expected


def test_step_facts_are_atoms():
    x = disjoin([Lit(StepFact(3)), Lit(StepFact(4, 1), False)])
    assert {lit.atom.fact for lit in literals(x)} == {3, 4}
    assert evaluate(x, lambda atom: atom.fact == 4 and atom.offset == 1) is False
