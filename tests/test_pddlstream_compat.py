"""PDDLStream's own inputs and import surface (issue 12), on problems of our own.

None of these needs PDDLStream: each problem is written here in PDDLStream's style (the way its
examples write them) and checks one point of the drop-in: semantics PDDLStream users rely on.
"""

from __future__ import annotations

import logging
import sys

import pytest

import coast_z3
from coast_z3.errors import DuplicateName, StreamFunctionError
from coast_z3.streams.generator import from_fn, from_gen_fn, from_test
from coast_z3.streams.language import And, Equal, PDDLProblem, PlanConstraints

# a line world: the robot moves between sampled positions; the goal is derived
DOMAIN = """
(define (domain line)
  (:predicates (Pos ?p) (At ?p) (Good ?p) (Reached))
  (:functions (Cost))
  (:action move
    :parameters (?a ?b)
    :precondition (and (Pos ?a) (Pos ?b) (At ?a))
    :effect (and (At ?b) (not (At ?a)) (increase (total-cost) (Cost))))
  (:derived (Reached) (exists (?p) (and (At ?p) (Good ?p)))))
"""

STREAMS = """
(define (stream line)
  (:stream sample-pos
    :inputs (?a) :domain (Pos ?a) :outputs (?b) :certified (Pos ?b))
  (:stream test-good
    :inputs (?p) :domain (Pos ?p) :certified (Good ?p)))
"""


def _line(good=lambda p: p >= 3, step=lambda a: (a + 1,), init_extra=()):
    stream_map = {"sample-pos": from_fn(step), "test-good": from_test(good)}
    init = [("Pos", 0), ("At", 0), Equal(("Cost",), 2.5), Equal(("total-cost",), 0),
            *init_extra]
    return PDDLProblem(DOMAIN, {}, STREAMS, stream_map, init, ("Reached",))


def test_a_goal_behind_a_derived_predicate_is_refined():
    # (Reached) needs (Good ?p) of the last position: before, only what actions' preconditions
    # needed was sampled, and the plan failed the final check ("goal not satisfied")
    solution = coast_z3.solve(_line(), max_time=60)
    assert solution.plan is not None, solution.stats["reason"]
    assert solution.plan[-1].args[1] >= 3
    assert ("good", solution.plan[-1].args[1]) in solution.certificate.preimage_facts


def test_numeric_init_values_and_an_undeclared_total_cost():
    # the domain declares no (total-cost) nor (Cost): PDDLStream declares total-cost, and
    # Equal(('Cost',), 2.5) is Cost's value, not two objects in an atom
    solution = coast_z3.solve(_line(), max_time=60)
    assert solution.cost == pytest.approx(2.5 * len(solution.plan))


def test_fast_downward_plans_a_task_whose_cost_terms_have_no_value():
    # the optimistic task has no metric; Fast Downward used to drop every action whose cost
    # term had no value in the problem it read, so it found no plan at all
    solution = coast_z3.solve(_line(), planner="fd", max_time=120)
    assert solution.plan is not None, solution.stats["reason"]


def test_a_deeper_goal_raises_the_instantiation_level():
    # five samples away: three levels of optimistic instantiation are not enough
    solution = coast_z3.solve(_line(good=lambda p: p >= 5), max_time=60)
    assert solution.plan is not None, solution.stats["reason"]
    assert solution.stats["max_level"] > 3


def test_undeclared_facts_and_extra_stream_map_entries_are_ignored(caplog):
    problem = _line(init_extra=[("Colour", 0, "red")])
    problem = problem._replace(stream_map={**problem.stream_map, "unused": from_fn(abs)})
    with caplog.at_level(logging.WARNING):
        solution = coast_z3.solve(problem, max_time=60)
    assert solution.plan is not None
    text = caplog.text
    assert "colour" in text and "unused" in text


def test_a_stream_that_raises_is_an_error_naming_it():
    def broken(a):
        raise ValueError("no model for this position")

    problem = _line()
    problem = problem._replace(stream_map={**problem.stream_map, "sample-pos": from_fn(broken)})
    with pytest.raises(StreamFunctionError, match="sample-pos.*ValueError.*no model.*0"):
        coast_z3.solve(problem, max_time=60)
    counted = coast_z3.solve(problem, max_time=5, stream_errors="sample",
                             max_refinement_failures=3)
    assert counted.plan is None and counted.stats["stream_errors"]


