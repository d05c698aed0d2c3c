"""The Cooking domain: its problems, the five physical facts as geometric and physical stream
failures (never symbolic rules), the sim pieces they rest on, the reference file, end to end."""

from __future__ import annotations

import json

import numpy as np
import pytest

from coast_z3.cli import main
from coast_z3.constraints.loader import load_constraints
from coast_z3.domains import cooking
from coast_z3.domains.cooking.streams import CookingStreams
from coast_z3.domains.registry import get_domain
from coast_z3.errors import SimError
from coast_z3.sim.fixtures import add_lid, add_table
from coast_z3.sim.geometry import Pose
from coast_z3.sim.samplers import Region, box_grasps, sample_placements
from coast_z3.sim.stability import check_stability
from coast_z3.sim.world import World
from coast_z3.streams.problem import load, named_problem


@pytest.fixture(scope="module")
def kitchen():
    """Problem (3 ingredients, seed 0): red and green on one plate, yellow on the other."""
    made = cooking.problem(3, 0)
    streams = CookingStreams(made.world, made.scene, np.random.default_rng(3),
                             {arm: cooking.HOME for arm in ("left", "right")})
    yield made, streams
    made.world.close()


def _state(world: World, **moved: Pose) -> list[tuple]:
    """The state's AtPose facts: every movable body where the world has it, some moved."""
    return [("atpose", b, moved.get(b.replace("-", "_"), world.pose(b)))
            for b in world.movable()]


def _place(streams: CookingStreams, body: str, surface: str, fluents) -> Pose | None:
    draw = streams.sample_place(body, surface, fluents=fluents)
    for _ in range(3):
        found = next(draw)
        if found is not None:
            return found[0]
    return None


def _tries(generator, n: int = 2) -> bool:
    """Whether the generator yields a result within ``n`` draws."""
    return any(next(generator) is not None for _ in range(n))


# ---------------------------------------------------------------------- problems
def test_benchmark_set_is_fixed_sorted_and_seeded():
    sizes = [n for n, _ in cooking.BENCHMARK]
    assert len(sizes) == 30 and sizes == sorted(sizes)
    assert [sizes.count(n) for n in (2, 3, 4, 5)] == [8, 8, 7, 7]
    assert cooking.task(4, 2) == cooking.task(4, 2)
    tasks = [cooking.task(*entry) for entry in cooking.BENCHMARK]
    assert len(set(tasks)) == 30
    for task in tasks:
        assert all(plate in cooking.START_PLATES for _, plate in task.start)
        assert not all(s == "raw" and p == dict(task.start)[n] for n, s, p in task.goal)
        plates = [p for _, _, p in task.goal]
        assert max(plates.count(p) for p in plates) <= cooking.GOAL_CAPACITY
        assert [s for _, s, _ in task.goal].count("steamed") <= cooking.STEAMED_AT_MOST
    with pytest.raises(ValueError, match="2 to 5 ingredients"):
        cooking.task(6, 0)


def test_domain_is_blind_to_the_five_facts():
    """The streams read only where bodies are and what the arms hold; no action mentions
    reach, covering or stacking."""
    loaded = load(cooking.benchmark_problem(0))
    assert {s.name for s in loaded.streams.streams} == {"sample-grasp", "sample-place", "plan-pick",
                                               "plan-place"}
    for stream in loaded.streams.streams:
        assert set(stream.fluents) <= {"atpose", "atgrasp"}
    for action in loaded.domain.actions:
        text = str(action.precondition).lower()
        assert "lid" not in text and "pot" not in text and "arm " not in text
    with open(cooking.streams.__file__, encoding="utf-8") as handle:
        source = handle.read()
    assert '"on"' not in source.lower() and "fryer" not in source.lower()


