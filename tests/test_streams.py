"""stream.pddl parsing with PDDLStream's checks, and the generator wrappers' semantics."""

from __future__ import annotations

import pytest
from conftest import TOY_DOMAIN, TOY_STREAMS

from coast_z3.errors import StreamError
from coast_z3.streams import (
    WildOutput,
    empty_gen,
    fn_from_constant,
    from_constant,
    from_fn,
    from_gen_fn,
    from_list_fn,
    from_list_gen_fn,
    from_sampler,
    from_test,
    get_next,
    negate_test,
    parse_stream_pddl,
    universe_test,
)

STREAMS = """(define (stream tamp)
  (:stream sample-pose
    :inputs (?o ?r)
    :domain (Stackable ?o ?r)
    :outputs (?p)
    :certified (and (Pose ?o ?p) (Supported ?o ?p ?r)))
  (:stream inverse-kinematics
    :inputs (?o ?p)
    :domain (Pose ?o ?p)
    :fluents (AtPose)
    :outputs (?q ?t)
    :certified (and (Conf ?q) (Traj ?t) (Kin ?o ?p ?q ?t)))
  (:stream test-cfree
    :inputs (?o1 ?p1 ?o2 ?p2)
    :domain (and (Pose ?o1 ?p1) (Pose ?o2 ?p2))
    :certified (CFree ?o1 ?p1 ?o2 ?p2))
  (:function (Distance ?q1 ?q2) (and (Conf ?q1) (Conf ?q2)))
  (:predicate (TrajCollision ?t ?o2 ?p2) (and (Traj ?t) (Pose ?o2 ?p2)))
  (:rule :inputs (?o ?p) :domain (Pose ?o ?p) :certified (Graspable ?o)))"""


def test_parses_every_declaration_kind():
    sp = parse_stream_pddl(STREAMS, "stream.pddl")
    assert sp.name == "tamp"
    pose, ik, cfree = sp.streams
    assert pose.inputs == ("?o", "?r") and pose.outputs == ("?p",)
    assert [str(a) for a in pose.certified] == ["(pose ?o ?p)", "(supported ?o ?p ?r)"]
    assert ik.fluents == ("atpose",) and cfree.is_test and not pose.is_test
    assert sp.functions[0].name == "distance" and sp.functions[0].parameters == ("?q1", "?q2")
    assert sp.predicates[0].name == "trajcollision"
    assert [str(a) for a in sp.rules[0].certified] == ["(graspable ?o)"]
    assert pose.line == 2 and sp.functions[0].line == 17


BAD = [
    ("(define (stream s) (:stream a :inputs (?x) :domain (P ?y) :outputs (?z) "
     ":certified (Q ?x ?z)))", "?y in :domain (p ?y) is not declared in :inputs", 1, 52),
    ("(define (stream s) (:stream a :inputs (?x) :domain (or (P ?x) (R ?x))))",
     "must be a conjunction of atoms; 'or'", 1, 52),
    ("(define (stream s) (:stream a :inputs (?x) :outputs (?x)))",
     "?x is both an input and an output", 1, 53),
    ("(define (stream s) (:stream a :inputs (?x) :certified (Q ?x ?w)))",
     "?w in :certified (q ?x ?w) is neither an input nor an output", 1, 55),
    ("(define (stream s)\n  (:stream a :inputs (?x))\n  (:stream A :inputs (?x)))",
     "duplicate name 'A' (first declared on line 2)", 3, 12),
    ("(define (stream s) (:stream a :inputs (?x) :outputz (?y)))",
     "unknown keyword ':outputz'", 1, 44),
    ("(define (stream s) (:stream a :inputs (x)))", "'x' in stream 'a' :inputs is not a "
     "variable", 1, 40),
    ("(define (stream s) (:action a))", "unknown declaration ':action'", 1, 20),
    ("(define (domain s))", "starts with (define (stream NAME)", 1, 1),
    ("(define (stream s) (:function (Cost ?a) (Conf ?b)))",
     "?b in its domain (conf ?b) is not one of its parameters", 1, 41),
    ("(define (stream s) (:stream a :inputs (?x ?x)))", "appears twice", 1, 43),
]


