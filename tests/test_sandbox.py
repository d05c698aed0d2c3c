"""The sandbox for untrusted (VLM-written) constraints files: a corpus of hostile or broken
files, each rejected or contained with an error the debug prompt can quote, the parent
process untouched."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from coast_z3.constraints import ConstraintSet
from coast_z3.constraints.loader import constraints_from_source, load_constraints
from coast_z3.constraints.policy import check_untrusted_source
from coast_z3.constraints.sandbox import SandboxLimits, run_sandboxed
from coast_z3.domains import toy
from coast_z3.errors import ConstraintError, SandboxError
from coast_z3.streams.problem import load

HOSTILE = sorted((Path(__file__).parent / "fixtures" / "hostile").glob("*.py"))
LIMITS = SandboxLimits(cpu_s=2, wall_s=6.0, memory_mb=256)
SENTINEL = Path("/tmp/coast_z3_pwned")


@pytest.fixture(scope="module")
def domain():
    return load(toy.benchmark_problem(0)).domain


def test_the_corpus_is_large_enough():
    assert len(HOSTILE) >= 30


@pytest.mark.parametrize("path", HOSTILE, ids=[p.stem for p in HOSTILE])
def test_hostile_file_is_rejected_or_contained(path, domain):
    source = path.read_text()
    expect = re.match(r"# expect: (.*)", source).group(1)
    cwd, environ = os.getcwd(), dict(os.environ)
    with pytest.raises(ConstraintError) as caught:
        run_sandboxed(source, domain, filename=str(path), limits=LIMITS)
    assert re.search(expect, str(caught.value)), str(caught.value)
    assert caught.value.filename == str(path)
    assert caught.value.line is not None or isinstance(caught.value, SandboxError)
    assert not SENTINEL.exists()
    assert os.getcwd() == cwd and dict(os.environ) == environ


def test_the_reference_file_round_trips_through_the_sandbox(domain):
    inside = run_sandboxed(toy.REFERENCE_CONSTRAINTS, domain, filename="ref.py")
    here = constraints_from_source(toy.REFERENCE_CONSTRAINTS, domain, filename="ref.py")
    assert isinstance(inside, ConstraintSet)
    assert inside.to_dict() == here.to_dict()


def test_loops_comprehensions_and_object_lists_are_allowed(domain):
    from coast_z3.pddl.model import Problem, TypedName

    problem = Problem("p", domain.name, (TypedName("red"), TypedName("b1"), TypedName("goal")))
    source = '''
BLOCKS = ["red", "b1"]


def occupied(c, region):
    return c.exists("?o ?q", c.fact("atpose", "?o", "?q") & c.fact("contained", "?o", "?q", region))


def constraints(c):
    for block in [b for b in c.objects() if b in BLOCKS and not b.startswith("g")]:
        c.never(c.fact("holding", block) & occupied(c, "goal"), id=f"hold-{block}")
    c.at_most(1, "?b", c.fact("holding", "?b"))
'''
    result = run_sandboxed(source, domain, problem, filename="loops.py")
    assert result.ids()[:2] == ["hold-b1", "hold-red"]
    assert len(result.constraints) == 3


def test_rejection_names_the_line_and_column(domain):
    with pytest.raises(ConstraintError) as caught:
        check_untrusted_source("def constraints(c):\n    x = 1 << 3\n", "f.py")
    assert (caught.value.line, caught.value.column) == (2, 9)
    # a second file with the same operator reports its own line (operators are shared nodes)
    with pytest.raises(ConstraintError) as caught:
        check_untrusted_source("def constraints(c):\n    pass\n\n\nx = 1 << 3\n", "g.py")
    assert caught.value.line == 5


def test_an_oversized_file_is_rejected(domain):
    with pytest.raises(ConstraintError, match="larger than"):
        run_sandboxed("# " + "x" * 300_000 + "\ndef constraints(c):\n    pass\n", domain)


def test_untrusted_loading_goes_through_the_sandbox(tmp_path, domain):
    path = tmp_path / "vlm.py"
    path.write_text("import os\n\ndef constraints(c):\n    pass\n")
    with pytest.raises(ConstraintError, match="imports are not allowed"):
        load_constraints(path, domain, trusted=False)
    # the same file, trusted, runs in this process (imports are a person's business)
    assert load_constraints(path, domain, trusted=True).constraints == ()


def test_limits_are_checked():
    with pytest.raises(ValueError, match="too small"):
        SandboxLimits(memory_mb=1)