def test_a_cost_function_that_raises_is_an_error_naming_it():
    """PDDLStream's wild example divides by zero in its cost function when a split lands on
    an end (one run in thirty): it was a bare ZeroDivisionError from deep in the replay."""
    domain = DOMAIN.replace("(:functions (Cost))", "(:functions (Dist ?a ?b))").replace(
        "(increase (total-cost) (Cost))", "(increase (total-cost) (Dist ?a ?b))")
    streams = STREAMS.replace("(:stream test-good", "(:function (Dist ?a ?b) "
                              "(and (Pos ?a) (Pos ?b)))\n  (:stream test-good")
    stream_map = {"sample-pos": from_fn(lambda a: (a + 1,)),
                  "test-good": from_test(lambda p: p >= 1),
                  "Dist": lambda a, b: 1.0 / (b - a - 1)}
    problem = PDDLProblem(domain, {}, streams, stream_map, [("Pos", 0), ("At", 0)],
                          ("Reached",))
    with pytest.raises(StreamFunctionError, match="dist.*ZeroDivisionError.*0, 1"):
        coast_z3.solve(problem, max_time=60)


def test_plan_constraints_skeletons_are_followed():
    # two ways to a good position: straight to 3, or by 1 (any order) -- the skeleton says
    # which; "?x" must be one object throughout, "*" anything
    def jumps(a):
        yield (a + 1,)
        yield (a + 3,)

    problem = _line()._replace(stream_map={"sample-pos": from_gen_fn(jumps),
                                           "test-good": from_test(lambda p: p >= 3)})
    skeleton = [("move", [0, "?x"]), ("move", ["?x", "*"])]
    solution = coast_z3.solve(problem, constraints=PlanConstraints(skeletons=[skeleton]),
                              max_time=60)
    assert solution.plan is not None, solution.stats["reason"]
    assert len(solution.plan) == 2 and solution.plan[0].args[1] == solution.plan[1].args[0]
    assert solution.stats["plan_constraints"]["skeletons"] == 1
    impossible = [("move", [0, "?x"]), ("move", ["?x", 0])]  # ends where it started
    none = coast_z3.solve(problem, constraints=PlanConstraints(skeletons=[impossible]),
                          max_time=60)
    assert none.plan is None
    dear = coast_z3.solve(problem, constraints=PlanConstraints(max_cost=1.0), max_time=60)
    assert dear.plan is None and dear.stats["status"] == "over-max-cost"


def test_identical_duplicate_predicate_declarations_are_accepted():
    from coast_z3.pddl.parser import parse_domain

    text = "(define (domain d) (:predicates (p ?x) (q) (p ?x)))"
    assert [p.name for p in parse_domain(text).predicates] == ["p", "q"]
    with pytest.raises(DuplicateName):
        parse_domain("(define (domain d) (:predicates (p ?x) (p ?x ?y)))")


def test_debug_stream_maps_solve_with_placeholders():
    from coast_z3.compat.pddlstream.language.stream import SHARED_DEBUG
    from coast_z3.streams.language import Exists, Not

    # every test holds under a debug map, so ask to leave the start
    goal = Exists(["?p"], And(("At", "?p"), Not(Equal("?p", 0))))
    problem = _line()._replace(stream_map=SHARED_DEBUG, goal=goal)
    solution = coast_z3.solve(problem, max_time=60)
    assert solution.plan is not None
    assert repr(solution.plan[-1].args[1]).startswith("&")


def test_algorithm_names_and_keywords_pddlstream_passes():
    solution = coast_z3.solve(_line(), algorithm="adaptive", hierarchy=[], max_time=float("inf"),
                              planner="max-astar", unit_costs=True, success_cost=float("inf"),
                              max_planner_time=10, stream_info={}, replan_actions=set(),
                              start_complexity=float("inf"))  # turtlebots passes it
    assert solution.plan is not None and solution.stats["algorithm"] == "adaptive"
    assert "start_complexity" in solution.stats["ignored_options"]
    with pytest.raises(ValueError, match="unknown PDDLStream algorithm"):
        coast_z3.solve(_line(), algorithm="astar")


@pytest.fixture
def aliased():
    saved = {k: v for k, v in sys.modules.items() if k.split(".")[0] == "pddlstream"}
    import coast_z3.compat.pddlstream as compat

    compat.alias()
    yield
    for k in [k for k in sys.modules if k.split(".")[0] == "pddlstream"]:
        del sys.modules[k]
    sys.modules.update(saved)


