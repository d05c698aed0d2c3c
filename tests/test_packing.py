"""Packing: the sim pieces it needs (box lid, top grasps, row placements, the physics check)
and the domain (its problems, its geometric failures, the reference file, end to end)."""

from __future__ import annotations

import numpy as np
import pytest

from coast_z3.errors import SimError
from coast_z3.sim import fixtures
from coast_z3.sim.fixtures import inside
from coast_z3.sim.geometry import Pose
from coast_z3.sim.samplers import box_grasps, packed_placements, top_grasps
from coast_z3.sim.stability import check_stability
from coast_z3.sim.world import World


def _box_world() -> World:
    world = World()
    fixtures.add_table(world)
    fixtures.add_container(world, "box", inner=(0.16, 0.28, 0.03), position=(0.5, 0.0, 0.0))
    fixtures.add_box_lid(world, "lid", "box", position=(0.4, -0.42, 0.0))
    return world


def test_box_lid_closes_the_box_and_is_grasped_by_its_knob():
    world = _box_world()
    with pytest.raises(SimError, match="2 parts|6 parts"):
        box_grasps(world, "lid")
    with pytest.raises(SimError, match="name the part"):
        top_grasps(world, "lid")
    grasps = top_grasps(world, "lid", part=fixtures.LID_KNOB, below_top=0.015)
    knob = world.body("lid").parts[fixtures.LID_KNOB]
    assert grasps and all(g.approach_local == (0.0, 0.0, -1.0) for g in grasps)
    top = knob.offset[2] + knob.size[2] / 2
    assert all(g.tool_in_body.position[2] == pytest.approx(top - 0.015) for g in grasps)
    closed = fixtures.closing_pose(world, "lid", "box", lift=0.002)
    assert closed.position[2] == pytest.approx(0.01 + 0.03 + 0.002)  # on the rim
    report = check_stability(world, ["lid"], poses=[("lid", closed)])
    assert report.stable, report.reason
    assert world.pose("lid").position[1] == pytest.approx(-0.42)  # the check put it back


def test_top_grasps_hold_a_slab_near_its_top_and_refuse_what_the_hand_cannot_span():
    world = _box_world()
    world.add_box("slab", (0.06, 0.26, 0.025), (0.5, 0.3, 0.0125))
    grasps = top_grasps(world, "slab", below_top=0.004)
    assert len(grasps) == 2  # across the 6 cm width, two wrist turns; not across 26 cm
    assert all(g.tool_in_body.position[2] == pytest.approx(0.0085) for g in grasps)
    world.add_box("wide", (0.2, 0.2, 0.02), (0.5, 0.6, 0.01))
    assert top_grasps(world, "wide") == []


def test_stability_sees_an_overhanging_block_fall_and_a_lid_on_a_tall_stack_tip():
    world = _box_world()
    world.add_box("big", (0.06, 0.08, 0.07), (0.5, 0.0, 0.047))
    world.add_box("small", (0.06, 0.08, 0.04), (0.5, 0.0, 0.104))
    assert check_stability(world, ["big", "small"]).stable
    report = check_stability(world, ["small"], poses=[("small", Pose((0.5, 0.065, 0.104)))])
    assert not report.stable and "small fell" in report.reason
    # a second small block makes the column taller than the closed box: the lid tips
    world.add_box("small2", (0.06, 0.08, 0.04), (0.5, 0.0, 0.146))
    closed = fixtures.closing_pose(world, "lid", "box", lift=0.002)
    assert not check_stability(world, ["lid", "big", "small", "small2"],
                               poses=[("lid", closed)]).stable
    with pytest.raises(SimError, match="no body"):
        check_stability(world, ["nothing"])


