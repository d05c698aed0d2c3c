"""PDDLStream's shared optimistic outputs: instantiation, refinement of a plan's chain, the
plan renamed onto it (with a hidden step put back), and the loop end to end."""

from __future__ import annotations

import pytest

from coast_z3.errors import StreamError
from coast_z3.pddl.ground import ground
from coast_z3.refine import refine_incremental
from coast_z3.refine.result import RefinementStatus
from coast_z3.refine.unfold import unfold
from coast_z3.streams import from_fn
from coast_z3.streams.info import PartialInputs, StreamInfo
from coast_z3.streams.language import PDDLProblem
from coast_z3.streams.optimistic import refine_shared, stream_plan
from coast_z3.streams.problem import load, optimistic_problem

#: a robot touches blocks, each from its own grasp configuration, moving along motions
#: between configurations (PDDLStream's kitchen in miniature: the grasp configurations of
#: all blocks are one shared object, and so are all motions' trajectories)
TOUCH_DOMAIN = """(define (domain touch)
  (:predicates (Block ?b) (Conf ?q) (GraspConf ?b ?q) (Motion ?q1 ?q2 ?t) (AtConf ?q)
               (Touched ?b))
  (:action move :parameters (?q1 ?q2 ?t)
    :precondition (and (AtConf ?q1) (Motion ?q1 ?q2 ?t))
    :effect (and (AtConf ?q2) (not (AtConf ?q1))))
  (:action touch :parameters (?b ?q)
    :precondition (and (GraspConf ?b ?q) (AtConf ?q))
    :effect (Touched ?b)))"""
TOUCH_STREAMS = """(define (stream touch)
  (:stream sample-grasp :inputs (?b) :domain (Block ?b) :outputs (?q)
    :certified (and (GraspConf ?b ?q) (Conf ?q)))
  (:stream plan-motion :inputs (?q1 ?q2) :domain (and (Conf ?q1) (Conf ?q2)) :outputs (?t)
    :certified (Motion ?q1 ?q2 ?t)))"""
GRASPS = {"b1": 1.0, "b2": 2.0, "b3": 3.0}


def touch_problem(blocks=("b1", "b2"), calls=None):
    def motion(q1, q2):
        if calls is not None:
            calls.append((q1, q2))
        return ((q1, q2),)

    stream_map = {"sample-grasp": from_fn(lambda b: (GRASPS[b],)),
                  "plan-motion": from_fn(motion)}
    init = [("Conf", 0.0), ("AtConf", 0.0)] + [("Block", b) for b in blocks]
    goal = ("and", *(("Touched", b) for b in blocks))
    return PDDLProblem(TOUCH_DOMAIN, {b: b for b in blocks}, TOUCH_STREAMS, stream_map, init,
                       goal)


def test_shared_outputs_are_one_object_per_stream_output_until_refined():
    loaded = load(touch_problem(("b1", "b2", "b3")), shared_outputs=True)
    assert set(loaded.shared_outputs) == {"sample-grasp", "plan-motion"}
    _, unique = optimistic_problem(load(touch_problem(("b1", "b2", "b3"))), 3)
    _, shared = optimistic_problem(loaded, 3, refined=frozenset())
    grasps = {r.outputs for r in shared.results if r.stream.name == "sample-grasp"}
    assert len(grasps) == 1 and all(r.shared for r in shared.results)
    # unique: 3 grasp confs, then a motion between every pair of the 4 configurations
    assert len(unique.results) == 3 + 16
    assert len(shared.results) == 3 + 4  # one shared grasp conf: motions over 2 confs
    b1 = loaded.session.intern("b1")
    _, refined = optimistic_problem(loaded, 3, refined=frozenset({("sample-grasp", (b1,))}))
    own = [r for r in refined.results if r.stream.name == "sample-grasp" and not r.shared]
    assert [r.inputs for r in own] == [(b1,)]
    assert own[0].outputs != next(iter(grasps))


