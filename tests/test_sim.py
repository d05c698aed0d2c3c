"""The PyBullet layer: kinematics, IK, collision checking (self, static, movable, held,
arm-arm), RRT-Connect, samplers, streams, rendering, description, execution, and that worlds
never share state."""

from __future__ import annotations

import io
import time

import numpy as np
import pybullet as pb
import pytest

from coast_z3.errors import SimError
from coast_z3.sim.collision import CollisionChecker
from coast_z3.sim.execute import Executor
from coast_z3.sim.geometry import Pose, matrix_quat, quat_matrix
from coast_z3.sim.motion import path_is_free, rrt_connect
from coast_z3.sim.robot import PANDA_READY
from coast_z3.sim.samplers import Region, box_grasps, sample_placements
from coast_z3.sim.scenes import shelf_scene, tile_centres
from coast_z3.sim.streams import Conf, MotionStreams
from coast_z3.sim.world import Camera, Part, World

INTO_SHELF = matrix_quat(np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]]))  # tool z along +x


@pytest.fixture(scope="module")
def shelf():
    world, scene = shelf_scene(6, seed=1)
    yield world, scene
    world.close()


def _brute_force(world, robot, margin):
    """Every link against every body and every self pair, no filtering."""
    pairs = robot.self_collision_pairs()
    for a, b in pairs:
        if pb.getClosestPoints(robot.id, robot.id, margin, a, b, physicsClientId=world.client):
            return False
    for info in world.bodies.values():
        for link in robot.moving_links:
            if pb.getClosestPoints(robot.id, info.id, margin, link, -1,
                                   physicsClientId=world.client):
                return False
    return True


def test_forward_kinematics_matches_pybullet(shelf):
    world, _ = shelf
    robot = world.robot("panda")
    rng = np.random.default_rng(0)
    with world.preserved():
        for q in rng.uniform(robot.lower, robot.upper, size=(5, 7)):
            robot.set_configuration(q)
            state = pb.getLinkState(robot.id, robot.tool_link, computeForwardKinematics=True,
                                    physicsClientId=world.client)
            ours = robot.tool_matrix(q)
            assert np.allclose(ours[:3, 3], state[4], atol=1e-6)
            assert np.allclose(ours[:3, :3], quat_matrix(state[5]), atol=1e-6)


def test_ik_round_trip_on_random_reachable_targets(shelf):
    world, _ = shelf
    robot = world.robot("panda")
    rng = np.random.default_rng(1)
    targets = [robot.tool_matrix(q) for q in rng.uniform(robot.lower, robot.upper, (40, 7))]
    solved = 0
    for target in targets:
        solutions = robot.ik(target, rng)
        if len(solutions):
            solved += 1
            q = solutions[0]
            assert robot.within_limits(q)
            reached = robot.tool_matrix(q)
            assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) < 2e-3
            assert np.allclose(reached[:3, :3], target[:3, :3], atol=2e-2)
    assert solved >= 38


def test_ik_has_no_answer_out_of_reach(shelf):
    world, _ = shelf
    robot = world.robot("panda")
    assert len(robot.ik(Pose((2.0, 0.0, 0.5), INTO_SHELF), np.random.default_rng(0))) == 0


def test_checker_agrees_with_brute_force(shelf):
    world, _ = shelf
    robot = world.robot("panda")
    checker = CollisionChecker(world, robot)
    rng = np.random.default_rng(2)
    with world.preserved():
        qs = rng.uniform(robot.lower, robot.upper, size=(150, 7))
        ours = [checker(q) for q in qs]
        theirs = []
        for q in qs:
            robot.set_configuration(q)
            theirs.append(_brute_force(world, robot, checker.margin))
    assert ours == theirs
    assert 20 < sum(ours) < 140  # both outcomes occur: the test can fail either way