def test_stability_holds_the_bodies_not_checked_where_they_are():
    """A block on a slab floating in the air stays when only the block is checked (the slab
    is held in place: the question is about the block) and falls with it when both are."""
    world = _box_world()
    world.add_box("shelf", (0.2, 0.2, 0.02), (0.5, 0.5, 0.3))
    world.add_box("block", (0.06, 0.08, 0.04), (0.5, 0.5, 0.331))
    assert check_stability(world, ["block"]).stable
    report = check_stability(world, ["block", "shelf"])
    assert report.fell == ("block", "shelf") and report.moved["shelf"] > 0.05
    assert world.pose("shelf").position[2] == pytest.approx(0.3)  # put back


def test_packed_placements_fill_a_row_flush_and_then_run_out():
    world = _box_world()
    region = inside(world, "box")
    rng = np.random.default_rng(0)
    placed = []
    for i in range(4):
        world.add_box(f"b{i}", (0.06, 0.08, 0.05), (0.3, 0.5 + 0.1 * i, 0.025))
        pose = next(packed_placements(world, f"b{i}", region, rng))
        if pose is None:
            break
        world.set_pose(f"b{i}", pose)
        placed.append(pose)
    assert len(placed) == 3  # 3 x 8 cm and the gaps fit in 28 cm; a fourth does not
    ys = sorted(p.position[1] for p in placed)
    assert all(b - a >= 0.08 + 0.006 - 1e-6 for a, b in zip(ys, ys[1:]))
    assert all(p.position[0] == pytest.approx(0.5) for p in placed)  # centred across


# ---------------------------------------------------------------------------- the domain
def test_benchmark_set_is_fixed_sorted_and_fits():
    from coast_z3.domains import packing

    sizes = [len(kinds) for kinds, _ in packing.BENCHMARK]
    assert sizes == sorted(sizes) and [sizes.count(n) for n in (3, 4, 5, 6)] == [7, 8, 8, 7]
    assert packing.composition(5, 3) == packing.composition(5, 3)
    assert all(packing.fits(kinds) for kinds, _ in packing.BENCHMARK)
    assert any("slab" in kinds for kinds, _ in packing.BENCHMARK)
    assert any("slab" not in kinds for kinds, _ in packing.BENCHMARK)
    assert not packing.fits(("big", "big", "big", "big"))  # two big ones never stack
    with pytest.raises(ValueError, match="3 to 6 items"):
        packing.composition(7, 0)


def test_domain_is_blind_to_volume():
    """No action precondition and no stream declaration reads an item's kind: only the
    constraints file may; the stream code never names one either."""
    from coast_z3.domains import packing
    from coast_z3.domains.packing import streams
    from coast_z3.streams.problem import load

    loaded = load(packing.benchmark_problem(1))
    kinds = ("slab", "block", "bigblock", "smallblock")
    for action in loaded.domain.actions:
        text = str(action.precondition).lower()
        assert not any(f"'{k}'" in text or f"({k} " in text for k in kinds), action.name
    assert not any(f"({k} " in packing.STREAM_PDDL.lower() for k in kinds)
    with open(streams.__file__, encoding="utf-8") as handle:
        source = handle.read()
    assert not any(k in source for k in ("BigBlock", "SmallBlock", "scene.items["))


def test_a_full_floor_and_a_tall_stack_fail_geometrically():
    """The same streams succeed or fail by where the state puts the items (the fluents)."""
    from coast_z3.domains import packing
    from coast_z3.domains.packing.streams import PackingStreams

    problem = packing.problem(("big", "small", "small", "small"), 0)
    world = problem.world
    streams = PackingStreams(world, problem.scene, np.random.default_rng(0))
    state: list[tuple] = []
    for name in ("small1", "small2", "small3"):
        (pose,) = next(streams.sample_floor(name, fluents=state))
        state.append(("atpose", name, pose))
    assert next(streams.sample_floor("big1", fluents=state)) is None  # the row is full
    assert next(streams.sample_lid("lid", fluents=state)) is not None
    (on_top,) = next(streams.sample_stack("big1", "small1", fluents=state))
    taller = [*state, ("atpose", "big1", on_top)]
    assert next(streams.sample_lid("lid", fluents=taller)) is not None  # 4 + 7 cm fit
    (third,) = next(streams.sample_stack("small2", "big1", fluents=[
        f for f in taller if f[1] != "small2"]))
    tallest = [f for f in taller if f[1] != "small2"] + [("atpose", "small2", third)]
    assert next(streams.sample_lid("lid", fluents=tallest)) is None  # 15 cm do not
    assert list(streams.sample_stack("big1", "big1", fluents=state)) == []