@pytest.mark.parametrize("text,message,line,column", BAD, ids=[b[1][:30] for b in BAD])
def test_errors_name_file_line_and_column(text, message, line, column):
    with pytest.raises(StreamError) as info:
        parse_stream_pddl(text, "stream.pddl")
    error = info.value
    assert message in error.message, error.message
    assert (error.filename, error.line, error.column) == ("stream.pddl", line, column), str(error)


def test_stream_map_is_checked():
    sp = parse_stream_pddl(STREAMS, "stream.pddl")
    fn = from_fn(lambda *a: None)
    full = {"sample-pose": fn, "INVERSE-KINEMATICS": fn, "test-cfree": fn, "Distance": fn,
            "TrajCollision": fn}
    assert set(sp.check_stream_map(full)) == {n for n in sp.external_names()}
    missing = dict(full)
    del missing["test-cfree"]
    with pytest.raises(StreamError, match="stream 'test-cfree' has no entry") as info:
        sp.check_stream_map(missing)
    assert info.value.line == 13
    # an entry for an undeclared stream is dropped, as PDDLStream drops it (issue 12)
    assert "sample-grasp" not in sp.check_stream_map({**full, "sample-grasp": fn})
    with pytest.raises(StreamError, match="is not callable"):
        sp.check_stream_map({**full, "distance": 3.0})


# ------------------------------------------------------------------ wrappers


def _drain(generator, limit=10):
    out = []
    for _ in range(limit):
        values, enumerated = get_next(generator)
        out.append(values)
        if enumerated:
            return out, True
    return out, False


def test_gen_fn_yields_one_tuple_per_call_and_none_is_empty():
    gen = from_gen_fn(lambda x: iter([(x + 1,), None, (x + 2,)]))(1)
    assert _drain(gen) == ([[(2,)], [], [(3,)], []], True)


def test_list_gen_fn_passes_lists_through():
    gen = from_list_gen_fn(lambda: iter([[(1,), (2,)], []]))()
    assert _drain(gen) == ([[(1,), (2,)], [], []], True)


def test_fn_and_list_fn_are_enumerated_after_one_call():
    assert _drain(from_fn(lambda a, b: (a + b,))(1, 2)) == ([[(3,)]], True)
    assert _drain(from_fn(lambda: None)()) == ([[]], True)
    assert _drain(from_list_fn(lambda: [(1,), (2,)])()) == ([[(1,), (2,)]], True)


def test_tests_constants_and_negation():
    assert _drain(from_test(lambda x: x > 0)(1)) == ([[()]], True)
    assert _drain(from_test(lambda x: x > 0)(-1)) == ([[]], True)
    assert _drain(universe_test()) == ([[()]], True)
    assert _drain(from_constant((7,))()) == ([[(7,)]], True)
    assert fn_from_constant(2.5)(1, 2, key=3) == 2.5
    assert negate_test(lambda x: x > 0)(-1) is True
    assert _drain(empty_gen()(1)) == ([[]], True)


def test_sampler_is_asked_until_max_attempts():
    calls = []

    def sampler(x):
        calls.append(x)
        return (len(calls),)

    gen = from_sampler(sampler, max_attempts=3)(5)
    assert _drain(gen) == ([[(1,)], [(2,)], [(3,)], []], True) and calls == [5, 5, 5]
    unbounded, enumerated = _drain(from_sampler(lambda: (0,))(), limit=50)
    assert not enumerated and len(unbounded) == 50


def test_wild_output():
    out = WildOutput(values=(1,), facts=(("on", "a", "b"),))
    assert out.values == (1,) and out.facts[0][0] == "on" and WildOutput() == ((), ())


# ------------------------------------------------------------------ optimistic planning

def _toy_problem():
    from coast_z3.streams.language import And, PDDLProblem

    region = (2.0, 3.0)
    stream_map = {"sample-pose": from_gen_fn(lambda b, r: iter([((r[0] + r[1]) / 2,)])),
                  "inverse-kinematics": from_fn(lambda b, p: (p + 0.1,))}
    init = [("Block", "a"), ("Pose", "a", 0.0), ("AtPose", "a", 0.0), ("HandEmpty",),
            ("Region", region)]
    return PDDLProblem(TOY_DOMAIN, {"a": "a"}, TOY_STREAMS, stream_map, init,
                       And(("In", "a", region)))