def test_collision_cases(shelf):
    world, scene = shelf
    robot = world.robot("panda")
    rng = np.random.default_rng(3)
    with world.preserved():
        ready = robot.configuration()
        assert CollisionChecker(world, robot)(ready)
        # a block where the hand is
        world.set_pose("b1", Pose(robot.tool_pose().position))
        hits = CollisionChecker(world, robot).collisions(ready)
        assert any(label == "b1" for _, label in hits)
    with world.preserved():
        # holding a block: the same arm configuration collides only because of what it holds
        x, y = scene.tiles["t03"]
        target = Pose((x - 0.05, y, scene.floor_z + 0.08), INTO_SHELF)
        q = robot.ik_free(target, CollisionChecker(world, robot), rng)
        robot.set_configuration(q)
        tool = np.array(robot.tool_pose().position)
        world.set_pose("b5", Pose(tuple(tool - [0.0, 0.0, 0.07])))  # hangs 5 cm too low
        world.attach("b5", "panda")
        hits = CollisionChecker(world, robot).collisions(q)
        assert ("b5", "shelf") in hits  # the held block goes into the shelf floor
        world.detach("b5")
        assert not any(a == "b5" for a, _ in CollisionChecker(world, robot).collisions(q))
    assert world.attachments == {}  # preserved() put everything back


def test_self_collision_is_caught(shelf):
    world, _ = shelf
    robot = world.robot("panda")
    folded = np.array([0.0, 1.5, 0.0, -3.0, 0.0, 3.7, 0.0])  # the hand folded onto the base
    with world.preserved():
        hits = CollisionChecker(world, robot).collisions(folded)
    assert any(a.startswith("panda:") and b.startswith("panda:") for a, b in hits)


def test_arm_arm_collision():
    with World() as world:
        left = world.add_robot("left", Pose((0.0, 0.0, 0.0)))
        right = world.add_robot("right", Pose((0.9, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0)))
        reach = np.array([0.0, 1.2, 0.0, -0.3, 0.0, 1.5, 0.0])  # stretched towards the other
        left_check = CollisionChecker(world, left)
        assert left_check(left.configuration())
        right.set_configuration(reach)
        assert CollisionChecker(world, left)(reach) is False  # both stretched: they meet
        assert any(label.startswith("right:")
                   for _, label in CollisionChecker(world, left).collisions(reach))
        right.set_configuration(PANDA_READY)
        assert CollisionChecker(world, left)(np.array(PANDA_READY))  # both ready: 17 cm apart


def test_rrt_connect_returns_valid_paths_and_refuses_impossible_goals(shelf):
    world, scene = shelf
    robot = world.robot("panda")
    rng = np.random.default_rng(4)
    with world.preserved():
        checker = CollisionChecker(world, robot)
        start = robot.configuration()
        x, y = scene.tiles["t01"]
        goal = robot.ik_free(Pose((x - 0.12, y, scene.floor_z + 0.07), INTO_SHELF), checker,
                             rng)
        assert goal is not None
        result = rrt_connect(checker, start, goal, robot.lower, robot.upper, rng,
                             time_limit=5.0)
        assert result.ok, result.reason
        assert np.allclose(result.path[0], start) and np.allclose(result.path[-1], goal)
        assert path_is_free(checker, result.path, 0.005)  # an independent, finer re-check
        blocked = np.array([0.0, 1.5, 0.0, -3.0, 0.0, 3.7, 0.0])
        refused = rrt_connect(checker, start, blocked, robot.lower, robot.upper, rng)
        assert refused.path is None and "goal configuration is in collision" in refused.reason
        # a goal that is free but cannot be reached in the time given: the budget holds
        begin = time.perf_counter()
        inside = rrt_connect(checker, start, goal, robot.lower, robot.upper, rng,
                             time_limit=0.0005)
        assert time.perf_counter() - begin < 0.5
        assert inside.path is None or path_is_free(checker, inside.path, 0.005)


def test_grasp_filter_keeps_only_the_open_side(shelf):
    world, _ = shelf
    every = box_grasps(world, "red")
    front = box_grasps(world, "red", allowed=[(1.0, 0.0, 0.0)])
    assert len(every) == 16 and len(front) == 2
    pose = world.pose("red")
    for grasp in front:
        assert np.allclose(grasp.approach(pose), [1.0, 0.0, 0.0])
        tool = grasp.tool_pose(pose).matrix()
        assert np.allclose(tool[:3, 2], [1.0, 0.0, 0.0])  # the tool's z is the approach
        assert grasp.pregrasp_pose(pose).position[0] < pose.position[0] - 0.05