# ---------------------------------------------------------------------- sim additions
def test_lid_grasped_by_its_knob_and_placed_by_its_bottom():
    with World() as world:
        add_table(world)
        add_lid(world, "lid", position=(0.5, 0.0, 0.0))
        with pytest.raises(SimError, match="name the part"):
            box_grasps(world, "lid")
        with pytest.raises(SimError, match="cylinder"):
            box_grasps(world, "lid", part=0)
        grasps = box_grasps(world, "lid", part=1, allowed=[(0.0, 0.0, -1.0)])
        assert grasps and all(g.tool_in_body.position == pytest.approx((0, 0, 0.03))
                              for g in grasps)  # the knob's centre, 1 cm disc below it
        region = Region((0.3, -0.3), (0.7, 0.3), 0.0, "table")
        pose = next(sample_placements(world, "lid", region, np.random.default_rng(0)))
        assert pose is not None and pose.position[2] == pytest.approx(0.002)  # disc on top


def test_physics_check_sees_what_falls_when_its_support_goes():
    with World() as world:
        add_table(world)
        add_lid(world, "lid", position=(0.5, 0.0, 0.0))
        world.add_box("cube", (0.04, 0.04, 0.04), (0.55, 0.0, 0.031))
        world.add_box("other", (0.04, 0.04, 0.04), (0.2, 0.0, 0.021))
        before = world.pose("cube")
        assert check_stability(world, duration=0.25).stable
        dropped = check_stability(world, removed=["lid"], duration=0.25)
        assert dropped.fell == ("cube",) and dropped.moved["cube"] > 0.005
        assert "cube fell" in dropped.reason
        assert world.pose("cube") == before  # the world is put back
        world.add_robot("arm", Pose((0.0, -0.6, 0.0)))
        world.attach("lid", "arm")  # what a hand holds rests on nothing: it is taken away
        assert check_stability(world, duration=0.25).fell == ("cube",)
        assert check_stability(world, ["other"], duration=0.25).stable


def test_what_another_arm_holds_is_carried_in_its_hand(kitchen):
    """An (atgrasp arm body grasp) fact puts the body in that arm's hand, attached to it, so
    the other arm's checks see it there and not where the world last had it."""
    made, streams = kitchen
    world = made.world
    (grasp,) = next(streams.sample_grasp("lid-right"))
    before = world.pose("lid-right")
    with world.preserved():
        streams.motion["left"].apply([("atgrasp", "right", "lid-right", grasp)])
        tool = np.array(world.robot("right").tool_pose().position)
        held = np.array(world.pose("lid-right").position)
        assert world.attachments["lid-right"].robot == "right"
        assert np.linalg.norm(held + [0.0, 0.0, 0.035] - tool) < 1e-6  # the knob in the hand
    assert world.pose("lid-right") == before and "lid-right" not in world.attachments


# ---------------------------------------------------------------------- the five facts
def test_1_a_covered_pot_blocks_the_hand(kitchen):
    """Into the steamer with its lid on: the placement fits under the lid, the hand does
    not; with the lid on its table patch the same place is planned."""
    made, streams = kitchen
    world = made.world
    (grasp,) = next(streams.sample_grasp("red"))
    covered = _state(world)
    inside = _place(streams, "red", "pot-left", covered)
    assert inside is not None  # room inside the pot, under the lid
    assert not _tries(streams.plan_place("left", "red", grasp, inside, fluents=covered))
    lid_away = _place(streams, "lid-left", "table-left", covered)
    uncovered = _state(world, lid_left=lid_away)
    assert _tries(streams.plan_place("left", "red", grasp, inside, fluents=uncovered), 3)
    # taking it out again: blocked once the lid is back
    in_pot = _state(world, red=inside)
    assert not _tries(streams.plan_pick("left", "red", grasp, inside, fluents=in_pot))


def test_2_each_arm_reaches_its_side_and_the_middle(kitchen):
    made, streams = kitchen
    world = made.world
    state = _state(world)
    (grasp,) = next(streams.sample_grasp("red"))
    start = made.scene.ingredients["red"]
    own, other = ("left", "right") if start == "plate-left" else ("right", "left")
    assert _tries(streams.plan_pick(own, "red", grasp, world.pose("red"), fluents=state))
    assert not _tries(streams.plan_pick(other, "red", grasp, world.pose("red"), fluents=state))
    middle = _place(streams, "red", "plate-middle", state)
    for arm in ("left", "right"):
        assert _tries(streams.plan_place(arm, "red", grasp, middle, fluents=state), 3), arm


