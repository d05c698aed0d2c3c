"""Refining a packing plan: several blocks onto one small plate (PDDLStream's
examples/pybullet/tamp, `packed`, in one dimension and without PyBullet).

The plate holds two blocks only if both sit near its edges. Each block's pose sampler is a
fixed sequence, so the tests know which sample is hopeless: the first pose of every block is
the plate's centre, next to which nothing fits. What the packing example needs from the
binding of a stream plan:

- the pose redrawn is the one bound last (conflict-directed), and once it has been redrawn a
  few times in a row, the one bound before it (the earlier block may leave no room);
- a stream's ``StreamInfo(p_success=...)`` orders the stream plan before anything is measured:
  a collision test runs before the inverse kinematics of a pose that collides;
- ``search_sample_ratio=`` gives the binding a time budget beyond the fixed passes.
"""

from __future__ import annotations

import itertools

from coast_z3 import solve
from coast_z3.domains import toy
from coast_z3.streams import from_fn, from_gen_fn, from_list_fn, from_test
from coast_z3.streams.info import StreamInfo
from coast_z3.streams.language import PDDLProblem

PLATE = (0.0, 2.2)  # centres 0.5 .. 1.7 for a block of width 1: two fit only at the edges
TABLE = (10.0, 20.0)


def sequences(a_plate, b_plate):
    """Pose samplers: on the plate, the given sequences (the last value repeats); on the
    table, free spots."""
    plate = {"a": a_plate, "b": b_plate}

    def sample_pose(block, region):
        if tuple(region) == PLATE:
            values = plate[block]
            yield from ((v,) for v in values)
            while True:
                yield (values[-1],)
        for x in itertools.count():
            yield (11.0 + 2 * x + (block == "b"),)

    return sample_pose


def cfree(block, pose, other, other_pose):
    return abs(pose - other_pose) >= 1.0


def packing(a_plate, b_plate, kinematic=False, ik_calls=None):
    init = [("HandEmpty",), ("Region", PLATE), ("Region", TABLE)]
    for block, x in (("a", 12.0), ("b", 15.0)):
        init += [("Block", block), ("Pose", block, x), ("AtPose", block, x),
                 ("Contained", block, x, TABLE)]
    stream_map = {"sample-pose": from_gen_fn(sequences(a_plate, b_plate)),
                  "test-cfree": from_test(cfree)}
    domain, streams = toy.DOMAIN, toy.STREAMS
    if kinematic:
        domain, streams = toy.KINEMATIC_DOMAIN, toy.KINEMATIC_STREAMS
        init += [("Conf", 0.0), ("AtConf", 0.0)]

        def ik(block, pose):
            ik_calls.append((block, pose))
            return (pose + 0.5,)

        stream_map.update({"inverse-kinematics": from_fn(ik),
                           "test-motion": from_test(lambda q1, q2: True)})
    goal = ("and", ("In", "a", PLATE), ("In", "b", PLATE))
    return PDDLProblem(domain, {"a": "a", "b": "b"}, streams, stream_map, init, goal)


def plate_poses(solution):
    return sorted(a.args[1] for a in solution.plan if a.name == "place")


def test_the_sample_that_leaves_no_room_is_redrawn_within_the_plan():
    # a: the centre, then the left edge; b: the centre, then 1.6 and the right edge. The
    # first pass fails (both at the centre); b is redrawn three times (b was bound last) and
    # then a: both at the edges. Before, only the producer of the test's last input (the
    # block already on the plate) was ever redrawn, next to the other block's centre pose:
    # every pass failed, in either order of the places
    solution = solve(packing([1.1, 0.5], [1.1, 1.6, 1.7]), method="incremental",
                     planner="pysat", max_time=60)
    assert solution.stats["status"] == "solved", solution.stats["reason"]
    assert plate_poses(solution) == [0.5, 1.7]
    assert solution.stats["refinement_failures"] == 0


def test_stream_info_p_success_puts_a_collision_test_before_inverse_kinematics():
    calls: list[tuple] = []
    info = {"test-cfree": StreamInfo(p_success=1e-2)}
    solution = solve(packing([1.1, 0.5], [1.1, 1.6, 1.7], kinematic=True, ik_calls=calls),
                     method="incremental", planner="pysat", max_time=60, stream_info=info)
    assert solution.stats["status"] == "solved", solution.stats["reason"]
    on_plate = sorted(p for _, p in calls if PLATE[0] <= p <= PLATE[1])
    # only the poses of the refined plan: no inverse kinematics of a colliding pose (before:
    # the untried streams went by name, inverse-kinematics before test-cfree, and the arm
    # was solved for the centre, 1.6, ... as they were drawn)
    assert on_plate == plate_poses(solution) == [0.5, 1.7]