def test_placement_inside_a_container():
    with World() as world:
        t, inner = 0.01, 0.2
        walls = [Part((inner + 2 * t, inner + 2 * t, t), (0, 0, t / 2)),
                 Part((t, inner, 0.1), (inner / 2 + t / 2, 0, 0.05 + t)),
                 Part((t, inner, 0.1), (-inner / 2 - t / 2, 0, 0.05 + t)),
                 Part((inner + 2 * t, t, 0.1), (0, inner / 2 + t / 2, 0.05 + t)),
                 Part((inner + 2 * t, t, 0.1), (0, -inner / 2 - t / 2, 0.05 + t))]
        world.add_compound("bin", walls, (0.5, 0.0, 0.0), category="container", colour="grey")
        world.add_box("big", (0.12, 0.12, 0.05), (1.5, 0.0, 0.025))
        world.add_box("small", (0.06, 0.06, 0.05), (1.5, 0.5, 0.025))
        region = Region((0.4, -0.1), (0.6, 0.1), t, "bin")
        rng = np.random.default_rng(5)
        placements = sample_placements(world, "big", region, rng)
        for _ in range(10):
            pose = next(placements)
            x, y, _ = pose.position
            assert 0.4 + 0.06 - 1e-6 <= x <= 0.6 - 0.06 + 1e-6 and abs(y) <= 0.04 + 1e-6
            assert world.pose("big").position[0] == 1.5  # the world was left as it was
        world.set_pose("big", next(placements))
        # the small block still fits beside it, and never overlaps it
        for _ in range(5):
            pose = next(sample_placements(world, "small", region, rng))
            if pose is not None:
                world.set_pose("small", pose)
                assert not pb.getClosestPoints(world.body("small").id, world.body("big").id,
                                               0.001, physicsClientId=world.client)
        tiny = Region((0.5, 0.0), (0.55, 0.05), t, "bin")
        assert next(sample_placements(world, "big", tiny, rng)) is None


def test_stacking_placement(shelf):
    world, _ = shelf
    with world.preserved():
        region = Region.top_of(world, "b2")
        pose = next(sample_placements(world, "b1", region, np.random.default_rng(6),
                                      yaws=(0.0,)))
        assert pose is not None
        top = world.bounds("b2")[1][2]
        assert pose.position[2] == pytest.approx(top + 0.05 + 0.002, abs=1e-4)  # half a block up
        world.set_pose("b1", pose)
        assert world.support("b1") == "b2"


def test_render_and_describe(shelf):
    from PIL import Image

    world, scene = shelf
    image = world.render(Camera(scene.camera.target, scene.camera.distance, scene.camera.yaw,
                                scene.camera.pitch, width=160, height=120))
    assert image.shape == (120, 160, 3) and image.dtype == np.uint8
    assert image.std() > 10 and len(np.unique(image.reshape(-1, 3), axis=0)) > 50
    png = world.render_png(Camera(width=64, height=48))
    assert Image.open(io.BytesIO(png)).size == (64, 48)
    text = world.describe()
    assert "red: red block (movable)" in text and "on shelf" in text
    again, _ = shelf_scene(6, seed=1)
    try:
        assert again.describe() == text
    finally:
        again.close()


def test_worlds_are_independent():
    a, _ = shelf_scene(3, seed=0)
    b = World()
    try:
        b.add_robot("panda")
        b.add_box("red", (0.12, 0.12, 0.12), (0.4, 0.0, 0.5))  # bigger than the finger gap
        q = b.robot("panda").configuration()
        ra = a.robot("panda")
        ra.set_configuration(np.zeros(7))
        assert np.allclose(b.robot("panda").configuration(), q)
        assert a.pose("red") != b.pose("red")
        assert set(a.bodies) != set(b.bodies)
        # the same question, different scenes, different answers
        target = Pose(b.pose("red").position)
        b.robot("panda").set_configuration(q)
        assert CollisionChecker(a, ra)(np.array(q))
        b.set_pose("red", Pose(b.robot("panda").tool_pose().position))
        assert not CollisionChecker(b, "panda")(np.array(q))
        assert target
    finally:
        a.close()
        b.close()