def test_a_refined_chain_costs_no_instantiation_level():
    """A refined instance is instantiated in the level its inputs are made in: with one
    level, the motion from the start to b1's own grasp configuration still exists (its
    shared stand-in did, at level one)."""
    loaded = load(touch_problem(("b1",)), shared_outputs=True)
    b1, start = loaded.session.intern("b1"), loaded.session.intern(0.0)
    names: dict = {}
    _, first = optimistic_problem(loaded, 2, names=names, refined=frozenset())
    grasp = next(r for r in first.results if r.stream.name == "sample-grasp")
    motion = next(r for r in first.results if r.stream.name == "plan-motion"
                  and r.inputs == (start, grasp.outputs[0]))
    chain, stands_for = refine_shared([grasp, motion], first, loaded.session, names)
    own_grasp = names[("sample-grasp", (b1,), 0)]
    assert chain == sorted([("sample-grasp", (b1,)), ("plan-motion", (start, own_grasp[0]))])
    assert stands_for[grasp.outputs[0]] == [own_grasp[0]]
    _, second = optimistic_problem(loaded, 2, names=names, refined=frozenset(chain))
    own = [r for r in second.results if not r.shared]
    assert {(r.stream.name, r.inputs) for r in own} == set(chain)
    assert {r.level for r in own} == {0}


def test_a_plan_over_shared_objects_is_renamed_and_its_hidden_move_put_back():
    """Over the shared grasp configuration the plan touches b2 right after b1, without a
    move: both grasp configurations are one object. Renamed onto their own, b2's is elsewhere,
    and the move between them is inserted."""
    loaded = load(touch_problem(), shared_outputs=True)
    names: dict = {}
    problem, facts = optimistic_problem(loaded, 3, names=names, refined=frozenset())
    task = ground(loaded.domain, problem)
    b1, b2, start = (loaded.session.intern(x) for x in ("b1", "b2", 0.0))
    q = next(r for r in facts.results if r.stream.name == "sample-grasp").outputs[0]
    t = next(r for r in facts.results if r.inputs == (start, q)).outputs[0]
    index = {(a.name, a.args): a for a in task.actions}
    plan = [index[("move", (start, q, t))], index[("touch", (b1, q))],
            index[("touch", (b2, q))]]
    ordered = stream_plan(loaded.domain, [(a.name, a.args) for a in plan], facts,
                          goal=loaded.goal)
    chain, stands_for = refine_shared(ordered, facts, loaded.session, names)
    refined = frozenset(chain)
    problem, facts = optimistic_problem(loaded, 3, names=names, refined=refined)
    task = ground(loaded.domain, problem)
    assert unfold(task, plan, stands_for, insert=False) is None  # the move is missing
    renamed = unfold(task, plan, stands_for)
    assert renamed is not None
    q1, q2 = names[("sample-grasp", (b1,), 0)][0], names[("sample-grasp", (b2,), 0)][0]
    assert [(a.name, a.args[:2]) for a in renamed] == [
        ("move", (start, q1)), ("touch", (b1, q1)), ("move", (q1, q2)), ("touch", (b2, q2))]
    state = task.initial_state()
    for action in renamed:
        assert task.applicable(action, state)
        state = task.apply(action, state)
    assert task.goal_reached(state)


@pytest.mark.parametrize("planner", ["pysat", "z3"])
def test_the_loop_samples_only_instances_of_their_own(planner):
    """End to end: every motion is computed for the two configurations it joins (before
    the chain was refined, one shared trajectory stood for all of them), and the plan
    validates on real values."""
    calls: list = []
    result = refine_incremental(load(touch_problem(calls=calls), shared_outputs=True),
                                planner)
    assert result.status is RefinementStatus.SOLVED, result.reason
    moves = [a.args for a in result.plan if a.name == "move"]
    assert all(t == (q1, q2) for q1, q2, t in moves)
    touched = {a.args[0]: a.args[1] for a in result.plan if a.name == "touch"}
    assert touched == {"b1": 1.0, "b2": 2.0}
    assert sorted(set(calls)) == sorted({(q1, q2) for q1, q2, _ in moves})
    strategy = result.stats.strategy
    assert strategy.shared_refinements >= 1 and strategy.instances_refined >= 3
    assert result.stats.refinement_failures == 0