def test_the_import_surface_of_pddlstream_examples(aliased, capsys):
    import importlib

    names = {
        "pddlstream.algorithms.meta": "solve create_parser ALGORITHMS FOCUSED_ALGORITHMS "
                                      "analyze_goal",
        "pddlstream.algorithms.focused": "solve_focused solve_adaptive solve_binding",
        "pddlstream.algorithms.incremental": "solve_incremental",
        "pddlstream.algorithms.downward": "get_cost_scale set_cost_scale MAX_FD_COST",
        "pddlstream.algorithms.search": "solve_from_pddl ABSTRIPSLayer",
        "pddlstream.algorithms.constraints": "PlanConstraints WILD",
        "pddlstream.algorithms.common": "SOLUTIONS",
        "pddlstream.algorithms.visualization": "VISUALIZATIONS_DIR create_visualizations "
                                               "log_plans visualize_stream_plan",
        "pddlstream.language.constants": "TOTAL_COST Output And Equal Exists Fact Imply Not Or "
                                         "PDDLProblem print_solution partition_facts MINIMIZE "
                                         "get_constraints read_pddl_pair str_from_plan OptPlan",
        "pddlstream.language.generator": "from_gen_fn from_fn from_test from_list_fn from_gen "
                                         "outputs_from_boolean empty_test universe_test "
                                         "fn_from_constant accelerate_list_gen_fn empty_gen",
        "pddlstream.language.stream": "StreamInfo PartialInputs DEBUG SHARED_DEBUG WildOutput",
        "pddlstream.language.function": "FunctionInfo PredicateInfo add_opt_function",
        "pddlstream.language.external": "defer_shared defer_unique never_defer "
                                        "get_defer_all_unbound get_defer_any_unbound",
        "pddlstream.language.object": "UniqueOptValue SharedOptValue DebugValue",
        "pddlstream.language.temporal": "retime_plan get_end compute_duration",
        "pddlstream.language.optimizer": "OptimizerOutput",
        "pddlstream.language.statistics": "load_data compute_plan_effort",
        "pddlstream.utils": "read INF get_file_path Profiler str_eq user_input randomize "
                            "str_from_object sorted_str_from_list implies inclusive_range "
                            "ensure_dir safe_rm_dir find_unique flatten SEPARATOR "
                            "inf_generator irange safe_zip elapsed_time read_pddl value_or_id "
                            "neighbors_from_orders safe_apply_mapping negate_test",
    }
    for module, listed in names.items():
        loaded = importlib.import_module(module)
        missing = [n for n in listed.split() if not hasattr(loaded, n)]
        assert not missing, (module, missing)
    from pddlstream.algorithms import instantiate_task  # noqa: F401
    from pddlstream.algorithms.common import SOLUTIONS
    from pddlstream.algorithms.meta import create_parser, solve
    from pddlstream.language.constants import Output, print_solution
    from pddlstream.language.generator import from_test as ps_from_test
    from pddlstream.language.generator import universe_test
    from pddlstream.utils import Profiler

    assert Output(1, 2) == (1, 2) and universe_test() is True
    assert next(iter(ps_from_test(universe_test)())) == [()]
    args = create_parser().parse_args(["-a", "incremental", "-u"])
    assert args.algorithm == "incremental" and args.unit
    with Profiler(field="cumtime", num=20):
        solution = solve(_line(), algorithm=args.algorithm, unit_costs=args.unit, max_time=60)
    print_solution(solution)
    out = capsys.readouterr().out
    assert "Solved: True" in out and f"Length: {len(solution.plan)}" in out
    assert SOLUTIONS and SOLUTIONS[0].plan == solution.plan


def test_solve_from_pddl_plans_classical_pddl(aliased):
    from pddlstream.algorithms.search import solve_from_pddl

    domain = ("(define (domain s) (:predicates (a) (b)) "
              "(:action go :parameters () :precondition (a) :effect (and (b) (not (a)))))")
    problem = "(define (problem p) (:domain s) (:init (a)) (:goal (b)))"
    plan, cost = solve_from_pddl(domain, problem, planner="ff-astar")
    assert plan == [("go", ())] and cost == 1.0