def test_bad_names_are_clear_errors(shelf):
    world, _ = shelf
    with pytest.raises(SimError, match="no body named 'blue'.*red"):
        world.pose("blue")
    with pytest.raises(SimError, match="no robot named"):
        world.robot("kuka")
    with pytest.raises(SimError, match="already has a body named 'red'"):
        world.add_box("red", (0.1, 0.1, 0.1), (0, 0, 0))
    with pytest.raises(SimError, match="no body named"):
        CollisionChecker(world, "panda", ignore=["ghost"])


def test_pick_and_place_streams_execute_in_physics():
    world, scene = shelf_scene(4, seed=3, boxed=False)
    try:
        robot = world.robot("panda")
        rng = np.random.default_rng(0)
        x, y = tile_centres()["t01"]
        streams = MotionStreams(world, rng, allowed_approaches=[(1.0, 0.0, 0.0)], yaws=(0.0,),
                                regions={"t01": Region((x - 0.04, y - 0.04),
                                                       (x + 0.04, y + 0.04), scene.floor_z,
                                                       "shelf")})
        body = "b2"  # on t02, in the front row
        start_pose = world.pose(body)
        before = world.snapshot()
        pick = None
        for (grasp,) in streams.sample_grasp(body):
            pick = next(streams.inverse_kinematics(body, start_pose, grasp))
            if pick:
                break
        place_pose = place = None
        for _ in range(10):
            sample = next(streams.sample_placement(body, "t01"))
            if sample is None:
                continue
            place = next(streams.inverse_kinematics(body, sample[0], grasp,
                                                    fluents=[("atpose", body, sample[0])]))
            if place:
                place_pose = sample[0]
                break
        assert pick and place
        home = Conf("panda", tuple(robot.configuration()))
        (to_pick,) = next(streams.plan_free_motion(home, pick[0]))
        (carry,) = next(streams.plan_holding_motion(pick[0], place[0], body, grasp))
        (back,) = next(streams.plan_free_motion(place[0], home,
                                                fluents=[("atpose", body, place_pose)]))
        assert world.snapshot() == before  # the streams left the world as it was
        assert streams.cfree_trajectory_pose(carry, "b1", world.pose("b1"))
        executor = Executor(world)
        executor.follow(to_pick)
        executor.follow(pick[1])
        executor.grasp("panda", body)
        executor.follow(pick[1].reverse())
        executor.follow(carry)
        executor.follow(place[1])
        executor.release(body)
        executor.follow(place[1].reverse())
        executor.follow(back)
        executor.settle()
        others = {name: pose for name, pose in before.poses
                  if name in world.movable() and name != body}
        report = executor.check({body: place_pose} | others, tolerance=0.01)
        assert report.ok, report.reason
    finally:
        world.close()


def test_a_path_that_fails_the_fine_recheck_is_replanned_finer():
    def check(q):  # a wall 2 cm thick that points 5 cm apart step over
        return not (0.51 <= q[0] <= 0.53 and -0.3 <= q[1] <= 0.3)

    rng = np.random.default_rng(7)
    result = rrt_connect(check, [0.0, 0.0], [1.0, 0.0], [-1.0, -1.0], [2.0, 2.0], rng,
                         time_limit=5.0)
    assert result.ok, result.reason
    assert result.stats["resolutions"][:2] == [0.05, 0.025]
    assert path_is_free(check, result.path, 0.001)


