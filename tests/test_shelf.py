"""The Shelf domain: its problems, its geometric failures, the reference file, end to end."""

from __future__ import annotations

import json

import numpy as np
import pytest

from coast_z3.cli import main
from coast_z3.constraints.loader import load_constraints
from coast_z3.domains import shelf
from coast_z3.domains.registry import BundledDomain, domain_names, get_domain, register_domain
from coast_z3.domains.shelf.streams import ShelfStreams
from coast_z3.errors import CoastZ3Error
from coast_z3.refine.solve import solve
from coast_z3.sim.collision import CollisionChecker
from coast_z3.streams.problem import load, named_problem


def test_benchmark_set_is_fixed_sorted_and_seeded():
    sizes = [blocks for blocks, _ in shelf.BENCHMARK]
    assert len(sizes) == 30 and sizes == sorted(sizes)
    assert [sizes.count(n) for n in range(3, 9)] == [5] * 6
    assert shelf.layout(6, 2) == shelf.layout(6, 2)
    assert len({shelf.layout(*entry) for entry in shelf.BENCHMARK}) == 30
    for blocks, seed in shelf.BENCHMARK:
        tiles = shelf.layout(blocks, seed)
        assert tiles[0].startswith("t2") and len(set(tiles)) == blocks  # red at the back
    with pytest.raises(ValueError, match="3 to 8 blocks"):
        shelf.layout(9, 0)


def test_domain_is_blind_to_the_corridor():
    """No action and no stream declaration reads InFront: only the constraints file may."""
    loaded = load(shelf.benchmark_problem(0))
    for action in loaded.domain.actions:
        assert "infront" not in str(action.precondition).lower()
    assert "infront" not in shelf.STREAM_PDDL.lower()
    with open(shelf.streams.__file__, encoding="utf-8") as handle:
        source = handle.read().replace("no stream looks at ``InFront``", "")
    assert "InFront" not in source and "infront" not in source.lower()


def test_home_is_collision_free_and_grasps_come_from_the_front():
    problem = shelf.problem(3, 0)
    world = problem.world
    robot = world.robot("panda")
    assert CollisionChecker(world, robot)(np.array(shelf.HOME))
    streams = ShelfStreams(world, problem.scene, np.random.default_rng(0))
    (grasp,) = next(streams.sample_grasp("red"))
    assert grasp.approach(world.pose("red")) == pytest.approx([1.0, 0.0, 0.0])


def test_a_block_in_front_makes_inverse_kinematics_fail_geometrically():
    """The same pick is solvable once the block in front is moved away (by the fluents
    alone: the stream reads the state, never a symbolic rule)."""
    problem = shelf.problem(3, 0)
    world, scene = problem.world, problem.scene
    red_tile = scene.blocks["red"]
    front = f"t1{red_tile[2]}"
    blocker = next(b for b, t in scene.blocks.items() if b != "red")
    streams = ShelfStreams(world, scene, np.random.default_rng(1))
    (grasp,) = next(streams.sample_grasp("red"))
    (in_front,) = next(streams.sample_place(blocker, front))
    poses = {b: world.pose(b) for b in scene.blocks}
    blocked = [("atpose", b, p) for b, p in poses.items() if b != blocker]
    blocked.append(("atpose", blocker, in_front))
    clear = [("atpose", b, p) for b, p in poses.items() if b != blocker]
    clear.append(("atpose", blocker, next(streams.sample_place(blocker, "t03"))[0]))
    ik = streams.inverse_kinematics("red", grasp, poses["red"], fluents=blocked)
    assert all(next(ik) is None for _ in range(2))
    ik = streams.inverse_kinematics("red", grasp, poses["red"], fluents=clear)
    assert any(next(ik) is not None for _ in range(4))


def test_reference_file_loads_through_the_sandbox():
    loaded = load(shelf.benchmark_problem(0))
    with shelf.reference_constraints_path() as path:
        rules = load_constraints(path, loaded.domain, named_problem(loaded), trusted=False)
    assert set(rules.ids()) == {"pick-corridor", "place-corridor"}
    assert "HAND-WRITTEN" in shelf.REFERENCE_CONSTRAINTS