def test_3_lids_do_not_stack(kitchen):
    made, streams = kitchen
    state = _state(made.world)
    assert _place(streams, "lid-right", "lid-left", state) is None  # the knob is in the way
    assert _place(streams, "lid-right", "table-right", state) is not None


def test_4_a_lid_covers_a_whole_plate(kitchen):
    made, streams = kitchen
    world = made.world
    state = _state(world)
    assert _place(streams, "red", "plate-middle", state) is not None
    lid = _place(streams, "lid-left", "plate-middle", state)
    assert lid is not None
    covered = _state(world, lid_left=lid)
    assert _place(streams, "red", "plate-middle", covered) is None
    assert _place(streams, "lid-right", "plate-middle", covered) is None


def test_5_lifting_a_lid_drops_what_lies_on_it(kitchen):
    made, streams = kitchen
    world = made.world
    state = _state(world)
    (grasp,) = next(streams.sample_grasp("lid-left"))
    assert _tries(streams.plan_pick("left", "lid-left", grasp, world.pose("lid-left"),
                                    fluents=state), 3)
    on_lid = _place(streams, "red", "lid-left", state)
    assert on_lid is not None  # an ingredient fits beside the knob
    loaded = _state(world, red=on_lid)
    assert not _tries(streams.plan_pick("left", "lid-left", grasp, world.pose("lid-left"),
                                        fluents=loaded))


def test_a_place_needs_room_for_a_finger_in_its_own_state(kitchen):
    """A pose is sampled for the state of its first use; a later place at the same pose
    with another ingredient put beside it since fails (before, it was planned, and the pick
    from there failed: problem 23)."""
    made, streams = kitchen
    world = made.world
    state = _state(world)
    pose = _place(streams, "green", "plate-middle", state)
    assert pose is not None and streams._room("green", pose, state)
    x, y, z = pose.position
    beside = Pose((x + 0.06, y, z))  # 2 cm between the cubes: no room for a finger
    crowded = _state(world, red=beside)
    (grasp,) = next(streams.sample_grasp("green"))
    assert not streams._room("green", pose, crowded)
    assert next(streams.plan_place("right", "green", grasp, pose, fluents=crowded)) is None


def test_every_start_pose_leaves_room_to_put_its_ingredient_back():
    """A placement must leave a finger's room to the other ingredients; the start layout
    must too, or an ingredient taken from a full plate can never go back to where it was
    (Cooking 28: orange's start was 1.4 cm from its diagonal neighbour, and every sample of
    "place orange at its start" failed)."""
    from collections import Counter

    full = next((n, seed) for n, seed in cooking.BENCHMARK
                if max(Counter(p for _, p in cooking.task(n, seed).start).values()) == 3)
    made = cooking.problem(*full)
    try:
        streams = CookingStreams(made.world, made.scene, np.random.default_rng(0),
                                 {arm: cooking.HOME for arm in ("left", "right")})
        state = _state(made.world)
        for body, plate in made.scene.ingredients.items():
            assert streams._room(body, made.world.pose(body), state), (body, plate)
    finally:
        made.world.close()


# ---------------------------------------------------------------------- the loop's order
FLUENT_DOMAIN = """(define (domain two-fluent) (:requirements :strips)
  (:predicates (Block ?b) (Region ?r) (Pose ?b ?p) (AtPose ?b ?p) (Holding ?b) (HandEmpty)
               (In ?b ?r) (Contained ?b ?p ?r))
  (:action pick :parameters (?b ?p)
    :precondition (and (AtPose ?b ?p) (HandEmpty))
    :effect (and (Holding ?b) (not (AtPose ?b ?p)) (not (HandEmpty))))
  (:action place :parameters (?b ?p ?r)
    :precondition (and (Holding ?b) (Contained ?b ?p ?r))
    :effect (and (AtPose ?b ?p) (HandEmpty) (In ?b ?r) (not (Holding ?b)))))"""