def test_streams_plug_into_the_pddlstream_wrappers(shelf):
    from coast_z3.streams.generator import from_gen_fn, from_test, get_next

    world, scene = shelf
    rng = np.random.default_rng(8)
    x, y = scene.tiles["t01"]
    streams = MotionStreams(world, rng, allowed_approaches=[(1.0, 0.0, 0.0)],
                            regions={"front": Region((x - 0.05, y - 0.05), (x + 0.05, y + 0.05),
                                                     scene.floor_z, "shelf")})
    grasps = from_gen_fn(streams.sample_grasp)("b5")
    batch, _ = get_next(grasps)
    assert len(batch) == 1 and batch[0][0].body == "b5"
    # a fluent stream: with b1 moved away (the state says so), its tile is free to place on
    before = world.snapshot()
    placements = from_gen_fn(streams.sample_placement)("b4", "front")
    away = Pose((1.5, 1.5, 0.05))
    fluent = from_gen_fn(streams.sample_placement)("b4", "front",
                                                   fluents=[("atpose", "b1", away)])
    blocked = [get_next(placements)[0] for _ in range(3)]
    freed = [get_next(fluent)[0] for _ in range(3)]
    assert all(b == [] for b in blocked)  # b1 stands on t01: nothing fits there
    assert all(len(f) == 1 for f in freed)
    assert world.snapshot() == before
    test = from_test(streams.cfree_pose_pose)
    assert get_next(test("b1", world.pose("b1"), "b2", world.pose("b2")))[0] == [()]
    assert get_next(test("b1", world.pose("b1"), "b2", world.pose("b1")))[0] == []


def test_kitchen_fixtures_two_arms_and_supports():
    from coast_z3.sim.fixtures import add_container, add_lid, add_plate, add_pot, add_table
    from coast_z3.sim.fixtures import inside as inside_of

    with World() as world:
        add_table(world)
        left = world.add_robot("left", Pose((0.0, -0.4, 0.0)))
        world.add_robot("right", Pose((0.0, 0.4, 0.0)))
        add_pot(world, "pot", position=(0.55, 0.0, 0.0))
        add_lid(world, "lid", position=(0.55, 0.0, 0.111))
        add_plate(world, "plate", position=(0.45, -0.3, 0.0))
        add_container(world, "bin", position=(0.45, 0.35, 0.0))
        world.add_box("food", (0.04, 0.04, 0.04), (0.45, 0.35, 0.031), colour="yellow")
        assert world.support("lid") == "pot" and world.support("food") == "bin"
        assert world.support("plate") == "table"
        region = inside_of(world, "bin")
        assert region.low == pytest.approx((0.33, 0.23)) and region.high == pytest.approx(
            (0.57, 0.47))
        assert "lid: brown lid (movable)" in world.describe()
        left.close_gripper()
        assert left.gripper() == 0.0
        left.open_gripper()
        assert left.gripper() == pytest.approx(0.04)
        # the lid is a cylinder: a hand pressed onto it collides
        check = CollisionChecker(world, left)
        q = left.ik_free(Pose((0.55, 0.0, 0.13), (1.0, 0.0, 0.0, 0.0)), lambda q: True,
                         np.random.default_rng(9))
        assert q is not None and not check(q)
        pot = inside_of(world, "pot")  # the square inscribed in the round floor
        assert pot.support == "pot" and pot.z == pytest.approx(0.01)
        assert pot.high[0] - pot.low[0] == pytest.approx(0.2 / np.sqrt(2))
        with pytest.raises(SimError, match="not a container"):
            inside_of(world, "plate")


def test_a_seed_gives_the_same_motion_on_a_slow_machine(monkeypatch):
    # the budget is a count: before, a 50 ms shortcut deadline and a 1 s planning limit
    # cut the work short on a loaded machine, and Shelf plans differed between runs
    import types

    from coast_z3.sim import motion

    def maze(q):  # two walls: the tree must go round both
        return not ((0.3 <= q[0] <= 0.4 and -1.0 <= q[1] <= 1.5)
                    or (0.7 <= q[0] <= 0.8 and -0.5 <= q[1] <= 2.0))

    def plan():
        return rrt_connect(maze, [0.0, 0.0], [1.0, 0.0], [-1.0, -1.0], [2.0, 2.0],
                           np.random.default_rng(3))

    quick = plan()
    ticks = iter(range(10**9))  # a machine where each look at the clock costs 10 ms
    monkeypatch.setattr(motion, "time", types.SimpleNamespace(
        perf_counter=lambda: next(ticks) * 0.01))
    slow = plan()
    assert quick.ok and slow.ok, slow.reason
    assert np.array_equal(quick.path, slow.path)