def test_registry_lists_shelf_and_takes_a_users_domain(capsys, monkeypatch):
    from coast_z3.domains import registry

    assert {"toy", "shelf"} <= set(domain_names())
    assert main(["list-domains", "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)["domains"]}
    assert rows["shelf"]["problems"] == 30 and rows["shelf"]["sizes"] == [3, 4, 5, 6, 7, 8]
    assert rows["shelf"]["execute"] and not rows["toy"]["execute"]
    monkeypatch.setattr(registry, "_FACTORIES", dict(registry._FACTORIES))
    toy = get_domain("toy")
    register_domain("mine", lambda: toy, replace=True)
    assert get_domain("mine").name == "mine"
    with pytest.raises(CoastZ3Error, match="already registered"):
        register_domain("shelf", lambda: toy)
    register_domain("broken", lambda: "not a domain", replace=True)
    with pytest.raises(CoastZ3Error, match="not a BundledDomain"):
        get_domain("broken")
    assert isinstance(get_domain("shelf"), BundledDomain)


def test_render_shows_every_block_and_describe_names_the_tiles(tmp_path):
    from io import BytesIO

    from PIL import Image

    bundled = get_domain("shelf")
    index = 29  # 8 blocks
    image = np.asarray(Image.open(BytesIO(bundled.render_png(index))).convert("RGB"))
    from coast_z3.sim.world import COLOURS

    blocks, seed = shelf.BENCHMARK[index]
    colours = ["red", "blue", "green", "yellow", "purple", "orange", "cyan", "pink"][:blocks]
    for name in colours:  # each block's colour covers a patch of the image: none is hidden
        target = np.array(COLOURS[name][:3]) * 255
        near = np.all(np.abs(image.astype(float) - target) < 40, axis=2)
        assert near.sum() > 150, name
    text = bundled.describe(index)
    assert "t11 (goal tile)" in text and "roof" in text and "red: red block" in text


def test_end_to_end_plan_refine_execute(tmp_path, capsys):
    """A 3-block problem with the red block boxed in: solved with the reference file
    without a refinement failure, and the plan does what it says in physics."""
    gif = tmp_path / "plan.gif"
    code = main(["solve", "--domain", "shelf", "--problem", "0", "--method", "viz-coast",
                 "--constraints", "reference", "--gif", str(gif), "--json"])
    payload = json.loads(capsys.readouterr().out)
    assert code == 0, payload
    stats = payload["stats"]
    assert stats["constraints_source"].startswith("reference (hand-written")
    assert stats["refinement_failures"] == 0
    assert stats["execution"] == {"ok": True, "reason": stats["execution"]["reason"]}
    assert [step[0] for step in payload["plan"]][-1] == "place"
    assert payload["plan"][-1][1] == "red" and payload["plan"][-1][3] == "t11"
    assert gif.read_bytes()[:6] == b"GIF89a"


@pytest.mark.slow
def test_without_constraints_the_blocked_plan_fails_to_refine():
    """Problem 0 has a block in front of the red one: incremental (no file) plans through
    it and meets a refinement failure at inverse kinematics (whether it then solves within
    the time is the benchmark's business: 100 s here once, a timeout at 45 s another time)."""
    solution = solve(shelf.benchmark_problem(0), method="incremental", max_time=20)
    assert solution.stats["refinement_failures"] >= 1
    assert solution.stats["streams"]["inverse-kinematics"]["successes"] < \
        solution.stats["streams"]["inverse-kinematics"]["attempts"]


def test_solve_flags_are_checked(capsys):
    assert main(["solve", "--domain", "toy", "--execute"]) == 2
    assert "no physics" in capsys.readouterr().err
    assert main(["solve", "--domain", "shelf", "--method", "coast+fd", "--constraints",
                 "reference"]) == 2
    assert "takes no --constraints" in capsys.readouterr().err


@pytest.mark.slow
def test_demo_exits_0_and_writes_its_files(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["methods"]["viz-coast"]["refinement_failures"] == 0
    assert payload["methods"]["viz-coast"]["execution"]["ok"]
    assert (tmp_path / "scene.png").stat().st_size > 1000
    assert (tmp_path / "plan.gif").read_bytes()[:6] == b"GIF89a"