def test_unique_partial_inputs_keep_a_stream_unshared_and_bad_inputs_are_errors():
    info = {"plan-motion": StreamInfo(opt_gen_fn=PartialInputs(unique=True))}
    loaded = load(touch_problem(), stream_info=info, shared_outputs=True)
    assert loaded.shared_outputs == {"sample-grasp": ()}
    info = {"plan-motion": StreamInfo(opt_gen_fn=PartialInputs(inputs="?q1"))}
    loaded = load(touch_problem(), stream_info=info, shared_outputs=True)
    assert loaded.shared_outputs["plan-motion"] == ("?q1",)
    _, facts = optimistic_problem(loaded, 3, refined=frozenset())
    by_start: dict = {}
    for r in facts.results:
        if r.stream.name == "plan-motion":
            by_start.setdefault(r.inputs[0], set()).add(r.outputs)
    assert len(by_start) == 2 and all(len(v) == 1 for v in by_start.values())
    assert len({next(iter(v)) for v in by_start.values()}) == 2  # one per start
    with pytest.raises(StreamError, match="PartialInputs.*\\?nope"):
        load(touch_problem(), stream_info={
            "plan-motion": StreamInfo(opt_gen_fn=PartialInputs(inputs="?nope"))},
            shared_outputs=True)
    assert load(touch_problem()).shared_outputs == {}  # off unless asked


def test_a_shared_result_is_refined_over_at_most_so_many_input_combinations(monkeypatch):
    """A motion between two shared grasp configurations, each standing for three blocks'
    own: nine combinations, cut at the bound (here four), in a fixed order."""
    import coast_z3.streams.optimistic as optimistic

    loaded = load(touch_problem(("b1", "b2", "b3")), shared_outputs=True)
    names: dict = {}
    _, facts = optimistic_problem(loaded, 3, names=names, refined=frozenset())
    grasps = [r for r in facts.results if r.stream.name == "sample-grasp"]
    q = grasps[0].outputs[0]
    motion = next(r for r in facts.results if r.stream.name == "plan-motion"
                  and r.inputs == (q, q))
    chain, _ = refine_shared(grasps + [motion], facts, loaded.session, dict(names))
    assert len([k for k in chain if k[0] == "plan-motion"]) == 9
    monkeypatch.setattr(optimistic, "MAX_REFINED_COMBINATIONS", 4)
    chain, stands_for = refine_shared(grasps + [motion], facts, loaded.session, dict(names))
    motions = [k for k in chain if k[0] == "plan-motion"]
    assert len(motions) == 4
    assert len(stands_for[q]) == 3  # the grasps' own: each has one input combination


def test_no_plan_over_shared_objects_gives_every_instance_its_own(tmp_path):
    """The toy line's reference rule forbids placing into the goal while another block sits
    at a pose contained in it. One shared pose stands for every region's: the blocker put
    anywhere sits at a goal pose, and no plan is left. Before the fix the loop ended
    "unsolvable"; it now drops sharing and solves."""
    from coast_z3 import solve
    from coast_z3.domains import toy

    reference = tmp_path / "toy_reference.py"
    reference.write_text(toy.REFERENCE_CONSTRAINTS)
    solution = solve(toy.problem(5, 0), method="viz-coast", constraints=str(reference),
                     seed=0, max_time=60, shared_outputs=True)
    assert solution.plan is not None, solution.stats["reason"]
    assert solution.stats["unshared_after_no_plan"] is True


def test_no_plan_over_shared_objects_unshares_before_the_constraint_writer_relaxes(tmp_path):
    """Same toy problem and rule, with a constraint writer (a VLM's place) that records
    what it is asked: the rule is right, so the loop must first give every instance its own
    objects, and only then (if still no plan) ask to relax. It used to ask first, so a VLM
    was told to weaken a correct constraints file."""
    from coast_z3 import solve
    from coast_z3.domains import toy

    reference = tmp_path / "toy_reference.py"
    reference.write_text(toy.REFERENCE_CONSTRAINTS)
    problem = toy.problem(5, 0)

    class Writer:
        def __init__(self):
            self.asked = []

        def revise(self, failures, constraints):
            self.asked.append("revise")
            return None

        def relax(self, reason, conflicting, constraints):
            self.asked.append("relax")
            return None

        def repair(self, error, constraints):
            self.asked.append("repair")
            return None

    writer = Writer()
    solution = solve(problem, method="viz-coast", constraints=str(reference), seed=0,
                     max_time=60, shared_outputs=True, feedback=writer)
    assert solution.plan is not None, solution.stats["reason"]
    assert solution.stats["unshared_after_no_plan"] is True
    assert "relax" not in writer.asked