def test_reference_file_loads_through_the_sandbox_and_is_labelled():
    from coast_z3.constraints.loader import load_constraints
    from coast_z3.domains import packing
    from coast_z3.streams.problem import load, named_problem

    assert "HAND-WRITTEN" in packing.REFERENCE_CONSTRAINTS
    loaded = load(packing.benchmark_problem(8))
    with packing.reference_constraints_path() as path:
        rules = load_constraints(path, loaded.domain, named_problem(loaded), trusted=False)
    assert {"slab-covers-floor", "floor-row", "two-high", "one-on-a-block"} <= {
        c.id for c in rules.constraints}


def test_a_small_packing_problem_end_to_end():
    """Plan with the reference file, refine (fluent placements read the poses the earlier
    steps bound: before stream plans ordered fluent results by first use, the second floor
    placement read an unbound pose and raised), then replay in physics."""
    from coast_z3.domains import packing
    from coast_z3.domains.registry import get_domain
    from coast_z3.refine.solve import solve

    domain = get_domain("packing")
    with packing.reference_constraints_path() as path:
        solution = solve(domain.problem(1), method="viz-coast", constraints=str(path),
                         max_time=120)
    assert solution.plan is not None and solution.stats["refinement_failures"] == 0
    names = [a.name for a in solution.plan]
    assert names[:2] == ["pick", "place-floor"] and names[-1] == "place-lid"
    assert solution.plan[1].args[0] == "slab"  # the slab covers the floor
    run = domain.execute(1, solution.plan, None)
    assert run.ok, run.reason


def test_picture_and_text_show_every_object():
    from coast_z3.domains.registry import get_domain

    domain = get_domain("packing")
    png = domain.render_png(23)
    assert png.startswith(b"\x89PNG")
    text = domain.describe(23)
    for name in ("slab", "big1", "small4", "lid", "box"):
        assert name in text
    assert "closed box is 0.12 m tall inside" in text
    assert domain.problem_sizes(23) == 6 and "from above" in domain.grasp_specification


def test_fluent_results_come_in_the_order_the_plan_uses_them():
    """A floor pose is sampled with the poses of the items placed before it bound, so the
    stream plan puts the fluent results in the order of the steps relying on them, whatever
    the items' names (before: by name, and a floor placement could read an unbound pose)."""
    from coast_z3.domains import packing
    from coast_z3.pddl import ground
    from coast_z3.planners import PlanStatus, create_planner
    from coast_z3.streams.optimistic import stream_plan
    from coast_z3.streams.problem import load, optimistic_problem

    loaded = load(packing.benchmark_problem(0))  # big1, big2, small1: all fit on the floor
    problem, facts = optimistic_problem(loaded)
    # Fast Downward's plan is the shortest one: every item on the floor (the SAT planner's
    # stacks would make the reversed order below no plan at all)
    result = create_planner("fd").solve(ground(loaded.domain, problem))
    assert result.status is PlanStatus.SOLVED
    steps = [(a.name, a.args) for a in result.plan]
    pairs = [steps[i:i + 2] for i in range(0, len(steps), 2)]
    items, lid = [p for p in pairs if p[1][0] == "place-floor"], [p for p in pairs
                                                                   if p[1][0] != "place-floor"]
    assert len(items) == 3 and len(lid) == 1
    for order in (items, items[::-1]):
        plan = [step for pair in (*order, *lid) for step in pair]
        ordered = stream_plan(loaded.domain, plan, facts)
        floors = [r.inputs[0] for r in ordered if r.stream.name == "sample-floor"]
        assert floors == [pair[1][1][0] for pair in order]
