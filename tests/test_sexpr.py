import pytest

from coast_z3.errors import PDDLSyntaxError
from coast_z3.pddl.sexpr import MAX_DEPTH, SList, Symbol, read, read_all


def test_tokens_keep_line_and_column():
    root = read("(define\n  (domain Foo) ; comment (with parens)\n   (:x ?y))")
    assert (root.line, root.column) == (1, 1)
    domain = root[1]
    assert isinstance(domain, SList) and (domain.line, domain.column) == (2, 3)
    name = domain[1]
    assert isinstance(name, Symbol)
    assert (name.text, name.raw, name.line, name.column) == ("foo", "Foo", 2, 11)
    var = root[2][1]
    assert (var.text, var.line, var.column) == ("?y", 3, 8)


def test_comments_are_skipped():
    nodes = read_all("; only a comment\n(a ; inner\n b)\n; trailing")
    assert len(nodes) == 1 and [s.text for s in nodes[0]] == ["a", "b"]


@pytest.mark.parametrize("text, line, column, fragment", [
    ("(define (domain x)", 1, 1, "never closed"),
    ("(a (b)\n  (c", 2, 3, "never closed"),
    ("(a))", 1, 4, "unbalanced ')'"),
    ("", 1, 1, "empty file"),
    ("   ; nothing\n", 1, 1, "empty file"),
    ("(a) (b)", 1, 5, "after the closing parenthesis"),
    ("define", 1, 1, "expected '('"),
])
def test_errors_name_position(text, line, column, fragment):
    with pytest.raises(PDDLSyntaxError) as info:
        read(text, "f.pddl")
    error = info.value
    assert (error.filename, error.line, error.column) == ("f.pddl", line, column)
    assert fragment in str(error)
    assert str(error).startswith(f"f.pddl:{line}:{column}: ")


def test_deep_nesting_does_not_recurse():
    root = read("(" * MAX_DEPTH + ")" * MAX_DEPTH)
    assert isinstance(root, SList)


@pytest.mark.parametrize("depth", [MAX_DEPTH + 1, 20000, 300000])
def test_nesting_deeper_than_the_cap_is_a_syntax_error_at_the_first_list_too_deep(depth):
    text = "(a\n" + "(" * (depth - 1) + ")" * depth
    with pytest.raises(PDDLSyntaxError, match=f"nested more than {MAX_DEPTH} deep") as info:
        read(text, "deep.pddl")
    assert (info.value.line, info.value.column) == (2, MAX_DEPTH)