def test_search_sample_ratio_resamples_past_the_fixed_passes():
    # b's first 20 plate poses are the centre: far more than the 10 passes of one refinement
    hopeless = [1.1] * 20 + [1.7]
    without = solve(packing([0.5], hopeless), method="incremental", planner="pysat",
                    max_time=60)
    assert without.stats["status"] == "solved", without.stats["reason"]
    assert without.stats["refinement_failures"] >= 1
    assert "search_sample_ratio" not in without.stats["ignored_options"]
    budgeted = solve(packing([0.5], hopeless), method="incremental", planner="pysat",
                     max_time=60, search_sample_ratio=1000)
    assert budgeted.stats["status"] == "solved", budgeted.stats["reason"]
    assert budgeted.stats["refinement_failures"] == 0
    assert "search_sample_ratio" not in budgeted.stats["ignored_options"]
    assert plate_poses(budgeted) == [0.5, 1.7]


REACH_DOMAIN = """(define (domain reach) (:requirements :strips)
  (:predicates (Block ?b) (Region ?r) (Pose ?b ?p) (Grasp ?b ?g) (Kin ?b ?p ?g ?q)
               (AtPose ?b ?p) (Holding ?b ?g) (HandEmpty) (Contained ?b ?p ?r) (In ?b ?r))
  (:action pick :parameters (?b ?p ?g ?q)
    :precondition (and (Kin ?b ?p ?g ?q) (AtPose ?b ?p) (HandEmpty))
    :effect (and (Holding ?b ?g) (not (AtPose ?b ?p)) (not (HandEmpty))))
  (:action place :parameters (?b ?p ?g ?q ?r)
    :precondition (and (Kin ?b ?p ?g ?q) (Holding ?b ?g) (Contained ?b ?p ?r))
    :effect (and (AtPose ?b ?p) (HandEmpty) (In ?b ?r) (not (Holding ?b ?g)))))"""

REACH_STREAMS = """(define (stream reach)
  (:stream sample-pose :inputs (?b ?r) :domain (and (Block ?b) (Region ?r))
    :outputs (?p) :certified (and (Pose ?b ?p) (Contained ?b ?p ?r)))
  (:stream sample-grasp :inputs (?b) :domain (Block ?b) :outputs (?g)
    :certified (Grasp ?b ?g))
  (:stream inverse-kinematics :inputs (?b ?p ?g) :domain (and (Pose ?b ?p) (Grasp ?b ?g))
    :outputs (?q) :certified (Kin ?b ?p ?g ?q)))"""


def test_an_unreachable_pose_is_redrawn_when_the_grasp_list_has_nothing_else():
    # PDDLStream's pybullet/kuka: one in four runs sampled a stove pose the arm cannot reach.
    # The IK's last input is the grasp, a list of one: before, the grasp was "redrawn" (there
    # is no second one, so the pass failed on the grasp stream), the pose never, and the run
    # ended unsolvable after six refinement failures
    stove = (5.0, 6.0)

    def sample_pose(block, region):
        yield (5.9,)  # out of the arm's reach
        while True:
            yield (5.2,)

    def ik(block, pose, grasp):
        return None if pose > 5.5 else (pose + 0.5,)

    stream_map = {"sample-pose": from_gen_fn(sample_pose),
                  "sample-grasp": from_list_fn(lambda block: [("top",)]),
                  "inverse-kinematics": from_fn(ik)}
    init = [("Block", "a"), ("Region", stove), ("Pose", "a", 0.0), ("AtPose", "a", 0.0),
            ("HandEmpty",)]
    problem = PDDLProblem(REACH_DOMAIN, {"a": "a"}, REACH_STREAMS, stream_map, init,
                          ("In", "a", stove))
    solution = solve(problem, method="incremental", planner="pysat", max_time=60)
    assert solution.stats["status"] == "solved", solution.stats["reason"]
    assert solution.stats["refinement_failures"] == 0
    assert [a.args[1] for a in solution.plan if a.name == "place"] == [5.2]
