"""The toy line world: a real refinement failure for incremental, none for viz-coast with
the reference constraints; the stream-free PDDLStream blocksworld."""

from __future__ import annotations

import pytest

import coast_z3
from coast_z3.domains import toy


@pytest.mark.parametrize("n", [2, 3])
def test_incremental_fails_to_refine_first_and_viz_coast_does_not(n, tmp_path):
    rules = tmp_path / "toy_rules.py"
    rules.write_text(toy.REFERENCE_CONSTRAINTS)
    plain = coast_z3.solve(toy.problem(n, seed=1), method="incremental", planner="pysat",
                           max_time=60)
    guided = coast_z3.solve(toy.problem(n, seed=1), method="viz-coast", planner="pysat",
                            constraints=str(rules), max_time=60)
    for solution in (plain, guided):
        assert solution.stats["status"] == "solved", solution.stats["reason"]
        names = [(a.name, a.args[0]) for a in solution.plan]
        assert names.index(("pick", "b1")) < names.index(("place", "red"))  # blocker first
        red = [a.args[1] for a in solution.plan if a.name == "place" and a.args[0] == "red"]
        assert toy.GOAL[0] + 0.5 <= red[-1] <= toy.GOAL[1] - 0.5  # inside, red is 1.0 wide
    assert plain.stats["refinement_failures"] >= 1
    assert guided.stats["refinement_failures"] == 0


def test_seeded_and_reproducible():
    first = coast_z3.solve(toy.problem(3, seed=4), planner="pysat", max_time=60)
    again = coast_z3.solve(toy.problem(3, seed=4), planner="pysat", max_time=60)
    assert first.plan == again.plan


def test_toy_sizes_are_checked():
    with pytest.raises(ValueError, match="2 to 8 blocks"):
        toy.problem(9)


@pytest.mark.parametrize("method", ["incremental", "viz-coast"])
def test_pddlstream_blocksworld_without_streams(method):
    solution = coast_z3.solve(toy.blocksworld(4), method=method, planner="pysat")
    plan, cost, _ = solution
    assert cost == len(plan) and plan[-1].name == "stack"
    assert solution.stats["refinement_failures"] == 0


def test_picture_is_a_labelled_scene_of_the_right_size_and_stable():
    import io

    from PIL import Image

    from coast_z3.domains.registry import get_domain

    bundled = get_domain("toy")
    png = bundled.render_png(12)
    image = Image.open(io.BytesIO(png))
    assert image.size == (800, 260)
    colours = image.convert("RGB").getcolors(maxcolors=100_000)
    assert len(colours) > 5  # blocks, region, table, labels: not blank
    assert (214, 39, 40) in {c for _, c in colours}  # the red block is drawn in red
    assert png == bundled.render_png(12)  # same bytes: transcripts hash images
    text = bundled.describe(12)
    assert text == bundled.describe(12)
    assert "b1: centre 13.000, width 1.800, occupies [12.100, 13.900], in goal, table" in text
    assert "Goal: red inside the goal region." in text


def test_the_kinematic_toy_needs_its_moves_and_incremental_solves_it():
    from coast_z3 import solve

    s = solve(toy.kinematic_problem(2, 0), method="incremental", seed=0, max_time=60)
    assert s.stats["status"] == "solved"
    assert [a.name for a in s.plan] == ["move", "pick", "move", "place"] * 2
    assert s.stats["refinement_failures"] <= 2