FLUENT_STREAMS = """(define (stream two-fluent)
  (:stream sample-pose :inputs (?b ?r) :domain (and (Block ?b) (Region ?r))
    :fluents (AtPose) :outputs (?p) :certified (and (Pose ?b ?p) (Contained ?b ?p ?r))))"""


def test_a_fluent_stream_runs_after_the_results_its_state_reads():
    """Both placements are fluent samplers; a's reads where b was put (its state has b's
    sampled pose). Before, the order put a's first (by name) and it got b's pose unbound:
    None."""
    from coast_z3.refine import refine_incremental
    from coast_z3.streams import from_gen_fn
    from coast_z3.streams.language import PDDLProblem

    def sample(block, region, fluents=()):
        others = [p for (_, b, p) in fluents if b != block]
        assert all(p is not None for p in others), fluents
        for x in np.linspace(region[0], region[1], 5):
            if all(abs(x - p) >= 1.0 for p in others):
                yield (float(x),)

    init = [("Block", "a"), ("Block", "b"), ("Pose", "a", 0.0), ("AtPose", "a", 0.0),
            ("Pose", "b", 6.0), ("AtPose", "b", 6.0), ("HandEmpty",), ("Region", (5.0, 7.0)),
            ("Region", (10.0, 12.0))]
    problem = PDDLProblem(FLUENT_DOMAIN, {"a": "a", "b": "b"}, FLUENT_STREAMS,
                          {"sample-pose": from_gen_fn(sample)}, init,
                          ("and", ("In", "a", (5.0, 7.0)), ("In", "b", (10.0, 12.0))))
    result = refine_incremental(load(problem), "pysat", max_failures=20, attempts=2)
    assert result.status.json_status == "solved", result.reason


# ---------------------------------------------------------------------- the domain's pieces
def test_reference_file_loads_through_the_sandbox():
    loaded = load(cooking.benchmark_problem(0))
    with cooking.reference_constraints_path() as path:
        rules = load_constraints(path, loaded.domain, named_problem(loaded), trusted=False)
    ids = set(rules.ids())
    assert {"pick-covered-pot", "place-under-lid", "place-on-lid",
            "lid-on-taken-plate"} <= ids
    assert {"pick-right-plate-left", "place-left-pot-right"} <= ids
    assert "HAND-WRITTEN" in cooking.REFERENCE_CONSTRAINTS


def test_registry_render_and_describe(capsys):
    from io import BytesIO

    from PIL import Image

    from coast_z3.sim.world import COLOURS

    assert main(["list-domains", "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)["domains"]}
    assert rows["cooking"]["problems"] == 30 and rows["cooking"]["sizes"] == [2, 3, 4, 5]
    assert rows["cooking"]["execute"]
    bundled = get_domain("cooking")
    index = 29  # 5 ingredients
    image = np.asarray(Image.open(BytesIO(bundled.render_png(index))).convert("RGB"))
    for name in ("red", "green", "yellow", "orange", "purple", "brown"):  # and the lids
        target = np.array(COLOURS[name][:3]) * 255
        near = np.all(np.abs(image.astype(float) - target) < 40, axis=2)
        assert near.sum() > 40, name
    text = bundled.describe(index)
    for line in ("red: red ingredient", "lid-left: brown lid", "pot-left: grey pot",
                 "plate-middle: white plate", "robot left", "robot right", "Goal:"):
        assert line in text, line


def test_end_to_end_plan_refine_execute(capsys):
    """Problem 1 (red fried onto the left plate, green raw to the middle one): solved with
    the reference file without a refinement failure, and the plan, replayed in physics,
    fries red (it comes to rest in the left pot) and serves both where asked."""
    code = main(["solve", "--domain", "cooking", "--problem", "1", "--method", "viz-coast",
                 "--constraints", "reference", "--execute", "--json"])
    payload = json.loads(capsys.readouterr().out)
    assert code == 0, payload
    stats = payload["stats"]
    assert stats["constraints_source"].startswith("reference (hand-written")
    assert stats["refinement_failures"] == 0
    assert stats["execution"]["ok"], stats["execution"]
    assert "cooked as asked" in stats["execution"]["reason"]