SCRIPT = '''
from pddlstream.algorithms.meta import solve, create_parser
from pddlstream.language.constants import PDDLProblem, print_solution, Equal
from pddlstream.language.generator import from_fn, from_test
import sys

DOMAIN = {domain!r}
STREAMS = {streams!r}

parser = create_parser()
parser.add_argument("-g", "--good", type=int, default=3)
args = parser.parse_args()
problem = PDDLProblem(DOMAIN, {{}}, STREAMS,
                      {{"sample-pos": from_fn(lambda a: (a + 1,)),
                        "test-good": from_test(lambda p: p >= args.good)}},
                      [("Pos", 0), ("At", 0), Equal(("Cost",), 1)], ("Reached",))
solution = solve(problem, algorithm=args.algorithm, unit_costs=args.unit, max_time=60)
print_solution(solution)
print("argv", sys.argv[1:])
'''


def test_the_pddlstream_command_runs_an_unchanged_script(aliased, tmp_path, capsys):
    from coast_z3.cli import main

    script = tmp_path / "run.py"
    script.write_text(SCRIPT.format(domain=DOMAIN, streams=STREAMS))
    assert main(["pddlstream", str(script), "-a", "incremental", "-g", "2"]) == 0
    out = capsys.readouterr().out
    assert "Solved: True" in out and "argv ['-a', 'incremental', '-g', '2']" in out
    assert main(["pddlstream", str(tmp_path / "missing.py")]) == 2
    assert "no such script" in capsys.readouterr().err
    assert main(["pddlstream", str(script), "-a", "astar"]) == 2  # the script's argparse


def test_python_dash_m_entry_point(tmp_path):
    import os
    import subprocess

    script = tmp_path / "run.py"
    script.write_text(SCRIPT.format(domain=DOMAIN, streams=STREAMS))
    env = dict(os.environ, PYTHONPATH=os.path.dirname(os.path.dirname(coast_z3.__file__)))
    done = subprocess.run([sys.executable, "-m", "coast_z3.compat.pddlstream", str(script)],
                          capture_output=True, text=True, env=env, timeout=120, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "Solved: True" in done.stdout


def test_an_undeclared_cost_function_is_declared_from_its_use(caplog):
    from coast_z3.pddl.parser import parse_domain

    text = ("(define (domain d) (:predicates (p ?x)) (:action a :parameters (?x) "
            ":precondition (p ?x) :effect (increase (total-cost) (Cost ?x))))")
    with caplog.at_level(logging.WARNING):
        domain = parse_domain(text, "d.pddl")
    assert {f.name: len(f.parameters) for f in domain.functions} == {"total-cost": 0, "cost": 1}
    assert "d.pddl:1:" in caplog.text and "'cost' is not declared" in caplog.text


def test_a_step_given_as_one_wild_output():
    # PDDLStream's list functions may return one WildOutput for a whole step: its values are
    # that step's output tuples (discrete_tamp/push); before, its two fields were taken as
    # two outputs
    from coast_z3.streams.generator import WildOutput, from_list_fn

    step = from_list_fn(lambda a: WildOutput(values=[(a + 3,)], facts=[("Seen", a)]))
    problem = _line()._replace(stream_map={"sample-pos": step,
                                           "test-good": from_test(lambda p: p >= 3)})
    solution = coast_z3.solve(problem, max_time=60)
    assert solution.plan is not None and solution.plan[-1].args[1] == 3
    assert ("Seen", 0) in solution.stats["wild_facts"]


def test_pddlstreams_solve_shares_optimistic_outputs_as_pddlstream_does(aliased):
    """``pddlstream.algorithms.meta.solve`` plans over PDDLStream's shared optimistic
    outputs (its default); coast-z3's own ``solve`` keeps one object per instance unless
    asked. Shared, the plan is one move to the shared position, refined along the chain of
    increments until a position is good (3); one object per instance, the three moves over
    level by level."""
    from pddlstream.algorithms.meta import solve

    shared = solve(_line(), max_time=60)
    assert shared.plan is not None, shared.stats["reason"]
    assert [a.args for a in shared.plan] == [(0, 3)]
    # the empty plan (0 is not good), then the shared position refined to 1, 2 and 3
    assert shared.stats["shared_refinements"] == 3
    assert shared.stats["refinement_failures"] == 3
    assert shared.stats["instances_refined"] == 3
    own = coast_z3.solve(_line(), max_time=60)
    assert [a.args for a in own.plan][-1][1] == 3
    assert "shared_refinements" not in own.stats
    assert own.stats["optimistic_results"] > shared.stats["optimistic_results"]
    unshared = solve(_line(), max_time=60, shared_outputs=False)
    assert "shared_refinements" not in unshared.stats
