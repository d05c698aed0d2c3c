"""A continuous toy world without PyBullet: blocks of different widths on a line.

The gripper takes a block and puts it down anywhere it fits; blocks may not overlap. The red
block must go into the goal region, which another block (``b1``) occupies: every pose sampled
there collides, so a plan that does not move ``b1`` first fails to refine. That is a real
refinement failure, found by sampling and collision checking (numpy), not scripted.

``problem(n, seed)`` builds the PDDLStream problem with ``n`` blocks (2..8: the red one, the
blocker and clutter on the table); ``REFERENCE_CONSTRAINTS`` is the constraints file a person
(or a VLM) would write for it; ``blocksworld(n, seed)`` is a PDDLStream-style blocksworld with
no streams at all.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

from ...errors import OptionError
from ...streams.generator import from_fn, from_gen_fn, from_test
from ...streams.language import PDDLProblem

DOMAIN = """(define (domain toy-line) (:requirements :strips :derived-predicates :equality)
  (:predicates (Block ?b) (Region ?r) (Pose ?b ?p) (AtPose ?b ?p) (Holding ?b) (HandEmpty)
               (Contained ?b ?p ?r) (In ?b ?r) (CFree ?b ?p ?b2 ?p2) (UnsafePose ?b ?p))
  (:derived (UnsafePose ?b ?p)
    (exists (?b2 ?p2) (and (Pose ?b ?p) (Block ?b2) (AtPose ?b2 ?p2)
                           (not (= ?b ?b2)) (not (CFree ?b ?p ?b2 ?p2)))))
  (:action pick :parameters (?b ?p)
    :precondition (and (AtPose ?b ?p) (HandEmpty))
    :effect (and (Holding ?b) (not (AtPose ?b ?p)) (not (HandEmpty))))
  (:action place :parameters (?b ?p ?r)
    :precondition (and (Holding ?b) (Contained ?b ?p ?r) (not (UnsafePose ?b ?p)))
    :effect (and (AtPose ?b ?p) (HandEmpty) (In ?b ?r) (not (Holding ?b)))))"""

STREAMS = """(define (stream toy-line)
  (:stream sample-pose :inputs (?b ?r) :domain (and (Block ?b) (Region ?r))
    :outputs (?p) :certified (and (Pose ?b ?p) (Contained ?b ?p ?r)))
  (:stream test-cfree :inputs (?b ?p ?b2 ?p2) :domain (and (Pose ?b ?p) (Pose ?b2 ?p2))
    :certified (CFree ?b ?p ?b2 ?p2)))"""

REFERENCE_CONSTRAINTS = '''"""Toy line: the goal region is full while another block sits in it."""
VERSION = 1


def constraints(c):
    c.forbid(c.action("place", b="?b", r="goal"),
             when=c.exists("?o ?q", c.fact("atpose", "?o", "?q")
                           & c.fact("contained", "?o", "?q", "goal") & ~c.equal("?o", "?b")),
             reason="the goal region is occupied", id="goal-occupied")
'''

TABLE = (0.0, 20.0)
GOAL = (12.0, 14.0)


@dataclass(frozen=True, slots=True)
class ToyScene:
    """The geometry of one toy problem: block widths and initial centres on the line, and
    the regions (closed intervals). What the picture shows and the description states."""

    widths: dict[str, float]
    poses: dict[str, float]
    regions: dict[str, tuple[float, float]]
    goal_block: str = "red"
    goal_region: str = "goal"

    def contained(self, block: str, pose: float, region: tuple[float, float]) -> bool:
        half = self.widths[block] / 2
        return region[0] <= pose - half and pose + half <= region[1]


def scene(n: int = 2, seed: int = 0) -> ToyScene:
    """The scene of ``problem(n, seed)``: red at 2, the blocker ``b1`` centred in the goal,
    clutter spaced along the table with seeded widths."""
    import numpy as np

    if not 2 <= n <= 8:
        raise OptionError("the toy line holds 2 to 8 blocks")
    rng = np.random.default_rng(seed)
    widths = {"red": 1.0, "b1": 1.8}
    for i in range(2, n):
        widths[f"b{i}"] = round(float(rng.uniform(0.6, 1.2)), 3)
    poses = {"red": 2.0, "b1": 13.0}
    x = 4.0
    for name in widths:
        if name not in poses:
            poses[name] = x
            x += 1.5
    return ToyScene(widths, poses, {"table": TABLE, "goal": GOAL})


@dataclass(frozen=True, slots=True)
class ToyParts:
    """What ``problem(n, seed)`` is made of, before any stream wrapper: the facts, the goal,
    the named objects and the two plain stream functions (a pose generator and a collision
    test). The benchmark against PDDLStream wraps these with PDDLStream's own wrappers, so
    both planners get the very same problem."""

    init: tuple
    goal: tuple
    constant_map: dict
    sample_pose: Callable[[str, tuple[float, float]], Iterator[tuple[float] | None]]
    cfree: Callable[[str, float, str, float], bool]


def parts(n: int = 2, seed: int = 0) -> ToyParts:
    """The parts of ``problem(n, seed)``; see :class:`ToyParts`."""
    import numpy as np

    geometry = scene(n, seed)
    widths, regions = geometry.widths, geometry.regions
    # the sampler's own generator, seeded apart from the scene's so both stay reproducible
    rng = np.random.default_rng([seed, 1])

    def sample_pose(block, region):
        low, high = region[0] + widths[block] / 2, region[1] - widths[block] / 2
        while True:
            if high < low:
                yield None
            else:
                yield (round(float(rng.uniform(low, high)), 3),)

    def cfree(block, pose, other, other_pose):
        return abs(pose - other_pose) >= (widths[block] + widths[other]) / 2

    init: list[tuple[object, ...]] = [("HandEmpty",)]
    for name in ("table", "goal"):
        init.append(("Region", regions[name]))
    for block, pose in geometry.poses.items():
        init += [("Block", block), ("Pose", block, pose), ("AtPose", block, pose)]
        init += [("Contained", block, pose, r) for r in regions.values()
                 if geometry.contained(block, pose, r)]
    constant_map = {name: name for name in widths} | regions
    return ToyParts(tuple(init), ("In", "red", GOAL), constant_map, sample_pose, cfree)


def problem(n: int = 2, seed: int = 0) -> PDDLProblem:
    """The toy line with ``n`` blocks (see the module docstring), as a PDDLStream problem."""
    made = parts(n, seed)
    stream_map = {"sample-pose": from_gen_fn(made.sample_pose),
                  "test-cfree": from_test(made.cfree)}
    return PDDLProblem(DOMAIN, made.constant_map, STREAMS, stream_map, list(made.init),
                       made.goal)


KINEMATIC_DOMAIN = """(define (domain toy-kin) (:requirements :strips :derived-predicates :equality)
  (:predicates (Block ?b) (Region ?r) (Pose ?b ?p) (AtPose ?b ?p) (Holding ?b) (HandEmpty)
               (Contained ?b ?p ?r) (In ?b ?r) (CFree ?b ?p ?b2 ?p2) (UnsafePose ?b ?p)
               (Conf ?q) (AtConf ?q) (Kin ?b ?p ?q) (Motion ?q1 ?q2))
  (:derived (UnsafePose ?b ?p)
    (exists (?b2 ?p2) (and (Pose ?b ?p) (Block ?b2) (AtPose ?b2 ?p2)
                           (not (= ?b ?b2)) (not (CFree ?b ?p ?b2 ?p2)))))
  (:action move :parameters (?q1 ?q2)
    :precondition (and (AtConf ?q1) (Motion ?q1 ?q2))
    :effect (and (AtConf ?q2) (not (AtConf ?q1))))
  (:action pick :parameters (?b ?p ?q)
    :precondition (and (AtPose ?b ?p) (HandEmpty) (Kin ?b ?p ?q) (AtConf ?q))
    :effect (and (Holding ?b) (not (AtPose ?b ?p)) (not (HandEmpty))))
  (:action place :parameters (?b ?p ?r ?q)
    :precondition (and (Holding ?b) (Contained ?b ?p ?r) (Kin ?b ?p ?q) (AtConf ?q)
                       (not (UnsafePose ?b ?p)))
    :effect (and (AtPose ?b ?p) (HandEmpty) (In ?b ?r) (not (Holding ?b)))))"""

KINEMATIC_STREAMS = """(define (stream toy-kin)
  (:stream sample-pose :inputs (?b ?r) :domain (and (Block ?b) (Region ?r))
    :outputs (?p) :certified (and (Pose ?b ?p) (Contained ?b ?p ?r)))
  (:stream inverse-kinematics :inputs (?b ?p) :domain (Pose ?b ?p)
    :outputs (?q) :certified (and (Conf ?q) (Kin ?b ?p ?q)))
  (:stream test-motion :inputs (?q1 ?q2) :domain (and (Conf ?q1) (Conf ?q2))
    :certified (Motion ?q1 ?q2))
  (:stream test-cfree :inputs (?b ?p ?b2 ?p2) :domain (and (Pose ?b ?p) (Pose ?b2 ?p2))
    :certified (CFree ?b ?p ?b2 ?p2)))"""


def kinematic_problem(n: int = 2, seed: int = 0) -> PDDLProblem:
    """The toy line with a robot configuration: pick and place need the arm at the block's IK
    configuration, reached by ``move`` actions, so the blocked goal needs an 8-step plan (move,
    pick the blocker, move, place it, move, pick red, move, place). COAST's exact prefix blocks meet
    the same failure again under every variant of the moves (issue #19); ``coast``'s default
    ``relevant`` blocks ignore the moves and solve it (tests/test_coast.py)."""
    made = parts(n, seed)
    stream_map = {"sample-pose": from_gen_fn(made.sample_pose),
                  "test-cfree": from_test(made.cfree),
                  "inverse-kinematics": from_fn(lambda b, p: (round(p + 0.5, 3),)),
                  "test-motion": from_test(lambda q1, q2: True)}
    init = list(made.init) + [("Conf", 0.0), ("AtConf", 0.0)]
    return PDDLProblem(KINEMATIC_DOMAIN, made.constant_map, KINEMATIC_STREAMS, stream_map,
                       init, made.goal)


#: The benchmark set: 30 problems sorted by size, 2..7 blocks with 5 seeds each.
BENCHMARK = tuple((2 + i // 5, i % 5) for i in range(30))


def benchmark_problem(index: int) -> PDDLProblem:
    """Problem ``index`` (0-29) of the benchmark set: ``problem(blocks, seed)``."""
    if not 0 <= index < len(BENCHMARK):
        raise OptionError(f"the toy benchmark set has problems 0 to {len(BENCHMARK) - 1}")
    blocks, seed = BENCHMARK[index]
    return problem(blocks, seed)


BLOCKSWORLD = """(define (domain pddlstream-blocks) (:requirements :strips)
  (:predicates (on ?x ?y) (ontable ?x) (clear ?x) (handempty) (holding ?x))
  (:action pick-up :parameters (?x)
    :precondition (and (clear ?x) (ontable ?x) (handempty))
    :effect (and (holding ?x) (not (ontable ?x)) (not (clear ?x)) (not (handempty))))
  (:action put-down :parameters (?x) :precondition (holding ?x)
    :effect (and (ontable ?x) (clear ?x) (handempty) (not (holding ?x))))
  (:action stack :parameters (?x ?y) :precondition (and (holding ?x) (clear ?y))
    :effect (and (on ?x ?y) (clear ?x) (handempty) (not (holding ?x)) (not (clear ?y))))
  (:action unstack :parameters (?x ?y) :precondition (and (on ?x ?y) (clear ?x) (handempty))
    :effect (and (holding ?x) (clear ?y) (not (on ?x ?y)) (not (clear ?x))
                 (not (handempty)))))"""


def blocksworld(n: int = 4, seed: int = 0) -> PDDLProblem:
    """A PDDLStream problem with no streams: a tower of n blocks to reverse."""
    del seed  # deterministic; kept for the benchmark's uniform signature
    names = [f"block{i}" for i in range(n)]
    init = [("handempty",), ("ontable", names[0]), ("clear", names[-1])]
    init += [("on", upper, lower) for lower, upper in zip(names, names[1:])]
    goal = ("and", *[("on", lower, upper) for lower, upper in zip(names, names[1:])])
    return PDDLProblem(BLOCKSWORLD, {}, None, {}, init, goal)