def test_optimistic_plan_and_its_stream_plan():
    from coast_z3.pddl import ground
    from coast_z3.planners import PlanStatus, create_planner
    from coast_z3.streams.optimistic import stream_plan
    from coast_z3.streams.problem import load, optimistic_problem

    loaded = load(_toy_problem())
    assert loaded.session.value("a") == "a" and loaded.session.value("v1") == (2.0, 3.0)
    problem, facts = optimistic_problem(loaded)
    names = sorted(str(r) for r in facts.results)
    assert any(r.startswith("inverse-kinematics(a, v0)") for r in names)  # initial pose
    assert any(r.startswith("sample-pose(a, v1)") for r in names)
    task = ground(loaded.domain, problem)
    result = create_planner("pysat", schedule="linear").solve(task)
    assert result.status is PlanStatus.SOLVED
    assert [a.name for a in result.plan] == ["pick", "place"]
    plan = [(a.name, a.args) for a in result.plan]
    ordered = stream_plan(loaded.domain, plan, facts)
    kinds = [r.stream.name for r in ordered]
    # the initial pose needs only its kinematics; the placement needs a pose, then its IK
    assert kinds.count("sample-pose") == 1 and kinds.count("inverse-kinematics") == 2
    assert kinds.index("sample-pose") < max(i for i, k in enumerate(kinds)
                                            if k == "inverse-kinematics")
    pose = next(r for r in ordered if r.stream.name == "sample-pose")
    ik_of_pose = next(r for r in ordered if r.inputs == ("a", pose.outputs[0]))
    assert ordered.index(pose) < ordered.index(ik_of_pose)


def test_stream_map_errors_surface_when_loading():
    from coast_z3.streams.language import PDDLProblem
    from coast_z3.streams.problem import load

    problem = _toy_problem()
    broken = PDDLProblem(*problem[:3], {"sample-pose": problem.stream_map["sample-pose"]},
                         *problem[4:])
    with pytest.raises(StreamError, match="'inverse-kinematics' has no entry in stream_map"):
        load(broken)


def test_fresh_optimistic_copies_keep_earlier_names():
    from coast_z3.streams.optimistic import instantiate
    from coast_z3.streams.problem import load

    loaded = load(_toy_problem())
    names: dict = {}
    first = instantiate(loaded.streams, loaded.init, loaded.session, names=names)
    pose = next(r for r in first.results if r.stream.name == "sample-pose")
    again = instantiate(loaded.streams, loaded.init, loaded.session, names=names,
                        copies={("sample-pose", pose.inputs): 2})
    poses = [r for r in again.results if r.stream.name == "sample-pose"]
    assert [r.copy for r in poses] == [0, 1] and poses[0].outputs == pose.outputs
    assert poses[1].outputs != pose.outputs  # a fresh optimistic sample
    assert len({r.key for r in again.results}) == len(again.results)


def test_an_error_in_a_stream_file_read_with_read_names_that_file(tmp_path):
    from coast_z3 import PDDLProblem, read, solve
    from coast_z3.domains import toy
    from coast_z3.errors import StreamError

    path = tmp_path / "mini_stream.pddl"
    path.write_text("(define (stream s)\n  (:stream bad :inputs (?x)\n    :outputz (?y)))\n")
    problem = PDDLProblem(toy.DOMAIN, {}, read(str(path)), {}, [], ("HandEmpty",))
    with pytest.raises(StreamError, match=r"^mini_stream\.pddl:3:5: "):
        solve(problem)


def test_a_cut_instantiation_says_so(caplog):
    """At ``max_results`` the instantiation stops mid-level; before, nothing said so and a
    plan needing the rest of the level was reported as "the task is unsolvable" (PDDLStream's
    kitchen example: 11775 results at level 3 against a cap of 5000)."""
    from coast_z3.domains import toy
    from coast_z3.streams.optimistic import instantiate
    from coast_z3.streams.problem import load

    loaded = load(toy.problem(4, 0))
    whole = instantiate(loaded.streams, loaded.init, loaded.session, 3)
    assert not whole.truncated
    with caplog.at_level("WARNING", logger="coast_z3.streams.optimistic"):
        cut = instantiate(loaded.streams, loaded.init, loaded.session, 3, max_results=10)
    assert cut.truncated and len(cut.results) < len(whole.results)
    assert "stopped at" in caplog.text
